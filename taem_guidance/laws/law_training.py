"""Training of the feedback laws of ``taem_guidance.laws.trained_law`` by SQP (the heat-load study's Sec. 3.5).

The parameters theta of a law of fixed form are chosen by SLSQP to maximize the mean range gain
over max L/D, sum_i (R_i(theta) / R_maxLD,i - 1) / n in percent, over a training set of flight cases,
each case flown to its A&L-interface energy by the batched predictor (``ControlLaw.TRAINED``). The
gain relative to each case's own max-L/D range weighs a short (headwind, low-energy) case like a long
one. Gradients are forward differences: for each case the law at theta and its P perturbations are
integrated as ONE batch of P + 1 trajectories, as the range optimizer does with its nodes. The
command stays inside [-6, 21] deg by the law's own smooth saturation; optional interface targets
(a final flight-path angle, within a tolerance) are inequality constraints per case. A trial point
at which any case leaves the model's envelope (``Trajectory.breakdown``) gets an infinite objective,
so SLSQP's line search backtracks.

Normalization: each feature's center and scale are the mean and standard deviation of that feature
along the max-L/D trajectories of the training set, so every x_i is O(1) where the law flies.
A polynomial starts at theta = 0 (max L/D); a network starts with seeded random hidden weights and a
zero output layer, which is max L/D too but with a non-zero gradient.
"""

import math
import time
from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize

from taem_guidance.laws.offline import fly, fly_law
from taem_guidance.laws.trained_law import FEATURE_COUNT, LawForm, TrainedLaw, parameter_count
from taem_guidance.prediction.predict import Trajectory
from taem_sim.case import FlightCase
from taem_sim.constants import RAD_TO_DEG
from taem_sim.dynamics import flight_condition

SLSQP_TOLERANCE = 1e-7
# Forward-difference step on theta (normalized features make every parameter O(1) deg).
FINITE_DIFFERENCE_STEP = 1e-6
# Standard deviation of a network's initial hidden weights and biases.
INITIAL_WEIGHT_SIGMA = 0.5
DEFAULT_MAX_ITERATIONS = 150
# The objective in percent of range gain: SLSQP's first quasi-Newton steps are then O(1) in theta.
PERCENT = 100.0


@dataclass(frozen=True)
class InterfaceTarget:
    """Final flight-path angle every training case must reach, within ``tolerance_deg``."""

    flight_path_angle_deg: float
    tolerance_deg: float = 1.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.flight_path_angle_deg) and -90.0 < self.flight_path_angle_deg < 90.0):
            raise ValueError(f"interface flight-path angle must be between -90 and 90 deg, "
                             f"got {self.flight_path_angle_deg!r}")
        if not (math.isfinite(self.tolerance_deg) and self.tolerance_deg > 0.0):
            raise ValueError(f"interface flight-path-angle tolerance must be > 0 deg, got {self.tolerance_deg!r}")


def feature_normalization(trajectories: list[Trajectory]) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """(centers, scales) of the features along ``trajectories``: their means and standard deviations."""
    energy = np.concatenate([np.broadcast_to(t.energy_height_ft[:, None], t.velocity_fps.shape).ravel()
                             for t in trajectories])
    velocity = np.concatenate([t.velocity_fps.ravel() for t in trajectories])
    gamma = np.concatenate([t.flight_path_angle_rad.ravel() for t in trajectories])
    altitude = np.concatenate([t.altitude_ft.ravel() for t in trajectories])
    qbar = flight_condition(velocity, altitude)[1]
    columns = (energy, velocity, gamma, qbar)
    return (tuple(float(np.mean(c)) for c in columns),
            tuple(float(max(np.std(c), 1e-6 * max(abs(float(np.mean(c))), 1.0))) for c in columns))


def initial_theta(form: LawForm, size: int, seed: int) -> np.ndarray:
    """Starting parameters: zeros for a polynomial; seeded hidden weights and a zero output layer for a network."""
    theta = np.zeros(parameter_count(form, size))
    if form is LawForm.NEURAL:
        hidden = size * (FEATURE_COUNT + 1)
        theta[:hidden] = np.random.default_rng(seed).normal(0.0, INITIAL_WEIGHT_SIGMA, hidden)
    return theta


@dataclass(frozen=True)
class TrainingResult:
    law: TrainedLaw
    initial_mean_gain_percent: float
    mean_gain_percent: float
    gains_percent: np.ndarray
    iterations: int
    message: str
    train_time_s: float


