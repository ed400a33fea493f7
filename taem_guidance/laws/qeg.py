"""Control laws of thesis Ch. 4: maximum L/D and the quasi-equilibrium glides (CVQEG, CDPQEG).

* Maximum L/D flies alpha*(Mach) (``taem_sim.aero.max_ld_alpha_deg``).
* A quasi-equilibrium glide (QEG) holds, at the current velocity and altitude, the angle of attack
  and flight-path angle that make two rates zero: gammadot and either Vdot (CVQEG, constant
  velocity, Eqs. 4.7-4.8) or qbardot (CDPQEG, constant dynamic pressure, Eqs. 4.23-4.24, with
  qbardot = 0.5 drho/dh V^3 sin(gamma) + rho V Vdot). ``solve_qeg`` finds them by the
  finite-difference Newton-Raphson iteration of DragValleyNewton.m (App. B.10).
* The QEG feedback law (Sec. 4.4, EOM.m) tracks that reference with a gain placed at every call:
  alpha = alpha_ref - K_gamma (gamma - gamma_ref), K_gamma = (dgammadot/dgamma - lambda_CL) /
  (dgammadot/dalpha), linearized on the constant Mach-0.6 drag polar (Table 4.1).

The QEG functions are numba-compiled and vectorized over a batch of states (a compiled Newton
iteration per state, ~0.3 us each in a batch). The ``*_kernel`` functions take 1-D float64
arrays and are what ``taem_guidance.prediction.predict`` calls at each Runge-Kutta stage; the public
functions accept any array shape (or scalars) and broadcast their arguments against each other.

Units: ft, ft/s, lbf, psf, rad for gamma, deg for alpha (as in App. B).
"""

import dataclasses
import math
from dataclasses import dataclass
from enum import IntEnum

import numpy as np
from numba import njit

from taem_sim.aero import POLAR_CL1_PER_DEG, alpha_star_deg, alpha_star_point, polynomial_coefficients
from taem_sim.case import FlightCase
from taem_sim.constants import (
    ALPHA_MAX_DEG, ALPHA_MIN_DEG, DEG_TO_RAD, GRAVITY_FPS2, MASS_SLUG, RAD_TO_DEG, WING_AREA_FT2,
)
from taem_sim.dynamics import flight_condition, flight_condition_point


class QegMode(IntEnum):
    """Which rate, besides gammadot, a quasi-equilibrium glide holds at zero."""

    CVQEG = 1   # Vdot = 0: constant velocity
    CDPQEG = 2  # qbardot = 0: constant dynamic pressure


# Newton-Raphson settings of DragValleyNewton.m.
_START_GAMMA_RAD = -6.0 * DEG_TO_RAD
_ALPHA_PERTURBATION_DEG = 1e-5
_GAMMA_PERTURBATION_RAD = 1e-5 * DEG_TO_RAD
_ALPHA_TOLERANCE_DEG = 1e-3
_GAMMA_TOLERANCE_RAD = 1e-3 * DEG_TO_RAD
_MAX_ITERATIONS = 60
# The first convergence test compares the start with this "previous guess" (xprev = [-100; -100]),
# so it never passes.
_NO_PREVIOUS_GUESS = -100.0
_CDPQEG = int(QegMode.CDPQEG)

# Angle of attack the QEG law commands where the QEG conditions have no solution (EOM.m): a
# deliberate reset of what was probably an unprofitable command (Sec. 4.4).
NO_SOLUTION_ALPHA_DEG = 0.0
# Closed-loop eigenvalue of the QEG gain design used throughout Sec. 4.4 (1/s).
DEFAULT_LAMBDA_CL_PER_S = -0.05


