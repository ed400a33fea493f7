"""The guidance's model atmosphere (issue 24): a forecast profile file, the density factor learnt
against it and relaxed with depth, and the PERFECT-KNOWLEDGE oracle guidance of the campaigns."""

import math

import numpy as np
import pytest

from taem_guidance.campaign.flight import LoopSettings, fly_closed_loop
from taem_guidance.campaign.reference import PerfectKnowledgeEstimator, oracle_guidance, truth_model
from taem_guidance.estimation.estimate import ModelEstimator, StateMeasurement
from taem_guidance.guidance import PARAMETER_DEFAULTS, GuidanceSettings, SettingsError
from taem_guidance.prediction import model_air
from taem_sim.air_profile import Atmosphere, msis_profile, parse_time_utc
from taem_sim.case import FlightCase
from taem_sim.dispersions import Dispersions
from taem_sim.truth import EndReason, TruthVehicle, fly

SHORT_CASE = FlightCase(final_altitude_ft=50_000.0)   # a ~300 s glide


@pytest.fixture(scope="module")
def forecast_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("air") / "edwards_january.csv"
    msis_profile(34.9, -117.9, parse_time_utc("2026-01-15T12:00")).write_csv(path)
    return path


def _settings(**values) -> GuidanceSettings:
    return GuidanceSettings.from_parameters({**PARAMETER_DEFAULTS, **values})


def test_a_forecast_file_becomes_the_guidance_model_atmosphere(forecast_file, tmp_path):
    settings = _settings(atmosphere_file=str(forecast_file))
    assert settings.model_air is not None and settings.model_air.source == str(forecast_file)
    assert _settings().model_air is None and math.isinf(_settings().density_memory_ft)
    bad = tmp_path / "bad.csv"
    bad.write_text("altitude_m,density_kg_m3\n0,1.2\n")
    with pytest.raises(SettingsError, match=rf"atmosphere_file: {bad} line 1: the header lacks temperature_k"):
        _settings(atmosphere_file=str(bad))
    with pytest.raises(SettingsError, match=r"density_memory_m = 10.0 m is not allowed"):
        _settings(density_memory_m=10.0)


def _learnt(dispersions: Dispersions, estimator: ModelEstimator) -> float:
    """The density factor learnt over a glide of ``dispersions`` (every state fed in)."""
    vehicle = TruthVehicle(SHORT_CASE, dispersions)
    while vehicle.end_reason is None:
        state = vehicle.step()
        if vehicle.steps % 2 == 0:  # 10 Hz
            estimator.update(StateMeasurement(state.time_s, state.velocity_fps, state.flight_path_angle_rad,
                                              state.altitude_ft, state.range_ft, state.dynamic_pressure_psf,
                                              state.alpha_deg, state.mach))
    return estimator.estimate().density_scale


def test_the_density_factor_is_learnt_against_the_forecast(forecast_file):
    """Flying in the forecast's own air, the factor learnt against the forecast is 1; against the
    thesis atmosphere it is the forecast's ratio to it at the end of the glide."""
    in_forecast_air = Dispersions(atmosphere=Atmosphere("file", file=str(forecast_file)))
    prior = _settings(atmosphere_file=str(forecast_file)).model_air
    assert _learnt(in_forecast_air, ModelEstimator(prior)) == pytest.approx(1.0, abs=1e-3)
    ratio = in_forecast_air.air_table().against_thesis(50_000.0)[0][0]
    assert _learnt(in_forecast_air, ModelEstimator()) == pytest.approx(ratio, abs=5e-3)
    assert abs(ratio - 1.0) > 0.03


