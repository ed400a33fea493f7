"""The predictor with bank (prediction/banked.py) and the runway solve (optimize_range with a target)."""

import math

import numpy as np
import pytest

from taem_guidance.prediction.banked import Target, predict_banked
from taem_guidance.prediction.optimize import (
    OptimizationStatus, OptimizerOptions, TerminalConstraints, optimize_case, optimize_range,
)
from taem_guidance.prediction.predict import PredictionModel, predict_sensitivities
from taem_guidance.prediction.profile import node_energies_ft
from taem_guidance.prediction import optimize as optimize_module, runway
from taem_guidance.prediction.runway import FINAL_APPROACH_SPAN_FT, GLIDE_BAND_DEG, GLIDE_SCALE_DEG, runway_objective
from taem_sim.case import FlightCase

CASE = FlightCase()
NODES = node_energies_ft(CASE.initial_energy_ft, CASE.final_energy_ft, 17)
DEVIATIONS = np.linspace(-1.0, 2.0, 17)
# The nodes' shares of the energy to go (the runway objective's reserve), last node first to fly.
SHARES = np.linspace(0.0, 1.0, 17)
MODELS = [PredictionModel(), PredictionModel(lift_scale=1.05, drag_scale=0.97, tailwind_fps=30.0,
                                             tailwind_shear_per_s=0.002)]
INTERFACE = TerminalConstraints(altitude_ft=CASE.final_altitude_ft, max_flight_path_angle_rate_deg_s=0.1)


def _banked(deviations, banks, model, heading_rad=0.0):
    state = np.array([CASE.velocity_fps, CASE.flight_path_angle_rad, heading_rad, 0.0, 0.0, 0.0])
    return predict_banked(CASE.initial_energy_ft, CASE.final_energy_ft, state, NODES, deviations, banks, model=model)


@pytest.mark.parametrize("model", MODELS, ids=["nominal", "dispersed-wind"])
def test_wings_level_is_the_vertical_plane(model):
    """Every bank node zero and heading zero: predict_sensitivities' flight and alpha derivatives, to round-off."""
    banked, banked_derivatives = _banked(DEVIATIONS, np.zeros(17), model)
    plane, derivatives = predict_sensitivities(CASE.initial_energy_ft, CASE.final_energy_ft,
                                               np.array([CASE.velocity_fps, CASE.flight_path_angle_rad, 0.0, 0.0]),
                                               NODES, DEVIATIONS, model=model)
    for name in ("velocity_fps", "flight_path_angle_rad", "range_ft", "time_s"):
        np.testing.assert_allclose(getattr(banked, name), getattr(plane, name), rtol=1e-12, atol=1e-9)
        np.testing.assert_allclose(getattr(banked_derivatives, name)[:, :17], getattr(derivatives, name),
                                   rtol=1e-9, atol=1e-9 * np.abs(getattr(derivatives, name)).max())
    assert np.all(banked.crossrange_ft == 0.0) and np.all(banked.heading_rad == 0.0)


@pytest.mark.parametrize("model", MODELS, ids=["nominal", "dispersed-wind"])
def test_bank_and_alpha_gradients_match_central_differences(model):
    banks = np.linspace(10.0, -20.0, 17)
    _, exact = _banked(DEVIATIONS, banks, model, heading_rad=0.1)
    step = 1e-4
    names = ("velocity_fps", "flight_path_angle_rad", "range_ft", "time_s", "heading_rad", "crossrange_ft")
    for column in range(34):
        up_dev, down_dev, up_bank, down_bank = DEVIATIONS.copy(), DEVIATIONS.copy(), banks.copy(), banks.copy()
        if column < 17:
            up_dev[column] += step
            down_dev[column] -= step
        else:
            up_bank[column - 17] += step
            down_bank[column - 17] -= step
        up = _banked(up_dev, up_bank, model, 0.1)[0]
        down = _banked(down_dev, down_bank, model, 0.1)[0]
        for name in names:
            central = (getattr(up, name)[-1, 0] - getattr(down, name)[-1, 0]) / (2.0 * step)
            derivative = getattr(exact, name)[-1, column]
            scale = np.abs(getattr(exact, name)[-1]).max()
            assert derivative == pytest.approx(central, rel=1e-5, abs=1e-6 * scale), (name, column)


def _assert_gradient_matches_central_differences(objective, x):
    """``objective(x)`` is (J, dJ/dx): dJ/dx against central differences of J, column by column."""
    _, gradient = objective(x)
    step = 1e-4
    for column in range(x.size):
        up, down = x.copy(), x.copy()
        up[column] += step
        down[column] -= step
        central = (objective(up)[0] - objective(down)[0]) / (2.0 * step)
        assert gradient[column] == pytest.approx(central, rel=1e-5, abs=1e-7 * np.abs(gradient).max()), column


