"""The truth vehicle: the X-34 flown in time, as a flight test (or the simulator node) sees it.

Fixed-step classical Runge-Kutta in time on ``dynamics.banked_time_rates_in_air`` (the 3-DOF point
mass: V, gamma, h, downrange x, heading psi, crossrange y in the TAEM frame), with the commands
(alpha and bank) held over each step (zero-order hold, like a flight computer's output) and the
flown alpha following its command through the lag and rate limit of ``Dispersions`` (solved
exactly over the step, so a short time constant never makes the step unstable); the bank is
flown as commanded. Wings level in calm crosswind, the flight stays in the vertical plane of the
initial track, to the bit the thesis's. The air is the flight's ``AirTable``
(``Dispersions.air_table``: the thesis atmosphere unless a profile or perturbations are flown), with
the density factor on top; winds and scale factors enter ``time_rates_in_air`` as arguments.

The flight ends at the A&L-interface energy height or on ground contact, whichever comes first;
the last step is shortened to land exactly on it (a root of the step length, found with Brent's
method on the RK4 step itself), which is how a flight test would report the interface state.

Commands are limited to [ALPHA_MIN_DEG, ALPHA_MAX_DEG] and |bank| <= BANK_MAX_DEG; a non-finite
command is refused and the previous one held, so the vehicle is never without a sane command.

Units: ft, ft/s, rad for gamma and psi, deg for alpha and bank, s (the flight model's).
"""

import math
from collections.abc import Callable
from dataclasses import dataclass
from enum import IntEnum

from numba import njit
from scipy.optimize import brentq

import numpy as np

from taem_sim.aero import alpha_star_deg, limit_alpha_deg, max_ld_alpha_deg
from taem_sim.atmosphere import tabulated
from taem_sim.case import FlightCase
from taem_sim.constants import ALPHA_MAX_DEG, ALPHA_MIN_DEG, BANK_MAX_DEG, DEG_TO_RAD
from taem_sim.dispersions import Dispersions, alpha_response_deg, wind_at
from taem_sim.dynamics import banked_time_rates_in_air, energy_height_ft

DEFAULT_STEP_S = 0.05
# A flight that neither reaches the interface nor the ground in this time is stopped: only
# strong wind shear (energy gained from the air) could make the glide last that long.
DEFAULT_MAX_FLIGHT_TIME_S = 3600.0
# Brent's method on the final step's length: a nanosecond is far below any reported digit.
_END_TOLERANCE_S = 1e-9


class EndReason(IntEnum):
    """Why a flight ended (the values are FlightSummary's END_* constants)."""

    INTERFACE_ENERGY = 0
    GROUND_CONTACT = 1
    TIME_LIMIT = 2


@dataclass(frozen=True)
class TruthState:
    """State of the truth vehicle; V, gamma and psi relative to the air, range (downrange, along the
    initial track) and crossrange (to its left) over the ground, in the TAEM frame."""

    time_s: float
    velocity_fps: float
    flight_path_angle_rad: float
    altitude_ft: float
    range_ft: float
    alpha_deg: float             # flown, not commanded
    energy_height_ft: float
    mach: float
    dynamic_pressure_psf: float  # with the dispersed density
    heading_rad: float = 0.0     # from the initial track, positive to the left
    crossrange_ft: float = 0.0   # positive to the left of the initial track
    bank_deg: float = 0.0        # flown; positive right wing down (turning right)


@njit(cache=True)
def air_data(velocity_fps, altitude_ft, air, density_scale):
    """Mach and dynamic pressure (psf) of the truth at one state, in its air (``AirTable.kernel_args``)."""
    density, sound_speed_fps, _, _ = tabulated(altitude_ft, air)
    density = density * density_scale
    return velocity_fps / sound_speed_fps, 0.5 * density * velocity_fps * velocity_fps


