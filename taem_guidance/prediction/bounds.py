"""How far the optima are from the best range the vehicle can fly (issue 14).

* ``node_study``: the point-mass optimum (``taem_guidance.prediction.optimize``) as the node count grows,
  each solve started from the previous optimum resampled onto its nodes (the thesis's "inherited
  initials"), every solve on one common energy grid so that the differences between node counts
  are those of the control parameterization alone, not of the integration.
* ``richardson``: the limit of the optimum as the node spacing goes to zero, from three node
  counts whose spacings halve (N = 2^k + 1), with the observed order of convergence.
* ``second_order_check``: in the spirit of the seed's Jacobi test, the reduced Hessian of the
  discrete problem at its solution -- the Hessian of the Lagrangian of the minimized -range,
  projected on the null space of the active constraints -- whose eigenvalues are all positive at
  a strict local maximum of the range. Second differences of the predicted range, all in one
  predictor batch.
* ``plot_paths``: the figure of the intermediate-model optimum against the max-L/D glide.

Units: ft, s, deg for the angle-of-attack deviations; Hessians in ft/deg^2.
"""

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from scipy.linalg import null_space

from taem_guidance.laws.offline import fly
from taem_guidance.prediction.intermediate_model import DEFAULT_SEGMENTS, IntermediateSolution, level_flight_alpha_deg
from taem_guidance.prediction.intermediate_model import solve as solve_intermediate
from taem_guidance.prediction.optimize import (
    DEVIATION_BOUNDS_DEG, OptimizationResult, OptimizerOptions, optimize_case,
)
from taem_guidance.prediction.predict import DEFAULT_MAX_STEP_FT, Trajectory, predict_profile
from taem_sim.aero import alpha_star_deg
from taem_sim.case import FlightCase
from taem_sim.constants import ALPHA_MAX_DEG, ALPHA_MIN_DEG, RAD_TO_DEG
from taem_sim.dynamics import flight_condition

# 17 and 65 as in the thesis, then halving the spacing twice more for the extrapolation.
DEFAULT_NODE_COUNTS = (17, 33, 65, 129, 257)
# The optima whose second-order check is reported.
CHECKED_NODE_COUNTS = (17, 65)
# RK4 steps per node interval of the finest node count (see study_max_step_ft).
STEPS_PER_FINEST_INTERVAL = 4
# Large solves need more SLSQP iterations and time than a guidance replan.
STUDY_MAX_ITERATIONS = 2000
STUDY_TIME_LIMIT_S = 3600.0
# Second-difference step. The discrete range is only piecewise smooth (see second_order_check):
# below ~0.02 deg the second differences straddle single kinks and the 65-node Hessian on the
# 88 ft grid shows kink artefacts (eigenvalues down to -175 ft/deg^2 at 0.01 deg); at 0.02 and
# 0.05 deg it is positive definite (smallest eigenvalue 1.7 and 9.4 ft/deg^2).
HESSIAN_STEP_DEG = 0.05
# A node angle of attack or deviation this close to its limit counts as an active constraint.
ACTIVE_TOLERANCE_DEG = 1e-4
FIGURE_SIZE_IN = (13.0, 9.0)
FIGURE_DPI = 100
# One-sided slopes at x: probe step (curvature adds ~1e-5 x 1e4 = 0.1 ft/deg), and the slope jump
# that counts as a kink.
KINK_PROBE_DEG = 1e-5
KINK_SLOPE_JUMP_FT_PER_DEG = 1.0
# The sampled strict-maximum test: random unit directions in the node space, at this distance.
SAMPLED_DIRECTIONS = 256
SAMPLE_DISTANCE_DEG = 0.05
# Profiles per predictor call of the check (a 65-node check flies 8,451).
_CHUNK = 2048


def study_max_step_ft(case: FlightCase, node_counts: Sequence[int]) -> float:
    """The predictor step of the study: ``STEPS_PER_FINEST_INTERVAL`` steps per node interval of the
    finest count (or the default step if smaller).

    With spacings that halve, every node count then integrates on exactly the same grid
    (``predict.energy_grid_ft`` splits each node interval into equal steps); the margin keeps the
    ceiling of interval / step at the whole number it is. One step per interval is not enough:
    the optimum ends in a dive that sharpens as the last interval shrinks, and RK4 on the
    257-node spacing (352 ft) misses 8 ft of the 257-node profile's range (0.05 ft on a quarter of it).
    """
    finest = max(node_counts)
    spacing_ft = (case.initial_energy_ft - case.final_energy_ft) / (finest - 1)
    return min(DEFAULT_MAX_STEP_FT, spacing_ft / STEPS_PER_FINEST_INTERVAL * (1.0 + 1e-9))