# This profile's final approach glides at -6.8 deg: 1.2 deg off -8 (beyond the 1 deg band), 0.7 off -7.5 (inside).
@pytest.mark.parametrize("glide_deg", [None, -8.0, -7.5], ids=["no-glide", "glide-beyond-band", "glide-in-band"])
def test_the_runway_objective_s_gradient_matches_central_differences(glide_deg):
    banks = np.linspace(10.0, -20.0, 17)
    target = Target(400000.0, 30000.0, 0.3)
    grid = _banked(DEVIATIONS, banks, MODELS[0], 0.1)[0].energy_height_ft
    final = np.flatnonzero(grid <= CASE.final_energy_ft + FINAL_APPROACH_SPAN_FT)

    def objective(x):
        trajectory, sensitivities = _banked(x[:17], x[17:], MODELS[0], 0.1)
        return runway_objective(trajectory, sensitivities, x, SHARES, 45.0, target, target.heading_rad, final,
                                glide_deg)

    x = np.concatenate((DEVIATIONS, banks))
    _assert_gradient_matches_central_differences(objective, x)


def test_the_final_approach_s_glide_costs_nothing_inside_its_band_and_its_excess_beyond():
    banks = np.linspace(10.0, -20.0, 17)
    target = Target(400000.0, 30000.0, 0.3)
    trajectory, sensitivities = _banked(DEVIATIONS, banks, MODELS[0], 0.1)
    final = np.flatnonzero(trajectory.energy_height_ft <= CASE.final_energy_ft + FINAL_APPROACH_SPAN_FT)
    gamma_deg = np.degrees(trajectory.flight_path_angle_rad[final, 0])

    def objective(glide_deg):
        return runway_objective(trajectory, sensitivities, np.concatenate((DEVIATIONS, banks)), SHARES, 45.0,
                                target, target.heading_rad, final, glide_deg)[0]

    free = objective(None)
    inside = gamma_deg.mean() + 0.5 * GLIDE_BAND_DEG   # every point within the band of it
    assert np.all(np.abs(gamma_deg - inside) < GLIDE_BAND_DEG)
    assert objective(inside) == free
    beyond = gamma_deg.mean() - 3.0 * GLIDE_BAND_DEG
    excess = np.abs(gamma_deg - beyond) - GLIDE_BAND_DEG
    assert objective(beyond) - free == pytest.approx(np.mean((excess / GLIDE_SCALE_DEG) ** 2), abs=1e-9)


def _path_band_case():
    """A runway objective of a banked flight as a function of x (its 34 node values), its x, and the
    flown path's flight-path angles (deg)."""
    banks = np.linspace(10.0, -20.0, 17)
    target = Target(400000.0, 30000.0, 0.3)
    trajectory, _ = _banked(DEVIATIONS, banks, MODELS[0], 0.1)
    final = np.flatnonzero(trajectory.energy_height_ft <= CASE.final_energy_ft + FINAL_APPROACH_SPAN_FT)

    def objective(x):
        flown, sensitivities = _banked(x[:17], x[17:], MODELS[0], 0.1)
        return runway_objective(flown, sensitivities, x, SHARES, 45.0, target, target.heading_rad, final, -8.0)

    return objective, np.concatenate((DEVIATIONS, banks)), np.degrees(trajectory.flight_path_angle_rad[:, 0])


def test_the_path_s_flight_path_angle_costs_nothing_inside_its_band_and_its_excess_beyond(monkeypatch):
    objective, x, gamma_deg = _path_band_case()
    monkeypatch.setattr(runway, "PATH_GAMMA_BAND_DEG", (gamma_deg.min() - 0.1, gamma_deg.max() + 0.1))
    free = objective(x)[0]
    monkeypatch.setattr(runway, "PATH_GAMMA_BAND_DEG", (-90.0, 90.0))
    assert objective(x)[0] == free
    low, high = np.percentile(gamma_deg, [25, 75])   # half the path beyond the band, on both sides
    monkeypatch.setattr(runway, "PATH_GAMMA_BAND_DEG", (low, high))
    excess = np.maximum(gamma_deg - high, 0.0) + np.maximum(low - gamma_deg, 0.0)
    assert objective(x)[0] - free == pytest.approx(np.mean((excess / GLIDE_SCALE_DEG) ** 2), rel=1e-9)


def test_the_path_band_s_gradient_matches_central_differences(monkeypatch):
    objective, x, gamma_deg = _path_band_case()
    monkeypatch.setattr(runway, "PATH_GAMMA_BAND_DEG", tuple(np.percentile(gamma_deg, [25, 75])))
    _assert_gradient_matches_central_differences(objective, x)