@njit(cache=True, error_model="numpy")
def _equilibrium_residuals(mode, velocity_fps, sin_gamma, cos_gamma, dynamic_pressure_psf, density,
                           density_gradient, alpha_deg, mach):
    """(Vdot or qbardot, gammadot, drag) at one state: Eqs. (4.7) or (4.23), and (4.8).

    The equations of motion of EOM.m with the atmosphere evaluated once per (V, h), as
    DragValleyNewton.m does; ``test_laws.py`` checks them against ``taem_sim.dynamics.time_rates``.
    """
    lift_coefficient, drag_coefficient = polynomial_coefficients(alpha_deg, mach)
    force_scale = dynamic_pressure_psf * WING_AREA_FT2
    drag = force_scale * drag_coefficient
    velocity_rate = -drag / MASS_SLUG - GRAVITY_FPS2 * sin_gamma
    gamma_rate = force_scale * lift_coefficient / (MASS_SLUG * velocity_fps) - GRAVITY_FPS2 / velocity_fps * cos_gamma
    if mode == _CDPQEG:
        pressure_rate = 0.5 * density_gradient * velocity_fps**3 * sin_gamma + density * velocity_fps * velocity_rate
        return pressure_rate, gamma_rate, drag
    return velocity_rate, gamma_rate, drag


@njit(cache=True, error_model="numpy")
def _solve_state(mode, velocity_fps, dynamic_pressure_psf, density, density_gradient, mach, alpha_start_deg):
    """Newton-Raphson of DragValleyNewton.m at one (V, h): (alpha deg, gamma rad, drag lbf), NaN if none."""
    alpha = alpha_start_deg
    gamma = _START_GAMMA_RAD
    previous_alpha = _NO_PREVIOUS_GUESS
    previous_gamma = _NO_PREVIOUS_GUESS
    for _ in range(_MAX_ITERATIONS):
        sin_gamma = np.sin(gamma)
        cos_gamma = np.cos(gamma)
        f1, f2, drag = _equilibrium_residuals(mode, velocity_fps, sin_gamma, cos_gamma, dynamic_pressure_psf, density,
                                              density_gradient, alpha, mach)
        # A guess that moved by at most the tolerances is the answer, accepted only inside the
        # aerodynamic data; either way the iteration ends (MATLAB's while condition).
        if abs(alpha - previous_alpha) <= _ALPHA_TOLERANCE_DEG and abs(gamma - previous_gamma) <= _GAMMA_TOLERANCE_RAD:
            if ALPHA_MIN_DEG <= alpha <= ALPHA_MAX_DEG:
                return alpha, gamma, drag
            break
        f1_alpha, f2_alpha, _ = _equilibrium_residuals(mode, velocity_fps, sin_gamma, cos_gamma, dynamic_pressure_psf,
                                                       density, density_gradient, alpha + _ALPHA_PERTURBATION_DEG, mach)
        f1_gamma, f2_gamma, _ = _equilibrium_residuals(
            mode, velocity_fps, np.sin(gamma + _GAMMA_PERTURBATION_RAD), np.cos(gamma + _GAMMA_PERTURBATION_RAD),
            dynamic_pressure_psf, density, density_gradient, alpha, mach)
        j11 = (f1_alpha - f1) / _ALPHA_PERTURBATION_DEG
        j21 = (f2_alpha - f2) / _ALPHA_PERTURBATION_DEG
        j12 = (f1_gamma - f1) / _GAMMA_PERTURBATION_RAD
        j22 = (f2_gamma - f2) / _GAMMA_PERTURBATION_RAD
        determinant = j11 * j22 - j12 * j21
        previous_alpha = alpha
        previous_gamma = gamma
        alpha = previous_alpha - (j22 * f1 - j12 * f2) / determinant
        gamma = previous_gamma - (j11 * f2 - j21 * f1) / determinant
        # A singular Jacobian: in MATLAB the NaN errors end the loop without a solution.
        if not (np.isfinite(alpha) and np.isfinite(gamma)):
            break
    return np.nan, np.nan, np.nan