def _check_node_counts(node_counts: Sequence[int]) -> None:
    if len(node_counts) == 0 or any(isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 2
                                    for n in node_counts):
        raise ValueError(f"node counts must be integers >= 2, got {list(node_counts)!r}")
    if list(node_counts) != sorted(set(node_counts)):
        raise ValueError(f"node counts must increase, got {list(node_counts)!r}")


def node_study(case: FlightCase = FlightCase(), node_counts: Sequence[int] = DEFAULT_NODE_COUNTS,
               max_step_ft: float | None = None) -> list[OptimizationResult]:
    """The optimum at each node count, inherited initials, on one grid (``study_max_step_ft`` by default)."""
    _check_node_counts(node_counts)
    step_ft = study_max_step_ft(case, node_counts) if max_step_ft is None else max_step_ft
    results: list[OptimizationResult] = []
    for node_count in node_counts:
        options = OptimizerOptions(node_count=int(node_count), max_iterations=STUDY_MAX_ITERATIONS,
                                   time_limit_s=STUDY_TIME_LIMIT_S, max_step_ft=step_ft)
        results.append(optimize_case(case, options, results[-1] if results else None))
    return results


@dataclass(frozen=True)
class Extrapolation:
    """Richardson extrapolation of R(spacing) = R_inf - C spacing^p from three spacings that halve."""

    limit_ft: float
    observed_order: float
    # R_inf minus the finest of the three: what the finest still misses, by the estimate.
    finest_error_ft: float


def richardson(node_counts: Sequence[int], ranges_ft: Sequence[float]) -> Extrapolation:
    """The limit of the last three (node count, range) pairs, whose node spacings must halve.

    The observed order is p = log2((R_2 - R_1) / (R_3 - R_2)) and the limit
    R_3 + (R_3 - R_2) / (2^p - 1); a NaN order means the differences do not shrink monotonically
    (no asymptotic regime yet), and then the limit is NaN too.
    """
    if len(node_counts) < 3 or len(node_counts) != len(ranges_ft):
        raise ValueError("richardson needs at least three node counts and one range for each")
    (n1, n2, n3), (r1, r2, r3) = node_counts[-3:], ranges_ft[-3:]
    if not (n2 - 1 == 2 * (n1 - 1) and n3 - 1 == 2 * (n2 - 1)):
        raise ValueError(f"the node spacings must halve (N - 1 doubling), got node counts {n1}, {n2}, {n3}")
    coarse, fine = r2 - r1, r3 - r2
    if coarse == 0.0 or fine / coarse <= 0.0 or abs(fine) >= abs(coarse):
        return Extrapolation(math.nan, math.nan, math.nan)
    order = math.log2(coarse / fine)
    correction = fine / (2.0 ** order - 1.0)
    return Extrapolation(r3 + correction, order, correction)


@dataclass(frozen=True)
class SecondOrderCheck:
    """Second-order evidence that a solution is a strict local maximum of the discrete range.

    ``eigenvalues``: of the reduced Hessian of the minimized -range (ft/deg^2), all > 0 at a
    strict local maximum, from second differences with ``step_deg``. The discrete range is only
    piecewise smooth (see ``second_order_check``), so ``kinked_directions`` counts the node
    directions along which the one-sided slopes at the solution differ by more than
    ``KINK_SLOPE_JUMP_FT_PER_DEG`` (largest jump ``largest_slope_jump_ft_per_deg``), and
    ``largest_sampled_change_ft`` is the largest change of the range over ``sampled_directions``
    random directions at distance ``SAMPLE_DISTANCE_DEG`` (< 0 at a strict local maximum).
    """

    eigenvalues: np.ndarray
    active_constraints: int
    step_deg: float
    kinked_directions: int
    largest_slope_jump_ft_per_deg: float
    sampled_directions: int
    largest_sampled_change_ft: float

    @property
    def min_eigenvalue(self) -> float:
        return float(self.eigenvalues[0])

    @property
    def positive_definite(self) -> bool:
        return bool(self.eigenvalues[0] > 0.0)

    @property
    def strict_local_maximum(self) -> bool:
        return self.positive_definite and self.largest_sampled_change_ft < 0.0