def test_with_a_density_memory_the_model_relaxes_the_learnt_factor_below_the_vehicle(forecast_file):
    prior = _settings(atmosphere_file=str(forecast_file)).model_air
    estimator = ModelEstimator(prior, density_memory_ft=10_000.0)
    _learnt(Dispersions(density_scale=1.06), estimator)
    estimate = estimator.estimate()
    model = estimate.model
    assert model.density_scale == 1.0
    learnt = np.asarray(model.air.density_factor) / np.asarray(prior.density_factor)
    grid = list(model_air.GRID_FT)
    at_vehicle = grid.index(round(estimate.altitude_ft / 500.0) * 500.0)
    assert learnt[at_vehicle] == pytest.approx(model.air.density_factor[at_vehicle] / prior.density_factor[at_vehicle])
    assert learnt[at_vehicle] > learnt[grid.index(20_000.0)] > learnt[grid.index(0.0)] > 1.0
    # Without a memory: today's model, one factor, the forecast's shape.
    held = ModelEstimator(prior)
    _learnt(Dispersions(density_scale=1.06), held)
    assert held.estimate().model.density_scale == pytest.approx(estimate.density_scale, rel=0.02)
    # (the speed of sound met, the thesis's, differs from the forecast's: that factor is learnt too)
    assert held.estimate().model.air.density_factor == prior.density_factor


def test_the_oracle_knows_the_truth_and_learns_nothing():
    dispersions = Dispersions(lift_scale=0.93, drag_scale=1.05, density_scale=1.04, tailwind_fps=-30.0,
                              atmosphere=Atmosphere("msis", latitude_deg=28.5, longitude_deg=-80.6,
                                                    time_utc="2026-07-15T12:00"))
    model = truth_model(SHORT_CASE, dispersions)
    assert (model.lift_scale, model.drag_scale, model.density_scale) == (0.93, 1.05, 1.04)
    assert model.tailwind_fps == pytest.approx(-30.0, abs=1e-9) and model.air is not None
    estimator = PerfectKnowledgeEstimator(model, 4.0)
    estimator.update(None)
    assert estimator.estimate().model is model and estimator.estimate().wind_scatter_fps == 4.0
    settings = LoopSettings(guidance=_settings(node_count=5))
    oracle = oracle_guidance(SHORT_CASE, dispersions, settings)
    assert oracle.end_reason is EndReason.INTERFACE_ENERGY
    assert oracle.final_estimate.lift_scale == 0.93
    blind = fly_closed_loop(SHORT_CASE, dispersions, settings)
    max_ld = fly(TruthVehicle(SHORT_CASE, dispersions)).range_ft
    assert oracle.range_ft > max_ld and blind.range_ft > max_ld
    assert abs(oracle.range_ft - blind.range_ft) < 0.01 * oracle.range_ft
    assert blind.final_estimate.lift_scale != 0.93


def test_the_speed_of_sound_met_is_learnt_and_flown():
    """In NRLMSIS air the estimator learns the speed of sound met over the model's (V / Mach against
    a(h)) and the predictor flies it; in the thesis atmosphere it learns 1 and the model has no air."""
    msis = Dispersions(atmosphere=Atmosphere("msis", latitude_deg=28.5, longitude_deg=-80.6,
                                             time_utc="2026-07-15T12:00"))
    estimator = ModelEstimator()
    _learnt(msis, estimator)
    estimate = estimator.estimate()
    true_ratio = msis.air_table().at(estimate.altitude_ft)[1][0] / TruthVehicle(SHORT_CASE).air.at(
        estimate.altitude_ft)[1][0]
    # A 30 s fading memory of a ratio that changes along the glide: 0.9721 learnt against 0.9740 at the end.
    assert estimate.sound_speed_scale == pytest.approx(true_ratio, abs=3e-3)
    assert abs(true_ratio - 1.0) > 0.01
    model = estimate.model
    at_vehicle = int(round(estimate.altitude_ft / model_air.GRID_STEP_FT))
    assert model.air.sound_speed_factor[at_vehicle] == pytest.approx(estimate.sound_speed_scale, rel=1e-3)
    thesis = ModelEstimator()
    _learnt(Dispersions(), thesis)
    assert thesis.estimate().sound_speed_scale == pytest.approx(1.0, abs=1e-12)
    assert thesis.estimate().model.air is None
