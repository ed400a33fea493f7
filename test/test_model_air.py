"""The prediction model's atmosphere (taem_guidance.prediction.model_air): factors on the thesis
atmosphere against altitude, flown by the predictor with exact sensitivities.

Independent values: the truth vehicle flying the same air in time (RK4 in time against RK4 in
energy height) and the thesis atmosphere; the sensitivities in a model air are checked against
central differences with the others' (test_predict.py).
"""

import numpy as np
import pytest

from taem_guidance.prediction import model_air
from taem_guidance.prediction.predict import (
    DEFAULT_MAX_STEP_FT, ControlLaw, PredictionModel, integrate,
)
from taem_sim.air_profile import Atmosphere, thesis_profile
from taem_sim.case import FlightCase
from taem_sim.dispersions import Dispersions
from taem_sim.truth import TruthVehicle, fly

CASE = FlightCase()
INITIAL_STATE = np.array([CASE.velocity_fps, CASE.flight_path_angle_rad, 0.0, 0.0])
CAPE_JULY = Atmosphere("msis", latitude_deg=28.5, longitude_deg=-80.6, time_utc="2026-07-15T12:00")
# NRLMSIS air with GRAM-style perturbations and a jet stream: every term of the model air at work.
REAL_AIR = Dispersions(atmosphere=CAPE_JULY, density_perturbation_sigma=0.02, temperature_perturbation_sigma_k=3.0,
                       jet_peak_tailwind_fps=-120.0, seed=4)


def _max_ld(model: PredictionModel, max_step_ft: float = DEFAULT_MAX_STEP_FT) -> dict:
    """Max L/D (zero deviations) predicted from TAEM start."""
    nodes = np.array([CASE.final_energy_ft, CASE.initial_energy_ft])
    return integrate(ControlLaw.PROFILE, CASE.initial_energy_ft, CASE.final_energy_ft, INITIAL_STATE[None, :],
                     np.zeros((1, 2)), nodes, nodes, max_step_ft, model=model).final()


def test_without_a_model_air_the_kernel_model_is_the_five_numbers():
    assert PredictionModel(lift_scale=0.9).as_array().tolist() == [0.9, 1.0, 1.0, 0.0, 0.0]


def test_the_thesis_atmosphere_as_a_forecast_is_the_thesis_atmosphere():
    air = model_air.from_profile(thesis_profile())
    # The profile is log-linear between rows 250 m apart, the thesis's layers are not: 1.4e-4 at most.
    assert np.asarray(air.density_factor) == pytest.approx(1.0, abs=2e-4)
    assert np.asarray(air.sound_speed_factor) == pytest.approx(1.0, abs=1e-12)
    assert _max_ld(PredictionModel(air=air))["range_ft"] == pytest.approx(_max_ld(PredictionModel())["range_ft"],
                                                                        abs=5.0)


def test_the_predictor_in_the_truths_air_flies_what_the_truth_flies():
    """Max L/D predicted in the truth's own air (perfect knowledge) lands where the truth does.
    Measured on 499,201 ft: -106 ft at the predictor's 500 ft energy steps, of which -80 ft is the
    jet stream's strong shear (0.03 (ft/s)/ft) crossed in 500 ft steps, -1.7 ft at 25 ft steps;
    NRLMSIS alone +0.15 ft. Without the air the prediction misses by thousands of feet."""
    truth = fly(TruthVehicle(CASE, REAL_AIR))
    model = PredictionModel(air=model_air.from_air_table(REAL_AIR.air_table(CASE)))
    assert truth.range_ft == pytest.approx(_max_ld(model)["range_ft"], abs=200.0)
    fine = _max_ld(model, max_step_ft=25.0)
    assert truth.range_ft == pytest.approx(fine["range_ft"], abs=20.0)
    assert truth.time_s == pytest.approx(fine["time_s"], abs=0.2)
    assert abs(truth.range_ft - _max_ld(PredictionModel())["range_ft"]) > 1000.0


def test_a_learnt_factor_relaxes_to_the_prior_below_the_vehicle():
    prior = model_air.from_profile(thesis_profile())
    air = model_air.blended(prior, 40_000.0, 1.08, 0.99, 10_000.0)
    at = {h: i for i, h in enumerate(model_air.GRID_FT)}
    density = np.asarray(air.density_factor) / np.asarray(prior.density_factor)
    assert density[at[40_000.0]] == pytest.approx(1.08) and density[at[50_000.0]] == pytest.approx(1.08)
    assert density[at[30_000.0]] == pytest.approx(1.08 ** np.exp(-1.0))
    assert density[at[0.0]] == pytest.approx(1.08 ** np.exp(-4.0))
    held = model_air.blended(None, 40_000.0, 1.08, 0.99, float("inf"))
    assert np.asarray(held.density_factor) == pytest.approx(1.08)
