"""The bank command: wings level, or the heading-to-target law towards a runway's A&L interface point.

A target (parameters ``target_downrange_m``, ``target_crossrange_m``, ``target_heading_rad``; NaN
downrange: none) is the A&L interface point in the TAEM frame (``msg_defs/msg/VehicleState.msg``:
x along the initial heading, y to its left) and the runway heading there. The bank law
(``bank_law``) says how the guidance banks:

* ``runway``, the default: with a target, every plan is solved to it (``prediction.optimize``: a bank
  profile beside alpha's; the miss, the final approach on the runway's centreline and heading, and a
  steady hand-over in the objective and constraints) and its bank flown, closed on its ground track
  (``track_correction_deg``); the fallback laws fly wings level. Without a target it is wings level:
  maximum range, the thesis's problem;
* ``wings_level``: no bank, whatever the law of the alpha command: the vertical plane of the thesis;
* ``heading_to_target``: the simple law, the runway guidance's baseline: bank towards the
  bearing of the target, ``sigma = clip(BANK_PER_HEADING_ERROR (psi - bearing), +-TO_TARGET_MAX_BANK_DEG)``
  (a positive bank turns right, so a heading left of the bearing banks right), with the heading
  error wrapped to (-180, 180] deg. It steers the glide to the point; it manages no energy (the
  alpha command is today's guidance's: maximum range, so a target nearer than the footprint's far
  edge is overflown) and does not align with the runway heading.

Units: ft, rad for the states, deg for the bank.
"""

import math
from enum import Enum
from typing import TYPE_CHECKING

from taem_guidance.prediction.banked import Target, wrapped_rad
from taem_sim.constants import BANK_MAX_DEG, RAD_TO_DEG

if TYPE_CHECKING:  # the sample imports the settings, which import this module
    from taem_guidance.guidance.sample import VehicleSample

BANK_PER_HEADING_ERROR = 1.5       # deg of bank per deg of heading error
TO_TARGET_MAX_BANK_DEG = 30.0
# A runway plan's ground track is closed with the same heading gain, steering back onto the track
# over this distance (the heading aims at a point this far ahead on it).
TRACK_LOOKAHEAD_FT = 20000.0


class BankLaw(Enum):
    """How the guidance banks (parameter ``bank_law``)."""

    RUNWAY = "runway"
    WINGS_LEVEL = "wings_level"
    HEADING_TO_TARGET = "heading_to_target"


def bank_deg(law: BankLaw, target: Target | None, sample: "VehicleSample") -> float:
    """The bank command (deg, positive right wing down) of ``law`` at ``sample``."""
    if law is not BankLaw.HEADING_TO_TARGET or target is None:
        return 0.0
    bearing = math.atan2(target.crossrange_ft - sample.crossrange_ft, target.downrange_ft - sample.range_ft)
    error_deg = wrapped_rad(sample.heading_rad - bearing) * RAD_TO_DEG
    return min(max(BANK_PER_HEADING_ERROR * error_deg, -TO_TARGET_MAX_BANK_DEG), TO_TARGET_MAX_BANK_DEG)


def track_correction_deg(sample: "VehicleSample", downrange_ft: float, crossrange_ft: float,
                         heading_rad: float) -> float:
    """The bank (deg) added to a runway plan's to bring ``sample`` back onto the plan's ground track, given the
    track's point nearest the sample and its heading there: the heading error from the track's heading turned
    towards the track, ``atan(d / TRACK_LOOKAHEAD_FT)`` for a sample d ft to its left, times
    BANK_PER_HEADING_ERROR. Whether the sample is early or late on the track for its energy is energy
    management, the plans' business."""
    left_ft = (-(sample.range_ft - downrange_ft) * math.sin(heading_rad)
               + (sample.crossrange_ft - crossrange_ft) * math.cos(heading_rad))
    wanted_rad = heading_rad - math.atan(left_ft / TRACK_LOOKAHEAD_FT)
    return BANK_PER_HEADING_ERROR * wrapped_rad(sample.heading_rad - wanted_rad) * RAD_TO_DEG


def limit_bank_deg(bank_deg: float) -> float:
    """A bank command within the vehicle's +-BANK_MAX_DEG (the truth holds no more)."""
    return min(max(bank_deg, -BANK_MAX_DEG), BANK_MAX_DEG)
