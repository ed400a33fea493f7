"""The receding-horizon maximum-range optimizer (thesis Sec. 3.1; App. B.1 RangeOpt.m, B.3, B.6).

From any state (V, gamma, R, t) at energy height e_0, find the angle-of-attack deviations
dalpha_i (deg) at N nodes evenly spaced in energy from the A&L-interface energy e_f to e_0
(``profile.node_energies_ft``) that maximize the predicted range at e_f, flying
alpha(e) = alpha*(Mach) + dalpha(e) through ``predict.predict_profile``. SLSQP
(``scipy.optimize.minimize``) solves the nonlinear program; the thesis used fmincon.

Side constraints. RangeOpt.m bounds node i by ``-6 - AeroX34AlphaStar(e_pts(i))`` and
``21 - AeroX34AlphaStar(e_pts(i))``, passing the node's *energy* (~1e4-1e5 ft) as the Mach number;
alpha* clamps to its Mach-2.5 value and every node gets the same box [-17.26, 9.74] deg. That is
not the stated intent (Eq. 3.5, MODEL.md): -6 <= alpha*(Mach at the node) + dalpha_i <= 21 deg.
The Mach number at a node is only known once the trajectory is flown, so here the intent is
met in two parts:

* a box on each dalpha_i that every feasible point satisfies whatever the Mach number:
  [-6 - max alpha*, 21 - min alpha*] = [-17.26, 17.55] deg over the Mach range of the model
  (``DEVIATION_BOUNDS_DEG``); it keeps SLSQP's steps inside the region where the model is
  meaningful without cutting off any profile Eq. 3.5 allows;
* a nonlinear inequality constraint on the flown alpha at each node along the predicted
  trajectory, alpha*(M(e_i)) + dalpha_i in [-6, 21] deg, whose Jacobian comes from the same
  evaluation as the objective's.

As in the thesis, alpha between nodes is not constrained (it rarely leaves the range, and the
polynomial model extrapolates smoothly); the optimum of the nominal case uses neither limit.

Gradients. The predictor integrates on a fixed energy grid aligned with the nodes, so the final
range is a smooth function of the node values (to about 1e-9 relative) and its derivatives are
those of the RK4 itself: by default (``OptimizerOptions.gradient = "exact"``) the forward tangent
of the same RK4 on the same grid (``predict.predict_sensitivities``) gives the derivatives of
every predicted state with respect to the N deviations in one pass that costs about two
trajectories, and the objective, the constraints and all their Jacobians at a point are read from
it. ``"finite-difference"`` keeps the former way for checking: the nominal profile and its N
forward perturbations (1e-6 deg, gradients to ~1e-6 relative) integrated as one batch of N + 1
trajectories.

Scaling. The range enters SLSQP in thousands of feet: the first quasi-Newton step (identity
Hessian) is then the gradient in kft/deg, a few degrees, the size of the optimal deviations, and
SLSQP's tolerance of 1e-6 means the range changes by less than 1e-3 ft at convergence. With the
thesis's -R/1e5 the first steps are 100 times too short and SLSQP needs about twice the
iterations.

Terminal constraints (Eqs. 3.2-3.4, nonlcon.m) are equality constraints on the predicted final
state; path limits are inequality constraints at every point of the predicted trajectory on the
dynamic pressure (``dynamics.flight_condition``) and the load factor n = L/W
(``dynamics.aerodynamic_forces``).

Envelope. A trial point whose prediction leaves the region where energy-height integration
means something, or reaches the ground (``predict.Trajectory.breakdown``: V <= 0, |gamma| >= 90
deg, non-finite, implausible steps, ground contact), gets an infinite objective, so SLSQP's line
search backtracks from it; an iterate there ends the solve with FAILED, saying where and why.

The guidance node runs the solve in a worker thread: a set ``cancel`` event or the passing of
the time limit stops it at the next trajectory evaluation with status TIME_LIMIT, and any other
failure (an iterate outside the envelope, an SLSQP failure, an exception) returns status FAILED
with the reason. A stopped solve reports its last iterate, flagged as not converged: only
CONVERGED results are plans to fly.
"""

import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np
from scipy.optimize import minimize

