"""Trajectory prediction in energy height: from any state down to the A&L-interface energy.

This is the onboard prediction model of the guidance and the thesis's Traj.m: the equations of
motion of ``taem_sim.dynamics`` (the same code the simulator flies) integrated over energy
height with a fixed-step classical Runge-Kutta scheme. Fixed steps, aligned with the profile's
nodes, make the final range a smooth function of the node values (ode45's adaptive steps make
it noisy, which is what cost fmincon its thousands of evaluations), and let a whole batch of
profiles -- every finite-difference perturbation of a gradient -- be integrated as one
vectorized pass. ``test/test_predict.py`` proves the scheme against ``scipy.integrate.solve_ivp``.

The law flown is named by a ``ControlLaw`` value and evaluated over a batch of B states with
``batch_params``, a (B, P) array (one row per trajectory), and ``shared_params``, a 1-D array
common to all. (A law id rather than a function argument, because numba cannot cache functions
that take functions.)
"""

import math
from dataclasses import dataclass
from enum import Enum, IntEnum

import numpy as np
from numba import njit

from taem_guidance.laws import QegMode, qeg_alpha_command_kernel
from taem_guidance.profile import deviation_at
from taem_guidance.trained_law import trained_alpha_kernel
from taem_sim.aero import alpha_star_deg
from taem_sim.dynamics import altitude_from_energy_ft, energy_rates, flight_condition

# 500 ft steps put the max-L/D range within 1 ft of the step-converged value (test_predict.py).
DEFAULT_MAX_STEP_FT = 500.0
# The QEG feedback of EOM.m is stiff (its gain works out about 57 times the pole-placed one, see
# taem_guidance.laws): RK4 on 500 ft steps goes unstable for lambda_CL <= -0.02 1/s. 25 ft steps
# put the QEG ranges within ~10 ft of the step-converged values for lambda_CL in [-0.06, -0.01]
# and in open loop (test_laws.py).
QEG_MAX_STEP_FT = 25.0
# A larger change of velocity (relative) or flight-path angle (rad) in one energy step is no flight.
MAX_STEP_CHANGE_RELATIVE_VELOCITY = 0.5
MAX_STEP_CHANGE_FLIGHT_PATH_ANGLE_RAD = 1.0


class ControlLaw(IntEnum):
    """Laws the predictor can fly; batch and shared parameters as each law's function documents."""

    PROFILE = 0
    # A QEG law's value is its QegMode's, so the law id is the mode.
    CVQEG = int(QegMode.CVQEG)
    CDPQEG = int(QegMode.CDPQEG)
    # alpha*(Mach) + f(features; theta): batch params one theta per row, shared params the law's layout
    # (taem_guidance.trained_law).
    TRAINED = 3


@njit(cache=True)
def profile_law(energy_ft, velocity_fps, flight_path_angle_rad, altitude_ft, mach, deviations_deg, node_energies_ft):
    """alpha = alpha*(Mach) + dalpha(e): the open-loop profile (max L/D when the deviations are zero)."""
    return alpha_star_deg(mach) + deviation_at(energy_ft, node_energies_ft, deviations_deg)


def qeg_shared_params(lambda_cl_per_s: float, feedback: bool) -> np.ndarray:
    """``shared_params`` of the QEG laws: [lambda_CL (1/s), 1 for feedback or 0 for K_gamma = 0]."""
    return np.array([float(lambda_cl_per_s), 1.0 if feedback else 0.0])


@njit(cache=True)
def qeg_law(mode, velocity_fps, flight_path_angle_rad, altitude_ft, shared_params):
    """The QEG control system of ``mode`` (a QegMode value, as a plain int) with ``shared_params`` from
    ``qeg_shared_params``; no batch parameters (see ``taem_guidance.laws.qeg_alpha_command_deg``)."""
    return qeg_alpha_command_kernel(mode, velocity_fps, flight_path_angle_rad, altitude_ft, shared_params[0],
                                    shared_params[1] != 0.0)


@njit(cache=True)
def alpha_command_deg(law, energy_ft, velocity_fps, flight_path_angle_rad, altitude_ft, mach, batch_params,
                      shared_params):
    """Angle of attack (deg) that ``law`` (a ControlLaw value) commands for a batch of states."""
    if law == ControlLaw.CVQEG or law == ControlLaw.CDPQEG:
        return qeg_law(law, velocity_fps, flight_path_angle_rad, altitude_ft, shared_params)
    if law == ControlLaw.TRAINED:
        return trained_alpha_kernel(energy_ft, velocity_fps, flight_path_angle_rad, altitude_ft, mach, batch_params,
                                    shared_params)
    return profile_law(energy_ft, velocity_fps, flight_path_angle_rad, altitude_ft, mach, batch_params, shared_params)


@njit(cache=True)
def _rates(law, energy_ft, velocity_fps, gamma_rad, batch_params, shared_params):
    altitude_ft = altitude_from_energy_ft(energy_ft, velocity_fps)
    mach, _, _, _ = flight_condition(velocity_fps, altitude_ft)
    alpha_deg = alpha_command_deg(law, energy_ft, velocity_fps, gamma_rad, altitude_ft, mach, batch_params,
                                  shared_params)
    return energy_rates(energy_ft, velocity_fps, gamma_rad, alpha_deg)


