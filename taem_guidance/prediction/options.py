"""A solve's options and outcome: ``OptimizerOptions`` (nodes, limits, terminal and path constraints, a
runway target) and ``OptimizationResult``, the plan a solve found (``optimize.optimize_range``)."""

import math
from dataclasses import dataclass
from enum import IntEnum

import numpy as np

from taem_guidance.prediction.banked import Target
from taem_guidance.prediction.predict import DEFAULT_MAX_STEP_FT
from taem_guidance.prediction.runway import PLAN_MAX_BANK_DEG
from taem_sim.constants import BANK_MAX_DEG, GRAVITY_FPS2
from taem_sim.dynamics import energy_height_ft

# Both final altitude and final velocity may be given only if they agree with the final energy
# height to this much (they are then one constraint, h_f = e_f - V_f^2 / 2g).
TERMINAL_ENERGY_TOLERANCE_FT = 1.0


class OptimizationStatus(IntEnum):
    """Outcome of a solve; the values are GuidancePlan.STATUS_*."""

    CONVERGED = 0
    ITERATION_LIMIT = 1
    TIME_LIMIT = 2
    FAILED = 3


def _require_finite(name: str, value: float | None) -> None:
    if value is not None and not math.isfinite(value):
        raise ValueError(f"{name} must be a finite number, got {value!r}")


@dataclass(frozen=True)
class TerminalConstraints:
    """Final-state equality constraints at the A&L-interface energy (thesis Eqs. 3.2-3.4); None = free.

    With ``flight_path_angle_tolerance_deg`` > 0 the flight-path angle is not an equality but a
    window, flight_path_angle_deg +- tolerance (two inequality constraints). A
    ``max_flight_path_angle_rate_deg_s`` keeps the hand-over steady: the flight-path angle's mean rate
    over the predictor's last energy step within +- that (two inequality constraints).
    """

    altitude_ft: float | None = None
    velocity_fps: float | None = None
    flight_path_angle_deg: float | None = None
    flight_path_angle_tolerance_deg: float = 0.0
    max_flight_path_angle_rate_deg_s: float | None = None

    def __post_init__(self) -> None:
        for name in ("altitude_ft", "velocity_fps", "flight_path_angle_deg", "flight_path_angle_tolerance_deg",
                     "max_flight_path_angle_rate_deg_s"):
            _require_finite(f"terminal {name}", getattr(self, name))
        if self.max_flight_path_angle_rate_deg_s is not None and self.max_flight_path_angle_rate_deg_s <= 0.0:
            raise ValueError("terminal max_flight_path_angle_rate_deg_s must be > 0 deg/s, "
                             f"got {self.max_flight_path_angle_rate_deg_s:g}")
        if self.flight_path_angle_tolerance_deg < 0.0:
            raise ValueError("terminal flight_path_angle_tolerance_deg must be >= 0 deg (0: an equality), "
                             f"got {self.flight_path_angle_tolerance_deg:g}")
        if self.altitude_ft is not None and self.altitude_ft < 0.0:
            raise ValueError(f"terminal altitude_ft must be >= 0 ft (the ground), got {self.altitude_ft:g}")
        if self.velocity_fps is not None and self.velocity_fps <= 0.0:
            raise ValueError(f"terminal velocity_fps must be > 0 ft/s, got {self.velocity_fps:g}")
        if self.flight_path_angle_deg is not None and not -90.0 < self.flight_path_angle_deg < 90.0:
            raise ValueError("terminal flight_path_angle_deg must be strictly between -90 and 90 deg, "
                             f"got {self.flight_path_angle_deg:g}")

    def check_against(self, final_energy_ft: float) -> None:
        """Raise ValueError if the targets cannot lie on the final energy height e_f = h + V^2 / 2g."""
        if self.altitude_ft is not None and self.altitude_ft >= final_energy_ft:
            raise ValueError(f"terminal altitude {self.altitude_ft:g} ft must be below the final energy height "
                             f"{final_energy_ft:.1f} ft (h = e_f - V^2/2g with V > 0)")
        if self.velocity_fps is not None:
            kinetic_ft = self.velocity_fps ** 2 / (2.0 * GRAVITY_FPS2)
            if kinetic_ft > final_energy_ft:
                raise ValueError(f"terminal velocity {self.velocity_fps:g} ft/s needs more than the final energy "
                                 f"height {final_energy_ft:.1f} ft (V <= sqrt(2 g e_f) = "
                                 f"{math.sqrt(2.0 * GRAVITY_FPS2 * final_energy_ft):.1f} ft/s)")
        if self.altitude_ft is not None and self.velocity_fps is not None:
            energy_ft = float(energy_height_ft(self.velocity_fps, self.altitude_ft))
            if abs(energy_ft - final_energy_ft) > TERMINAL_ENERGY_TOLERANCE_FT:
                raise ValueError(
                    f"terminal altitude {self.altitude_ft:g} ft and velocity {self.velocity_fps:g} ft/s have energy "
                    f"height {energy_ft:.1f} ft, not the final {final_energy_ft:.1f} ft: give one of them, or both "
                    f"consistent within {TERMINAL_ENERGY_TOLERANCE_FT:g} ft")