from taem_guidance.prediction.banked import Target, predict_banked
from taem_guidance.prediction.options import (
    EXACT_GRADIENT, FINITE_DIFFERENCE_GRADIENT, GRADIENTS, TERMINAL_ENERGY_TOLERANCE_FT, OptimizationResult,
    OptimizationStatus, OptimizerOptions, PathLimits, TerminalConstraints,
)
from taem_guidance.prediction.predict import (
    NOMINAL_MODEL, Breakdown, PredictionModel, Sensitivities, Trajectory, energy_grid_ft, predict_profile,
    predict_sensitivities, profile_quantities,
)
from taem_guidance.prediction.profile import node_energies_ft, resample
from taem_guidance.prediction.runway import (
    FINAL_APPROACH_SPAN_FT, REACHED_MISS_FT, final_miss_ft, nearest_branch_rad, runway_objective, s_turn_starts,
)
from taem_sim.aero import MACH_NODES, alpha_star_deg
from taem_sim.case import FlightCase
from taem_sim.constants import ALPHA_MAX_DEG, ALPHA_MIN_DEG, GRAVITY_FPS2, RAD_TO_DEG, WEIGHT_LBF
from taem_sim.dynamics import altitude_from_energy_ft, flight_condition

# The solve's options and outcome live in ``options``; this module is where callers take them from.
__all__ = [
    "DEVIATION_BOUNDS_DEG", "EXACT_GRADIENT", "FINITE_DIFFERENCE_GRADIENT", "GRADIENTS", "OptimizationResult",
    "OptimizationStatus", "OptimizerOptions", "PathLimits", "TERMINAL_ENERGY_TOLERANCE_FT", "TerminalConstraints",
    "optimize_case", "optimize_range",
]

# alpha* is piecewise linear in the clamped Mach number, so its extremes sit at the Mach nodes.
_ALPHA_STAR_AT_NODES_DEG = alpha_star_deg(MACH_NODES)
DEVIATION_BOUNDS_DEG = (ALPHA_MIN_DEG - float(_ALPHA_STAR_AT_NODES_DEG.max()),
                        ALPHA_MAX_DEG - float(_ALPHA_STAR_AT_NODES_DEG.min()))

# Range in kft in the objective (see the module docstring); SLSQP's tolerance then means 1e-3 ft.
RANGE_SCALE_FT = 1000.0
SLSQP_TOLERANCE = 1e-6
# Forward-difference step: truncation and round-off errors are both ~1e-6 of the gradient here.
FINITE_DIFFERENCE_STEP_DEG = 1e-6

# Constraint units, chosen so that one unit costs about as much range as one degree of a node
# moves it; SLSQP's tolerance on constraint violation is SLSQP_TOLERANCE in these units.
ALTITUDE_SCALE_FT = 1000.0
VELOCITY_SCALE_FPS = 10.0
FLIGHT_PATH_ANGLE_SCALE_DEG = 1.0
DYNAMIC_PRESSURE_SCALE_PSF = 10.0
LOAD_FACTOR_SCALE = 0.1

FLIGHT_PATH_ANGLE_RATE_SCALE_DEG_S = 0.1

class _Stop(Exception):
    """Ends the solve from inside SLSQP's callbacks with a status and a reason."""

    def __init__(self, status: OptimizationStatus, message: str) -> None:
        super().__init__(message)
        self.status = status


@dataclass(frozen=True)
class _Flown:
    """Trajectories flown at a point: a batch (K, B) for the profiles ``deviations`` (B, N), and for a
    single profile (B = 1) with exact gradients its ``sensitivities`` (else None)."""

    trajectory: Trajectory
    deviations: np.ndarray
    sensitivities: Sensitivities | None


# A constraint family maps what was flown to values of shape (m, B), feasible when zero (equality)
# or non-negative (inequality), and, when the sensitivities are there, their Jacobian (m, N).
_ConstraintFunction = Callable[[_Flown], tuple[np.ndarray, np.ndarray | None]]


@dataclass(frozen=True)
class _Sample:
    """One evaluation at a point: the nominal trajectory (column 0) and the derivatives of the
    objective and the constraints (exact, or from the forward-difference columns of the batch).

    An invalid sample (a trajectory leaves the model's envelope: ``breakdown``) has no derivatives.
    """

    trajectory: Trajectory
    breakdown: Breakdown | None
    objective: float
    objective_gradient: np.ndarray | None
    constraint_values: tuple[np.ndarray, ...]
    constraint_jacobians: tuple[np.ndarray, ...] | None


# What SLSQP is told about a trial point whose trajectory leaves the envelope: an infinite
# objective (with finite constraint values, so the L1 merit function is infinite whatever the
# penalty weights), on which its line search backtracks -- the step shrinks 10x per trial --
# instead of being steered by a meaningless prediction.
_INVALID_OBJECTIVE = math.inf


