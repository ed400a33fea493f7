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

from taem_guidance.laws.qeg import QegMode, qeg_alpha_command_kernel
from taem_guidance.laws.trained_law import trained_alpha_point
from taem_guidance.prediction.model_air import ARRAY_HEADER, ModelAir, air_factors
from taem_guidance.prediction.profile import interpolated_deviation, node_interval
from taem_sim.aero import alpha_star_point, polynomial_point
from taem_sim.constants import WING_AREA_FT2
from taem_sim.dynamics import air_data_point, altitude_from_energy_ft, energy_rates_point, flight_condition

# 500 ft steps put the max-L/D range within 1 ft of the step-converged value (test_predict.py).
DEFAULT_MAX_STEP_FT = 500.0
# The QEG feedback of EOM.m is stiff (its gain works out about 57 times the pole-placed one, see
# taem_guidance.laws.qeg): RK4 on 500 ft steps goes unstable for lambda_CL <= -0.02 1/s. 25 ft steps
# put the QEG ranges within ~10 ft of the step-converged values for lambda_CL in [-0.06, -0.01]
# and in open loop (test_laws.py).
QEG_MAX_STEP_FT = 25.0
# A larger change of velocity (relative) or flight-path angle (rad) in one energy step is no flight.
MAX_STEP_CHANGE_RELATIVE_VELOCITY = 0.5
MAX_STEP_CHANGE_FLIGHT_PATH_ANGLE_RAD = 1.0
# LLVM fast-math flags of the integration kernels: contraction into fused multiply-adds, division
# by reciprocals and signless zeros (8 % off a batch of 18, bench/predictor_kernel.py; the same
# trajectories to 3e-12 relative). Not "nnan"/"ninf": a trajectory leaving the envelope must still
# show as NaN or inf (Trajectory.breakdown).
KERNEL_FASTMATH = {"contract", "arcp", "nsz"}


class ControlLaw(IntEnum):
    """Laws the predictor can fly; batch and shared parameters as each law's function documents."""

    PROFILE = 0
    # A QEG law's value is its QegMode's, so the law id is the mode.
    CVQEG = int(QegMode.CVQEG)
    CDPQEG = int(QegMode.CDPQEG)
    # alpha*(Mach) + f(features; theta): batch params one theta per row, shared params the law's layout
    # (taem_guidance.laws.trained_law).
    TRAINED = 3


@dataclass(frozen=True)
class PredictionModel:
    """What the prediction assumes about the vehicle and the air: factors on C_L, C_D and density,
    an along-track wind W(h) = tailwind_fps + tailwind_shear_per_s h (positive: tailwind), and the
    model atmosphere (``air``: factors on the thesis atmosphere and a tailwind against altitude,
    ``taem_guidance.prediction.model_air``; None: the thesis atmosphere).

    The defaults are the nominal model of the thesis. Guidance may feed on-line estimates and a
    forecast atmosphere here; never the truth's dispersions (those are the simulator's, and the
    campaigns' perfect-knowledge references alone hand them over, labelled so).
    """

    lift_scale: float = 1.0
    drag_scale: float = 1.0
    density_scale: float = 1.0
    tailwind_fps: float = 0.0
    tailwind_shear_per_s: float = 0.0
    air: ModelAir | None = None

    def __post_init__(self) -> None:
        for name in ("lift_scale", "drag_scale", "density_scale", "tailwind_fps", "tailwind_shear_per_s"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float, np.floating)) or not math.isfinite(value):
                raise ValueError(f"{name} must be a finite number, got {value!r}")
        for name in ("lift_scale", "drag_scale", "density_scale"):
            if getattr(self, name) <= 0.0:
                raise ValueError(f"{name} must be > 0 (1 = nominal), got {getattr(self, name):g}")

    def as_array(self) -> np.ndarray:
        """The kernel's ``model`` argument: [lift, drag, density scale, W0 ft/s, shear 1/s], then the
        model atmosphere's grid if any (``ModelAir.kernel_tail``)."""
        head = np.array([self.lift_scale, self.drag_scale, self.density_scale, self.tailwind_fps,
                         self.tailwind_shear_per_s], dtype=float)
        return head if self.air is None else np.concatenate((head, self.air.kernel_tail()))


NOMINAL_MODEL = PredictionModel()


