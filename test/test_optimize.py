"""taem_guidance.prediction.optimize: the thesis's optimum ranges (Sec. 3.2), warm starts from later states,
stopping on cancel and time limit, the side, terminal and path constraints, and option validation.

Ranges are compared with max L/D flown by the same predictor (zero deviations), so the
improvements are those of the thesis's Figs. 3.3-3.4 on this model.
"""

import json
import threading

import numpy as np
import pytest

from taem_guidance.cli.main import main
from taem_guidance.prediction.optimize import (
    DEVIATION_BOUNDS_DEG, FINITE_DIFFERENCE_GRADIENT, OptimizationStatus, OptimizerOptions, PathLimits,
    TerminalConstraints, _RangeProblem, optimize_range,
)
from taem_guidance.prediction.predict import PredictionModel, Trajectory, predict_profile, predict_sensitivities
from taem_guidance.prediction.profile import node_energies_ft
from taem_sim.aero import alpha_star_deg
from taem_sim.case import FlightCase
from taem_sim.constants import ALPHA_MAX_DEG, ALPHA_MIN_DEG, DEG_TO_RAD, RAD_TO_DEG, WEIGHT_LBF
from taem_sim.dynamics import aerodynamic_forces, energy_height_ft, flight_condition

CASE = FlightCase()
INITIAL_STATE = np.array([CASE.velocity_fps, CASE.flight_path_angle_rad, 0.0, 0.0])
E0, EF = CASE.initial_energy_ft, CASE.final_energy_ft


def _max_ld_range_ft() -> float:
    return predict_profile(E0, EF, INITIAL_STATE, np.array([EF, E0]), np.zeros(2)).final()["range_ft"]


def _fly(result, initial_energy_ft=E0, state=INITIAL_STATE) -> Trajectory:
    return predict_profile(initial_energy_ft, EF, state, result.node_energies_ft, result.deviations_deg)


def _state_at(trajectory: Trajectory, energy_ft: float) -> tuple[float, np.ndarray]:
    """(energy, state) at the grid point of ``trajectory`` nearest ``energy_ft`` (grids contain the nodes)."""
    k = int(np.argmin(np.abs(trajectory.energy_height_ft - energy_ft)))
    return float(trajectory.energy_height_ft[k]), np.array([
        trajectory.velocity_fps[k, 0], trajectory.flight_path_angle_rad[k, 0], trajectory.range_ft[k, 0],
        trajectory.time_s[k, 0]])


def _alpha_along(trajectory: Trajectory, result) -> np.ndarray:
    """Angle of attack (deg) flown at each grid point, from np.interp rather than the predictor's code."""
    mach = flight_condition(trajectory.velocity_fps[:, 0], trajectory.altitude_ft[:, 0])[0]
    return alpha_star_deg(mach) + np.interp(trajectory.energy_height_ft, result.node_energies_ft,
                                            result.deviations_deg)


@pytest.fixture(scope="module")
def optimum_17():
    return optimize_range(E0, INITIAL_STATE, EF, OptimizerOptions(node_count=17))


def test_17_nodes_from_zero_improve_on_max_ld_as_in_the_thesis(optimum_17):
    # Thesis: +3.10 % (fmincon, ode45); a straight scipy port 524,782.5 ft. At least +3.05 %.
    assert optimum_17.status == OptimizationStatus.CONVERGED and optimum_17.converged
    improvement_pct = 100.0 * (optimum_17.range_ft / _max_ld_range_ft() - 1.0)
    assert improvement_pct >= 3.05
    # Thesis: 816.9 s of flight for the 17-node optimum; within 2 s.
    assert optimum_17.flight_time_s == pytest.approx(816.9, abs=2.0)


def test_65_nodes_with_inherited_initials_reach_the_thesis_range(optimum_17):
    # Thesis: 525,093.4 ft with inherited initials; at least 525,000 ft.
    result = optimize_range(E0, INITIAL_STATE, EF, OptimizerOptions(node_count=65),
                            warm_start=(optimum_17.node_energies_ft, optimum_17.deviations_deg))
    assert result.converged
    assert result.range_ft >= 525_000.0
    assert result.range_ft > optimum_17.range_ft


