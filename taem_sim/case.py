"""A TAEM flight case: the initial state and the A&L-interface target, validated against the envelope."""

import math
from dataclasses import dataclass

from taem_sim.constants import (
    DEG_TO_RAD, INTERFACE_ALTITUDE_FT, INTERFACE_VELOCITY_FPS, NOMINAL_ALTITUDE_FT, NOMINAL_FLIGHT_PATH_ANGLE_DEG,
    NOMINAL_VELOCITY_FPS,
)
from taem_sim.dynamics import energy_height_ft

# The envelope in which the model means something: the aerodynamic data cover Mach 0.3-2.5, the
# atmosphere model 0-47 km and beyond.
VELOCITY_RANGE_FPS = (100.0, 3000.0)
ALTITUDE_RANGE_FT = (0.0, 150000.0)
FLIGHT_PATH_ANGLE_RANGE_DEG = (-60.0, 60.0)


def _check_range(name: str, value: float, bounds: tuple[float, float], unit: str) -> None:
    if not math.isfinite(value):
        raise ValueError(f"{name} must be a finite number, got {value!r}")
    low, high = bounds
    if not low <= value <= high:
        raise ValueError(f"{name} = {value:g} {unit} is outside the allowed range [{low:g}, {high:g}] {unit}")


@dataclass(frozen=True)
class FlightCase:
    """Initial state at TAEM start and the A&L interface to reach (thesis Table 3.1 by default)."""

    velocity_fps: float = NOMINAL_VELOCITY_FPS
    altitude_ft: float = NOMINAL_ALTITUDE_FT
    flight_path_angle_deg: float = NOMINAL_FLIGHT_PATH_ANGLE_DEG
    final_velocity_fps: float = INTERFACE_VELOCITY_FPS
    final_altitude_ft: float = INTERFACE_ALTITUDE_FT

    def __post_init__(self) -> None:
        _check_range("initial velocity", self.velocity_fps, VELOCITY_RANGE_FPS, "ft/s")
        _check_range("initial altitude", self.altitude_ft, ALTITUDE_RANGE_FT, "ft")
        _check_range("initial flight-path angle", self.flight_path_angle_deg, FLIGHT_PATH_ANGLE_RANGE_DEG, "deg")
        _check_range("final velocity", self.final_velocity_fps, VELOCITY_RANGE_FPS, "ft/s")
        _check_range("final altitude", self.final_altitude_ft, ALTITUDE_RANGE_FT, "ft")
        if self.final_energy_ft >= self.initial_energy_ft:
            raise ValueError(
                f"the A&L-interface energy height ({self.final_energy_ft:.1f} ft) must be below the initial "
                f"energy height ({self.initial_energy_ft:.1f} ft): an unpowered glider only loses energy")

    @property
    def initial_energy_ft(self) -> float:
        return float(energy_height_ft(self.velocity_fps, self.altitude_ft))

    @property
    def final_energy_ft(self) -> float:
        return float(energy_height_ft(self.final_velocity_fps, self.final_altitude_ft))

    @property
    def flight_path_angle_rad(self) -> float:
        return self.flight_path_angle_deg * DEG_TO_RAD

    def with_energy(self, velocity_fps: float) -> "FlightCase":
        """The same initial energy and flight-path angle at another velocity (thesis Table 4.3)."""
        altitude_ft = self.initial_energy_ft - (float(energy_height_ft(velocity_fps, 0.0)))
        return FlightCase(velocity_fps, altitude_ft, self.flight_path_angle_deg, self.final_velocity_fps,
                          self.final_altitude_ft)
