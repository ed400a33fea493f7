"""taem_guidance.prediction.bounds and ``taem bounds``: the node study on one grid, its Richardson limit, the
second-order check of the optima, and the command's output and refusals.

The 129- and 257-node reference (minutes of solves) is measured by bench/bounds.py; here the study
stops at 65 nodes, whose figures it shares with the reference study (same chain, same grid rule).
"""

import json

import numpy as np
import pytest

from taem_guidance.cli.main import main
from taem_guidance.prediction.bounds import (
    node_study, reduced_hessian, richardson, second_order_check, study_max_step_ft, study_node_counts,
)
from taem_sim.case import FlightCase

# About 10 s of CPU for the module and 15 s for the command test, but minutes of wall time on a
# loaded 2-core machine: room beyond the 120 s default.
pytestmark = pytest.mark.timeout(600)

CASE = FlightCase()
SMALL_STUDY = study_node_counts(65)


@pytest.fixture(scope="module")
def study():
    return node_study(CASE, SMALL_STUDY)


def test_study_node_counts_halve_the_spacing():
    assert study_node_counts(257) == (17, 33, 65, 129, 257)
    for bad in (33, 100, 258):
        with pytest.raises(ValueError, match="2\\^k \\+ 1"):
            study_node_counts(bad)


def test_every_node_count_of_the_study_integrates_on_the_same_grid():
    from taem_guidance.prediction.predict import energy_grid_ft
    from taem_guidance.prediction.profile import node_energies_ft

    step_ft = study_max_step_ft(CASE, SMALL_STUDY)
    grids = [energy_grid_ft(CASE.initial_energy_ft, CASE.final_energy_ft,
                            node_energies_ft(CASE.initial_energy_ft, CASE.final_energy_ft, n), step_ft)
             for n in SMALL_STUDY]
    # Four RK4 steps per 65-node interval: 257 points.
    assert grids[0].size == 257
    for grid in grids[1:]:
        np.testing.assert_allclose(grid, grids[0], rtol=0.0, atol=1e-6)


def test_richardson_recovers_a_known_limit_and_order():
    spacings = np.array([4.0, 2.0, 1.0])
    extrapolation = richardson([17, 33, 65], list(100.0 - 3.0 * spacings ** 2))
    assert extrapolation.observed_order == pytest.approx(2.0)
    assert extrapolation.limit_ft == pytest.approx(100.0)
    assert extrapolation.finest_error_ft == pytest.approx(3.0)
    # Differences that grow: no asymptotic regime, no limit.
    assert np.isnan(richardson([17, 33, 65], [0.0, 1.0, 3.0]).limit_ft)
    with pytest.raises(ValueError, match="halve"):
        richardson([17, 33, 66], [0.0, 1.0, 1.5])


def test_reduced_hessian_projects_on_the_null_space_of_active_constraints():
    hessian = np.diag([2.0, -1.0])
    # With x_2 held by an active constraint, only the x_1 curvature remains.
    np.testing.assert_allclose(reduced_hessian(hessian, np.array([[0.0, 1.0]])), [[2.0]])
    np.testing.assert_allclose(reduced_hessian(hessian, np.zeros((0, 2))), hessian)


def test_study_optima_on_the_common_grid(study):
    nodes_17, nodes_33, nodes_65 = study
    assert all(result.converged for result in study)
    # Measured on the 353.3 ft grid (taem bounds --reference-nodes 65): 524,776.0, 524,911.6, 525,270.6 ft.
    # 17 nodes as in the thesis (524,775.5 ft); each count above the previous one.
    assert nodes_17.range_ft == pytest.approx(524_776.0, abs=2.0)
    assert nodes_33.range_ft == pytest.approx(524_911.6, abs=5.0)
    assert nodes_65.range_ft == pytest.approx(525_270.6, abs=10.0)
    assert nodes_17.range_ft < nodes_33.range_ft < nodes_65.range_ft


def test_17_node_optimum_is_a_strict_local_maximum(study):
    check = second_order_check(CASE, study[0], study_max_step_ft(CASE, SMALL_STUDY))
    # No constraint active at the nominal optimum; measured min eigenvalue 42.7 ft/deg^2 at the default
    # 0.05 deg step, 42.9 at 0.025 deg (below ~0.02 deg the kinks of the discrete range show, see
    # second_order_check), max 12,900.
    assert check.active_constraints == 0
    assert check.positive_definite
    assert check.min_eigenvalue == pytest.approx(42.7, abs=5.0)
    # Every one of 256 random directions 0.05 deg away loses range (at least 0.72 ft).
    assert check.largest_sampled_change_ft < -0.5
    assert check.strict_local_maximum
    finer = second_order_check(CASE, study[0], study_max_step_ft(CASE, SMALL_STUDY), step_deg=0.025)
    assert finer.min_eigenvalue == pytest.approx(check.min_eigenvalue, rel=0.1)


def test_a_non_optimal_profile_fails_the_check(study):
    # Max L/D (zero deviations) is no maximum: some sampled direction gains range.
    from dataclasses import replace

    max_ld = replace(study[0], deviations_deg=np.zeros_like(study[0].deviations_deg))
    check = second_order_check(CASE, max_ld, study_max_step_ft(CASE, SMALL_STUDY))
    assert check.largest_sampled_change_ft > 0.0
    assert not check.strict_local_maximum


@pytest.mark.parametrize("argv, message", [
    (["--reference-nodes", "100"], "--reference-nodes"),
    (["--reference-nodes", "33"], "--reference-nodes"),
    (["--segments", "5"], "--segments"),
    (["--figure", "/nonexistent/dir/paths.png"], "--figure"),
    (["--v0-fps", "-1"], "initial velocity"),
])
def test_bad_options_get_one_line_and_exit_2(capsys, argv, message):
    assert main(["bounds", *argv]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("taem bounds: error:") and message in err and "\n" not in err


@pytest.mark.slow
def test_bounds_command_json_and_figure(capsys, tmp_path):
    figure = tmp_path / "paths.png"
    assert main(["bounds", "--reference-nodes", "65", "--segments", "64", "--json", "--figure", str(figure)]) == 0
    fields = json.loads(capsys.readouterr().out)
    assert fields["max_ld_range_ft"] == pytest.approx(508_995.0, abs=1.0)
    assert fields["intermediate_model_range_ft"] == pytest.approx(524_677.3, abs=5.0)
    assert fields["nodes_17_range_ft"] == pytest.approx(524_776.0, abs=2.0)
    assert fields["nodes_65_range_ft"] == pytest.approx(525_270.6, abs=10.0)
    assert fields["reference_nodes"] == 65 and fields["reference_range_ft"] == fields["nodes_65_range_ft"]
    # 17, 33, 65: differences grow (135, 359 ft), so there is no limit from these three yet.
    assert fields["reference_limit_ft"] is None and fields["observed_order"] is None
    assert fields["hessian_17_strict_local_maximum"] and fields["hessian_65_strict_local_maximum"]
    # Measured 10.3 ft/deg^2 (0.05 deg step, 353 ft grid).
    assert fields["hessian_65_min_eigenvalue"] == pytest.approx(10.3, abs=3.0)
    assert fields["energy_state_range_ft"] > fields["intermediate_model_range_ft"]
    assert [entry["nodes"] for entry in fields["study"]] == [17, 33, 65]
    assert figure.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
