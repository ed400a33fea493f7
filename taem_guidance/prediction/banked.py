"""The predictor with bank: the 3-DOF glide in energy height, its bank a second profile beside alpha's.

``predict.py`` flies the vertical plane (V, gamma, R, t). With a bank angle the glide also turns:
the states are (V, gamma, psi, x, y, t) in the TAEM frame of ``msg_defs/msg/VehicleState.msg`` (x
along the initial ground track, y to its left, psi counted from x towards y; a positive bank
lowers the right wing and turns right), integrated over energy height by the same fixed-step RK4
on the same grid (``predict.energy_grid_ft``), with the equations of
``taem_sim.dynamics.banked_energy_rates_point``: the lift's vertical share L cos(sigma) holds the
glide, its horizontal share turns it, and the model's wind W(h) blows along x.

The controls are two profiles on the same nodes (``profile.node_energies_ft``), both piecewise
linear in energy: alpha(e) = alpha*(Mach) + dalpha(e) and sigma(e) (deg). The forward tangent of
the RK4 gives every predicted state's derivatives with respect to all 2N node values in one pass,
as ``predict_sensitivities`` does for the N alpha nodes: exact derivatives of what the predictor
computes (``test/test_banked.py`` checks them against central differences). With every bank node
zero and psi = 0 the flight is ``predict_sensitivities``'s, to round-off.
"""

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from taem_guidance.prediction.predict import (
    DEFAULT_MAX_STEP_FT, KERNEL_FASTMATH, NOMINAL_MODEL, PredictionModel, Sensitivities, Trajectory, _model_air_data,
    _rk4_sum, _step, energy_grid_ft,
)
from taem_guidance.prediction.profile import interpolated_deviation
from taem_sim.aero import alpha_star_point
from taem_sim.constants import DEG_TO_RAD
from taem_sim.dynamics import banked_energy_rates_point

# Rows of a banked state and of its history.
BANKED_STATES = ("velocity_fps", "flight_path_angle_rad", "heading_rad", "downrange_ft", "crossrange_ft", "time_s")
STATE_COUNT = len(BANKED_STATES)


@dataclass(frozen=True)
class Target:
    """The A&L interface point of a runway in the TAEM frame (ft) and the runway heading there (rad)."""

    downrange_ft: float
    crossrange_ft: float
    heading_rad: float

    def miss_ft(self, downrange_ft: float, crossrange_ft: float) -> float:
        """Horizontal distance from (downrange, crossrange) to the target point."""
        return math.hypot(downrange_ft - self.downrange_ft, crossrange_ft - self.crossrange_ft)

    def along_and_left_ft(self, downrange_ft: float, crossrange_ft: float) -> tuple[float, float]:
        """Where (downrange, crossrange) is from the target point in the runway's axes: along the runway
        heading (positive: past the point) and to the left of its centreline (ft)."""
        dx, dy = downrange_ft - self.downrange_ft, crossrange_ft - self.crossrange_ft
        sin_h, cos_h = math.sin(self.heading_rad), math.cos(self.heading_rad)
        return dx * cos_h + dy * sin_h, -dx * sin_h + dy * cos_h


def wrapped_rad(angle_rad: float) -> float:
    """An angle wrapped to (-pi, pi]."""
    wrapped = math.remainder(angle_rad, 2.0 * math.pi)
    return math.pi if wrapped == -math.pi else wrapped