class _RangeProblem:
    """The nonlinear program of one solve, every quantity at a point read from one evaluation."""

    def __init__(self, energy_height_ft: float, state: np.ndarray, final_energy_ft: float, nodes_ft: np.ndarray,
                 options: OptimizerOptions, model: PredictionModel, cancel: threading.Event | None,
                 deadline_s: float) -> None:
        self.energy_height_ft = energy_height_ft
        self.state = state
        self.final_energy_ft = final_energy_ft
        self.nodes_ft = nodes_ft
        self.max_step_ft = options.max_step_ft
        self.exact = options.gradient == EXACT_GRADIENT
        self.model = model
        self.model_array = model.as_array()
        self.cancel = cancel
        self.deadline_s = deadline_s
        self.target = options.target
        # The runway heading on the branch nearest the vehicle's heading: a plan turns to it the short way,
        # and a loop (the same heading 360 deg on) is an error of 360 deg, not none.
        self.target_heading_rad = math.nan if self.target is None else nearest_branch_rad(self.target.heading_rad,
                                                                                          float(state[2]))
        self.max_bank_deg = options.max_bank_deg
        self.count = nodes_ft.size
        self.columns = 2 * self.count if self.target is not None else self.count
        self.trajectories = 0
        self._last: tuple[bytes, _Sample] | None = None
        # The points SLSQP asked for derivatives at: its iterates (x, sample), the last one and a count.
        self.iterate: tuple[np.ndarray, _Sample] | None = None
        self.iterates = 0
        self.grid_ft = energy_grid_ft(energy_height_ft, final_energy_ft, nodes_ft, options.max_step_ft)
        # The grid contains every node energy (predict.energy_grid_ft).
        self.node_index = np.array([int(np.argmin(np.abs(self.grid_ft - e))) for e in nodes_ft])
        # Deviation at every grid point = weights @ node deviations (linear between nodes, ends held).
        self.weights = np.column_stack([np.interp(self.grid_ft, nodes_ft, unit) for unit in np.eye(nodes_ft.size)])
        # d dalpha_i / d x: the alpha nodes are the first N of the decision vector.
        self.alpha_part = np.eye(nodes_ft.size, self.columns)
        self.alpha_weights = self.weights @ self.alpha_part
        # A runway solve's final approach: the grid points within FINAL_APPROACH_SPAN_FT of the interface energy.
        self.final_approach = np.flatnonzero(self.grid_ft <= final_energy_ft + FINAL_APPROACH_SPAN_FT)
        # Each node's share of the energy to go (runway_objective's reserve).
        self.reserve_shares = np.clip((nodes_ft - final_energy_ft) / (energy_height_ft - final_energy_ft), 0.0, 1.0)
        self.equalities: list[_ConstraintFunction] = []
        self.inequalities: list[_ConstraintFunction] = [self._node_alpha_margins]
        terminal = options.terminal
        # A runway plan's final approach is flown at the interface window's flight-path angle (runway_objective).
        self.glide_deg = None if terminal is None else terminal.flight_path_angle_deg
        if terminal is not None:
            if terminal.altitude_ft is not None:
                self.equalities.append(self._final_altitude_error(terminal.altitude_ft))
            elif terminal.velocity_fps is not None:
                self.equalities.append(self._final_velocity_error(terminal.velocity_fps))
            if terminal.flight_path_angle_deg is not None and terminal.flight_path_angle_tolerance_deg > 0.0:
                self.inequalities.append(self._final_flight_path_angle_margins(
                    terminal.flight_path_angle_deg, terminal.flight_path_angle_tolerance_deg))
            elif terminal.flight_path_angle_deg is not None:
                self.equalities.append(self._final_flight_path_angle_error(terminal.flight_path_angle_deg))
            if terminal.max_flight_path_angle_rate_deg_s is not None:
                self.inequalities.append(self._final_flight_path_angle_rate_margins(
                    terminal.max_flight_path_angle_rate_deg_s))
        path = options.path
        if path is not None:
            if path.max_dynamic_pressure_psf is not None:
                self.inequalities.append(self._dynamic_pressure_margins(path.max_dynamic_pressure_psf))
            if path.max_load_factor is not None:
                self.inequalities.append(self._load_factor_margins(path.max_load_factor))

    # -- constraint families -------------------------------------------------------------------

    def _quantities(self, flown: _Flown, points: np.ndarray | slice, deviation: np.ndarray) -> np.ndarray:
        """``predict.profile_quantities`` at grid ``points`` of every column, shape (9, P, B);
        ``deviation`` (P, B) is dalpha(e) there."""
        velocity = flown.trajectory.velocity_fps[points]
        energy = np.broadcast_to(self.grid_ft[points, None], velocity.shape)
        return profile_quantities(np.ascontiguousarray(energy).ravel(), np.ascontiguousarray(velocity).ravel(),
                                  np.ascontiguousarray(deviation).ravel(), self.model_array).reshape(
                                      (9,) + velocity.shape)

    def _node_alpha_margins(self, flown: _Flown) -> tuple[np.ndarray, np.ndarray | None]:
        """Eq. 3.5 at the nodes along the trajectory: alpha - (-6) >= 0 and 21 - alpha >= 0 (deg)."""
        quantities = self._quantities(flown, self.node_index, flown.deviations.T)
        alpha = quantities[4]
        values = np.vstack([alpha - ALPHA_MIN_DEG, ALPHA_MAX_DEG - alpha])
        if flown.sensitivities is None:
            return values, None
        # alpha_i = alpha*(Mach(e_i, V_i)) + dalpha_i
        dalpha = quantities[5] * flown.sensitivities.velocity_fps[self.node_index] + self.alpha_part
        return values, np.vstack([dalpha, -dalpha])

    @staticmethod
    def _final_altitude_error(target_ft: float) -> _ConstraintFunction:
        def error(flown: _Flown) -> tuple[np.ndarray, np.ndarray | None]:
            values = (flown.trajectory.altitude_ft[-1:] - target_ft) / ALTITUDE_SCALE_FT
            if flown.sensitivities is None:
                return values, None
            # h_f = e_f - V_f^2 / 2g
            velocity = flown.trajectory.velocity_fps[-1, 0]
            return values, (-velocity / GRAVITY_FPS2 * flown.sensitivities.velocity_fps[-1:]) / ALTITUDE_SCALE_FT
        return error

    @staticmethod
    def _final_velocity_error(target_fps: float) -> _ConstraintFunction:
        def error(flown: _Flown) -> tuple[np.ndarray, np.ndarray | None]:
            values = (flown.trajectory.velocity_fps[-1:] - target_fps) / VELOCITY_SCALE_FPS
            if flown.sensitivities is None:
                return values, None
            return values, flown.sensitivities.velocity_fps[-1:] / VELOCITY_SCALE_FPS
        return error

    @staticmethod
    def _final_flight_path_angle_error(target_deg: float) -> _ConstraintFunction:
        def error(flown: _Flown) -> tuple[np.ndarray, np.ndarray | None]:
            values = (flown.trajectory.flight_path_angle_rad[-1:] * RAD_TO_DEG - target_deg) \
                / FLIGHT_PATH_ANGLE_SCALE_DEG
            if flown.sensitivities is None:
                return values, None
            return values, flown.sensitivities.flight_path_angle_rad[-1:] * RAD_TO_DEG / FLIGHT_PATH_ANGLE_SCALE_DEG
        return error

    @staticmethod
    def _final_flight_path_angle_margins(target_deg: float, tolerance_deg: float) -> _ConstraintFunction:
        """The window at the final point (a runway plan's final approach is held near its centre by the objective:
        ``runway.runway_objective``)."""
        def margins(flown: _Flown) -> tuple[np.ndarray, np.ndarray | None]:
            gamma_deg = flown.trajectory.flight_path_angle_rad[-1:] * RAD_TO_DEG
            values = np.vstack([gamma_deg - (target_deg - tolerance_deg),
                                target_deg + tolerance_deg - gamma_deg]) / FLIGHT_PATH_ANGLE_SCALE_DEG
            if flown.sensitivities is None:
                return values, None
            dgamma = flown.sensitivities.flight_path_angle_rad[-1:] * RAD_TO_DEG / FLIGHT_PATH_ANGLE_SCALE_DEG
            return values, np.vstack([dgamma, -dgamma])
        return margins

    @staticmethod
    def _final_flight_path_angle_rate_margins(limit_deg_s: float) -> _ConstraintFunction:
        def margins(flown: _Flown) -> tuple[np.ndarray, np.ndarray | None]:
            gamma = flown.trajectory.flight_path_angle_rad[-2:, 0]
            time_s = flown.trajectory.time_s[-2:, 0]
            duration_s = time_s[1] - time_s[0]
            if not duration_s > 0.0:  # a trajectory out of the envelope; its sample reads no values
                sensitivities = flown.sensitivities
                return np.zeros((2, 1)), None if sensitivities is None else np.zeros((2, sensitivities.time_s.shape[1]))
            rate_deg_s = (gamma[1] - gamma[0]) / duration_s * RAD_TO_DEG
            values = np.array([[rate_deg_s + limit_deg_s], [limit_deg_s - rate_deg_s]]) \
                / FLIGHT_PATH_ANGLE_RATE_SCALE_DEG_S
            if flown.sensitivities is None:
                return values, None
            sensitivities = flown.sensitivities
            dgamma = sensitivities.flight_path_angle_rad[-1] - sensitivities.flight_path_angle_rad[-2]
            dtime = sensitivities.time_s[-1] - sensitivities.time_s[-2]
            drate = (dgamma * RAD_TO_DEG - rate_deg_s * dtime) / duration_s / FLIGHT_PATH_ANGLE_RATE_SCALE_DEG_S
            return values, np.vstack([drate, -drate])
        return margins

    def _dynamic_pressure_margins(self, limit_psf: float) -> _ConstraintFunction:
        def margins(flown: _Flown) -> tuple[np.ndarray, np.ndarray | None]:
            # The initial point is given, not decided: it is left out (see optimize_range).
            points = slice(1, None)
            quantities = self._quantities(flown, points, self.weights[points] @ flown.deviations.T)
            values = (limit_psf - quantities[2]) / DYNAMIC_PRESSURE_SCALE_PSF
            if flown.sensitivities is None:
                return values, None
            return values, -quantities[3] * flown.sensitivities.velocity_fps[points] / DYNAMIC_PRESSURE_SCALE_PSF
        return margins

    def _load_factor_margins(self, limit: float) -> _ConstraintFunction:
        def margins(flown: _Flown) -> tuple[np.ndarray, np.ndarray | None]:
            quantities = self._quantities(flown, slice(None), self.weights @ flown.deviations.T)
            values = (limit - quantities[6] / WEIGHT_LBF) / LOAD_FACTOR_SCALE
            if flown.sensitivities is None:
                return values, None
            # L(V, alpha(V, dalpha)): through V (and Mach in alpha*) and through the interpolated deviation.
            lift_v = quantities[7] + quantities[8] * quantities[5]
            dlift = lift_v * flown.sensitivities.velocity_fps + quantities[8] * self.alpha_weights
            return values, -dlift / (WEIGHT_LBF * LOAD_FACTOR_SCALE)
        return margins

    # -- evaluation ----------------------------------------------------------------------------

    def _fly(self, x: np.ndarray) -> _Flown:
        """The profile at ``x`` with its sensitivities, or with its N forward-difference perturbations."""
        if self.target is not None:
            count = self.count
            trajectory, sensitivities = predict_banked(self.energy_height_ft, self.final_energy_ft, self.state,
                                                       self.nodes_ft, x[:count], x[count:], self.max_step_ft,
                                                       self.model, self.grid_ft)
            self.trajectories += 1
            return _Flown(trajectory, x[None, :count], sensitivities)
        if self.exact:
            trajectory, sensitivities = predict_sensitivities(self.energy_height_ft, self.final_energy_ft, self.state,
                                                              self.nodes_ft, x, self.max_step_ft, self.model,
                                                              self.grid_ft)
            self.trajectories += 1
            return _Flown(trajectory, x[None, :], sensitivities)
        count = x.size
        deviations = np.tile(x, (count + 1, 1))
        deviations[1:] += FINITE_DIFFERENCE_STEP_DEG * np.eye(count)
        trajectory = predict_profile(self.energy_height_ft, self.final_energy_ft, self.state, self.nodes_ft,
                                     deviations, self.max_step_ft, self.model)
        self.trajectories += count + 1
        return _Flown(trajectory, deviations, None)

    def sample(self, x: np.ndarray, interruptible: bool = True) -> _Sample:
        """The evaluation at ``x`` (cached for the last point, which SLSQP asks about several times)."""
        key = x.tobytes()
        if self._last is not None and self._last[0] == key:
            return self._last[1]
        if interruptible:
            if self.cancel is not None and self.cancel.is_set():
                raise _Stop(OptimizationStatus.TIME_LIMIT, "cancelled")
            if time.perf_counter() > self.deadline_s:
                raise _Stop(OptimizationStatus.TIME_LIMIT, "time limit reached")
        flown = self._fly(x)
        trajectory = flown.trajectory
        functions = self.equalities + self.inequalities
        breakdown = trajectory.breakdown()
        if breakdown is not None:
            zeros = tuple(np.zeros(function(flown)[0].shape[0]) for function in functions)
            result = _Sample(trajectory, breakdown, _INVALID_OBJECTIVE, None, zeros, None)
        elif flown.sensitivities is not None:
            evaluated = [function(flown) for function in functions]
            objective, gradient = self._objective(flown, x)
            result = _Sample(trajectory, None, objective, gradient, tuple(values[:, 0] for values, _ in evaluated),
                             tuple(jacobian for _, jacobian in evaluated))
        else:
            def split(values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
                return values[:, 0], (values[:, 1:] - values[:, :1]) / FINITE_DIFFERENCE_STEP_DEG

            objective, gradient = split(-trajectory.range_ft[-1:] / RANGE_SCALE_FT)
            constraints = [split(function(flown)[0]) for function in functions]
            result = _Sample(trajectory, None, float(objective[0]), gradient[0], tuple(c[0] for c in constraints),
                             tuple(c[1] for c in constraints))
        self._last = (key, result)
        return result

    def _objective(self, flown: _Flown, x: np.ndarray) -> tuple[float, np.ndarray]:
        """The objective and its gradient: minus the range (kft), or the runway target's (OptimizerOptions)."""
        trajectory, sensitivities = flown.trajectory, flown.sensitivities
        target = self.target
        if target is None:
            return float(-trajectory.range_ft[-1, 0] / RANGE_SCALE_FT), -sensitivities.range_ft[-1] / RANGE_SCALE_FT
        return runway_objective(trajectory, sensitivities, x, self.reserve_shares, self.max_bank_deg, target,
                                self.target_heading_rad, self.final_approach, self.glide_deg)

    def accept(self, x: np.ndarray, interruptible: bool = True) -> _Sample:
        """The batch at an iterate ``x`` (SLSQP wants derivatives there), which must be inside the envelope."""
        sample = self.sample(x, interruptible)
        if sample.breakdown is not None:
            raise _Stop(OptimizationStatus.FAILED, f"the predicted trajectory leaves the model's envelope: "
                                                   f"{sample.breakdown}")
        if self.iterate is None or not np.array_equal(self.iterate[0], x):
            self.iterate = (x.copy(), sample)
            self.iterates += 1
        return sample

    def scipy_constraints(self) -> list[dict]:
        """The constraints in scipy's dict form, each reading its value and Jacobian from the batch."""
        offset = len(self.equalities)
        entries = [("eq", i) for i in range(offset)] + [("ineq", offset + i) for i in range(len(self.inequalities))]
        return [{"type": kind,
                 "fun": lambda x, i=i: self.sample(x).constraint_values[i],
                 "jac": lambda x, i=i: self.accept(x).constraint_jacobians[i]}
                for kind, i in entries]


def _result(status: OptimizationStatus, message: str, problem: _RangeProblem, sample: _Sample, x: np.ndarray,
            iterations: int, started_s: float) -> OptimizationResult:
    final = sample.trajectory.final(0)
    count = problem.count
    banks = x[count:].copy() if problem.target is not None else None
    return OptimizationResult(status, message, problem.nodes_ft.copy(), x[:count].copy(), final["range_ft"],
                              final["velocity_fps"], final["altitude_ft"], final["flight_path_angle_rad"],
                              final["time_s"], iterations, problem.trajectories, time.perf_counter() - started_s,
                              banks, final.get("heading_rad", 0.0), final.get("crossrange_ft", 0.0))


def _check_arguments(energy_height_ft: float, state: np.ndarray, final_energy_ft: float,
                     options: OptimizerOptions) -> None:
    if not (math.isfinite(energy_height_ft) and math.isfinite(final_energy_ft)):
        raise ValueError(f"energy heights must be finite, got e0 = {energy_height_ft!r}, ef = {final_energy_ft!r}")
    if energy_height_ft <= final_energy_ft:
        raise ValueError(f"the energy height {energy_height_ft:.1f} ft must be above the final energy height "
                         f"{final_energy_ft:.1f} ft: an unpowered glider only loses energy")
    if options.target is not None:
        if state.shape != (6,) or not np.all(np.isfinite(state)):
            raise ValueError("a runway target's state must be 6 finite numbers (V ft/s, gamma rad, heading rad, "
                             f"downrange ft, crossrange ft, time s), got {state!r}")
    elif state.shape != (4,) or not np.all(np.isfinite(state)):
        raise ValueError(f"state must be 4 finite numbers (V ft/s, gamma rad, range ft, time s), got {state!r}")
    if state[0] <= 0.0 or abs(state[1]) >= 0.5 * math.pi:
        raise ValueError(f"state needs V > 0 and |gamma| < 90 deg, got V = {state[0]:g} ft/s, "
                         f"gamma = {state[1] * RAD_TO_DEG:g} deg")
    if options.terminal is not None:
        options.terminal.check_against(final_energy_ft)


def _initial_point(nodes_ft: np.ndarray, warm_start: tuple[np.ndarray, ...] | None, options: OptimizerOptions
                   ) -> np.ndarray:
    """The first iterate: the warm start's deviations (and, for a runway target, its banks, or wings level)
    resampled onto ``nodes_ft``, inside the bounds; max L/D and wings level without one."""
    deviations = _initial_deviations(nodes_ft, None if warm_start is None else warm_start[:2])
    if options.target is None:
        return deviations
    banks = np.zeros(nodes_ft.size)
    if warm_start is not None and len(warm_start) > 2 and warm_start[2] is not None:
        banks = np.clip(resample(np.asarray(warm_start[0], dtype=float), np.asarray(warm_start[2], dtype=float),
                                 nodes_ft), -options.max_bank_deg, options.max_bank_deg)
    return np.concatenate((deviations, banks))


def _initial_deviations(nodes_ft: np.ndarray, warm_start: tuple[np.ndarray, np.ndarray] | None) -> np.ndarray:
    if warm_start is None:
        return np.zeros(nodes_ft.size)
    old_nodes, old_deviations = (np.asarray(a, dtype=float) for a in warm_start)
    if old_nodes.ndim != 1 or old_nodes.shape != old_deviations.shape or old_nodes.size == 0:
        raise ValueError("warm_start must be (node_energies_ft, deviations_deg), two 1-D arrays of the same "
                         f"non-zero length, got shapes {old_nodes.shape} and {old_deviations.shape}")
    if not (np.all(np.isfinite(old_nodes)) and np.all(np.isfinite(old_deviations))
            and np.all(np.diff(old_nodes) > 0.0)):
        raise ValueError("warm_start node energies must be finite and increasing and its deviations finite")
    return np.clip(resample(old_nodes, old_deviations, nodes_ft), *DEVIATION_BOUNDS_DEG)


# SLSQP's exit modes that are not failures (scipy.optimize._slsqp_py).
_SLSQP_STATUS = {0: OptimizationStatus.CONVERGED, 9: OptimizationStatus.ITERATION_LIMIT}


def optimize_range(energy_height_ft: float, state: np.ndarray, final_energy_ft: float,
                   options: OptimizerOptions = OptimizerOptions(),
                   warm_start: tuple[np.ndarray, ...] | None = None,
                   cancel: threading.Event | None = None,
                   model: PredictionModel = NOMINAL_MODEL) -> OptimizationResult:
    """Maximize the range at ``final_energy_ft`` from ``state`` = (V ft/s, gamma rad, range ft, time s),
    predicting with ``model`` (the nominal vehicle and still air by default); with a runway target
    (``options.target``) fly to it instead, from ``state`` = (V, gamma, heading rad, downrange ft,
    crossrange ft, time s), the bank a second profile (warm start (nodes, deviations, banks)).

    ``warm_start`` is a previous plan (node_energies_ft, deviations_deg), resampled onto the new
    nodes; without it the solve starts from max L/D (zero deviations). A set ``cancel`` or the
    time limit ends the solve with TIME_LIMIT at the next evaluation. Invalid arguments
    (e.g. terminal targets that do not lie on the final energy height) raise ValueError; anything
    going wrong during the solve gives status FAILED with the reason, never an exception.
    """
    started_s = time.perf_counter()
    state = np.asarray(state, dtype=float)
    energy_height_ft = float(energy_height_ft)
    final_energy_ft = float(final_energy_ft)
    _check_arguments(energy_height_ft, state, final_energy_ft, options)
    nodes_ft = node_energies_ft(energy_height_ft, final_energy_ft, options.node_count)
    x0 = _initial_point(nodes_ft, warm_start, options)

    def solve(start: np.ndarray) -> OptimizationResult:
        problem = _RangeProblem(energy_height_ft, state, final_energy_ft, nodes_ft, options, model, cancel,
                                started_s + options.time_limit_s)
        return _solve(problem, start, options, started_s)

    result = solve(x0)
    target = options.target
    if target is None or _target_miss_ft(result, target, float(state[2])) <= REACHED_MISS_FT:
        return result
    # Wings level is a saddle of a target straight ahead and nearer than the glide reaches (S-turns
    # to the left and right lengthen the path alike), so SLSQP cannot leave it: try S-turns. A warm start
    # can hold the solve in the basin of a turn the last plan settled on (runway campaign flight 206: a
    # plan looping 360 deg, 104 kft short, where max L/D wings level from the same state meets the point),
    # and one that failed (its profile, flown from here, can leave the energy-height envelope) is no start:
    # max L/D wings level is tried first, then the S-turns on the warm start's alpha (max L/D's if it failed).
    evaluations = result.evaluations
    cold = np.zeros_like(x0)
    starts = s_turn_starts(x0 if result.converged else cold, options.max_bank_deg)
    for start in ([cold, *starts] if warm_start is not None or not result.converged else starts):
        if cancel is not None and cancel.is_set() or time.perf_counter() > started_s + options.time_limit_s:
            break
        candidate = solve(start)
        evaluations += candidate.evaluations
        if _target_miss_ft(candidate, target, float(state[2])) < _target_miss_ft(result, target, float(state[2])):
            result = candidate
    return replace(result, evaluations=evaluations, solve_time_s=time.perf_counter() - started_s)


def _target_miss_ft(result: OptimizationResult, target: Target, initial_heading_rad: float) -> float:
    """``runway.final_miss_ft`` of a converged runway solve's plan; inf for a plan not to fly."""
    if not result.converged:
        return math.inf
    return final_miss_ft(result.range_ft, result.final_crossrange_ft, result.final_heading_rad, target,
                         initial_heading_rad)


def _solve(problem: _RangeProblem, x0: np.ndarray, options: OptimizerOptions, started_s: float
           ) -> OptimizationResult:
    """SLSQP on ``problem`` from ``x0``: ``optimize_range``'s one solve."""
    nodes_ft, state, model = problem.nodes_ft, problem.state, problem.model
    energy_height_ft = problem.energy_height_ft
    try:
        if options.path is not None and options.path.max_dynamic_pressure_psf is not None:
            initial_qbar = float(flight_condition(state[0], altitude_from_energy_ft(energy_height_ft, state[0]),
                                                  model.density_scale)[1])
            if initial_qbar > options.path.max_dynamic_pressure_psf:
                raise _Stop(OptimizationStatus.FAILED,
                            f"the initial dynamic pressure {initial_qbar:.1f} psf already exceeds the limit "
                            f"{options.path.max_dynamic_pressure_psf:g} psf")
        problem.accept(x0)
        solution = minimize(lambda x: problem.sample(x).objective, x0,
                            jac=lambda x: problem.accept(x).objective_gradient, method="SLSQP",
                            bounds=_bounds(nodes_ft.size, options), constraints=problem.scipy_constraints(),
                            options={"maxiter": options.max_iterations, "ftol": SLSQP_TOLERANCE})
        x = np.asarray(solution.x, dtype=float)
        status = _SLSQP_STATUS.get(int(solution.status), OptimizationStatus.FAILED)
        return _result(status, f"SLSQP: {solution.message}", problem, problem.accept(x, interruptible=False), x,
                       int(solution.nit), started_s)
    except _Stop as stop:
        status, message = stop.status, str(stop)
    except Exception as error:  # noqa: BLE001 -- the worker must get a status, not a traceback
        status, message = OptimizationStatus.FAILED, f"{type(error).__name__}: {error}"
    if problem.iterate is None:
        return _failure(status, message, nodes_ft, x0, problem, started_s)
    # A stopped solve reports its last iterate (the initial profile at least), flagged as not converged.
    x, sample = problem.iterate
    return _result(status, message, problem, sample, x, problem.iterates - 1, started_s)


def _bounds(count: int, options: OptimizerOptions) -> list[tuple[float, float]]:
    """SLSQP's box: DEVIATION_BOUNDS_DEG on the alpha nodes, +- max_bank_deg on a runway solve's bank nodes."""
    banks = [(-options.max_bank_deg, options.max_bank_deg)] * count if options.target is not None else []
    return [DEVIATION_BOUNDS_DEG] * count + banks


def _failure(status: OptimizationStatus, message: str, nodes_ft: np.ndarray, x0: np.ndarray,
             problem: _RangeProblem, started_s: float) -> OptimizationResult:
    """A result with no plan worth flying: the starting profile and NaN predictions."""
    count = nodes_ft.size
    return OptimizationResult(status, message, nodes_ft.copy(), x0[:count].copy(), math.nan, math.nan, math.nan,
                              math.nan, math.nan, 0, problem.trajectories, time.perf_counter() - started_s,
                              x0[count:].copy() if problem.target is not None else None, math.nan, math.nan)


def optimize_case(case: FlightCase, options: OptimizerOptions = OptimizerOptions(),
                  warm_start: OptimizationResult | None = None,
                  model: PredictionModel = NOMINAL_MODEL) -> OptimizationResult:
    """``optimize_range`` from the initial state of ``case`` (range, time, heading and crossrange zero: the TAEM
    frame's origin), optionally from a previous plan."""
    state = np.array([case.velocity_fps, case.flight_path_angle_rad, 0.0, 0.0])
    if options.target is not None:
        state = np.array([case.velocity_fps, case.flight_path_angle_rad, 0.0, 0.0, 0.0, 0.0])
    start = None if warm_start is None else (warm_start.node_energies_ft, warm_start.deviations_deg,
                                             warm_start.banks_deg)
    return optimize_range(case.initial_energy_ft, state, case.final_energy_ft, options, warm_start=start, model=model)