def test_reported_prediction_is_that_of_the_returned_plan(optimum_17):
    # The batch's nominal row and a lone integration of the plan agree to round-off (1e-6 ft, s, rad).
    final = _fly(optimum_17).final()
    assert optimum_17.range_ft == pytest.approx(final["range_ft"], abs=1e-6)
    assert optimum_17.flight_time_s == pytest.approx(final["time_s"], abs=1e-6)
    assert optimum_17.final_velocity_fps == pytest.approx(final["velocity_fps"], abs=1e-6)
    assert optimum_17.final_altitude_ft == pytest.approx(final["altitude_ft"], abs=1e-6)
    assert optimum_17.final_flight_path_angle_rad == pytest.approx(final["flight_path_angle_rad"], abs=1e-9)
    # Exact gradients: one trajectory (and its tangent) per point SLSQP asks about.
    assert optimum_17.iterations + 1 <= optimum_17.evaluations <= 3 * (optimum_17.iterations + 1)


@pytest.mark.parametrize("node_index", [15, 8])
def test_warm_start_from_a_later_state_needs_fewer_iterations(optimum_17, node_index):
    # Fly the plan to one of its nodes, then re-solve over the remaining energy (17 new nodes).
    energy_ft, state = _state_at(_fly(optimum_17), optimum_17.node_energies_ft[node_index])
    cold = optimize_range(energy_ft, state, EF)
    warm = optimize_range(energy_ft, state, EF, warm_start=(optimum_17.node_energies_ft, optimum_17.deviations_deg))
    assert cold.converged and warm.converged
    assert warm.iterations < cold.iterations
    # Same optimum either way (to 0.5 ft), and the range includes the range already flown.
    assert warm.range_ft == pytest.approx(cold.range_ft, abs=0.5)
    assert warm.range_ft > state[2] and warm.flight_time_s > state[3]
    assert warm.node_energies_ft[0] == EF and warm.node_energies_ft[-1] == energy_ft


def test_solve_with_cancel_already_set_stops_without_a_plan():
    cancel = threading.Event()
    cancel.set()
    result = optimize_range(E0, INITIAL_STATE, EF, cancel=cancel)
    assert result.status == OptimizationStatus.TIME_LIMIT and not result.converged
    assert np.isnan(result.range_ft)
    assert result.evaluations == 0


def test_tiny_time_limit_stops_with_time_limit():
    result = optimize_range(E0, INITIAL_STATE, EF, OptimizerOptions(time_limit_s=1e-6))
    assert result.status == OptimizationStatus.TIME_LIMIT and not result.converged
    assert "time limit" in result.message


def test_cancel_during_a_solve_stops_it_at_the_next_evaluation():
    cancel = threading.Event()
    evaluations = []

    def cancel_after_three_batches(*args, **kwargs):
        evaluations.append(1)
        if len(evaluations) == 3:
            cancel.set()
        return predict_sensitivities(*args, **kwargs)

    with pytest.MonkeyPatch.context() as patch:
        patch.setattr("taem_guidance.prediction.optimize.predict_sensitivities", cancel_after_three_batches)
        result = optimize_range(E0, INITIAL_STATE, EF, cancel=cancel)
    assert result.status == OptimizationStatus.TIME_LIMIT and result.message == "cancelled"
    assert len(evaluations) == 3 and result.evaluations == 3  # one forward-tangent pass each
    # The last accepted iterate is reported with its prediction, flagged as not converged.
    assert result.range_ft == pytest.approx(_fly(result).final()["range_ft"], abs=1e-6)


def test_iteration_limit_is_reported():
    result = optimize_range(E0, INITIAL_STATE, EF, OptimizerOptions(max_iterations=3))
    assert result.status == OptimizationStatus.ITERATION_LIMIT and not result.converged
    assert result.iterations == 3


def test_prediction_failure_is_a_failed_status_not_an_exception():
    # 150 ft/s at ~104,600 ft: almost no dynamic pressure, the energy steps leave the envelope.
    result = optimize_range(E0, np.array([150.0, 0.0, 0.0, 0.0]), EF)
    assert result.status == OptimizationStatus.FAILED and not result.converged
    assert "envelope" in result.message and "integration breaks down below energy height" in result.message


def test_prediction_through_the_ground_is_a_failed_status():
    # Towards e_f = 155 ft (100 ft/s at the ground) max L/D, the starting profile, goes below h = 0.
    result = optimize_range(E0, INITIAL_STATE, float(energy_height_ft(100.0, 0.0)))
    assert result.status == OptimizationStatus.FAILED
    assert "envelope: the vehicle reaches the ground" in result.message