@njit(cache=True, inline="always")
def _banked_stage(energy_ft, velocity_fps, gamma_rad, heading_rad, deviations_deg, banks_deg, j, w, model, rates,
                  jacobian):
    """Rates and partials of one stage, in place (``banked_energy_rates_point``), with V's column taking alpha*'s
    Mach slope (alpha = alpha*(Mach) + dalpha moves with V) and sigma's column per deg of bank."""
    altitude, mach, dmach_dv, qbar, dqbar_dv, _, tailwind, shear = _model_air_data(energy_ft, velocity_fps, model)
    alpha_star, slope = alpha_star_point(mach)
    alpha = alpha_star + interpolated_deviation(deviations_deg, j, w)
    bank_rad = interpolated_deviation(banks_deg, j, w) * DEG_TO_RAD
    banked_energy_rates_point(velocity_fps, gamma_rad, heading_rad, alpha, bank_rad, altitude, mach, dmach_dv, qbar,
                              dqbar_dv, model[0], model[1], tailwind, shear, rates, jacobian)
    alpha_v = slope * dmach_dv
    for m in range(STATE_COUNT):
        jacobian[m, 0] += jacobian[m, 3] * alpha_v
        jacobian[m, 4] *= DEG_TO_RAD


@njit(cache=True, inline="always")
def _tangent(jacobian, j, w, start, c, k, acc, weight, n):
    """One stage of the forward tangent, in place: the stage input's tangent s = start + c k (rows V, gamma,
    psi feed the rates; k the previous stage's), the new k = J s + (d rates / d node values), and acc +=
    weight k. Columns 0..n-1 are the alpha nodes, n..2n-1 the bank nodes; a stage reads nodes j, j + 1."""
    columns = start.shape[1]
    for i in range(columns):
        s_v = start[0, i] + c * k[0, i]
        s_g = start[1, i] + c * k[1, i]
        s_p = start[2, i] + c * k[2, i]
        for m in range(STATE_COUNT):
            k[m, i] = jacobian[m, 0] * s_v + jacobian[m, 1] * s_g + jacobian[m, 2] * s_p
    for index, share in ((j, 1.0 - w), (j + 1, w)):
        if share != 0.0 and index < n:
            for m in range(STATE_COUNT):
                k[m, index] += jacobian[m, 3] * share
                k[m, n + index] += jacobian[m, 4] * share
    for m in range(STATE_COUNT):
        for i in range(columns):
            acc[m, i] += weight * k[m, i]


@njit(cache=True, nogil=True, fastmath=KERNEL_FASTMATH)
def _integrate_banked(energy_grid_ft, initial_state, deviations_deg, banks_deg, node_energies_ft, model):
    """The banked RK4 of one pair of profiles and its forward tangent: history (K, 6) and its derivatives
    with respect to the alpha then the bank node values, (K, 6, 2N) (per deg)."""
    steps = energy_grid_ft.size
    n = deviations_deg.size
    history = np.empty((steps, STATE_COUNT))
    history[0] = initial_state
    sensitivities = np.zeros((steps, STATE_COUNT, 2 * n))
    rates = np.empty((4, STATE_COUNT))
    jacobian = np.empty((STATE_COUNT, 5))
    k = np.zeros((STATE_COUNT, 2 * n))
    acc = np.empty((STATE_COUNT, 2 * n))
    for step in range(steps - 1):
        e, de, half, sixth, j1, w1, j2, w2, j4, w4 = _step(0, energy_grid_ft, step, node_energies_ft)
        x = history[step]
        start = sensitivities[step]
        acc[:] = 0.0
        _banked_stage(e, x[0], x[1], x[2], deviations_deg, banks_deg, j1, w1, model, rates[0], jacobian)
        _tangent(jacobian, j1, w1, start, 0.0, k, acc, 1.0, n)
        r = rates[0]
        _banked_stage(e + half, x[0] + half * r[0], x[1] + half * r[1], x[2] + half * r[2], deviations_deg, banks_deg,
                      j2, w2, model, rates[1], jacobian)
        _tangent(jacobian, j2, w2, start, half, k, acc, 2.0, n)
        r = rates[1]
        _banked_stage(e + half, x[0] + half * r[0], x[1] + half * r[1], x[2] + half * r[2], deviations_deg, banks_deg,
                      j2, w2, model, rates[2], jacobian)
        _tangent(jacobian, j2, w2, start, half, k, acc, 2.0, n)
        r = rates[2]
        _banked_stage(e + de, x[0] + de * r[0], x[1] + de * r[1], x[2] + de * r[2], deviations_deg, banks_deg,
                      j4, w4, model, rates[3], jacobian)
        _tangent(jacobian, j4, w4, start, de, k, acc, 1.0, n)
        for m in range(STATE_COUNT):
            history[step + 1, m] = _rk4_sum(x[m], sixth, rates[0, m], rates[1, m], rates[2, m], rates[3, m])
            for i in range(2 * n):
                sensitivities[step + 1, m, i] = start[m, i] + sixth * acc[m, i]
    return history, sensitivities