def _truth_state(time_s: float, velocity_fps: float, flight_path_angle_rad: float, altitude_ft: float,
                 range_ft: float, alpha_deg: float, air: tuple, density_scale: float, heading_rad: float,
                 crossrange_ft: float, bank_deg: float) -> TruthState:
    mach, dynamic_pressure_psf = air_data(velocity_fps, altitude_ft, air, density_scale)
    return TruthState(float(time_s), float(velocity_fps), float(flight_path_angle_rad), float(altitude_ft),
                      float(range_ft), float(alpha_deg), float(energy_height_ft(velocity_fps, altitude_ft)),
                      float(mach), float(dynamic_pressure_psf), float(heading_rad), float(crossrange_ft),
                      float(bank_deg))


@njit(cache=True)
def _stage(v, g, h, psi, alpha_deg, bank_rad, surface_fps, shear_per_s, spacing_ft, noise_fps, crosswind_fps,
           crosswind_shear_per_s, air, lift_scale, drag_scale, density_scale):
    density, sound_speed_fps, air_wind_fps, air_wind_gradient_per_s = tabulated(h, air)
    tailwind_fps, tailwind_gradient_per_s = wind_at(h, surface_fps, shear_per_s, spacing_ft, noise_fps)
    return banked_time_rates_in_air(v, g, psi, alpha_deg, bank_rad, density * density_scale, sound_speed_fps,
                                    tailwind_fps + air_wind_fps, crosswind_fps + crosswind_shear_per_s * h,
                                    tailwind_gradient_per_s + air_wind_gradient_per_s, crosswind_shear_per_s,
                                    lift_scale, drag_scale)


@njit(cache=True)
def rk4_step(v, g, h, r, psi, y, alpha_start_deg, alpha_command_deg, bank_deg, dt, time_constant_s, rate_limit_deg_s,
             surface_fps, shear_per_s, spacing_ft, noise_fps, crosswind_fps, crosswind_shear_per_s, air, lift_scale,
             drag_scale, density_scale):
    """One RK4 step of length ``dt`` (s) with the commands held; returns (V, gamma, h, x, psi, y, alpha flown at
    the end).

    ``air`` is the flight's ``AirTable.kernel_args``; the wind along the initial track is the dispersions'
    profile plus the table's, across it the crosswind and its shear."""
    a1 = alpha_response_deg(alpha_start_deg, alpha_command_deg, 0.0, time_constant_s, rate_limit_deg_s)
    a2 = alpha_response_deg(alpha_start_deg, alpha_command_deg, 0.5 * dt, time_constant_s, rate_limit_deg_s)
    a4 = alpha_response_deg(alpha_start_deg, alpha_command_deg, dt, time_constant_s, rate_limit_deg_s)
    sigma = bank_deg * DEG_TO_RAD
    half = 0.5 * dt
    wind = (surface_fps, shear_per_s, spacing_ft, noise_fps, crosswind_fps, crosswind_shear_per_s)
    vehicle = (air, lift_scale, drag_scale, density_scale)
    k1v, k1g, k1h, k1r, k1p, k1y = _stage(v, g, h, psi, a1, sigma, *wind, *vehicle)
    k2v, k2g, k2h, k2r, k2p, k2y = _stage(v + half * k1v, g + half * k1g, h + half * k1h, psi + half * k1p, a2, sigma,
                                          *wind, *vehicle)
    k3v, k3g, k3h, k3r, k3p, k3y = _stage(v + half * k2v, g + half * k2g, h + half * k2h, psi + half * k2p, a2, sigma,
                                          *wind, *vehicle)
    k4v, k4g, k4h, k4r, k4p, k4y = _stage(v + dt * k3v, g + dt * k3g, h + dt * k3h, psi + dt * k3p, a4, sigma,
                                          *wind, *vehicle)
    sixth = dt / 6.0
    return (v + sixth * (k1v + 2.0 * k2v + 2.0 * k3v + k4v),
            g + sixth * (k1g + 2.0 * k2g + 2.0 * k3g + k4g),
            h + sixth * (k1h + 2.0 * k2h + 2.0 * k3h + k4h),
            r + sixth * (k1r + 2.0 * k2r + 2.0 * k3r + k4r),
            psi + sixth * (k1p + 2.0 * k2p + 2.0 * k3p + k4p),
            y + sixth * (k1y + 2.0 * k2y + 2.0 * k3y + k4y),
            a4)