@njit(cache=True)
def solve_qeg_kernel(mode, velocity_fps, altitude_ft):
    """QEG alpha (deg), gamma (rad), drag (lbf), qbar (psf) and a converged mask for 1-D arrays.

    DragValleyNewton.m state by state: start at alpha*(Mach) and gamma = -6 deg; a Newton step
    with a forward-difference Jacobian (alpha + 1e-5 deg, gamma + 1e-5 deg); converged when a step
    changes alpha and gamma by at most 0.001 deg each, accepted only if then -6 <= alpha <= 21
    deg; at most 60 convergence tests. Unaccepted states are NaN. (A compiled loop over the
    states: a masked iteration of the whole batch spends its time allocating temporaries, ~60 us
    against ~4 us for a call on one state.)
    """
    size = velocity_fps.size
    mach, dynamic_pressure, density, density_gradient = flight_condition(velocity_fps, altitude_ft)
    alpha_start = alpha_star_deg(mach)
    alpha = np.empty(size)
    gamma = np.empty(size)
    drag = np.empty(size)
    for i in range(size):
        alpha[i], gamma[i], drag[i] = _solve_state(mode, velocity_fps[i], dynamic_pressure[i], density[i],
                                                   density_gradient[i], mach[i], alpha_start[i])
    converged = np.isfinite(alpha)
    return alpha, gamma, drag, np.where(converged, dynamic_pressure, np.nan), converged


@njit(cache=True)
def qeg_alpha_command_kernel(mode, velocity_fps, flight_path_angle_rad, altitude_ft, lambda_cl_per_s, feedback):
    """QEG feedback command (deg) for 1-D arrays; see ``qeg_alpha_command_deg``."""
    alpha_ref, gamma_ref, _, dynamic_pressure, converged = solve_qeg_kernel(mode, velocity_fps, altitude_ft)
    alpha = alpha_ref
    if feedback:
        # Pole placement on the drag polar (Eqs. 4.40, 4.41, 4.45); rho V S CL1 / (2 m) written with
        # qbar = rho V^2 / 2. dgammadot/dalpha is per deg, so K_gamma is in deg/rad.
        dgammadot_dgamma = GRAVITY_FPS2 / velocity_fps * np.sin(gamma_ref)
        dgammadot_dalpha = dynamic_pressure * WING_AREA_FT2 * POLAR_CL1_PER_DEG / (MASS_SLUG * velocity_fps)
        gain = (dgammadot_dgamma - lambda_cl_per_s) / dgammadot_dalpha
        # EOM.m: alpha = (alpha_ref*d2r - K_gamma*gamma_error)*r2d, i.e. the gain (deg/rad) times
        # the error (rad) is converted from rad to deg once more (see qeg_alpha_command_deg).
        alpha = alpha_ref - gain * (flight_path_angle_rad - gamma_ref) * RAD_TO_DEG
    return np.where(converged, np.minimum(np.maximum(alpha, ALPHA_MIN_DEG), ALPHA_MAX_DEG), NO_SOLUTION_ALPHA_DEG)


@njit(cache=True)
def max_ld_alpha_point_deg(velocity_fps, altitude_ft):
    """alpha*(Mach) (deg) at one state (floats) of the nominal atmosphere: the max-L/D fallback in one
    compiled call (``taem_sim.aero.max_ld_alpha_deg`` of the same Mach, to the bit)."""
    return alpha_star_point(flight_condition_point(velocity_fps, altitude_ft)[0])[0]


@njit(cache=True)
def qeg_alpha_command_point(mode, velocity_fps, flight_path_angle_rad, altitude_ft, lambda_cl_per_s, feedback):
    """``qeg_alpha_command_kernel`` at one state (floats), in one compiled call: the guidance's fallback
    at every command (its one-state arrays live inside the compiled code, so the command is the
    kernel's to the bit without the broadcasting of ``qeg_alpha_command_deg``)."""
    return qeg_alpha_command_kernel(mode, np.array([velocity_fps]), np.array([flight_path_angle_rad]),
                                    np.array([altitude_ft]), lambda_cl_per_s, feedback)[0]


@dataclass(frozen=True)
class QegSolution:
    """Quasi-equilibrium-glide state at each (V, h); NaN where DragValleyNewton.m finds none."""

    alpha_deg: np.ndarray
    flight_path_angle_rad: np.ndarray
    drag_lbf: np.ndarray
    dynamic_pressure_psf: np.ndarray
    converged: np.ndarray