@dataclass(frozen=True)
class BankedTrajectory(Trajectory):
    """A ``Trajectory`` of one banked flight (arrays (K, 1); ``range_ft`` is the downrange x) with its
    heading (rad) and crossrange y (ft)."""

    heading_rad: np.ndarray
    crossrange_ft: np.ndarray

    def final(self, index: int = 0) -> dict:
        """``Trajectory.final`` and the final heading_rad and crossrange_ft."""
        return {**super().final(index), "heading_rad": float(self.heading_rad[-1, index]),
                "crossrange_ft": float(self.crossrange_ft[-1, index])}


@dataclass(frozen=True)
class BankedSensitivities(Sensitivities):
    """Derivatives of a banked flight's states, (K, 2N) arrays per deg: columns 0..N-1 the alpha nodes,
    N..2N-1 the bank nodes (``range_ft``: the downrange x)."""

    heading_rad: np.ndarray
    crossrange_ft: np.ndarray


def predict_banked(initial_energy_ft: float, final_energy_ft: float, initial_state: np.ndarray,
                   node_energies_ft: np.ndarray, deviations_deg: np.ndarray, banks_deg: np.ndarray,
                   max_step_ft: float = DEFAULT_MAX_STEP_FT, model: PredictionModel = NOMINAL_MODEL,
                   grid_ft: np.ndarray | None = None) -> tuple[BankedTrajectory, BankedSensitivities]:
    """Fly the alpha profile ``deviations_deg`` and the bank profile ``banks_deg`` (both (N,), deg, on
    ``node_energies_ft``) from ``initial_state`` = (V ft/s, gamma rad, psi rad, x ft, y ft, t s) down to
    ``final_energy_ft``, with the exact derivatives of every state with respect to the 2N node values.
    ``grid_ft``, if given, is ``energy_grid_ft`` of these arguments."""
    nodes = np.ascontiguousarray(node_energies_ft, dtype=float)
    deviations = np.ascontiguousarray(deviations_deg, dtype=float)
    banks = np.ascontiguousarray(banks_deg, dtype=float)
    state = np.ascontiguousarray(initial_state, dtype=float)
    if deviations.shape != nodes.shape or banks.shape != nodes.shape:
        raise ValueError(f"one alpha deviation and one bank per node: {nodes.size} nodes, "
                         f"{deviations.size} deviations, {banks.size} banks")
    if state.shape != (STATE_COUNT,) or not np.all(np.isfinite(state)):
        raise ValueError(f"initial_state must be 6 finite numbers ({', '.join(BANKED_STATES)}), got {state!r}")
    grid = energy_grid_ft(initial_energy_ft, final_energy_ft, nodes, max_step_ft) if grid_ft is None else grid_ft
    history, derivatives = _integrate_banked(grid, state, deviations, banks, nodes, model.as_array())
    rows = [history[:, m:m + 1] for m in range(STATE_COUNT)]
    trajectory = BankedTrajectory(grid, rows[0], rows[1], rows[3], rows[5], rows[2], rows[4])
    sensitivities = BankedSensitivities(derivatives[:, 0], derivatives[:, 1], derivatives[:, 3], derivatives[:, 5],
                                        derivatives[:, 2], derivatives[:, 4])
    return trajectory, sensitivities