def test_the_reserve_weighs_alpha_off_max_ld_by_its_node_s_share_of_the_energy_to_go():
    # The same deviation costs more the earlier its node flies: of the plans that meet the point, the one
    # that dissipates late is preferred. One trajectory, so only the reserve sees the deviations.
    banks = np.linspace(10.0, -20.0, 17)
    target = Target(400000.0, 30000.0, 0.3)
    trajectory, sensitivities = _banked(DEVIATIONS, banks, MODELS[0], 0.1)
    final = np.flatnonzero(trajectory.energy_height_ft <= CASE.final_energy_ft + FINAL_APPROACH_SPAN_FT)

    def cost(deviations):
        return runway_objective(trajectory, sensitivities, np.concatenate((deviations, banks)), SHARES, 45.0,
                                target, target.heading_rad, final, -8.0)[0]

    level = cost(np.zeros(17))
    for node in (0, 8, 16):   # the interface's node (share 0), the middle one, the first to fly (share 1)
        deviations = np.zeros(17)
        deviations[node] = 3.0
        expected = runway.RESERVE_WEIGHT * SHARES[node] * (3.0 / runway.RESERVE_SCALE_DEG) ** 2 / 17
        assert cost(deviations) - level == pytest.approx(expected, rel=1e-6, abs=1e-15)


def test_a_turn_needs_bank():
    banked, _ = _banked(DEVIATIONS, np.full(17, 20.0), PredictionModel())
    assert banked.heading_rad[-1, 0] < -math.pi / 2   # a positive bank turns right
    assert banked.crossrange_ft[-1, 0] < 0.0


def test_predict_banked_refuses_mismatched_profiles():
    with pytest.raises(ValueError, match="one alpha deviation and one bank per node"):
        _banked(DEVIATIONS, np.zeros(16), PredictionModel())


@pytest.mark.parametrize("target", [Target(400000.0, 100000.0, math.radians(30.0)),
                                    Target(300000.0, -150000.0, math.radians(-60.0)),
                                    Target(250000.0, 0.0, 0.0)], ids=["left", "right", "near-ahead"])
def test_runway_solve_reaches_a_point_inside_the_footprint(target):
    """To the point, aligned with the runway, at the interface state, on a steady hand-over; the near target
    straight ahead needs S-turns or a turn around (wings level is a saddle there)."""
    result = optimize_case(CASE, OptimizerOptions(target=target, terminal=INTERFACE))
    assert result.status == OptimizationStatus.CONVERGED
    assert target.miss_ft(result.range_ft, result.final_crossrange_ft) < 10.0
    heading_error = math.remainder(result.final_heading_rad - target.heading_rad, 2.0 * math.pi)
    assert abs(math.degrees(heading_error)) < 0.1
    assert result.final_altitude_ft == pytest.approx(CASE.final_altitude_ft, abs=1.0)
    assert np.all(np.abs(result.banks_deg) <= OptimizerOptions().max_bank_deg + 1e-9)


def test_runway_solve_flies_to_the_nearest_point_of_a_target_out_of_reach():
    """A point 200,000 ft beyond the far edge straight ahead: the plan ends at the far edge, the farthest the
    interface state and a steady hand-over allow (the maximum-range solve with the same constraints), wings level.
    Within 3 %: the least-squares solve stops short of the far edge (503,291 ft against 516,913 ft today), a
    known shortfall of this first version (docs/footprint.md)."""
    farthest = optimize_case(CASE, OptimizerOptions(terminal=INTERFACE))
    target = Target(farthest.range_ft + 200000.0, 0.0, 0.0)
    result = optimize_case(CASE, OptimizerOptions(target=target, terminal=INTERFACE))
    assert result.status == OptimizationStatus.CONVERGED
    assert farthest.range_ft * 0.97 < result.range_ft <= farthest.range_ft + 1.0
    assert abs(result.final_crossrange_ft) < 10.0


def test_runway_options_need_exact_gradients():
    with pytest.raises(ValueError, match="exact gradients"):
        OptimizerOptions(target=Target(1.0, 0.0, 0.0), gradient="finite-difference")
    with pytest.raises(ValueError, match="max_bank_deg"):
        OptimizerOptions(max_bank_deg=70.0)