@njit(cache=True)
def profile_law(energy_ft, velocity_fps, flight_path_angle_rad, altitude_ft, mach, deviations_deg, node_energies_ft):
    """alpha = alpha*(Mach) + dalpha(e) for a batch of states (arrays; ``deviations_deg`` (B, N)): the
    open-loop profile (max L/D when the deviations are zero), as the predictor flies it."""
    j, w = node_interval(energy_ft, node_energies_ft)
    alpha = np.empty(mach.size)
    for b in range(mach.size):
        alpha[b] = alpha_star_point(mach[b])[0] + interpolated_deviation(deviations_deg[b], j, w)
    return alpha


@njit(cache=True)
def profile_alpha_point(energy_ft, mach, deviations_deg, node_energies_ft):
    """``profile_law`` at one state (floats; one profile's (N,) ``deviations_deg``): the guidance's command
    of a plan, the same arithmetic without a batch's arrays."""
    j, w = node_interval(energy_ft, node_energies_ft)
    return alpha_star_point(mach)[0] + interpolated_deviation(deviations_deg, j, w)


@njit(cache=True)
def interpolated_state(energy_ft, energies_ft, velocity_fps, flight_path_angle_rad):
    """(V, gamma) of a predicted trajectory (ascending ``energies_ft``) at one energy: ``np.interp`` of
    both (the same values to the bit, test_command_path.py) in one compiled call."""
    return (np.interp(energy_ft, energies_ft, velocity_fps),
            np.interp(energy_ft, energies_ft, flight_path_angle_rad))


def qeg_shared_params(lambda_cl_per_s: float, feedback: bool) -> np.ndarray:
    """``shared_params`` of the QEG laws: [lambda_CL (1/s), 1 for feedback or 0 for K_gamma = 0]."""
    return np.array([float(lambda_cl_per_s), 1.0 if feedback else 0.0])


@njit(cache=True, inline="always")
def _alpha_point(law, energy_ft, velocity_fps, flight_path_angle_rad, altitude_ft, mach, dmach_dv,
                 nominal_dynamic_pressure_psf, params, shared_params, j, w):
    """Angle of attack (deg) that ``law`` (a ControlLaw value) commands at one state, with ``params``
    the trajectory's row of batch parameters and (j, w) the profile's ``node_interval`` at the
    stage's energy (the same for every trajectory, so the kernel finds it once); and d alpha/dV at
    fixed e (through Mach), for the sensitivities. A new law is one more branch here.
    """
    if law == ControlLaw.CVQEG or law == ControlLaw.CDPQEG:
        # The QEG laws are not differentiated (the optimizer flies profiles); their one-state
        # arrays cost an allocation per stage, which their 25-ft steps can afford. int(law): the
        # profile kernels pass a literal law, and the QEG kernels typed for that literal would be
        # compiled again (15 s of a cold start) for a branch the compiler then drops.
        alpha = qeg_alpha_command_kernel(int(law), np.array([velocity_fps]), np.array([flight_path_angle_rad]),
                                         np.array([altitude_ft]), shared_params[0], shared_params[1] != 0.0)[0]
        return alpha, 0.0
    if law == ControlLaw.TRAINED:
        # Its features use the dynamic pressure of the nominal atmosphere (taem_guidance.laws.trained_law).
        return trained_alpha_point(energy_ft, velocity_fps, flight_path_angle_rad, nominal_dynamic_pressure_psf, mach,
                                   params, shared_params), 0.0
    alpha_star, slope = alpha_star_point(mach)
    return alpha_star + interpolated_deviation(params, j, w), slope * dmach_dv


@njit(cache=True, inline="always")
def _stage(law, energy_ft, velocity_fps, gamma_rad, params, shared_params, j, w, model):
    """Rates and partials of one Runge-Kutta stage (``energy_rates_point``), and d alpha/dV."""
    altitude, mach, dmach_dv, qbar, dqbar_dv, nominal_qbar, tailwind, shear = _model_air_data(energy_ft, velocity_fps,
                                                                                             model)
    alpha, alpha_v = _alpha_point(law, energy_ft, velocity_fps, gamma_rad, altitude, mach, dmach_dv, nominal_qbar,
                                  params, shared_params, j, w)
    rates = energy_rates_point(velocity_fps, gamma_rad, alpha, altitude, mach, dmach_dv, qbar, dqbar_dv, model[0],
                               model[1], tailwind, shear)
    return rates, alpha_v