def _flat_broadcast(*arrays) -> tuple[tuple[int, ...], list[np.ndarray]]:
    broadcast = np.broadcast_arrays(*[np.asarray(a, dtype=float) for a in arrays])
    return broadcast[0].shape, [np.ascontiguousarray(a).ravel() for a in broadcast]


def solve_qeg(mode: QegMode, velocity_fps, altitude_ft) -> QegSolution:
    """Solve the QEG conditions of ``mode`` for alpha and gamma at each velocity (ft/s) and altitude (ft).

    Velocity and altitude broadcast against each other (any shape); the solution has their
    broadcast shape.
    """
    shape, (velocity, altitude) = _flat_broadcast(velocity_fps, altitude_ft)
    alpha, gamma, drag, dynamic_pressure, converged = solve_qeg_kernel(int(QegMode(mode)), velocity, altitude)
    return QegSolution(alpha.reshape(shape), gamma.reshape(shape), drag.reshape(shape),
                       dynamic_pressure.reshape(shape), converged.reshape(shape))


def qeg_alpha_command_deg(mode: QegMode, velocity_fps, flight_path_angle_rad, altitude_ft,
                          lambda_cl_per_s: float = DEFAULT_LAMBDA_CL_PER_S, feedback: bool = True) -> np.ndarray:
    """Angle of attack (deg) that the QEG control system of Sec. 4.4 (EOM.m) commands.

    alpha = alpha_ref - K_gamma (gamma - gamma_ref) with the QEG reference of ``mode`` at (V, h)
    and the gain placing the closed-loop pole at ``lambda_cl_per_s`` (1/s) as EOM.m does;
    ``feedback=False`` flies the reference alone (K_gamma = 0, the thesis's open loop). Limited to
    [-6, 21] deg; 0 deg where the QEG conditions have no solution (NaN only for a NaN flight-path
    angle with feedback). Inputs broadcast (any shape).

    EOM.m's units are kept: dgammadot/dalpha is per degree, so K_gamma comes out in deg/rad, and
    the product K_gamma (gamma - gamma_ref) is then converted from rad to deg once more. The gain
    is therefore 180/pi times the pole-placed one, and the closed-loop eigenvalue of the
    linearization is 57.3 lambda_CL - 56.3 dgammadot/dgamma (about -1.0 1/s for lambda_CL =
    -0.02 1/s), not lambda_CL. The thesis's closed-loop results (Figs. 4.17-4.25) come from it, so
    this is what is flown; it is stiff, hence ``taem_guidance.prediction.predict.QEG_MAX_STEP_FT``.
    """
    if not np.isfinite(lambda_cl_per_s):
        raise ValueError(f"lambda_cl_per_s must be a finite number (1/s), got {lambda_cl_per_s!r}")
    shape, (velocity, gamma, altitude) = _flat_broadcast(velocity_fps, flight_path_angle_rad, altitude_ft)
    alpha = qeg_alpha_command_kernel(int(QegMode(mode)), velocity, gamma, altitude, float(lambda_cl_per_s),
                                     bool(feedback))
    return alpha.reshape(shape)


def qeg_initial_case(case: FlightCase, mode: QegMode) -> FlightCase:
    """``case`` started at the QEG flight-path angle of ``mode`` at its (V0, h0), as RangeSim.m starts the
    QEG flights (Table 4.2: about -7.56 deg for CDPQEG, -20.3 deg for CVQEG on the nominal case).

    Raises ValueError where the QEG conditions have no solution at (V0, h0) or the angle is not a
    valid initial flight-path angle.
    """
    mode = QegMode(mode)
    gamma_rad = float(solve_qeg(mode, case.velocity_fps, case.altitude_ft).flight_path_angle_rad)
    if not math.isfinite(gamma_rad):
        raise ValueError(f"the {mode.name} conditions have no solution at V0 = {case.velocity_fps:g} ft/s, "
                         f"h0 = {case.altitude_ft:g} ft, so there is no QEG initial flight-path angle")
    try:
        return dataclasses.replace(case, flight_path_angle_deg=gamma_rad * RAD_TO_DEG)
    except ValueError as error:
        raise ValueError(f"{mode.name} initial flight-path angle: {error}") from None
