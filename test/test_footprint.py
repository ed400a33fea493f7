"""taem_guidance.prediction.footprint and `taem footprint`: the banked glides, the edges, the command."""

import json

import numpy as np
import pytest
from PIL import Image

from taem_guidance.cli.main import main
from taem_guidance.guidance.footprint_worker import FootprintWorker
from taem_guidance.prediction.footprint import FootprintOptions, fly_banked, footprint
from taem_guidance.prediction.optimize import optimize_case
from taem_guidance.prediction.predict import PredictionModel, predict_profile
from taem_sim.case import FlightCase

CASE = FlightCase()


@pytest.fixture(scope="module")
def plan():
    return optimize_case(CASE)


def _footprint(plan, model=PredictionModel()):
    return footprint(CASE.initial_energy_ft, CASE.velocity_fps, CASE.flight_path_angle_rad, CASE.final_energy_ft,
                     plan=plan, model=model)


def test_wings_level_the_banked_glide_is_the_predictors_flight(plan):
    glides = fly_banked(CASE.initial_energy_ft, CASE.final_energy_ft, CASE.velocity_fps, CASE.flight_path_angle_rad,
                        plan.node_energies_ft, plan.deviations_deg, np.zeros(1), np.zeros(1), np.zeros(1))
    predicted = predict_profile(CASE.initial_energy_ft, CASE.final_energy_ft,
                                np.array([CASE.velocity_fps, CASE.flight_path_angle_rad, 0.0, 0.0]),
                                plan.node_energies_ft, plan.deviations_deg)
    # The same RK4 on the same energy grid, in numpy instead of the compiled kernel: equal to round-off.
    assert glides.downrange_ft[0] == pytest.approx(predicted.range_ft[-1, 0], rel=1e-10)
    assert glides.velocity_fps[0] == pytest.approx(predicted.velocity_fps[-1, 0], rel=1e-10)
    assert glides.time_s[0] == pytest.approx(predicted.time_s[-1, 0], rel=1e-10)
    assert glides.crossrange_ft[0] == 0.0 and glides.heading_rad[0] == 0.0 and glides.reached[0]


def test_a_turn_holds_its_new_heading_and_a_weave_swings_about_it(plan):
    turn, weave = np.deg2rad(-60.0), np.deg2rad(45.0)
    glides = fly_banked(CASE.initial_energy_ft, CASE.final_energy_ft, CASE.velocity_fps, CASE.flight_path_angle_rad,
                        plan.node_energies_ft, plan.deviations_deg, np.full(2, np.deg2rad(30.0)), np.full(2, turn),
                        np.array([0.0, weave]))
    assert glides.heading_rad[0] == pytest.approx(turn, abs=np.deg2rad(0.5))
    assert abs(glides.heading_rad[1] - turn) <= weave + np.deg2rad(3.0)
    # Turned right: to the right of the initial track; the S-turns cover less ground than the straight glide.
    assert glides.crossrange_ft[0] < 0.0 and glides.crossrange_ft[1] < 0.0
    assert np.hypot(glides.downrange_ft[1], glides.crossrange_ft[1]) < 0.9 * np.hypot(glides.downrange_ft[0],
                                                                                      glides.crossrange_ft[0])


def test_straight_ahead_the_far_edge_is_the_maximum_range(plan):
    result = _footprint(plan)
    ahead = int(np.argmin(np.abs(result.directions_deg)))
    assert result.directions_deg[ahead] == 0.0
    assert result.far_downrange_ft[ahead] == pytest.approx(plan.range_ft, rel=1e-3)
    assert result.far_crossrange_ft[ahead] == pytest.approx(0.0, abs=1e-6)
    # Every other direction is nearer than straight ahead, and the near edge inside the far one.
    far = np.hypot(result.far_downrange_ft, result.far_crossrange_ft)
    near = np.hypot(result.near_downrange_ft, result.near_crossrange_ft)
    finite = np.isfinite(far) & np.isfinite(near)
    assert np.nanmax(far) == far[ahead] and np.all(near[finite] <= far[finite] + 1e-6)
    assert near[ahead] < 0.7 * far[ahead]


