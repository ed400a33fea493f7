"""The model estimator against the truth vehicle: it learns the dispersions from the state stream only."""

import math

import numpy as np
import pytest

from dataclasses import replace

from taem_guidance.estimation.estimate import (
    FACTOR_PRIOR_SIGMA, PRIOR_ESTIMATE, WIND_PRIOR_SIGMA_FPS, ModelEstimator, StateMeasurement,
)
from taem_guidance.prediction.predict import NOMINAL_MODEL, PredictionModel
from taem_sim.aero import max_ld_alpha_deg
from taem_sim.case import FlightCase
from taem_sim.dispersions import Dispersions
from taem_sim.truth import TruthVehicle

STATE_PERIOD_STEPS = 2   # the simulator's 10 Hz state stream at its 0.05 s step


def measurement(state) -> StateMeasurement:
    """What the state stream carries (``VehicleState``), in the estimator's units: no truth parameter."""
    return StateMeasurement(state.time_s, state.velocity_fps, state.flight_path_angle_rad, state.altitude_ft,
                            state.range_ft, state.dynamic_pressure_psf, state.alpha_deg)


def max_ld(state) -> float:
    return float(max_ld_alpha_deg(state.mach))


def learn(dispersions: Dispersions, seconds: float, law=max_ld, estimator: ModelEstimator | None = None,
          vehicle: TruthVehicle | None = None) -> ModelEstimator:
    vehicle = vehicle or TruthVehicle(FlightCase(), dispersions)
    estimator = estimator or ModelEstimator()
    estimator.update(measurement(vehicle.state))
    while vehicle.end_reason is None and vehicle.state.time_s < seconds:
        vehicle.command(law(vehicle.state))
        vehicle.step()
        if vehicle.steps % STATE_PERIOD_STEPS == 0:
            estimator.update(measurement(vehicle.state))
    return estimator


def test_before_any_state_the_estimate_is_the_prior():
    assert ModelEstimator().estimate() == PRIOR_ESTIMATE
    assert PRIOR_ESTIMATE.model.lift_scale == 1.0 and PRIOR_ESTIMATE.lift_scale_sigma == FACTOR_PRIOR_SIGMA


def test_the_model_to_predict_with_weighs_each_estimate_against_its_prior():
    assert PRIOR_ESTIMATE.model == NOMINAL_MODEL
    sure = replace(PRIOR_ESTIMATE, lift_scale=0.9, lift_scale_sigma=1e-6, density_scale=1.05, density_scale_sigma=0.0,
                   surface_tailwind_fps=-50.0, tailwind_shear_per_s=1e-3, tailwind_sigma_fps=1e-6)
    assert isinstance(sure.model, PredictionModel)
    assert sure.model.lift_scale == pytest.approx(0.9) and sure.model.density_scale == pytest.approx(1.05)
    assert (sure.model.tailwind_fps, sure.model.tailwind_shear_per_s) == pytest.approx((-50.0, 1e-3))
    # As unsure as the prior: halfway; far less sure: hardly moved from nominal.
    halfway = replace(sure, lift_scale_sigma=FACTOR_PRIOR_SIGMA, tailwind_sigma_fps=WIND_PRIOR_SIGMA_FPS)
    assert halfway.model.lift_scale == pytest.approx(0.95)
    assert (halfway.model.tailwind_fps, halfway.model.tailwind_shear_per_s) == pytest.approx((-25.0, 5e-4))
    unsure = replace(sure, lift_scale_sigma=10 * FACTOR_PRIOR_SIGMA)
    assert unsure.model.lift_scale == pytest.approx(1.0, abs=0.001)
    assert replace(sure, lift_scale=5.0).model.lift_scale == 1.0   # no vehicle this model describes
    assert replace(sure, lift_scale=math.nan).model.lift_scale == 1.0


def test_nominal_truth_is_estimated_as_the_model():
    estimate = learn(Dispersions(), 120.0).estimate()
    assert estimate.lift_scale == pytest.approx(1.0, abs=0.005)
    assert estimate.drag_scale == pytest.approx(1.0, abs=0.005)
    assert estimate.density_scale == pytest.approx(1.0, abs=1e-6)
    assert estimate.tailwind_fps == pytest.approx(0.0, abs=0.5)