class _TrainingProblem:
    """The NLP of one training: every quantity at a point read from one set of per-case batches."""

    def __init__(self, law: TrainedLaw, cases: list[FlightCase], max_ld_ranges_ft: np.ndarray,
                 target: InterfaceTarget | None) -> None:
        self.law = law
        self.cases = cases
        self.max_ld_ranges_ft = max_ld_ranges_ft
        self.target = target
        self._last: tuple[bytes, tuple] | None = None

    def evaluate(self, x: np.ndarray) -> tuple[float, np.ndarray | None, np.ndarray, np.ndarray | None]:
        """(objective, gradient, constraint values, constraint Jacobian) at ``x``; no derivatives off the envelope."""
        key = x.tobytes()
        if self._last is not None and self._last[0] == key:
            return self._last[1]
        count = x.size
        rows = np.tile(x, (count + 1, 1))
        rows[1:] += FINITE_DIFFERENCE_STEP * np.eye(count)
        gains = np.empty((len(self.cases), count + 1))
        finals_deg = np.empty((len(self.cases), count + 1))
        valid = True
        for i, case in enumerate(self.cases):
            trajectory = fly_law(self.law, case, rows)
            if trajectory.breakdown() is not None:
                valid = False
                break
            gains[i] = PERCENT * (trajectory.range_ft[-1] / self.max_ld_ranges_ft[i] - 1.0)
            finals_deg[i] = trajectory.flight_path_angle_rad[-1] * RAD_TO_DEG
        constraint_count = 2 * len(self.cases) if self.target is not None else 0
        if not valid:
            result = (math.inf, None, np.zeros(constraint_count), None)
        else:
            objective = -gains.mean(axis=0)
            gradient = (objective[1:] - objective[0]) / FINITE_DIFFERENCE_STEP
            values = np.zeros((0, count + 1))
            if self.target is not None:
                error = finals_deg - self.target.flight_path_angle_deg
                values = np.vstack([self.target.tolerance_deg - error, self.target.tolerance_deg + error])
            jacobian = (values[:, 1:] - values[:, :1]) / FINITE_DIFFERENCE_STEP
            result = (float(objective[0]), gradient, values[:, 0], jacobian)
        self._last = (key, result)
        return result

    def gains_percent(self, x: np.ndarray) -> np.ndarray:
        return np.array([PERCENT * (fly_law(self.law, case, x[None, :]).range_ft[-1, 0]
                                    / max_ld - 1.0) for case, max_ld in zip(self.cases, self.max_ld_ranges_ft)])


def train_law(form: LawForm, size: int, cases: list[FlightCase], seed: int = 0,
              max_iterations: int = DEFAULT_MAX_ITERATIONS, target: InterfaceTarget | None = None,
              record: dict | None = None) -> TrainingResult:
    """Train a ``form`` law of ``size`` (degree or neurons) for the largest mean range gain over ``cases``.

    ``record`` is stored in the law's training record with the achieved figures. Raises ValueError for
    an empty training set or a case whose max-L/D flight already leaves the model's envelope.
    """
    if not cases:
        raise ValueError("the training set is empty: give at least one flight case")
    started_s = time.perf_counter()
    form = LawForm(form)
    max_ld = []
    for case in cases:
        trajectory = fly(case, "max-ld")
        breakdown = trajectory.breakdown()
        if breakdown is not None:
            raise ValueError(f"training case {case} cannot be flown at max L/D: {breakdown}")
        max_ld.append(trajectory)
    centers, scales = feature_normalization(max_ld)
    theta0 = initial_theta(form, size, seed)
    law = TrainedLaw(form, size, centers, scales, tuple(theta0))
    max_ld_ranges = np.array([t.range_ft[-1, 0] for t in max_ld])
    problem = _TrainingProblem(law, cases, max_ld_ranges, target)
    initial_gain = -problem.evaluate(theta0)[0]
    constraints = []
    if target is not None:
        constraints.append({"type": "ineq", "fun": lambda x: problem.evaluate(x)[2],
                            "jac": lambda x: problem.evaluate(x)[3]})
    solution = minimize(lambda x: problem.evaluate(x)[0], theta0, jac=lambda x: problem.evaluate(x)[1],
                        method="SLSQP", constraints=constraints,
                        options={"maxiter": max_iterations, "ftol": SLSQP_TOLERANCE})
    theta = np.asarray(solution.x, dtype=float)
    gains = problem.gains_percent(theta)
    if not np.all(np.isfinite(gains)) or gains.mean() < initial_gain:
        theta, gains = theta0, problem.gains_percent(theta0)
    figures = {
        "objective": "mean over the training cases of the predicted range gain over max L/D, percent",
        "training_cases": len(cases),
        "seed": seed,
        "interface_target": None if target is None else {"flight_path_angle_deg": target.flight_path_angle_deg,
                                                         "tolerance_deg": target.tolerance_deg},
        "initial_mean_gain_percent": initial_gain,
        "mean_gain_percent": float(gains.mean()),
        "min_gain_percent": float(gains.min()),
        "iterations": int(solution.nit),
        "slsqp_message": str(solution.message),
        "cases": [{"velocity_fps": c.velocity_fps, "altitude_ft": c.altitude_ft,
                   "flight_path_angle_deg": c.flight_path_angle_deg, "final_velocity_fps": c.final_velocity_fps,
                   "final_altitude_ft": c.final_altitude_ft, "gain_percent": float(g)}
                  for c, g in zip(cases, gains)],
    }
    trained = law.with_theta(theta, {**(record or {}), **figures})
    return TrainingResult(trained, initial_gain, float(gains.mean()), gains, int(solution.nit), str(solution.message),
                          time.perf_counter() - started_s)