@njit(cache=True, inline="always")
def _model_air_data(energy_ft, velocity_fps, model):
    """``air_data_point`` in the model's atmosphere, the thesis atmosphere's dynamic pressure (what the
    trained law's features read), and the wind line (W0, shear) that gives the model's local wind
    and its gradient at this altitude: the line's, plus the model atmosphere's w(h)."""
    f, f_slope, s, s_slope, w, w_slope = air_factors(altitude_from_energy_ft(energy_ft, velocity_fps), model)
    altitude, mach, dmach_dv, qbar, dqbar_dv = air_data_point(energy_ft, velocity_fps, model[2], f, f_slope, s,
                                                              s_slope)
    if model.size <= ARRAY_HEADER:
        return altitude, mach, dmach_dv, qbar, dqbar_dv, qbar / model[2], model[3], model[4]
    # energy_rates_point takes W = W0 + shear h: the local w(h) + slope (h' - h) folded into the line.
    shear = model[4] + w_slope
    return (altitude, mach, dmach_dv, qbar, dqbar_dv, qbar / (model[2] * f), model[3] + w - w_slope * altitude,
            shear)


@njit(cache=True, inline="always")
def _rk4_sum(x, sixth, k1, k2, k3, k4):
    """The RK4 update x + de/6 (k1 + 2 k2 + 2 k3 + k4)."""
    return x + sixth * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


@njit(cache=True)
def _step(law, energy_grid_ft, k, shared_params):
    """Step k of the grid: (e, de, de/2, de/6) and ``node_interval`` at its start, middle and end
    (PROFILE only; zeros for the other laws), the same for every trajectory of the batch."""
    e = energy_grid_ft[k]
    de = energy_grid_ft[k + 1] - e
    if law != ControlLaw.PROFILE:
        return e, de, 0.5 * de, de / 6.0, 0, 0.0, 0, 0.0, 0, 0.0
    j1, w1 = node_interval(e, shared_params)
    j2, w2 = node_interval(e + 0.5 * de, shared_params)
    j4, w4 = node_interval(e + de, shared_params)
    return e, de, 0.5 * de, de / 6.0, j1, w1, j2, w2, j4, w4


@njit(cache=True, inline="always")
def _rk4(law, energy_grid_ft, initial_states, batch_params, shared_params, model):
    """RK4 over the descending ``energy_grid_ft``; states are rows (V, gamma, R, t), history (K, B, 4).

    Scalar arithmetic, no temporaries: the cost is the flight model's arithmetic. The batch is the
    inner loop, so the processor overlaps the (independent) trajectories' long dependency chains.
    """
    steps = energy_grid_ft.size
    batch = initial_states.shape[0]
    history = np.empty((steps, batch, 4))
    history[0] = initial_states
    for k in range(steps - 1):
        e, de, half, sixth, j1, w1, j2, w2, j4, w4 = _step(law, energy_grid_ft, k, shared_params)
        for b in range(batch):
            params = batch_params[b]
            v, g = history[k, b, 0], history[k, b, 1]
            k1 = _stage(law, e, v, g, params, shared_params, j1, w1, model)[0]
            k2 = _stage(law, e + half, v + half * k1[0], g + half * k1[1], params, shared_params, j2, w2, model)[0]
            k3 = _stage(law, e + half, v + half * k2[0], g + half * k2[1], params, shared_params, j2, w2, model)[0]
            k4 = _stage(law, e + de, v + de * k3[0], g + de * k3[1], params, shared_params, j4, w4, model)[0]
            for m in range(4):
                history[k + 1, b, m] = _rk4_sum(history[k, b, m], sixth, k1[m], k2[m], k3[m], k4[m])
    return history


@njit(cache=True, nogil=True, fastmath=KERNEL_FASTMATH)  # releases the GIL: a solve in a thread never stalls a node
def _integrate(law, energy_grid_ft, initial_states, batch_params, shared_params, model):
    """``_rk4`` of any ``law`` (a ControlLaw value)."""
    return _rk4(law, energy_grid_ft, initial_states, batch_params, shared_params, model)


@njit(cache=True, nogil=True, fastmath=KERNEL_FASTMATH)
def _integrate_profile(energy_grid_ft, initial_states, batch_params, node_energies_ft, model):
    """``_rk4`` of ControlLaw.PROFILE, the law every solve and plan flies: with the law a constant the
    compiler drops the other laws' branches from the stages (13 % off a batch of 18)."""
    return _rk4(0, energy_grid_ft, initial_states, batch_params, node_energies_ft, model)