def test_terminal_altitude_constraint_is_met(optimum_17):
    # The A&L interface: 10,000 ft (hence 539 ft/s on the final energy), met to 0.01 ft.
    result = optimize_range(E0, INITIAL_STATE, EF, OptimizerOptions(terminal=TerminalConstraints(altitude_ft=10000.0)))
    assert result.converged
    final = _fly(result).final()
    assert final["altitude_ft"] == pytest.approx(10000.0, abs=0.01)
    assert final["velocity_fps"] == pytest.approx(539.0, abs=0.01)
    assert result.range_ft < optimum_17.range_ft  # the free optimum ends near 11,700 ft


def test_terminal_altitude_and_flight_path_angle_are_met_together():
    terminal = TerminalConstraints(altitude_ft=10000.0, velocity_fps=539.0, flight_path_angle_deg=-10.0)
    result = optimize_range(E0, INITIAL_STATE, EF, OptimizerOptions(terminal=terminal))
    assert result.converged
    assert result.final_altitude_ft == pytest.approx(10000.0, abs=0.01)
    assert result.final_flight_path_angle_rad * RAD_TO_DEG == pytest.approx(-10.0, abs=1e-4)


def test_load_factor_limit_holds_along_the_trajectory(optimum_17):
    # The free optimum pulls about 1.59 g; limited to 1.1 g at every grid point (to 1e-6 g).
    result = optimize_range(E0, INITIAL_STATE, EF, OptimizerOptions(path=PathLimits(max_load_factor=1.1)))
    assert result.converged
    trajectory = _fly(result)
    velocity, altitude = trajectory.velocity_fps[:, 0], trajectory.altitude_ft[:, 0]
    load_factor = aerodynamic_forces(velocity, altitude, _alpha_along(trajectory, result))[0] / WEIGHT_LBF
    assert load_factor.max() <= 1.1 + 1e-6
    assert result.range_ft < optimum_17.range_ft


def test_dynamic_pressure_limit_holds_from_a_later_state(optimum_17):
    # From 86,000 ft of energy (81 psf) the free optimum climbs back to ~146 psf; limit 130 psf.
    energy_ft, state = _state_at(_fly(optimum_17), 86_000.0)
    def max_qbar_psf(result) -> float:
        trajectory = _fly(result, energy_ft, state)
        return float(flight_condition(trajectory.velocity_fps[:, 0], trajectory.altitude_ft[:, 0])[1].max())

    free = optimize_range(energy_ft, state, EF)
    assert max_qbar_psf(free) > 140.0
    result = optimize_range(energy_ft, state, EF, OptimizerOptions(path=PathLimits(max_dynamic_pressure_psf=130.0)))
    assert result.converged
    assert max_qbar_psf(result) <= 130.0 + 1e-4
    assert result.range_ft < free.range_ft


def test_dynamic_pressure_limit_below_the_initial_one_fails_with_the_reason():
    result = optimize_range(E0, INITIAL_STATE, EF, OptimizerOptions(path=PathLimits(max_dynamic_pressure_psf=120.0)))
    assert result.status == OptimizationStatus.FAILED
    assert "initial dynamic pressure 154.8 psf" in result.message


def test_side_constraint_holds_on_the_flown_alpha_at_the_nodes():
    # A -60 deg dive: the optimum pulls up at alpha = 21 deg at the first nodes, where alpha* is
    # ~9.6 deg -- beyond the thesis's box (dalpha <= 9.74 deg) and at the limit of Eq. 3.5.
    state = np.array([CASE.velocity_fps, -60.0 * DEG_TO_RAD, 0.0, 0.0])
    result = optimize_range(E0, state, EF)
    assert result.converged
    trajectory = _fly(result, E0, state)
    nodes = [int(np.argmin(np.abs(trajectory.energy_height_ft - e))) for e in result.node_energies_ft]
    alpha_at_nodes = _alpha_along(trajectory, result)[nodes]
    assert alpha_at_nodes.min() >= ALPHA_MIN_DEG - 1e-6 and alpha_at_nodes.max() <= ALPHA_MAX_DEG + 1e-6
    assert alpha_at_nodes[-1] == pytest.approx(ALPHA_MAX_DEG, abs=1e-6)
    assert result.deviations_deg.max() > 9.74 + 1.0


def test_deviation_box_is_implied_by_the_alpha_limits_at_any_mach():
    mach = np.linspace(0.0, 3.0, 3001)
    assert DEVIATION_BOUNDS_DEG[0] == pytest.approx(ALPHA_MIN_DEG - alpha_star_deg(mach).max(), abs=1e-12)
    assert DEVIATION_BOUNDS_DEG[1] == pytest.approx(ALPHA_MAX_DEG - alpha_star_deg(mach).min(), abs=1e-12)


