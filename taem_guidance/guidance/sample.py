"""One received vehicle state (``VehicleSample``), whether it may be flown from, and the
fallback laws' command at it."""

import math
from dataclasses import dataclass

import numpy as np

from taem_guidance.estimation.estimate import StateMeasurement
from taem_guidance.guidance.settings import FallbackLaw, _CDPQEG
from taem_guidance.laws.qeg import max_ld_alpha_point_deg, qeg_alpha_command_point
from taem_guidance.laws.trained_law import TrainedLaw
from taem_sim.case import ALTITUDE_RANGE_FT, FLIGHT_PATH_ANGLE_RANGE_DEG, VELOCITY_RANGE_FPS
from taem_sim.constants import (
    DEG_TO_RAD, GRAVITY_FPS2,
)
from taem_sim.dynamics import flight_condition_point
from taem_sim.stamps import seconds


@dataclass(frozen=True)
class VehicleSample:
    """One received vehicle state in the flight model's units; ``stamp_ns`` is its sim-time stamp."""

    stamp_ns: int
    velocity_fps: float
    flight_path_angle_rad: float
    altitude_ft: float
    range_ft: float
    time_s: float
    # What the estimator needs besides (NaN when unknown: then only the wind is learnt).
    dynamic_pressure_psf: float = math.nan
    alpha_deg: float = math.nan   # flown
    measured_mach: float = math.nan   # the state's Mach number: with V, the speed of sound met
    heading_rad: float = 0.0      # TAEM frame (VehicleState.msg): from the initial heading, positive left
    crossrange_ft: float = 0.0    # to the left of the initial track
    bank_deg: float = 0.0         # flown, positive right wing down

    @property
    def measurement(self) -> StateMeasurement:
        return StateMeasurement(self.stamp_s, self.velocity_fps, self.flight_path_angle_rad, self.altitude_ft,
                                self.range_ft, self.dynamic_pressure_psf, self.alpha_deg, self.measured_mach,
                                self.heading_rad, self.bank_deg)

    @property
    def stamp_s(self) -> float:
        return seconds(self.stamp_ns)

    @property
    def energy_ft(self) -> float:
        # energy_height_ft's arithmetic, in Python: a compiled call costs more than it does.
        return self.altitude_ft + self.velocity_fps * self.velocity_fps / (2.0 * GRAVITY_FPS2)

    @property
    def mach(self) -> float:
        """The Mach number the laws fly by: the state's, else the thesis atmosphere's at this V and h."""
        if math.isfinite(self.measured_mach) and self.measured_mach > 0.0:
            return self.measured_mach
        return flight_condition_point(self.velocity_fps, self.altitude_ft)[0]

    @property
    def predictor_state(self) -> np.ndarray:
        """(V ft/s, gamma rad, range ft, time s), the state vector of ``predict``/``optimize``."""
        return np.array([self.velocity_fps, self.flight_path_angle_rad, self.range_ft, self.time_s])

    @property
    def banked_state(self) -> np.ndarray:
        """(V ft/s, gamma rad, heading rad, downrange ft, crossrange ft, time s), ``banked``'s state vector."""
        return np.array([self.velocity_fps, self.flight_path_angle_rad, self.heading_rad, self.range_ft,
                         self.crossrange_ft, self.time_s])


def state_problem(sample: VehicleSample) -> str | None:
    """Why a state must not be flown from (not finite, outside the model's envelope), or None."""
    values = {"velocity": sample.velocity_fps, "flight-path angle": sample.flight_path_angle_rad,
              "altitude": sample.altitude_ft, "downrange": sample.range_ft, "time since start": sample.time_s}
    bad = [name for name, value in values.items() if not math.isfinite(value)]
    if bad:
        return f"not finite: {', '.join(bad)}"
    limits = (("velocity", sample.velocity_fps, VELOCITY_RANGE_FPS, "ft/s"),
              ("altitude", sample.altitude_ft, ALTITUDE_RANGE_FT, "ft"),
              ("flight-path angle", sample.flight_path_angle_rad / DEG_TO_RAD, FLIGHT_PATH_ANGLE_RANGE_DEG, "deg"))
    for name, value, (low, high), unit in limits:
        if not low <= value <= high:
            return f"{name} {value:.6g} {unit} outside [{low:g}, {high:g}] {unit}"
    return None



def fallback_alpha_deg(law: FallbackLaw, sample: VehicleSample, lambda_cl_per_s: float,
                       trained_law: TrainedLaw | None = None) -> float:
    """Angle of attack (deg) of the fallback ``law`` at ``sample`` (a valid state); TRAINED flies ``trained_law``."""
    if law is FallbackLaw.TRAINED:
        return trained_law.alpha_deg(sample.velocity_fps, sample.flight_path_angle_rad, sample.altitude_ft)
    if law is FallbackLaw.CDPQEG:
        return qeg_alpha_command_point(_CDPQEG, sample.velocity_fps, sample.flight_path_angle_rad, sample.altitude_ft,
                                       lambda_cl_per_s, True)
    return max_ld_alpha_point_deg(sample.velocity_fps, sample.altitude_ft)