@njit(cache=True)
def _step_with_air_data(v, g, h, r, psi, y, alpha_start_deg, alpha_command_deg, bank_deg, dt, time_constant_s,
                        rate_limit_deg_s, surface_fps, shear_per_s, spacing_ft, noise_fps, crosswind_fps,
                        crosswind_shear_per_s, air, lift_scale, drag_scale, density_scale):
    """``rk4_step`` and the new state's ``air_data`` and energy height in one compiled call (the Python
    step's two dispatches were most of its cost): (V, gamma, h, x, psi, y, alpha, e, Mach, q-bar)."""
    nv, ng, nh, nr, npsi, ny, na = rk4_step(v, g, h, r, psi, y, alpha_start_deg, alpha_command_deg, bank_deg, dt,
                                            time_constant_s, rate_limit_deg_s, surface_fps, shear_per_s, spacing_ft,
                                            noise_fps, crosswind_fps, crosswind_shear_per_s, air, lift_scale,
                                            drag_scale, density_scale)
    mach, dynamic_pressure_psf = air_data(nv, nh, air, density_scale)
    return nv, ng, nh, nr, npsi, ny, na, energy_height_ft(nv, nh), mach, dynamic_pressure_psf


@njit(cache=True)
def _steps_until(v, g, h, r, psi, y, alpha, alpha_command_deg, max_ld, bank_deg, time_s, steps, step_s,
                 max_flight_time_s, final_energy_ft, until_time_s, hold_since_s, hold_limit_s, time_constant_s,
                 rate_limit_deg_s, surface_fps, shear_per_s, spacing_ft, noise_fps, crosswind_fps,
                 crosswind_shear_per_s, air, lift_scale, drag_scale, density_scale):
    """Full steps at the held bank, one after another, as ``TruthVehicle.step`` flies them: the alpha
    command held, or (``max_ld``) alpha*(Mach) commanded before each step as ``fly(vehicle, max_ld_law)``
    does. A step starts only while ``time_s - hold_since_s <= hold_limit_s`` (the command is still
    valid) and only if it reaches neither the interface energy, the ground nor the time limit (the
    step that ends a flight is shortened: ``TruthVehicle.step``'s); the loop stops after the first
    step that reaches ``until_time_s``. Returns the state then (V, gamma, h, x, psi, y, alpha flown,
    time) and the steps flown in all: the same arithmetic as ``step`` (``air_data``,
    ``alpha_star_deg``, the limits, ``rk4_step``, time from the step count), so the same flight to
    the bit."""
    while time_s < until_time_s and time_s - hold_since_s <= hold_limit_s:
        if max_ld:
            mach, _ = air_data(v, h, air, density_scale)
            alpha_command_deg = min(max(alpha_star_deg(np.array([mach]))[0], ALPHA_MIN_DEG), ALPHA_MAX_DEG)
        nv, ng, nh, nr, npsi, ny, na = rk4_step(v, g, h, r, psi, y, alpha, alpha_command_deg, bank_deg, step_s,
                                                time_constant_s, rate_limit_deg_s, surface_fps, shear_per_s,
                                                spacing_ft, noise_fps, crosswind_fps, crosswind_shear_per_s, air,
                                                lift_scale, drag_scale, density_scale)
        new_time_s = steps * step_s + step_s
        if energy_height_ft(nv, nh) <= final_energy_ft or nh <= 0.0 or new_time_s >= max_flight_time_s:
            break
        v, g, h, r, psi, y, alpha, time_s = nv, ng, nh, nr, npsi, ny, na, new_time_s
        steps += 1
    return v, g, h, r, psi, y, alpha, time_s, steps