def test_one_node_is_a_constant_offset_that_beats_max_ld():
    result = optimize_range(E0, INITIAL_STATE, EF, OptimizerOptions(node_count=1))
    assert result.converged and result.node_energies_ft.tolist() == [E0]
    assert result.range_ft > _max_ld_range_ft()


@pytest.mark.parametrize("make, message", [
    (lambda: OptimizerOptions(node_count=0), "node_count must be an integer >= 1"),
    (lambda: OptimizerOptions(max_iterations=0), "max_iterations must be an integer >= 1"),
    (lambda: OptimizerOptions(time_limit_s=0.0), "time_limit_s must be > 0"),
    (lambda: OptimizerOptions(max_step_ft=float("nan")), "max_step_ft must be a finite number"),
    (lambda: OptimizerOptions(gradient="adjoint"), "gradient must be one of exact, finite-difference"),
    (lambda: TerminalConstraints(flight_path_angle_deg=95.0), "strictly between -90 and 90 deg"),
    (lambda: TerminalConstraints(altitude_ft=-1.0), "altitude_ft must be >= 0"),
    (lambda: TerminalConstraints(velocity_fps=0.0), "velocity_fps must be > 0"),
    (lambda: PathLimits(max_dynamic_pressure_psf=-5.0), "max_dynamic_pressure_psf must be > 0"),
    (lambda: PathLimits(max_load_factor=0.8), "max_load_factor must be >= 1"),
])
def test_infeasible_options_are_refused_at_construction(make, message):
    with pytest.raises(ValueError, match=message):
        make()


@pytest.mark.parametrize("terminal, message", [
    (TerminalConstraints(altitude_ft=20000.0), "must be below the final energy height 14514.8 ft"),
    (TerminalConstraints(velocity_fps=1000.0), "needs more than the final energy height"),
    (TerminalConstraints(altitude_ft=10000.0, velocity_fps=600.0), "give one of them"),
])
def test_terminal_targets_off_the_final_energy_are_refused(terminal, message):
    with pytest.raises(ValueError, match=message):
        optimize_range(E0, INITIAL_STATE, EF, OptimizerOptions(terminal=terminal))


def test_bad_arguments_are_refused():
    with pytest.raises(ValueError, match="must be above the final energy height"):
        optimize_range(EF - 1.0, INITIAL_STATE, EF)
    with pytest.raises(ValueError, match="state must be 4 finite numbers"):
        optimize_range(E0, INITIAL_STATE[:3], EF)
    with pytest.raises(ValueError, match="warm_start must be"):
        optimize_range(E0, INITIAL_STATE, EF, warm_start=(np.array([EF, E0]), np.zeros(3)))


# -- the command line ---------------------------------------------------------------------------

def _taem_json(capsys, *args: str) -> tuple[int, dict]:
    status = main([*args, "--json"])
    return status, json.loads(capsys.readouterr().out)


def test_taem_optimize_json_reports_the_plan_and_the_improvement(capsys, optimum_17):
    status, report = _taem_json(capsys, "optimize", "--nodes", "17")
    assert status == 0 and report["converged"] and report["status"] == "CONVERGED"
    assert report["nodes"] == 17 and len(report["energy_nodes_ft"]) == len(report["dalpha_deg"]) == 17
    assert report["range_ft"] == pytest.approx(optimum_17.range_ft, abs=1e-6)
    assert report["max_ld_range_ft"] == pytest.approx(_max_ld_range_ft(), abs=1e-6)
    assert report["improvement_pct"] == pytest.approx(100.0 * (report["range_ft"] / report["max_ld_range_ft"] - 1.0))
    for key in ("solve_time_s", "iterations", "evaluations", "flight_time_s", "final_altitude_ft"):
        assert key in report


def test_taem_optimize_warm_start_and_terminal_flags(capsys):
    status, report = _taem_json(capsys, "optimize", "--nodes", "9", "--warm-start-from", "5",
                                "--final-altitude-ft", "10000")
    assert status == 0 and report["warm_start"]["nodes"] == 5 and report["warm_start"]["converged"]
    assert report["final_altitude_ft"] == pytest.approx(10000.0, abs=0.01)


def test_taem_optimize_exits_1_when_the_solve_does_not_converge(capsys):
    status, report = _taem_json(capsys, "optimize", "--nodes", "17", "--max-iterations", "2")
    assert status == 1 and report["status"] == "ITERATION_LIMIT" and not report["converged"]