def _check_values(case: FlightCase, nodes_ft: np.ndarray, profiles: np.ndarray, max_step_ft: float) -> np.ndarray:
    """(B, 1 + N): -range (ft) and the angle of attack (deg) flown at each node, for each profile.

    Predicted in chunks of ``_CHUNK`` profiles, so the batch's history stays small.
    """
    state = np.array([case.velocity_fps, case.flight_path_angle_rad, 0.0, 0.0])
    values = []
    for start in range(0, profiles.shape[0], _CHUNK):
        chunk = profiles[start:start + _CHUNK]
        trajectory = predict_profile(case.initial_energy_ft, case.final_energy_ft, state, nodes_ft, chunk, max_step_ft)
        index = np.array([int(np.argmin(np.abs(trajectory.energy_height_ft - e))) for e in nodes_ft])
        velocity = trajectory.velocity_fps[index]
        mach = flight_condition(velocity.ravel(), trajectory.altitude_ft[index].ravel())[0]
        alpha = alpha_star_deg(mach).reshape(velocity.shape).T + chunk
        values.append(np.column_stack([-trajectory.range_ft[-1], alpha]))
    return np.vstack(values)


def reduced_hessian(hessian: np.ndarray, active_jacobian: np.ndarray) -> np.ndarray:
    """Z^T H Z with Z an orthonormal basis of the null space of the active constraints' Jacobian (rows)."""
    if active_jacobian.shape[0] == 0:
        return hessian
    basis = null_space(active_jacobian)
    return basis.T @ hessian @ basis


def second_order_check(case: FlightCase, result: OptimizationResult, max_step_ft: float = DEFAULT_MAX_STEP_FT,
                       step_deg: float = HESSIAN_STEP_DEG, seed: int = 0) -> SecondOrderCheck:
    """The second-order check of ``result``, flown from ``case`` on the grid of ``max_step_ft``.

    Active constraints: node angles of attack at -6 or 21 deg (Eq. 3.5) and deviations at their
    box; the Lagrangian's curvature includes the node-alpha constraints' own (through alpha*(Mach)),
    weighted by least-squares multipliers. Profiles flown: x, x +- d e_i and x +- d e_i +- d e_j
    (2 N^2 + 1), x +- KINK_PROBE_DEG e_i (one-sided slopes) and x +- SAMPLE_DISTANCE_DEG u_k for
    ``SAMPLED_DIRECTIONS`` random unit vectors u_k (seeded by ``seed``).

    Why kinks: the aerodynamics and alpha* are piecewise linear in Mach and the atmosphere has
    layers, so wherever an RK4 stage of the fixed-step predictor crosses a tabulated Mach number
    or a layer base the predicted range has a kink in the node values; an optimum that rides a
    Mach node (as the level-flight L/D optimum does, see ``intermediate_model``) sits on such kinks.
    Second differences across a kink include it, so the eigenvalues depend somewhat on ``step_deg``.
    """
    x = np.asarray(result.deviations_deg, dtype=float)
    nodes_ft = result.node_energies_ft
    count = x.size
    eye = step_deg * np.eye(count)
    upper = [(i, j) for i in range(count) for j in range(i + 1, count)]
    directions = np.random.default_rng(seed).normal(size=(SAMPLED_DIRECTIONS, count))
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    profiles = [x[None, :], x + eye, x - eye]
    for si, sj in ((1, 1), (1, -1), (-1, 1), (-1, -1)):
        profiles.append(np.array([x + si * eye[i] + sj * eye[j] for i, j in upper]).reshape(-1, count))
    probe = KINK_PROBE_DEG * np.eye(count)
    profiles += [x + probe, x - probe, x + SAMPLE_DISTANCE_DEG * directions, x - SAMPLE_DISTANCE_DEG * directions]
    # Every function of the check, one column each: -range, then the node alphas (deg).
    values = _check_values(case, nodes_ft, np.vstack(profiles), max_step_ft)
    centre = values[0]
    plus, minus = values[1:1 + count], values[1 + count:1 + 2 * count]
    pairs = len(upper)
    offset = 1 + 2 * count
    corners = [values[offset + k * pairs:offset + (k + 1) * pairs] for k in range(4)]
    offset += 4 * pairs
    probe_plus, probe_minus = values[offset:offset + count, 0], values[offset + count:offset + 2 * count, 0]
    sampled = values[offset + 2 * count:, 0]
    # One-sided slopes of the range (values are -range) on either side of x along each node.
    slope_below = (probe_minus - centre[0]) / KINK_PROBE_DEG
    slope_above = (centre[0] - probe_plus) / KINK_PROBE_DEG
    jumps = np.abs(slope_below - slope_above)
    gradients = (plus - minus) / (2.0 * step_deg)                         # (N, F)
    hessians = np.empty((values.shape[1], count, count))
    diagonal = (plus - 2.0 * centre + minus) / step_deg ** 2
    for f in range(values.shape[1]):
        hessians[f][np.diag_indices(count)] = diagonal[:, f]
        off = (corners[0][:, f] - corners[1][:, f] - corners[2][:, f] + corners[3][:, f]) / (4.0 * step_deg ** 2)
        for (i, j), value in zip(upper, off):
            hessians[f, i, j] = hessians[f, j, i] = value
    # Active constraints c(x) >= 0: node alphas at a limit, then deviations at the box.
    node_alpha = centre[1:]
    rows, curvatures = [], []
    for i in range(count):
        if min(node_alpha[i] - ALPHA_MIN_DEG, ALPHA_MAX_DEG - node_alpha[i]) < ACTIVE_TOLERANCE_DEG:
            sign = 1.0 if node_alpha[i] - ALPHA_MIN_DEG < ALPHA_MAX_DEG - node_alpha[i] else -1.0
            rows.append(sign * gradients[:, 1 + i])
            curvatures.append(sign * hessians[1 + i])
    for i in range(count):
        for bound, sign in zip(DEVIATION_BOUNDS_DEG, (1.0, -1.0)):
            if abs(x[i] - bound) < ACTIVE_TOLERANCE_DEG:
                rows.append(sign * np.eye(count)[i])
                curvatures.append(np.zeros((count, count)))
    jacobian = np.array(rows).reshape(-1, count)
    lagrangian_hessian = hessians[0].copy()
    if rows:
        multipliers = np.linalg.lstsq(jacobian.T, gradients[:, 0], rcond=None)[0]
        lagrangian_hessian -= np.tensordot(multipliers, np.array(curvatures), axes=1)
    eigenvalues = np.linalg.eigvalsh(reduced_hessian(0.5 * (lagrangian_hessian + lagrangian_hessian.T), jacobian))
    # Values are -range: the range changes by centre - sampled.
    return SecondOrderCheck(eigenvalues, len(rows), step_deg, int(np.count_nonzero(jumps > KINK_SLOPE_JUMP_FT_PER_DEG)),
                            float(jumps.max()), SAMPLED_DIRECTIONS, float(np.max(centre[0] - sampled)))


