"""Runway targets drawn per flight in a campaign: the dispersion file's ``target`` section.

    target:
      footprint_band: 0.8                                           # the middle 80 % between the edges
      heading_offset_deg: {distribution: uniform, low: -30, high: 30}

Each flight's target (``banked.Target``: the A&L interface point and runway heading in the TAEM frame)
is drawn uniformly over the area of the *nominal* footprint from the case's TAEM start
(``prediction.footprint``: the guidance's nominal model, no dispersion), keeping to the middle
``footprint_band`` of the span between its near and far edges in each direction; the runway heading
is the bearing of the point from the TAEM start plus ``heading_offset_deg``. Whether the dispersed
vehicle can still reach it is what the flight finds out (the guidance says so, and the row records
both). The draws come from the flight's own stream, so they depend on (seed, flight) alone.
"""

import math
from dataclasses import dataclass
from functools import cache
from typing import TYPE_CHECKING

import numpy as np

from taem_guidance.guidance.settings import WARM_UP_TIME_LIMIT_S
from taem_guidance.prediction.banked import Target
from taem_guidance.prediction.footprint import Footprint, footprint
from taem_guidance.prediction.optimize import OptimizerOptions
from taem_sim.case import FlightCase
from taem_sim.constants import DEG_TO_RAD

if TYPE_CHECKING:  # campaign.spec parses the section and imports this module
    from taem_guidance.campaign.spec import Distribution

TARGET_KEY = "target"
TARGET_KEYS = ("footprint_band", "heading_offset_deg")
# A draw outside the band is drawn again; this many tries without one means the band is empty.
MAX_TRIES = 10000


@cache
def nominal_footprint(case: FlightCase) -> Footprint:
    """The footprint of the nominal model from ``case``'s TAEM start (computed once per case and process).

    Its maximum-range solve gets the time limit a cold numba compile fits in: the draws must not depend on
    the machine, and ``taem campaign rerun`` draws its flight before any kernel is loaded (in a fresh tree
    the default 30 s stopped the solve, and the rerun said there was no footprint)."""
    return footprint(case.initial_energy_ft, case.velocity_fps, case.flight_path_angle_rad, case.final_energy_ft,
                     solve_options=OptimizerOptions(time_limit_s=WARM_UP_TIME_LIMIT_S))


@dataclass(frozen=True)
class TargetDraws:
    """How each flight's runway target is drawn (module docstring); ``heading_offset`` is a spec distribution."""

    footprint_band: float
    heading_offset: "Distribution"   # campaign.spec's (deg)

    def __post_init__(self) -> None:
        if not 0.0 < self.footprint_band <= 1.0:
            raise ValueError(f"{TARGET_KEY}.footprint_band: must be in (0, 1], got {self.footprint_band:g}")

    def draw(self, rng: np.random.Generator, case: FlightCase) -> Target:
        """A target uniform over the band of ``case``'s nominal footprint, and its runway heading."""
        reach = nominal_footprint(case)
        points = np.array([(p["downrange_ft"], p["crossrange_ft"]) for p in reach.edge_points()])
        low, high = points.min(axis=0), points.max(axis=0)
        for _ in range(MAX_TRIES):
            x, y = rng.uniform(low, high)
            if reach.reaches(x, y, self.footprint_band):
                heading = math.atan2(y, x) + self.heading_offset.draw(rng) * DEG_TO_RAD
                return Target(float(x), float(y), math.remainder(heading, 2.0 * math.pi))
        raise ValueError(f"{TARGET_KEY}: no point of the nominal footprint's band found in {MAX_TRIES} draws")

    def to_mapping(self) -> dict:
        return {"footprint_band": self.footprint_band, "heading_offset_deg": self.heading_offset.to_mapping()}