@njit(cache=True, nogil=True)  # releases the GIL so a solve in a worker thread never stalls a node's callbacks
def _integrate(law, energy_grid_ft, initial_states, batch_params, shared_params):
    """RK4 over the descending ``energy_grid_ft``; states are rows (V, gamma, R, t), history (K, B, 4)."""
    steps = energy_grid_ft.size
    batch = initial_states.shape[0]
    history = np.empty((steps, batch, 4))
    history[0] = initial_states
    v = initial_states[:, 0].copy()
    g = initial_states[:, 1].copy()
    r = initial_states[:, 2].copy()
    t = initial_states[:, 3].copy()
    for k in range(steps - 1):
        e = energy_grid_ft[k]
        de = energy_grid_ft[k + 1] - e
        half = 0.5 * de
        k1v, k1g, k1r, k1t = _rates(law, e, v, g, batch_params, shared_params)
        k2v, k2g, k2r, k2t = _rates(law, e + half, v + half * k1v, g + half * k1g, batch_params, shared_params)
        k3v, k3g, k3r, k3t = _rates(law, e + half, v + half * k2v, g + half * k2g, batch_params, shared_params)
        k4v, k4g, k4r, k4t = _rates(law, e + de, v + de * k3v, g + de * k3g, batch_params, shared_params)
        sixth = de / 6.0
        v = v + sixth * (k1v + 2.0 * k2v + 2.0 * k3v + k4v)
        g = g + sixth * (k1g + 2.0 * k2g + 2.0 * k3g + k4g)
        r = r + sixth * (k1r + 2.0 * k2r + 2.0 * k3r + k4r)
        t = t + sixth * (k1t + 2.0 * k2t + 2.0 * k3t + k4t)
        history[k + 1, :, 0] = v
        history[k + 1, :, 1] = g
        history[k + 1, :, 2] = r
        history[k + 1, :, 3] = t
    return history


def energy_grid_ft(initial_energy_ft: float, final_energy_ft: float, node_energies_ft: np.ndarray | None = None,
                   max_step_ft: float = DEFAULT_MAX_STEP_FT) -> np.ndarray:
    """Descending energy grid from e_0 to e_f whose steps are at most ``max_step_ft`` and which
    contains every node energy inside (e_f, e_0), so that no step straddles a kink of the profile."""
    breaks = [initial_energy_ft, final_energy_ft]
    if node_energies_ft is not None:
        breaks += [e for e in node_energies_ft if final_energy_ft < e < initial_energy_ft]
    breaks = np.unique(np.asarray(breaks, dtype=float))[::-1]
    pieces = [np.linspace(high, low, int(np.ceil((high - low) / max_step_ft)) + 1)[:-1]
              for high, low in zip(breaks[:-1], breaks[1:])]
    return np.concatenate(pieces + [np.array([final_energy_ft])])


class BreakdownReason(Enum):
    """Why a predicted trajectory stops being a glide to the final energy height."""

    # V <= 0, |gamma| >= 90 deg, a non-finite state, or an implausible step (see Trajectory.breakdown).
    INTEGRATION = "integration"
    GROUND_CONTACT = "ground contact"


@dataclass(frozen=True)
class Breakdown:
    """The first point of a predicted trajectory that is not a glide, and why.

    ``step_index`` is that point's index on the energy grid and ``trajectory_index`` the batch
    column; the states are those of the column at that point, and ``last_valid_*`` those of the
    point before it (the initial point's own when the initial point is the one that fails).
    """

    reason: BreakdownReason
    trajectory_index: int
    step_index: int
    energy_height_ft: float
    altitude_ft: float
    time_s: float
    final_energy_height_ft: float
    last_valid_energy_height_ft: float
    last_valid_dynamic_pressure_psf: float

    def __str__(self) -> str:
        if self.reason == BreakdownReason.GROUND_CONTACT:
            return (f"the vehicle reaches the ground (altitude {self.altitude_ft:.0f} ft at energy height "
                    f"{self.energy_height_ft:.1f} ft, after {self.time_s:.3g} s) before the A&L-interface energy "
                    f"height {self.final_energy_height_ft:.1f} ft")
        where = "at the initial energy height" if self.step_index == 0 else "below energy height"
        return (f"the energy-height integration breaks down {where} {self.last_valid_energy_height_ft:.1f} ft, "
                f"where the dynamic pressure is {self.last_valid_dynamic_pressure_psf:.3g} psf: drag too small to "
                f"glide on energy steps (a start high and slow, or a zoom climb)")