@dataclass(frozen=True)
class PathLimits:
    """Inequality limits along the whole predicted trajectory; None = unlimited."""

    max_dynamic_pressure_psf: float | None = None
    max_load_factor: float | None = None

    def __post_init__(self) -> None:
        _require_finite("max_dynamic_pressure_psf", self.max_dynamic_pressure_psf)
        _require_finite("max_load_factor", self.max_load_factor)
        if self.max_dynamic_pressure_psf is not None and self.max_dynamic_pressure_psf <= 0.0:
            raise ValueError(f"max_dynamic_pressure_psf must be > 0 psf, got {self.max_dynamic_pressure_psf:g}")
        if self.max_load_factor is not None and self.max_load_factor < 1.0:
            raise ValueError("max_load_factor must be >= 1 (a glider needs about 1 g of lift to pull out), "
                             f"got {self.max_load_factor:g}")


# How the derivatives of the range and the constraints are computed (OptimizerOptions.gradient).
EXACT_GRADIENT = "exact"                          # forward tangent of the predictor's RK4
FINITE_DIFFERENCE_GRADIENT = "finite-difference"  # a batch of N + 1 trajectories (for checking)
GRADIENTS = (EXACT_GRADIENT, FINITE_DIFFERENCE_GRADIENT)


@dataclass(frozen=True)
class OptimizerOptions:
    """Settings of one solve: node count, SLSQP iteration and wall-time limits, predictor step, constraints,
    and how the gradients are computed (``GRADIENTS``).

    With a runway ``target`` the solve is the runway's, not the maximum range: the bank is a second
    profile on the same nodes, within +- ``max_bank_deg``, the predictor is ``banked.predict_banked``
    and the objective the target's (``runway.runway_objective``): the plan arrives
    at the point aligned with the runway if it can, and at the nearest point it can reach if not.
    """

    node_count: int = 17
    max_iterations: int = 200
    time_limit_s: float = 30.0
    max_step_ft: float = DEFAULT_MAX_STEP_FT
    terminal: TerminalConstraints | None = None
    path: PathLimits | None = None
    gradient: str = EXACT_GRADIENT
    target: Target | None = None
    max_bank_deg: float = PLAN_MAX_BANK_DEG

    def __post_init__(self) -> None:
        if isinstance(self.node_count, bool) or not isinstance(self.node_count, (int, np.integer)) \
                or self.node_count < 1:
            raise ValueError(f"node_count must be an integer >= 1, got {self.node_count!r}")
        if isinstance(self.max_iterations, bool) or not isinstance(self.max_iterations, (int, np.integer)) \
                or self.max_iterations < 1:
            raise ValueError(f"max_iterations must be an integer >= 1, got {self.max_iterations!r}")
        # math.inf: no wall-clock limit, the iteration limit alone bounds the solve (a campaign's, whose sim
        # time stands still while it runs).
        if not self.time_limit_s > 0.0:
            raise ValueError(f"time_limit_s must be > 0 s (inf: none), got {self.time_limit_s:g}")
        _require_finite("max_step_ft", self.max_step_ft)
        if self.max_step_ft <= 0.0:
            raise ValueError(f"max_step_ft must be > 0 ft, got {self.max_step_ft:g}")
        if self.terminal is not None and not isinstance(self.terminal, TerminalConstraints):
            raise ValueError(f"terminal must be a TerminalConstraints or None, got {type(self.terminal).__name__}")
        if self.path is not None and not isinstance(self.path, PathLimits):
            raise ValueError(f"path must be a PathLimits or None, got {type(self.path).__name__}")
        if self.gradient not in GRADIENTS:
            raise ValueError(f"gradient must be one of {', '.join(GRADIENTS)}, got {self.gradient!r}")
        _require_finite("max_bank_deg", self.max_bank_deg)
        if not 0.0 < self.max_bank_deg <= BANK_MAX_DEG:
            raise ValueError(f"max_bank_deg must be in (0, {BANK_MAX_DEG:g}] deg, got {self.max_bank_deg:g}")
        if self.target is not None:
            if not isinstance(self.target, Target):
                raise ValueError(f"target must be a Target or None, got {type(self.target).__name__}")
            if self.gradient != EXACT_GRADIENT:
                raise ValueError("a runway target's solve needs the exact gradients (gradient='exact')")


@dataclass(frozen=True)
class OptimizationResult:
    """A solve's outcome and the plan it found; only a CONVERGED plan is to be flown.

    The predicted quantities are those of flying the returned plan (``predict_profile``) from the
    initial state: range and time include the initial range and time.
    """

    status: OptimizationStatus
    message: str
    node_energies_ft: np.ndarray
    deviations_deg: np.ndarray
    range_ft: float
    final_velocity_fps: float
    final_altitude_ft: float
    final_flight_path_angle_rad: float
    flight_time_s: float
    iterations: int
    evaluations: int
    solve_time_s: float
    # A runway target's solve: the bank profile (deg, on the nodes), the final heading and crossrange.
    banks_deg: np.ndarray | None = None
    final_heading_rad: float = 0.0
    final_crossrange_ft: float = 0.0

    @property
    def converged(self) -> bool:
        return self.status == OptimizationStatus.CONVERGED