class TruthVehicle:
    """The dispersed vehicle flown step by step from a ``FlightCase`` to its A&L interface.

    ``command(alpha_deg)`` sets the held command, ``step()`` advances one step (the final step is
    shortened to end exactly at the interface energy or the ground). The initial flown alpha and
    the initial command are alpha*(Mach) at the initial state.
    """

    def __init__(self, case: FlightCase, dispersions: Dispersions = Dispersions(), step_s: float = DEFAULT_STEP_S,
                 max_flight_time_s: float = DEFAULT_MAX_FLIGHT_TIME_S) -> None:
        if not (math.isfinite(step_s) and step_s > 0.0):
            raise ValueError(f"step_s must be a finite number > 0 s, got {step_s!r}")
        if not (math.isfinite(max_flight_time_s) and max_flight_time_s > 0.0):
            raise ValueError(f"max_flight_time_s must be a finite number > 0 s, got {max_flight_time_s!r}")
        self.case = case
        self.dispersions = dispersions
        self.step_s = float(step_s)
        self.max_flight_time_s = float(max_flight_time_s)
        self.wind = dispersions.wind_profile()
        self.air = dispersions.air_table(case)
        self._air = self.air.kernel_args
        d, w = dispersions, self.wind
        # rk4_step's arguments after the commands and the step: the vehicle's and its air's, fixed.
        self._vehicle = (float(d.alpha_time_constant_s), float(d.alpha_rate_limit_deg_s), w.surface_tailwind_fps,
                         w.tailwind_shear_per_s, w.node_spacing_ft, w.noise_fps, w.crosswind_fps,
                         w.crosswind_shear_per_s, self._air, float(d.lift_scale), float(d.drag_scale),
                         float(d.density_scale))
        self.final_energy_ft = case.final_energy_ft
        self.steps = 0
        self.end_reason: EndReason | None = None
        mach, _ = air_data(case.velocity_fps, case.altitude_ft, self._air, dispersions.density_scale)
        alpha_deg = limit_alpha_deg(alpha_star_deg(mach))
        # The TAEM frame's x is the initial heading: psi = 0 at the start, wings level.
        self.state = _truth_state(0.0, case.velocity_fps, case.flight_path_angle_rad, case.altitude_ft, 0.0,
                                  alpha_deg, self._air, dispersions.density_scale, 0.0, 0.0, 0.0)
        self.alpha_command_deg = alpha_deg
        self.bank_command_deg = 0.0

    def command(self, alpha_deg: float, bank_deg: float = 0.0) -> bool:
        """Hold ``alpha_deg`` (limited to the alpha range) and ``bank_deg`` (to +-BANK_MAX_DEG; default wings
        level) from now on; a command with a non-finite value is refused whole (False)."""
        if not (math.isfinite(alpha_deg) and math.isfinite(bank_deg)):
            return False
        self.alpha_command_deg = limit_alpha_deg(alpha_deg)
        self.bank_command_deg = min(max(float(bank_deg), -BANK_MAX_DEG), BANK_MAX_DEG)
        return True

    def _advance(self, dt: float) -> TruthState:
        s = self.state
        bank_deg = self.bank_command_deg
        v, g, h, r, psi, y, alpha, e, mach, qbar = _step_with_air_data(
            s.velocity_fps, s.flight_path_angle_rad, s.altitude_ft, s.range_ft, s.heading_rad, s.crossrange_ft,
            s.alpha_deg, self.alpha_command_deg, bank_deg, dt, *self._vehicle)
        # Time from the step count, not accumulated: the steps stay on an exact grid.
        return TruthState(self.steps * self.step_s + dt, v, g, h, r, alpha, e, mach, qbar, psi, y, bank_deg)

    def fly_max_ld_until_the_last_step(self) -> None:
        """Fly max L/D in one compiled loop up to the step that ends the flight (``_steps_until``):
        what ``step`` with ``command(max_ld_law(state))`` before each would do, 45,000 steps in
        milliseconds instead of a Python call each."""
        self._fly_compiled(True, math.inf, 0.0, math.inf)

    def fly_held(self, until_time_s: float, hold_since_s: float, hold_limit_s: float) -> int:
        """Fly the held commands in one compiled loop (``_steps_until``) until a step reaches
        ``until_time_s``, while ``time_s - hold_since_s <= hold_limit_s`` at each step's start, and
        short of the step that would end the flight (``step`` flies that one); the steps flown."""
        return self._fly_compiled(False, until_time_s, hold_since_s, hold_limit_s)

    def _fly_compiled(self, max_ld: bool, until_time_s: float, hold_since_s: float, hold_limit_s: float) -> int:
        if self.end_reason is not None:
            return 0
        s = self.state
        bank_deg = self.bank_command_deg
        v, g, h, r, psi, y, alpha, time_s, steps = _steps_until(
            s.velocity_fps, s.flight_path_angle_rad, s.altitude_ft, s.range_ft, s.heading_rad, s.crossrange_ft,
            s.alpha_deg, self.alpha_command_deg, max_ld, bank_deg, s.time_s, self.steps, self.step_s,
            self.max_flight_time_s, self.final_energy_ft, until_time_s, hold_since_s, hold_limit_s, *self._vehicle)
        flown = steps - self.steps
        if flown > 0:
            self.state = _truth_state(time_s, v, g, h, r, alpha, self._air, self.dispersions.density_scale, psi, y,
                                      bank_deg)
            self.steps = steps
        return flown

    def _shortened(self, margin: Callable[[TruthState], float]) -> TruthState:
        """The state after the part of the step at which ``margin`` (positive at its start) reaches zero."""
        dt = brentq(lambda t: margin(self._advance(t)), 0.0, self.step_s, xtol=_END_TOLERANCE_S)
        return self._advance(dt)

    def step(self) -> TruthState:
        """Fly one step with the held command; returns the new state (also ``self.state``)."""
        if self.end_reason is not None:
            raise RuntimeError(f"the flight has ended ({self.end_reason.name}); no more steps")
        new = self._advance(self.step_s)
        ends = []
        if new.energy_height_ft <= self.final_energy_ft:
            ends.append((self._shortened(lambda x: x.energy_height_ft - self.final_energy_ft),
                         EndReason.INTERFACE_ENERGY))
        if new.altitude_ft <= 0.0:
            ends.append((self._shortened(lambda x: x.altitude_ft), EndReason.GROUND_CONTACT))
        if ends:
            new, self.end_reason = min(ends, key=lambda end: end[0].time_s)
        elif new.time_s >= self.max_flight_time_s:
            self.end_reason = EndReason.TIME_LIMIT
        self.state = new
        self.steps += 1
        return new


def max_ld_law(state: TruthState) -> float:
    """The max-L/D law as a law of the truth state: alpha*(Mach)."""
    return float(max_ld_alpha_deg(state.mach))


def fly(vehicle: TruthVehicle, law: Callable[[TruthState], float] = max_ld_law, bank_deg: float = 0.0) -> TruthState:
    """Fly ``vehicle`` to the end of its flight, commanding alpha ``law(state)`` before every step at the constant
    bank ``bank_deg`` (max L/D in one compiled loop: the same flight, to the bit)."""
    vehicle.command(vehicle.alpha_command_deg, bank_deg)
    if law is max_ld_law:
        vehicle.fly_max_ld_until_the_last_step()
    while vehicle.end_reason is None:
        vehicle.command(law(vehicle.state), bank_deg)
        vehicle.step()
    return vehicle.state