def test_runway_guidance_flies_to_a_target_ahead():
    """The in-process closed loop (guidance core, sim core in lockstep) with bank_law runway, nominal truth, a
    target 450,000 ft straight ahead: the point, the heading, the interface state and a steady hand-over."""
    from dataclasses import replace

    from taem_guidance.campaign.flight import LoopSettings, fly_closed_loop
    from taem_guidance.guidance.bank import BankLaw
    from taem_guidance.guidance.settings import default_settings

    target = Target(450000.0, 0.0, 0.0)
    guidance = replace(default_settings(), target=target, bank_law=BankLaw.RUNWAY, replan_period_s=5.0)
    states = []
    result = fly_closed_loop(CASE, settings=LoopSettings(guidance=guidance), on_state=states.append)
    final = result.final
    assert target.miss_ft(final.range_ft, final.crossrange_ft) < 500.0
    assert abs(math.degrees(final.heading_rad)) < 5.0
    assert abs(final.altitude_ft - CASE.final_altitude_ft) < 500.0
    assert abs(final.velocity_fps - CASE.final_velocity_fps) < 30.0
    gamma = np.array([s.flight_path_angle_rad for s in states[-11:]])
    time_s = np.array([s.time_s for s in states[-11:]])
    assert abs(math.degrees(gamma[-1] - gamma[0]) / (time_s[-1] - time_s[0])) < 0.2
    assert result.plans_accepted > 0 and result.time_on_source_s["OPTIMAL_PLAN"] > 0.9 * final.time_s


def test_a_runway_solve_whose_warm_start_leaves_the_envelope_restarts_from_max_ld():
    """A warm start whose profile, flown from here, breaks the energy-height integration (alpha 15 deg
    below alpha* throughout) fails its first solve; the solve starts again from max L/D and meets the point."""
    nodes = node_energies_ft(CASE.initial_energy_ft, CASE.final_energy_ft, 17)
    target = Target(400000.0, 100000.0, math.radians(30.0))
    state = np.array([CASE.velocity_fps, CASE.flight_path_angle_rad, 0.0, 0.0, 0.0, 0.0])
    result = optimize_range(CASE.initial_energy_ft, state, CASE.final_energy_ft,
                            OptimizerOptions(target=target, terminal=INTERFACE),
                            warm_start=(nodes, np.full(17, -15.0), np.zeros(17)))
    assert result.status == OptimizationStatus.CONVERGED
    assert target.miss_ft(result.range_ft, result.final_crossrange_ft) < 10.0


def test_a_warm_runway_solve_held_in_a_loop_s_basin_restarts_from_max_ld_wings_level(monkeypatch):
    """Runway campaign flight 206 (seed 2027, 0ad934c), its third solve as the guidance asked it: warm-started
    from the last plan (a turn through +-45 deg), SLSQP converged 104,398 ft short on a loop; from max L/D
    wings level, the first restart, it meets the point (the S-turn starts left out: this restart alone)."""
    monkeypatch.setattr(optimize_module, "s_turn_starts", lambda x0, max_bank_deg: [])
    state = np.array([1024.8240684835671, -0.096263423683406762, -0.15114783421672492, 76807.138576498081,
                      -20797.800672128167, 68.7])
    target = Target(17494.250001298788, -307152.05863492197, -1.7086356499038204)
    terminal = TerminalConstraints(altitude_ft=10000.0, flight_path_angle_deg=-8.0, flight_path_angle_tolerance_deg=3.0,
                                   max_flight_path_angle_rate_deg_s=0.1)
    model = PredictionModel(lift_scale=1.0332333058032543, drag_scale=1.0070311997696022,
                            density_scale=1.0199016293176442, tailwind_fps=-6.325632158718058,
                            tailwind_shear_per_s=1.2255666397570176e-05)
    nodes = np.linspace(14514.841176104928, 81710.55733108932, 17)
    deviations = np.array([-3.8545480248103452, -2.6732130879966181, -0.93567527748974422, -1.2926088234212774,
                           2.0957347952695908, 15.360060085005054, 0.0023944100130827047, 1.3403684813573435,
                           0.38579234221411418, 3.4265430032659738, 11.503958951177655, 16.049187343373873,
                           17.010428348144877, 8.4180526631004238, 5.3813882046821373, 5.4836855126912880,
                           6.0172904376029983])
    banks = np.array([-0.3762047842704996, -0.3442962031359129, 0.5251521783384657, -2.244582389225405, 45.0,
                      44.9999999419222, 12.047511496036476, -3.2443242445194755, -9.333961788275293,
                      -33.617531250273004, -44.99999997587021, -44.999999986246195, -44.99999998451715,
                      -31.939010884652983, -19.19813331122755, -12.986266925653817, -6.938770104514663])
    result = optimize_range(72124.74987958327, state, 14514.841176104928,
                            OptimizerOptions(target=target, terminal=terminal), warm_start=(nodes, deviations, banks),
                            model=model)
    assert result.status == OptimizationStatus.CONVERGED
    assert target.miss_ft(result.range_ft, result.final_crossrange_ft) < 100.0