def study_node_counts(reference_nodes: int) -> tuple[int, ...]:
    """17, 33, 65, ... up to ``reference_nodes`` (which must be 2^k + 1 and at least 65)."""
    counts = [17]
    while counts[-1] < reference_nodes:
        counts.append(2 * counts[-1] - 1)
    if counts[-1] != reference_nodes or reference_nodes < 65:
        raise ValueError(f"the reference node count must be 2^k + 1 and at least 65 (65, 129, 257, 513, ...), "
                         f"got {reference_nodes}")
    return tuple(counts)


@dataclass(frozen=True)
class BoundsReport:
    """Everything ``taem bounds`` reports: the max-L/D glide, the intermediate model, the node study."""

    case: FlightCase
    max_ld: Trajectory
    intermediate: IntermediateSolution
    study: list[OptimizationResult]
    study_max_step_ft: float
    extrapolation: Extrapolation
    # The second-order checks of the 17- and 65-node optima.
    checks: dict[int, SecondOrderCheck]
    # The reference optimum flown on the study grid.
    reference_trajectory: Trajectory

    @property
    def max_ld_range_ft(self) -> float:
        return float(self.max_ld.range_ft[-1, 0])

    def optimum(self, node_count: int) -> OptimizationResult:
        return next(result for result in self.study if result.node_energies_ft.size == node_count)

    @property
    def reference(self) -> OptimizationResult:
        return self.study[-1]


def compute_bounds(case: FlightCase = FlightCase(), reference_nodes: int = DEFAULT_NODE_COUNTS[-1],
                   segments: int = DEFAULT_SEGMENTS) -> BoundsReport:
    """The max-L/D glide, the intermediate-model optimum and the node study up to ``reference_nodes``."""
    node_counts = study_node_counts(reference_nodes)
    # Flown first, this also loads the compiled predictor, which the solve times would otherwise include.
    max_ld = fly(case, "max-ld")
    intermediate = solve_intermediate(case, segments)
    step_ft = study_max_step_ft(case, node_counts)
    study = node_study(case, node_counts, step_ft)
    extrapolation = richardson(node_counts, [result.range_ft for result in study])
    checks = {count: second_order_check(case, next(r for r in study if r.node_energies_ft.size == count), step_ft)
              for count in CHECKED_NODE_COUNTS}
    state = np.array([case.velocity_fps, case.flight_path_angle_rad, 0.0, 0.0])
    reference = predict_profile(case.initial_energy_ft, case.final_energy_ft, state, study[-1].node_energies_ft,
                                study[-1].deviations_deg, step_ft)
    return BoundsReport(case, max_ld, intermediate, study, step_ft, extrapolation, checks, reference)