def test_taem_optimize_table(capsys):
    assert main(["optimize", "--nodes", "3"]) == 0
    out = capsys.readouterr().out
    assert "CONVERGED" in out and "improvement" in out and out.count("\n") > 10


@pytest.mark.parametrize("args, message", [
    (["--nodes", "0"], "--nodes must be a whole number of nodes >= 1"),
    (["--warm-start-from", "0"], "--warm-start-from must be a whole number of nodes >= 1"),
    (["--max-load-factor", "0.5"], "max_load_factor must be >= 1"),
    (["--max-qbar-psf", "-1"], "max_dynamic_pressure_psf must be > 0"),
    (["--final-gamma-deg", "120"], "strictly between -90 and 90 deg"),
    (["--final-altitude-ft", "20000"], "must be below the final energy height"),
    (["--time-limit-s", "0"], "time_limit_s must be > 0"),
])
def test_taem_optimize_refuses_bad_input_in_one_line(capsys, args, message):
    assert main(["optimize", *args]) == 2
    err = capsys.readouterr().err
    assert err.startswith("taem optimize: error: ") and message in err and err.count("\n") == 1


def test_taem_simulate_optimal_flies_the_optimized_plan(capsys, optimum_17):
    status, report = _taem_json(capsys, "simulate", "--controller", "optimal", "--nodes", "17")
    assert status == 0 and report["controller"] == "optimal"
    assert report["range_ft"] == pytest.approx(optimum_17.range_ft, abs=1e-6)
    assert main(["simulate", "--controller", "max-ld", "--nodes", "5"]) == 2
    assert "--nodes applies to optimal only" in capsys.readouterr().err


def test_status_values_are_the_guidance_plan_constants():
    msg = pytest.importorskip("taem_msgs.msg", reason="taem_msgs is built by `make build`")
    for status in OptimizationStatus:
        assert getattr(msg.GuidancePlan, f"STATUS_{status.name}") == status.value


@pytest.mark.parametrize("model", [PredictionModel(), PredictionModel(0.95, 1.05, 0.9, -50.0, -0.001)],
                         ids=["nominal", "dispersed"])
def test_exact_jacobians_of_every_constraint_are_central_differences(model):
    """The optimizer's exact derivatives (forward tangent of the RK4) of the range, the node alpha
    margins, terminal altitude and flight-path angle, and the dynamic-pressure and load-factor
    margins at every point, against central differences (1e-4 deg) of the same values. Measured
    relative error at most ~1e-8 (the differences' own error); pinned at 1e-6 of each family's
    largest derivative."""
    options = OptimizerOptions(node_count=9, terminal=TerminalConstraints(altitude_ft=10000.0,
                                                                          flight_path_angle_deg=-7.0),
                               path=PathLimits(max_dynamic_pressure_psf=300.0, max_load_factor=2.0))
    nodes = node_energies_ft(E0, EF, 9)
    x = 1.5 * np.sin(np.linspace(0.0, 3.0 * np.pi, 9))

    def problem() -> _RangeProblem:
        return _RangeProblem(E0, INITIAL_STATE, EF, nodes, options, model, None, float("inf"))

    exact = problem().sample(x)
    assert exact.breakdown is None and len(exact.constraint_jacobians) == 5
    step = 1e-4
    columns = [[problem().sample(x + sign * step * unit) for sign in (1.0, -1.0)] for unit in np.eye(9)]
    central = np.array([(plus.objective - minus.objective) / (2 * step) for plus, minus in columns])
    assert np.max(np.abs(exact.objective_gradient - central)) <= 1e-6 * np.max(np.abs(central))
    for family, jacobian in enumerate(exact.constraint_jacobians):
        central = np.column_stack([(plus.constraint_values[family] - minus.constraint_values[family]) / (2 * step)
                                   for plus, minus in columns])
        assert jacobian.shape == central.shape
        assert np.max(np.abs(jacobian - central)) <= 1e-6 * np.max(np.abs(central)), family


def test_finite_difference_gradients_reach_the_same_optimum(optimum_17):
    """``gradient="finite-difference"`` (a batch of N + 1 trajectories per point) is kept for
    checking: the same 17-node optimum (measured identical to 0.01 ft, same iterations)."""
    result = optimize_range(E0, INITIAL_STATE, EF, OptimizerOptions(gradient=FINITE_DIFFERENCE_GRADIENT))
    assert result.converged
    assert result.range_ft == pytest.approx(optimum_17.range_ft, abs=0.1)
    assert result.evaluations >= 18 * (result.iterations + 1)