def test_lift_drag_density_and_wind_errors_are_learnt_with_honest_sigmas():
    truth = Dispersions(tailwind_fps=-80.0, tailwind_shear_per_s=1e-3, lift_scale=0.9, drag_scale=1.1,
                        density_scale=1.08, alpha_time_constant_s=0.3)
    estimator = learn(truth, 200.0)
    estimate = estimator.estimate()
    assert estimate.samples > 1000
    for name, expected, tolerance in (("lift_scale", 0.9, 0.01), ("drag_scale", 1.1, 0.01),
                                      ("density_scale", 1.08, 1e-4)):
        value = getattr(estimate, name)
        assert value == pytest.approx(expected, abs=tolerance), name
        sigma = getattr(estimate, f"{name}_sigma")
        assert math.isfinite(sigma) and sigma < tolerance, name
    wind_truth_fps = truth.tailwind_fps + truth.tailwind_shear_per_s * estimate.altitude_ft
    assert estimate.tailwind_fps == pytest.approx(wind_truth_fps, abs=1.0)
    assert estimate.tailwind_shear_per_s == pytest.approx(1e-3, abs=3e-4)
    model = estimate.model   # converged: the estimates themselves, hardly pulled toward the prior
    assert model.tailwind_fps + model.tailwind_shear_per_s * estimate.altitude_ft == pytest.approx(wind_truth_fps,
                                                                                                  abs=2.0)
    assert model.lift_scale == pytest.approx(0.9, abs=0.01) and model.drag_scale == pytest.approx(1.1, abs=0.01)


def test_a_noisy_wind_profile_shows_in_the_wind_sigma():
    calm = learn(Dispersions(tailwind_fps=30.0), 150.0).estimate()
    gusty = learn(Dispersions(tailwind_fps=30.0, wind_noise_sigma_fps=15.0, seed=4), 150.0).estimate()
    assert gusty.tailwind_sigma_fps > 5.0 * calm.tailwind_sigma_fps
    # The scatter about the line is the profile noise the line cannot follow (a few ft/s of it over
    # the fit's memory of ~6,000 ft of descent); a straight wind leaves none.
    assert calm.wind_scatter_fps < 0.5 < 5.0 < gusty.wind_scatter_fps < 15.0
    assert gusty.lift_scale == pytest.approx(1.0, abs=0.03)


def test_the_wind_s_departure_from_its_line_at_the_vehicle_is_measured_and_carried_down_when_asked():
    """The departure is the wind met less the line (the truth's profile error the line has not followed),
    over a second: 150 s into eight gusty glides it explains all but a fifth of the departure (its lag);
    with a depth the model's wind adds its mean over the descent left to the floor, without one nothing."""
    true_fps, measured_fps = [], []
    for seed in range(1, 9):
        dispersions = Dispersions(tailwind_fps=30.0, wind_noise_sigma_fps=15.0, seed=seed)
        vehicle = TruthVehicle(FlightCase(), dispersions)
        estimator = ModelEstimator(wind_departure_depth_ft=2000.0, wind_departure_floor_ft=10000.0)
        estimate = learn(dispersions, 150.0, estimator=estimator, vehicle=vehicle).estimate()
        true_fps.append(dispersions.wind_profile().at(vehicle.state.altitude_ft)[0] - estimate.tailwind_fps)
        measured_fps.append(estimate.tailwind_departure_fps)
    true_fps, measured_fps = np.array(true_fps), np.array(measured_fps)
    assert np.sqrt(np.mean(true_fps ** 2)) > 5.0   # departures worth carrying
    assert np.sqrt(np.mean((measured_fps - true_fps) ** 2)) < 0.3 * np.sqrt(np.mean(true_fps ** 2))
    ratio = (estimate.altitude_ft - 10000.0) / 2000.0
    assert estimate.wind_departure_fps == pytest.approx(estimate.tailwind_departure_fps * -math.expm1(-ratio) / ratio)
    line_alone = replace(estimate, wind_departure_depth_ft=0.0)
    assert line_alone.wind_departure_fps == 0.0
    assert estimate.model.tailwind_fps == line_alone.model.tailwind_fps + estimate.wind_departure_fps
    at_the_floor = replace(estimate, altitude_ft=10000.0)
    assert at_the_floor.wind_departure_fps == estimate.tailwind_departure_fps


def test_time_going_backwards_starts_over_and_a_gap_keeps_what_was_learnt():
    estimator = learn(Dispersions(lift_scale=0.9), 60.0)
    learnt = estimator.estimate()
    later = StateMeasurement(1000.0, 500.0, -0.1, 20000.0, 1e5, 300.0, 8.0)
    estimator.update(later)
    assert estimator.estimate().lift_scale == learnt.lift_scale
    estimator.update(StateMeasurement(0.0, 1500.0, -0.13, 70000.0, 0.0, 300.0, 8.0))
    assert estimator.estimate().lift_scale == 1.0


def test_states_without_dynamic_pressure_or_alpha_teach_only_the_wind():
    vehicle = TruthVehicle(FlightCase(), Dispersions(tailwind_fps=40.0))
    estimator = ModelEstimator()
    for _ in range(100):
        vehicle.step()
        s = vehicle.state
        estimator.update(StateMeasurement(s.time_s, s.velocity_fps, s.flight_path_angle_rad, s.altitude_ft,
                                          s.range_ft, math.nan, math.nan))
    estimate = estimator.estimate()
    assert estimate.samples == 0 and estimate.lift_scale == 1.0 and estimate.density_scale == 1.0
    assert estimate.tailwind_fps == pytest.approx(40.0, abs=0.5)
