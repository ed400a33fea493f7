"""Flying a plan closed loop: feedback on the velocity and flight-path-angle errors at the same energy.

A plan is a profile alpha(e) and the trajectory the predictor expects it to fly, V_p(e) and
gamma_p(e). Flown open loop, any model error (lift, drag, density, wind) makes the vehicle leave
that trajectory within seconds. Here the plan is tracked:

    alpha = alpha_p(e) - k_V (V - V_p(e)) - k_gamma (gamma - gamma_p(e)),

where alpha_p(e) is the profile's alpha at the reference state (V_p, h_p = e - V_p^2/2g) and the
errors are taken at the vehicle's energy height e. At a given energy the state has two degrees of
freedom, V and gamma (the altitude follows, dh = -(V/g) dV): the error dynamics are the
phugoid's. Their linearization comes from the equations of motion in energy height
(``dynamics.energy_rates``: dV/de, dgamma/de, with h recovered from e, so the constant-energy
coupling and the reference's own motion along e are in it), by central differences at the
reference point, scaled to time by de/dt (< 0) of the reference:

    d/dt [dV, dgamma] = A [dV, dgamma] + b dalpha,  A = (de/dt) d(f)/d(V, gamma),  b = (de/dt) d(f)/d(alpha).

The gains place both closed-loop poles of A - b k at s = omega (-zeta +- i sqrt(1 - zeta^2))
(Ackermann's formula, k = [0 1] [b, A b]^-1 (A^2 + 2 zeta omega A + omega^2 I)), recomputed at
every command, since A and b change by an order of magnitude between Mach 1.5 at 70,000 ft and
the interface (one compiled call of scalar arithmetic per command). The open-loop phugoid has
omega_n ~ sqrt(2) g / V (0.03-0.09 rad/s here) and almost no damping; TRACKING_DAMPING = 0.7 and
omega = ``frequency_rad_s`` (parameter ``tracking_frequency_rad_s``, default DEFAULT_TRACKING_FREQUENCY_RAD_S = 0.2 rad/s) make the
errors settle in about 4 / (zeta omega) ~ 30 s, well inside a 60 s replan period, while staying
a decade below the alpha response the guidance must live with (a 0.3-0.5 s lag, a few deg/s of
rate limit: a bandwidth of ~2-3 rad/s). The correction is limited to +-MAX_CORRECTION_DEG, so a
large error cannot command the profile away to an alpha limit; a correction at that limit is
reported as saturated (the plan cannot recover when it stays there).

Units: ft, ft/s, rad for gamma, deg for alpha; gains in deg per ft/s and deg per rad.
"""

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from taem_guidance.prediction.predict import interpolated_state, profile_alpha_point
from taem_sim.constants import GRAVITY_FPS2
from taem_sim.dynamics import air_data_point, energy_rates_point, flight_condition_point

TRACKING_DAMPING = 0.7
DEFAULT_TRACKING_FREQUENCY_RAD_S = 0.2
MAX_CORRECTION_DEG = 5.0
# Central-difference steps of the linearization (each ~1e-3 of its variable's scale of change).
_VELOCITY_STEP_FPS = 0.5
_GAMMA_STEP_RAD = 5e-4
_ALPHA_STEP_DEG = 0.01


@dataclass(frozen=True)
class TrackingGains:
    """dalpha = -(velocity_deg_per_fps dV + flight_path_angle_deg_per_rad dgamma)."""

    velocity_deg_per_fps: float
    flight_path_angle_deg_per_rad: float


ZERO_GAINS = TrackingGains(0.0, 0.0)


@njit(cache=True)
def _error_dynamics_point(energy_ft, velocity_fps, flight_path_angle_rad, alpha_deg):
    """(A11, A12, A21, A22, b1, b2) of ``error_dynamics``, in scalar arithmetic: each of the 7 points
    of the central differences through ``dynamics.energy_rates``'s own point functions."""
    steps = (_VELOCITY_STEP_FPS, _GAMMA_STEP_RAD, _ALPHA_STEP_DEG)
    dv_de = np.empty(7)
    dgamma_de = np.empty(7)
    dt_de = 0.0
    for p in range(7):   # the base point, then +- each step in turn
        velocity, gamma, alpha = velocity_fps, flight_path_angle_rad, alpha_deg
        sign = 1.0 if p % 2 == 1 else -1.0
        if p in (1, 2):
            velocity = velocity_fps + sign * steps[0]
        elif p in (3, 4):
            gamma = flight_path_angle_rad + sign * steps[1]
        elif p in (5, 6):
            alpha = alpha_deg + sign * steps[2]
        altitude, mach, dmach_dv, qbar, dqbar_dv = air_data_point(energy_ft, velocity, 1.0)
        rates = energy_rates_point(velocity, gamma, alpha, altitude, mach, dmach_dv, qbar, dqbar_dv)
        dv_de[p] = rates[0]
        dgamma_de[p] = rates[1]
        if p == 0:
            dt_de = rates[3]
    energy_rate = 1.0 / dt_de   # de/dt < 0
    columns = np.empty((2, 3))   # d/dV, d/dgamma, d/dalpha of (dV/de, dgamma/de)
    for j in range(3):
        columns[0, j] = (dv_de[1 + 2 * j] - dv_de[2 + 2 * j]) / (2.0 * steps[j])
        columns[1, j] = (dgamma_de[1 + 2 * j] - dgamma_de[2 + 2 * j]) / (2.0 * steps[j])
    return (energy_rate * columns[0, 0], energy_rate * columns[0, 1], energy_rate * columns[1, 0],
            energy_rate * columns[1, 1], energy_rate * columns[0, 2], energy_rate * columns[1, 2])


