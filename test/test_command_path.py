"""The guidance's per-command path in scalar arithmetic: the same commands, to the bit, as the array
forms the predictor, the simulator and the laws' own functions use (bench/command_time.py times it)."""

import math

import numpy as np
import pytest

from taem_guidance.estimation.tracking import TRACKING_DAMPING, error_dynamics, tracking_gains
from taem_guidance.guidance import FallbackLaw, VehicleSample, fallback_alpha_deg, profile_alpha_deg
from taem_guidance.laws.qeg import DEFAULT_LAMBDA_CL_PER_S, QegMode, qeg_alpha_command_deg
from taem_guidance.laws.trained_law import LawForm, TrainedLaw, parameter_count, trained_alpha_point
from taem_guidance.prediction.predict import interpolated_state, profile_law
from taem_sim.aero import max_ld_alpha_deg
from taem_sim.dynamics import energy_height_ft, flight_condition, flight_condition_point

RNG_SEED = 11
COUNT = 400


@pytest.fixture(scope="module")
def states() -> list[VehicleSample]:
    """Random states over the flight envelope: every atmosphere layer the glide crosses, subsonic to Mach 2.5."""
    rng = np.random.default_rng(RNG_SEED)
    velocity = rng.uniform(300.0, 2400.0, COUNT)
    altitude = rng.uniform(0.0, 120000.0, COUNT)
    gamma = rng.uniform(-0.5, 0.2, COUNT)
    return [VehicleSample(0, float(v), float(g), float(h), 0.0, 0.0) for v, g, h in zip(velocity, gamma, altitude)]


def test_flight_condition_point_is_the_array_form_to_the_bit(states):
    for s in states:
        mach, qbar, _, _ = flight_condition(np.array([s.velocity_fps]), np.array([s.altitude_ft]))
        assert flight_condition_point(s.velocity_fps, s.altitude_ft) == (mach[0], qbar[0])
        assert s.mach == mach[0]
        assert s.energy_ft == energy_height_ft(s.velocity_fps, s.altitude_ft)


def test_max_ld_and_cdpqeg_fallbacks_are_the_laws_own_commands_to_the_bit(states):
    for s in states:
        mach = flight_condition(np.array([s.velocity_fps]), np.array([s.altitude_ft]))[0]
        assert fallback_alpha_deg(FallbackLaw.MAX_LD, s, DEFAULT_LAMBDA_CL_PER_S) == max_ld_alpha_deg(mach)[0]
        expected = qeg_alpha_command_deg(QegMode.CDPQEG, s.velocity_fps, s.flight_path_angle_rad, s.altitude_ft,
                                         DEFAULT_LAMBDA_CL_PER_S)
        assert fallback_alpha_deg(FallbackLaw.CDPQEG, s, DEFAULT_LAMBDA_CL_PER_S) == float(expected)


@pytest.mark.parametrize("form, size", [(LawForm.POLYNOMIAL, 2), (LawForm.NEURAL, 4)])
def test_trained_fallback_is_the_predictors_law_to_the_bit(states, form, size):
    theta = np.random.default_rng(size).normal(0.0, 0.3, parameter_count(form, size))
    law = TrainedLaw(form, size, (60000.0, 900.0, -0.15, 250.0), (25000.0, 300.0, 0.1, 100.0), tuple(theta))
    for s in states:
        mach, qbar, _, _ = flight_condition(np.array([s.velocity_fps]), np.array([s.altitude_ft]))
        # The array atmosphere's features, as the batched predictor's ControlLaw.TRAINED reads them.
        expected = trained_alpha_point(energy_height_ft(s.velocity_fps, s.altitude_ft), s.velocity_fps,
                                       s.flight_path_angle_rad, qbar[0], mach[0], law.theta_array, law.shared_params)
        command = fallback_alpha_deg(FallbackLaw.TRAINED, s, DEFAULT_LAMBDA_CL_PER_S, law)
        assert type(command) is float and math.isfinite(command)
        assert command == expected


def test_plan_profile_command_is_the_predictors_profile_to_the_bit(states):
    nodes = np.linspace(15000.0, 105000.0, 17)
    deviations = np.random.default_rng(RNG_SEED).uniform(-3.0, 3.0, 17)
    for s in states:
        mach = flight_condition(np.array([s.velocity_fps]), np.array([s.altitude_ft]))[0]
        expected = profile_law(s.energy_ft, np.array([s.velocity_fps]), np.array([s.flight_path_angle_rad]),
                               np.array([s.altitude_ft]), mach, deviations[None, :], nodes)[0]
        assert profile_alpha_deg(s, nodes, deviations) == expected


def test_a_plans_predicted_state_is_np_interp_to_the_bit():
    rng = np.random.default_rng(RNG_SEED)
    energies = np.sort(rng.uniform(15000.0, 105000.0, 200))
    velocity, gamma = rng.uniform(500.0, 1500.0, 200), rng.uniform(-0.3, 0.1, 200)
    for energy in [*rng.uniform(10000.0, 110000.0, 300), *energies[:20]]:
        assert interpolated_state(energy, energies, velocity, gamma) == (np.interp(energy, energies, velocity),
                                                                        np.interp(energy, energies, gamma))


def test_tracking_gains_in_scalar_arithmetic_place_the_same_poles_as_numpy_ackermann(states):
    """The written-out 2 x 2 Ackermann formula against numpy's (LAPACK's) on the same error dynamics:
    1e-12 relative (round-off of a different elimination order; A and b are the same to the bit)."""
    for s in states[:100]:
        alpha = 5.0
        a, b = error_dynamics(s.energy_ft, s.velocity_fps, s.flight_path_angle_rad, alpha)
        controllability = np.column_stack([b, a @ b])
        characteristic = a @ a + 2.0 * TRACKING_DAMPING * 0.2 * a + 0.04 * np.eye(2)
        expected = np.linalg.solve(controllability.T, np.array([0.0, 1.0])) @ characteristic
        gains = tracking_gains(s.energy_ft, s.velocity_fps, s.flight_path_angle_rad, alpha, 0.2)
        assert [gains.velocity_deg_per_fps, gains.flight_path_angle_deg_per_rad] == pytest.approx(expected, rel=1e-12)
