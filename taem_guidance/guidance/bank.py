"""The bank command: wings level, or the heading-to-target law towards a runway's A&L interface point.

A target (parameters ``target_downrange_m``, ``target_crossrange_m``, ``target_heading_rad``; NaN
downrange: none) is the A&L interface point in the TAEM frame (``msg_defs/msg/VehicleState.msg``:
x along the initial heading, y to its left) and the runway heading there. The bank law
(``bank_law``) says how the guidance banks:

* ``wings_level``: no bank, whatever the law of the alpha command: the vertical plane of the thesis,
  the default;
* ``heading_to_target``: the simple law, a baseline for a runway guidance to come: bank towards the
  bearing of the target, ``sigma = clip(BANK_PER_HEADING_ERROR (psi - bearing), +-TO_TARGET_MAX_BANK_DEG)``
  (a positive bank turns right, so a heading left of the bearing banks right), with the heading
  error wrapped to (-180, 180] deg. It steers the glide to the point; it manages no energy (the
  alpha command is today's guidance's: maximum range, so a target nearer than the footprint's far
  edge is overflown) and does not align with the runway heading.

Units: ft, rad for the states, deg for the bank.
"""

import math
from dataclasses import dataclass
from enum import Enum
from typing import TYPE_CHECKING

from taem_sim.constants import RAD_TO_DEG

if TYPE_CHECKING:  # the sample imports the settings, which import this module
    from taem_guidance.guidance.sample import VehicleSample

BANK_PER_HEADING_ERROR = 1.5       # deg of bank per deg of heading error
TO_TARGET_MAX_BANK_DEG = 30.0


class BankLaw(Enum):
    """How the guidance banks (parameter ``bank_law``)."""

    WINGS_LEVEL = "wings_level"
    HEADING_TO_TARGET = "heading_to_target"


@dataclass(frozen=True)
class Target:
    """The A&L interface point of a runway in the TAEM frame (ft) and the runway heading there (rad)."""

    downrange_ft: float
    crossrange_ft: float
    heading_rad: float

    def miss_ft(self, downrange_ft: float, crossrange_ft: float) -> float:
        """Horizontal distance from (downrange, crossrange) to the target point."""
        return math.hypot(downrange_ft - self.downrange_ft, crossrange_ft - self.crossrange_ft)


def wrapped_rad(angle_rad: float) -> float:
    """An angle wrapped to (-pi, pi]."""
    wrapped = math.remainder(angle_rad, 2.0 * math.pi)
    return math.pi if wrapped == -math.pi else wrapped


def bank_deg(law: BankLaw, target: Target | None, sample: "VehicleSample") -> float:
    """The bank command (deg, positive right wing down) of ``law`` at ``sample``."""
    if law is BankLaw.WINGS_LEVEL or target is None:
        return 0.0
    bearing = math.atan2(target.crossrange_ft - sample.crossrange_ft, target.downrange_ft - sample.range_ft)
    error_deg = wrapped_rad(sample.heading_rad - bearing) * RAD_TO_DEG
    return min(max(BANK_PER_HEADING_ERROR * error_deg, -TO_TARGET_MAX_BANK_DEG), TO_TARGET_MAX_BANK_DEG)