def error_dynamics(energy_ft: float, velocity_fps: float, flight_path_angle_rad: float,
                   alpha_deg: float) -> tuple[np.ndarray, np.ndarray]:
    """(A, b) of the (dV, dgamma) error dynamics in time at a reference point (module docstring)."""
    a11, a12, a21, a22, b1, b2 = _error_dynamics_point(float(energy_ft), float(velocity_fps),
                                                       float(flight_path_angle_rad), float(alpha_deg))
    return np.array([[a11, a12], [a21, a22]]), np.array([b1, b2])


@njit(cache=True)
def _gains_point(energy_ft, velocity_fps, flight_path_angle_rad, alpha_deg, frequency_rad_s, damping):
    """(k_V, k_gamma, placeable): Ackermann's formula on the 2 x 2 error dynamics, written out."""
    a11, a12, a21, a22, b1, b2 = _error_dynamics_point(energy_ft, velocity_fps, flight_path_angle_rad, alpha_deg)
    ab1 = a11 * b1 + a12 * b2
    ab2 = a21 * b1 + a22 * b2
    determinant = b1 * ab2 - ab1 * b2   # of the controllability matrix [b, A b]
    if not (math.isfinite(determinant) and abs(determinant) >= 1e-18):
        return 0.0, 0.0, False
    # k = [0 1] [b, A b]^-1 P(A), P(A) = A^2 + 2 zeta omega A + omega^2 I; [0 1] [b, A b]^-1 = [-b2, b1] / det.
    c = 2.0 * damping * frequency_rad_s
    w2 = frequency_rad_s * frequency_rad_s
    p11 = a11 * a11 + a12 * a21 + c * a11 + w2
    p12 = a11 * a12 + a12 * a22 + c * a12
    p21 = a21 * a11 + a22 * a21 + c * a21
    p22 = a21 * a12 + a22 * a22 + c * a22 + w2
    y1 = -b2 / determinant
    y2 = b1 / determinant
    k_v = y1 * p11 + y2 * p21
    k_gamma = y1 * p12 + y2 * p22
    return k_v, k_gamma, math.isfinite(k_v) and math.isfinite(k_gamma)


def tracking_gains(energy_ft: float, velocity_fps: float, flight_path_angle_rad: float, alpha_deg: float,
                   frequency_rad_s: float, damping: float = TRACKING_DAMPING) -> TrackingGains:
    """Gains placing the error poles at ``frequency_rad_s`` and ``damping``; zero when off or not placeable."""
    if frequency_rad_s <= 0.0:
        return ZERO_GAINS
    k_v, k_gamma, placeable = _gains_point(float(energy_ft), float(velocity_fps), float(flight_path_angle_rad),
                                           float(alpha_deg), float(frequency_rad_s), float(damping))
    return TrackingGains(k_v, k_gamma) if placeable else ZERO_GAINS


@njit(cache=True)
def _correction_point(k_v, k_gamma, velocity_error_fps, flight_path_angle_error_rad):
    correction = -(k_v * velocity_error_fps + k_gamma * flight_path_angle_error_rad)
    if not math.isfinite(correction):
        return 0.0, True
    limited = min(max(correction, -MAX_CORRECTION_DEG), MAX_CORRECTION_DEG)
    return limited, limited != correction


def tracking_correction_deg(gains: TrackingGains, velocity_error_fps: float,
                            flight_path_angle_error_rad: float) -> tuple[float, bool]:
    """(dalpha deg, saturated): the feedback, limited to +-MAX_CORRECTION_DEG."""
    return _correction_point(gains.velocity_deg_per_fps, gains.flight_path_angle_deg_per_rad,
                             float(velocity_error_fps), float(flight_path_angle_error_rad))


@njit(cache=True)
def tracked_command_point(energy_ft, velocity_fps, flight_path_angle_rad, plan_energies_ft, plan_velocities_fps,
                          plan_flight_path_angles_rad, node_energies_ft, deviations_deg, frequency_rad_s):
    """A plan tracked at one state, in one compiled call (the guidance's command at every state):
    (alpha deg before the limits, saturated, V - V_p ft/s, gamma - gamma_p rad).

    The plan's predicted (V_p, gamma_p) at the state's energy (``interpolated_state``); its profile's
    alpha at that reference state, in the nominal atmosphere (``profile_alpha_point``); the gains
    there (``tracking_gains``, zero when not placeable) and the limited correction. ``frequency_rad_s``
    > 0 (the caller flies the profile open loop otherwise)."""
    velocity_p, gamma_p = interpolated_state(energy_ft, plan_energies_ft, plan_velocities_fps,
                                             plan_flight_path_angles_rad)
    velocity_error, gamma_error = velocity_fps - velocity_p, flight_path_angle_rad - gamma_p
    altitude_p = energy_ft - velocity_p * velocity_p / (2.0 * GRAVITY_FPS2)
    mach_p = flight_condition_point(velocity_p, altitude_p)[0]
    alpha = profile_alpha_point(altitude_p + velocity_p * velocity_p / (2.0 * GRAVITY_FPS2), mach_p, deviations_deg,
                                node_energies_ft)
    k_v, k_gamma, placeable = _gains_point(energy_ft, velocity_p, gamma_p, alpha, frequency_rad_s, TRACKING_DAMPING)
    if not placeable:
        k_v, k_gamma = 0.0, 0.0
    correction, saturated = _correction_point(k_v, k_gamma, velocity_error, gamma_error)
    return alpha + correction, saturated, velocity_error, gamma_error