def plot_paths(path: Path, report: BoundsReport) -> None:
    """The intermediate-model optimum against the max-L/D locus, the max-L/D glide and the reference optimum.

    Four panels: altitude against velocity, altitude minus the locus h*(e) against energy, the
    flight-path angle against energy, and the angle of attack flown minus alpha*(Mach).
    """
    case, intermediate, locus = report.case, report.intermediate, report.intermediate.locus
    reference, optimum = report.reference, report.reference_trajectory
    figure = Figure(figsize=FIGURE_SIZE_IN, layout="constrained")
    FigureCanvasAgg(figure)
    (vh, dh), (fpa, alpha) = figure.subplots(2, 2)
    locus_label = "level-flight max-L/D locus h*(e) (energy-state model)"
    intermediate_label = f"intermediate-model optimum ({intermediate.range_ft:,.0f} ft)"
    point_masses = ((report.max_ld, f"point-mass max-L/D glide ({report.max_ld_range_ft:,.0f} ft)", "tab:green"),
                    (optimum, f"point-mass optimum, {reference.node_energies_ft.size} nodes "
                              f"({reference.range_ft:,.0f} ft)", "tab:red"))
    vh.plot(locus.velocity_fps, locus.altitude_ft / 1e3, color="0.5", lw=3, alpha=0.6, label=locus_label)
    vh.plot(intermediate.velocity_fps, intermediate.altitude_ft / 1e3, color="tab:blue", label=intermediate_label)
    dh.axhline(0.0, color="0.5", lw=3, alpha=0.6, label=locus_label)
    dh.plot(intermediate.energy_ft / 1e3, (intermediate.altitude_ft - locus.altitude_ft) / 1e3, color="tab:blue",
            label=intermediate_label)
    segment_energies = 0.5 * (intermediate.energy_ft[1:] + intermediate.energy_ft[:-1])
    fpa.plot(segment_energies / 1e3, intermediate.flight_path_angle_rad * RAD_TO_DEG, color="tab:blue",
             label=intermediate_label)
    level_alpha = level_flight_alpha_deg(intermediate.energy_ft, intermediate.altitude_ft)
    level_mach = flight_condition(intermediate.velocity_fps, intermediate.altitude_ft)[0]
    alpha.plot(intermediate.energy_ft / 1e3, level_alpha - alpha_star_deg(level_mach), color="tab:blue",
               label=f"{intermediate_label}: level-flight alpha")
    for trajectory, label, colour in point_masses:
        energy = trajectory.energy_height_ft
        altitude = trajectory.altitude_ft[:, 0]
        velocity = trajectory.velocity_fps[:, 0]
        vh.plot(velocity, altitude / 1e3, color=colour, label=label)
        dh.plot(energy / 1e3, (altitude - np.interp(energy, locus.energy_ft, locus.altitude_ft)) / 1e3, color=colour,
                label=label)
        fpa.plot(energy / 1e3, trajectory.flight_path_angle_rad[:, 0] * RAD_TO_DEG, color=colour, label=label)
    alpha.plot(reference.node_energies_ft / 1e3, reference.deviations_deg, color="tab:red", marker=".", ms=3,
               label=point_masses[1][1])
    alpha.axhline(0.0, color="tab:green", label=point_masses[0][1])
    vh.set(xlabel="velocity (ft/s)", ylabel="altitude (kft)", title="altitude against velocity")
    dh.set(xlabel="energy height (kft)", ylabel="h - h*(e) (kft)", title="altitude off the max-L/D locus")
    fpa.set(xlabel="energy height (kft)", ylabel="flight-path angle (deg)", title="flight-path angle")
    alpha.set(xlabel="energy height (kft)", ylabel="alpha - alpha*(Mach) (deg)", title="angle of attack off max L/D")
    for axis in (dh, fpa, alpha):
        axis.invert_xaxis()  # the flight runs from high energy to low
    for axis in (vh, dh, fpa, alpha):
        axis.grid(True, alpha=0.3)
        axis.legend(fontsize=7)
    figure.savefig(path, dpi=FIGURE_DPI)