@njit(cache=True)
def _tangent_stage(rates, alpha_v, j, w, dv, dg, c, kv, kg, acc, weight):
    """One stage of the forward tangent, in place: with the stage input s = d + c k (d the step's
    start tangent, k = (kv, kg) the previous stage's), the new k = J s + (d rates/d alpha)(d alpha/d
    dalpha), and acc (the step's weighted sum of stages, rows V, gamma, R, t) += weight k."""
    n = dv.size
    fvv, fvg, fva = rates[4] + rates[6] * alpha_v, rates[5], rates[6]
    fgv, fgg, fga = rates[7] + rates[9] * alpha_v, rates[8], rates[9]
    frv, frg, fra = rates[10] + rates[12] * alpha_v, rates[11], rates[12]
    ftv, ftg, fta = rates[13] + rates[15] * alpha_v, rates[14], rates[15]
    for i in range(n):
        s_v = dv[i] + c * kv[i]
        s_g = dg[i] + c * kg[i]
        kv[i] = fvv * s_v + fvg * s_g
        kg[i] = fgv * s_v + fgg * s_g
        acc[0, i] += weight * kv[i]
        acc[1, i] += weight * kg[i]
        acc[2, i] += weight * (frv * s_v + frg * s_g)
        acc[3, i] += weight * (ftv * s_v + ftg * s_g)
    # alpha reads dalpha_j with weight 1 - w and dalpha_{j+1} with weight w.
    for index, share in ((j, 1.0 - w), (j + 1, w)):
        if share != 0.0 and index < n:
            kv[index] += fva * share
            kg[index] += fga * share
            acc[0, index] += weight * fva * share
            acc[1, index] += weight * fga * share
            acc[2, index] += weight * fra * share
            acc[3, index] += weight * fta * share


@njit(cache=True, nogil=True, fastmath=KERNEL_FASTMATH)
def _integrate_sensitivities(energy_grid_ft, initial_state, deviations_deg, node_energies_ft, model):
    """``_integrate`` of one profile and, alongside, the forward tangent of the same RK4 on the same
    grid: history (K, 4) and its derivatives with respect to the node deviations, (K, 4, N) (per deg)."""
    steps = energy_grid_ft.size
    n = deviations_deg.size
    law = 0  # ControlLaw.PROFILE: the sensitivities are those of a profile
    history = np.empty((steps, 4))
    history[0] = initial_state
    sensitivities = np.zeros((steps, 4, n))  # the initial state is given: zero derivatives
    kv = np.zeros(n)
    kg = np.zeros(n)
    acc = np.empty((4, n))
    for k in range(steps - 1):
        e, de, half, sixth, j1, w1, j2, w2, j4, w4 = _step(law, energy_grid_ft, k, node_energies_ft)
        v, g = history[k, 0], history[k, 1]
        dv, dg = sensitivities[k, 0], sensitivities[k, 1]
        acc[:] = 0.0
        k1, a1 = _stage(law, e, v, g, deviations_deg, node_energies_ft, j1, w1, model)
        _tangent_stage(k1, a1, j1, w1, dv, dg, 0.0, kv, kg, acc, 1.0)
        k2, a2 = _stage(law, e + half, v + half * k1[0], g + half * k1[1], deviations_deg, node_energies_ft, j2, w2,
                        model)
        _tangent_stage(k2, a2, j2, w2, dv, dg, half, kv, kg, acc, 2.0)
        k3, a3 = _stage(law, e + half, v + half * k2[0], g + half * k2[1], deviations_deg, node_energies_ft, j2, w2,
                        model)
        _tangent_stage(k3, a3, j2, w2, dv, dg, half, kv, kg, acc, 2.0)
        k4, a4 = _stage(law, e + de, v + de * k3[0], g + de * k3[1], deviations_deg, node_energies_ft, j4, w4, model)
        _tangent_stage(k4, a4, j4, w4, dv, dg, de, kv, kg, acc, 1.0)
        for m in range(4):
            history[k + 1, m] = _rk4_sum(history[k, m], sixth, k1[m], k2[m], k3[m], k4[m])
        for m in range(4):
            for i in range(n):
                sensitivities[k + 1, m, i] = sensitivities[k, m, i] + sixth * acc[m, i]
    return history, sensitivities