def test_in_calm_air_the_footprint_is_symmetric_in_crossrange(plan):
    result = _footprint(plan)
    directions = result.directions_deg
    for k, direction in enumerate(directions):
        mirror = np.flatnonzero(directions == -direction)
        if direction in (0.0, -180.0) or not mirror.size:
            continue
        for x, y in ((result.far_downrange_ft, result.far_crossrange_ft),
                     (result.near_downrange_ft, result.near_crossrange_ft)):
            assert np.isnan(x[k]) == np.isnan(x[mirror[0]])
            if np.isfinite(x[k]):
                assert x[k] == pytest.approx(x[mirror[0]], rel=1e-9, abs=1e-6)
                assert y[k] == pytest.approx(-y[mirror[0]], rel=1e-9, abs=1e-6)


def test_a_tailwind_in_the_model_stretches_the_footprint_downwind(plan):
    calm = _footprint(plan)
    windy = _footprint(plan, PredictionModel(tailwind_fps=50.0))
    ahead = int(np.argmin(np.abs(calm.directions_deg)))
    assert windy.far_downrange_ft[ahead] > calm.far_downrange_ft[ahead] + 10000.0


def test_bad_options_are_refused():
    with pytest.raises(ValueError, match="directions must be an integer >= 4"):
        FootprintOptions(directions=3)
    with pytest.raises(ValueError, match=r"banks must be in \(0, 60\] deg"):
        FootprintOptions(banks_deg=(80.0,))


def test_taem_footprint_json_has_the_edge_points_and_a_figure(tmp_path, capsys, plan):
    figure = tmp_path / "footprint.png"
    assert main(["footprint", "--json", "--figure", str(figure)]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert len(summary["points"]) >= 24
    assert all(set(point) == {"downrange_ft", "crossrange_ft"} for point in summary["points"])
    ahead = [point for point in summary["far"] if point["direction_deg"] == 0.0]
    assert ahead[0]["downrange_ft"] == pytest.approx(plan.range_ft, rel=1e-3)
    with Image.open(figure) as image:
        assert image.format == "PNG"


def test_taem_footprint_bad_input_is_one_line_and_exit_2(tmp_path, capsys):
    assert main(["footprint", "--directions", "2"]) == 2
    assert main(["footprint", "--figure", str(tmp_path / "no" / "f.png")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["taem footprint: error: directions must be an integer >= 4, got 2",
                   f"taem footprint: error: --figure {tmp_path / 'no' / 'f.png'}: must be a .png file in an "
                   "existing folder"]


def test_the_footprint_worker_computes_in_a_process_of_its_own():
    worker = FootprintWorker()
    try:
        assert worker.warm_up() >= 24   # the nominal case's edge points, computed in the worker process
        assert worker.poll() == [] and worker.errors == 0
    finally:
        worker.shutdown()


def test_a_target_is_reachable_between_the_edges_only(plan):
    result = _footprint(plan)
    assert result.reaches(400000.0, 0.0) and result.reaches(100000.0, 380000.0)
    assert not result.reaches(600000.0, 0.0)      # beyond the far edge
    assert not result.reaches(100000.0, 0.0)      # inside the near edge: too much energy to shed
    assert not result.reaches(-300000.0, 0.0)     # behind, where no glide of the families ends


def test_a_wind_seen_from_another_heading_pushes_the_footprint_across(plan):
    # From a state flying 90 deg left of the initial track, the model's tailwind (along that track) blows
    # towards the state's right: the edge to the right reaches farther than the one to the left, by about
    # the wind times the glide's duration, and straight ahead the glide drifts right.
    turned = footprint(CASE.initial_energy_ft, CASE.velocity_fps, CASE.flight_path_angle_rad, CASE.final_energy_ft,
                       plan=plan, model=PredictionModel(tailwind_fps=50.0), wind_direction_rad=-np.pi / 2.0)
    right = int(np.flatnonzero(turned.directions_deg == -90.0)[0])
    left = int(np.flatnonzero(turned.directions_deg == 90.0)[0])
    assert -turned.far_crossrange_ft[right] - turned.far_crossrange_ft[left] > 2.0 * 50.0 * 600.0
    ahead = int(np.flatnonzero(turned.directions_deg == 0.0)[0])
    glide = fly_banked(CASE.initial_energy_ft, CASE.final_energy_ft, CASE.velocity_fps, CASE.flight_path_angle_rad,
                       plan.node_energies_ft, plan.deviations_deg, np.zeros(1), np.zeros(1), np.zeros(1),
                       model=PredictionModel(tailwind_fps=50.0), wind_direction_rad=-np.pi / 2.0)
    assert glide.crossrange_ft[0] == pytest.approx(-50.0 * glide.time_s[0], rel=1e-9)
    assert np.isfinite(turned.far_downrange_ft[ahead])