@dataclass(frozen=True)
class Trajectory:
    """Predicted states along the energy grid for a batch of B trajectories (arrays of shape (K, B))."""

    energy_height_ft: np.ndarray
    velocity_fps: np.ndarray
    flight_path_angle_rad: np.ndarray
    range_ft: np.ndarray
    time_s: np.ndarray

    @property
    def altitude_ft(self) -> np.ndarray:
        return altitude_from_energy_ft(self.energy_height_ft[:, None], self.velocity_fps)

    def breakdown(self) -> Breakdown | None:
        """The first point, over the whole batch, where the prediction stops being a glide; None if none does.

        Energy height serves as the independent variable only while drag dissipates energy at a
        usable rate (de/dt = -D V / m g): V -> 0 is the singularity of the formulation, and from
        states of almost no dynamic pressure (a start high and slow, the top of a zoom climb) one
        fixed energy step jumps to non-physical states -- loops, reversals, |gamma| of thousands
        of degrees -- instead of failing. A glide to the A&L interface has none of these, and
        stays above the ground. A point is not a glide when V <= 0, |gamma| >= 90 deg, a state is
        not finite, the step to it changes V by more than MAX_STEP_CHANGE_RELATIVE_VELOCITY of V
        or gamma by more than MAX_STEP_CHANGE_FLIGHT_PATH_ANGLE_RAD, or time does not advance
        (INTEGRATION); or when it is below the ground (GROUND_CONTACT). At the same point an
        integration breakdown is reported before ground contact, and the lowest batch column first.
        """
        velocity = self.velocity_fps
        gamma = self.flight_path_angle_rad
        altitude = self.altitude_ft
        with np.errstate(invalid="ignore"):
            step_ok = ((np.abs(np.diff(velocity, axis=0)) <= MAX_STEP_CHANGE_RELATIVE_VELOCITY * velocity[:-1])
                       & (np.abs(np.diff(gamma, axis=0)) <= MAX_STEP_CHANGE_FLIGHT_PATH_ANGLE_RAD)
                       & (np.diff(self.time_s, axis=0) > 0.0))
            integrated = ((velocity > 0.0) & (np.abs(gamma) < 0.5 * math.pi) & np.isfinite(velocity)
                          & np.isfinite(self.range_ft) & np.isfinite(self.time_s))
            integrated[1:] &= step_ok
            valid = integrated & (altitude >= 0.0)
        if valid.all():
            return None
        step = int(np.argmin(valid.all(axis=1)))
        column = int(np.argmin(valid[step]))
        reason = BreakdownReason.INTEGRATION if not integrated[step, column] else BreakdownReason.GROUND_CONTACT
        last = max(step - 1, 0)
        _, dynamic_pressure_psf, _, _ = flight_condition(velocity[last, column], altitude[last, column])
        return Breakdown(reason, column, step, float(self.energy_height_ft[step]), float(altitude[step, column]),
                         float(self.time_s[step, column]), float(self.energy_height_ft[-1]),
                         float(self.energy_height_ft[last]), float(dynamic_pressure_psf))

    def final(self, index: int = 0) -> dict:
        """Final state of trajectory ``index``: velocity_fps, altitude_ft, flight_path_angle_rad, range_ft, time_s."""
        return {
            "velocity_fps": float(self.velocity_fps[-1, index]),
            "altitude_ft": float(self.altitude_ft[-1, index]),
            "flight_path_angle_rad": float(self.flight_path_angle_rad[-1, index]),
            "range_ft": float(self.range_ft[-1, index]),
            "time_s": float(self.time_s[-1, index]),
        }


def integrate(law: ControlLaw, initial_energy_ft: float, final_energy_ft: float, initial_states: np.ndarray,
              batch_params: np.ndarray, shared_params: np.ndarray, node_energies_ft: np.ndarray | None = None,
              max_step_ft: float = DEFAULT_MAX_STEP_FT) -> Trajectory:
    """Integrate a batch of trajectories flying ``law`` from e_0 down to e_f.

    ``initial_states`` has shape (B, 4): V (ft/s), gamma (rad), range (ft), time (s).
    """
    grid = energy_grid_ft(initial_energy_ft, final_energy_ft, node_energies_ft, max_step_ft)
    history = _integrate(int(law), grid, np.ascontiguousarray(initial_states, dtype=float),
                         np.ascontiguousarray(batch_params, dtype=float), np.ascontiguousarray(shared_params, dtype=float))
    return Trajectory(grid, history[:, :, 0], history[:, :, 1], history[:, :, 2], history[:, :, 3])


def predict_profile(initial_energy_ft: float, final_energy_ft: float, initial_state: np.ndarray,
                    node_energies_ft: np.ndarray, deviations_deg: np.ndarray,
                    max_step_ft: float = DEFAULT_MAX_STEP_FT) -> Trajectory:
    """Fly one or many alpha profiles (``deviations_deg`` of shape (N,) or (B, N)) from one state.

    ``initial_state`` is (V ft/s, gamma rad, range ft, time s).
    """
    deviations = np.atleast_2d(np.asarray(deviations_deg, dtype=float))
    states = np.tile(np.asarray(initial_state, dtype=float), (deviations.shape[0], 1))
    return integrate(ControlLaw.PROFILE, initial_energy_ft, final_energy_ft, states, deviations,
                     np.asarray(node_energies_ft, dtype=float), node_energies_ft, max_step_ft)