@njit(cache=True)
def profile_quantities(energy_ft, velocity_fps, deviation_deg, model):
    """What the optimizer's constraints read along a profile's trajectory (1-D arrays of points, the
    deviation dalpha(e) at each), with their derivatives with respect to V at fixed e and alpha:
    rows Mach, dMach/dV, qbar (psf), dqbar/dV, alpha (deg), dalpha/dV, lift (lbf), dlift/dV (at fixed
    alpha), dlift/dalpha; a (9, P) array. ``model`` as in ``_integrate``."""
    out = np.empty((9, energy_ft.size))
    for p in range(energy_ft.size):
        _, mach, dmach_dv, qbar, dqbar_dv, _, _, _ = _model_air_data(energy_ft[p], velocity_fps[p], model)
        alpha_star, slope = alpha_star_point(mach)
        alpha = alpha_star + deviation_deg[p]
        lift_c, _, lift_c_alpha, _, lift_c_mach, _ = polynomial_point(alpha, mach)
        scale = WING_AREA_FT2 * model[0]
        out[0, p], out[1, p], out[2, p], out[3, p] = mach, dmach_dv, qbar, dqbar_dv
        out[4, p], out[5, p] = alpha, slope * dmach_dv
        out[6, p] = scale * qbar * lift_c
        out[7, p] = scale * (dqbar_dv * lift_c + qbar * lift_c_mach * dmach_dv)
        out[8, p] = scale * qbar * lift_c_alpha
    return out


@njit(cache=True)
def _energy_grid(initial_energy_ft, final_energy_ft, node_energies_ft, max_step_ft):
    # The breaks (e_0, the nodes strictly inside, e_f) in descending order, without repeats.
    breaks = np.sort(np.concatenate((np.array([initial_energy_ft, final_energy_ft]), node_energies_ft[
        (node_energies_ft > final_energy_ft) & (node_energies_ft < initial_energy_ft)])))[::-1]
    distinct = np.concatenate((np.array([True]), breaks[1:] != breaks[:-1]))
    breaks = breaks[distinct]
    counts = np.empty(breaks.size - 1, dtype=np.int64)
    for i in range(counts.size):
        counts[i] = int(np.ceil((breaks[i] - breaks[i + 1]) / max_step_ft))
    grid = np.empty(counts.sum() + 1)
    k = 0
    for i in range(counts.size):
        # numpy.linspace(high, low, n + 1)[:-1]: start + j (stop - start) / n.
        step = (breaks[i + 1] - breaks[i]) / counts[i]
        for j in range(counts[i]):
            grid[k] = breaks[i] + j * step
            k += 1
    grid[k] = final_energy_ft
    return grid


def energy_grid_ft(initial_energy_ft: float, final_energy_ft: float, node_energies_ft: np.ndarray | None = None,
                   max_step_ft: float = DEFAULT_MAX_STEP_FT) -> np.ndarray:
    """Descending energy grid from e_0 to e_f whose steps are at most ``max_step_ft`` and which
    contains every node energy inside (e_f, e_0), so that no step straddles a kink of the profile."""
    nodes = np.zeros(0) if node_energies_ft is None else np.ascontiguousarray(node_energies_ft, dtype=float)
    return _energy_grid(float(initial_energy_ft), float(final_energy_ft), nodes, float(max_step_ft))


