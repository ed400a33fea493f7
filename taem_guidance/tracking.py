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
the interface. The open-loop phugoid has omega_n ~ sqrt(2) g / V (0.03-0.09 rad/s here) and
almost no damping; TRACKING_DAMPING = 0.7 and omega = ``frequency_rad_s`` (parameter
``tracking_frequency_rad_s``, default DEFAULT_TRACKING_FREQUENCY_RAD_S = 0.2 rad/s) make the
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

from taem_sim.dynamics import energy_rates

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


def error_dynamics(energy_ft: float, velocity_fps: float, flight_path_angle_rad: float,
                   alpha_deg: float) -> tuple[np.ndarray, np.ndarray]:
    """(A, b) of the (dV, dgamma) error dynamics in time at a reference point (module docstring)."""
    steps = np.array([_VELOCITY_STEP_FPS, _GAMMA_STEP_RAD, _ALPHA_STEP_DEG])
    base = np.array([velocity_fps, flight_path_angle_rad, alpha_deg])
    points = np.tile(base, (7, 1))
    for j in range(3):
        points[1 + 2 * j, j] += steps[j]
        points[2 + 2 * j, j] -= steps[j]
    dv_de, dgamma_de, _, dt_de = energy_rates(energy_ft, points[:, 0].copy(), points[:, 1].copy(),
                                              points[:, 2].copy())
    energy_rate = 1.0 / float(dt_de[0])   # de/dt < 0
    rates = np.vstack([dv_de, dgamma_de])
    jacobian = (rates[:, 1::2] - rates[:, 2::2]) / (2.0 * steps)   # columns d/dV, d/dgamma, d/dalpha
    return energy_rate * jacobian[:, :2], energy_rate * jacobian[:, 2]


def tracking_gains(energy_ft: float, velocity_fps: float, flight_path_angle_rad: float, alpha_deg: float,
                   frequency_rad_s: float, damping: float = TRACKING_DAMPING) -> TrackingGains:
    """Gains placing the error poles at ``frequency_rad_s`` and ``damping``; zero when off or not placeable."""
    if frequency_rad_s <= 0.0:
        return ZERO_GAINS
    a, b = error_dynamics(energy_ft, velocity_fps, flight_path_angle_rad, alpha_deg)
    controllability = np.column_stack([b, a @ b])
    if not np.all(np.isfinite(controllability)) or abs(np.linalg.det(controllability)) < 1e-18:
        return ZERO_GAINS
    characteristic = a @ a + 2.0 * damping * frequency_rad_s * a + frequency_rad_s ** 2 * np.eye(2)
    gains = np.linalg.solve(controllability.T, np.array([0.0, 1.0])) @ characteristic
    if not np.all(np.isfinite(gains)):
        return ZERO_GAINS
    return TrackingGains(float(gains[0]), float(gains[1]))


def tracking_correction_deg(gains: TrackingGains, velocity_error_fps: float,
                            flight_path_angle_error_rad: float) -> tuple[float, bool]:
    """(dalpha deg, saturated): the feedback, limited to +-MAX_CORRECTION_DEG."""
    correction = -(gains.velocity_deg_per_fps * velocity_error_fps
                   + gains.flight_path_angle_deg_per_rad * flight_path_angle_error_rad)
    if not math.isfinite(correction):
        return 0.0, True
    limited = min(max(correction, -MAX_CORRECTION_DEG), MAX_CORRECTION_DEG)
    return limited, limited != correction