@njit(cache=True)
def _first_invalid_point(energy_ft, velocity_fps, gamma_rad, range_ft, time_s):
    """(step, column, integrated) of the first point that is not a glide (``Trajectory.breakdown``), the
    lowest column at that step; (-1, -1, True) if there is none. A loop that stops at the first
    bad point instead of masks over the whole batch."""
    steps, batch = velocity_fps.shape
    for k in range(steps):
        for b in range(batch):
            v = velocity_fps[k, b]
            g = gamma_rad[k, b]
            integrated = (v > 0.0 and abs(g) < 0.5 * math.pi and math.isfinite(v) and math.isfinite(range_ft[k, b])
                          and math.isfinite(time_s[k, b]))
            if integrated and k > 0:
                previous_v = velocity_fps[k - 1, b]
                integrated = (abs(v - previous_v) <= MAX_STEP_CHANGE_RELATIVE_VELOCITY * previous_v
                              and abs(g - gamma_rad[k - 1, b]) <= MAX_STEP_CHANGE_FLIGHT_PATH_ANGLE_RAD
                              and time_s[k, b] - time_s[k - 1, b] > 0.0)
            if not (integrated and altitude_from_energy_ft(energy_ft[k], v) >= 0.0):
                return k, b, integrated
    return -1, -1, True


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
        step, column, integrated = _first_invalid_point(self.energy_height_ft, self.velocity_fps,
                                                        self.flight_path_angle_rad, self.range_ft, self.time_s)
        if step < 0:
            return None
        velocity = self.velocity_fps
        altitude = self.altitude_ft
        reason = BreakdownReason.INTEGRATION if not integrated else BreakdownReason.GROUND_CONTACT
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
              max_step_ft: float = DEFAULT_MAX_STEP_FT, model: PredictionModel = NOMINAL_MODEL) -> Trajectory:
    """Integrate a batch of trajectories flying ``law`` from e_0 down to e_f with the vehicle and air of ``model``.

    ``initial_states`` has shape (B, 4): V (ft/s), gamma (rad), range (ft), time (s).
    """
    grid = energy_grid_ft(initial_energy_ft, final_energy_ft, node_energies_ft, max_step_ft)
    arrays = (grid, np.ascontiguousarray(initial_states, dtype=float), np.ascontiguousarray(batch_params, dtype=float),
              np.ascontiguousarray(shared_params, dtype=float), model.as_array())
    history = _integrate_profile(*arrays) if law == ControlLaw.PROFILE else _integrate(int(law), *arrays)
    return Trajectory(grid, history[:, :, 0], history[:, :, 1], history[:, :, 2], history[:, :, 3])


def predict_profile(initial_energy_ft: float, final_energy_ft: float, initial_state: np.ndarray,
                    node_energies_ft: np.ndarray, deviations_deg: np.ndarray,
                    max_step_ft: float = DEFAULT_MAX_STEP_FT, model: PredictionModel = NOMINAL_MODEL) -> Trajectory:
    """Fly one or many alpha profiles (``deviations_deg`` of shape (N,) or (B, N)) from one state.

    ``initial_state`` is (V ft/s, gamma rad, range ft, time s).
    """
    deviations = np.atleast_2d(np.asarray(deviations_deg, dtype=float))
    states = np.tile(np.asarray(initial_state, dtype=float), (deviations.shape[0], 1))
    return integrate(ControlLaw.PROFILE, initial_energy_ft, final_energy_ft, states, deviations,
                     np.asarray(node_energies_ft, dtype=float), node_energies_ft, max_step_ft, model)


@dataclass(frozen=True)
class Sensitivities:
    """Derivatives of a single profile's predicted states with respect to its node deviations,
    (K, N) arrays per deg, from the forward tangent of the predictor's RK4 (``predict_sensitivities``)."""

    velocity_fps: np.ndarray
    flight_path_angle_rad: np.ndarray
    range_ft: np.ndarray
    time_s: np.ndarray


def predict_sensitivities(initial_energy_ft: float, final_energy_ft: float, initial_state: np.ndarray,
                          node_energies_ft: np.ndarray, deviations_deg: np.ndarray,
                          max_step_ft: float = DEFAULT_MAX_STEP_FT, model: PredictionModel = NOMINAL_MODEL,
                          grid_ft: np.ndarray | None = None) -> tuple[Trajectory, Sensitivities]:
    """``predict_profile`` of one profile (``deviations_deg`` of shape (N,)) and the exact derivatives of
    every predicted state with respect to the deviations: the same RK4, differentiated step by step
    (so they are the derivatives of what the predictor computes, not of the continuous flight).
    ``grid_ft``, if given, is ``energy_grid_ft`` of these arguments (a caller that has it saves its cost).
    """
    nodes = np.ascontiguousarray(node_energies_ft, dtype=float)
    grid = energy_grid_ft(initial_energy_ft, final_energy_ft, nodes, max_step_ft) if grid_ft is None else grid_ft
    history, sensitivities = _integrate_sensitivities(grid, np.ascontiguousarray(initial_state, dtype=float),
                                                      np.ascontiguousarray(deviations_deg, dtype=float), nodes,
                                                      model.as_array())
    trajectory = Trajectory(grid, history[:, 0:1], history[:, 1:2], history[:, 2:3], history[:, 3:4])
    return trajectory, Sensitivities(sensitivities[:, 0], sensitivities[:, 1], sensitivities[:, 2],
                                     sensitivities[:, 3])
