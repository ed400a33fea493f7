"""taem_sim.dispersions: wind profile, alpha response and the validation of Dispersions."""

import math
import re

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from taem_sim.dispersions import WIND_NOISE_NODE_SPACING_FT, Dispersions, alpha_response_deg


def test_default_dispersions_have_no_wind():
    wind = Dispersions().wind_profile()
    for altitude_ft in (0.0, 12345.0, 70000.0):
        assert wind.at(altitude_ft) == (0.0, 0.0)


def test_wind_is_surface_value_plus_linear_shear():
    wind = Dispersions(tailwind_fps=-40.0, tailwind_shear_per_s=0.001).wind_profile()
    tailwind_fps, gradient_per_s = wind.at(30000.0)
    assert tailwind_fps == pytest.approx(-40.0 + 30.0)
    assert gradient_per_s == pytest.approx(0.001)


def test_wind_noise_gradient_is_the_slope_of_the_profile():
    wind = Dispersions(wind_noise_sigma_fps=20.0, seed=3).wind_profile()
    altitude_ft, delta_ft = 31234.0, 1.0
    slope = (wind.at(altitude_ft + delta_ft)[0] - wind.at(altitude_ft - delta_ft)[0]) / (2 * delta_ft)
    assert wind.at(altitude_ft)[1] == pytest.approx(slope, rel=1e-9)


def test_wind_noise_has_the_requested_sigma_and_correlation():
    sigma_fps, correlation_ft = 10.0, 2000.0
    lag_nodes = int(correlation_ft / WIND_NOISE_NODE_SPACING_FT)
    profiles = np.array([Dispersions(wind_noise_sigma_fps=sigma_fps, wind_noise_correlation_ft=correlation_ft,
                                     seed=seed).wind_profile().noise_fps for seed in range(400)])
    # Across realisations, at any node: standard deviation sigma, and correlation exp(-1) one
    # correlation length apart (a first-order Gauss-Markov process).
    node = 300
    assert profiles[:, node].std() == pytest.approx(sigma_fps, rel=0.12)
    correlation = np.corrcoef(profiles[:, node], profiles[:, node + lag_nodes])[0, 1]
    assert correlation == pytest.approx(math.exp(-1.0), abs=0.1)


def test_same_seed_gives_the_same_wind_profile():
    first = Dispersions(wind_noise_sigma_fps=15.0, seed=42).wind_profile().noise_fps
    again = Dispersions(wind_noise_sigma_fps=15.0, seed=42).wind_profile().noise_fps
    other = Dispersions(wind_noise_sigma_fps=15.0, seed=43).wind_profile().noise_fps
    np.testing.assert_array_equal(first, again)
    assert not np.array_equal(first, other)


def _integrated_alpha_deg(start_deg, command_deg, elapsed_s, time_constant_s, rate_limit_deg_s):
    """Independent reference: the lag/rate-limit ODE integrated numerically."""
    def rate(_, alpha):
        return [np.clip((command_deg - alpha[0]) / time_constant_s, -rate_limit_deg_s, rate_limit_deg_s)]
    return solve_ivp(rate, (0.0, elapsed_s), [start_deg], rtol=1e-10, atol=1e-10, max_step=0.01).y[0, -1]


@pytest.mark.parametrize("start_deg, command_deg, time_constant_s, rate_limit_deg_s", [
    (0.0, 10.0, 1.0, 2.0),     # ramp, then exponential
    (12.0, -4.0, 0.5, 5.0),    # downwards
    (5.0, 6.0, 1.0, 2.0),      # small step: inside the band, no ramp at all
    (0.0, 10.0, 0.8, math.inf),
])
def test_alpha_response_is_the_exact_solution_of_lag_with_rate_limit(start_deg, command_deg, time_constant_s,
                                                                     rate_limit_deg_s):
    for elapsed_s in (0.0, 0.3, 1.0, 2.5, 4.0, 7.0):
        expected = _integrated_alpha_deg(start_deg, command_deg, elapsed_s, time_constant_s, rate_limit_deg_s) \
            if elapsed_s > 0 else start_deg
        assert alpha_response_deg(start_deg, command_deg, elapsed_s, time_constant_s, rate_limit_deg_s) == \
            pytest.approx(expected, abs=1e-6)


def test_pure_lag_reaches_63_percent_after_one_time_constant():
    assert alpha_response_deg(2.0, 12.0, 0.7, 0.7, math.inf) == pytest.approx(2.0 + 10.0 * (1 - math.exp(-1)))


def test_pure_rate_limit_ramps_then_holds_the_command():
    assert alpha_response_deg(0.0, 10.0, 1.5, 0.0, 4.0) == pytest.approx(6.0)
    assert alpha_response_deg(0.0, 10.0, 2.5, 0.0, 4.0) == 10.0
    assert alpha_response_deg(0.0, -10.0, 1.0, 0.0, 4.0) == pytest.approx(-4.0)


def test_without_lag_or_rate_limit_alpha_jumps_to_the_command_at_once():
    assert alpha_response_deg(0.0, 10.0, 0.0, 0.0, math.inf) == 10.0


@pytest.mark.parametrize("field, value, message", [
    ("lift_scale", 0.0, "lift_scale must be > 0"),
    ("drag_scale", -1.0, "drag_scale must be > 0"),
    ("density_scale", math.nan, "density_scale must be a finite number"),
    ("tailwind_fps", math.inf, "tailwind_fps must be a finite number"),
    ("alpha_time_constant_s", -0.1, "alpha_time_constant_s must be >= 0"),
    ("alpha_rate_limit_deg_s", 0.0, "alpha_rate_limit_deg_s must be > 0 (inf = no limit)"),
    ("alpha_rate_limit_deg_s", math.nan, "alpha_rate_limit_deg_s must be > 0"),
    ("wind_noise_sigma_fps", -2.0, "wind_noise_sigma_fps must be >= 0"),
    ("wind_noise_correlation_ft", 10.0, "wind_noise_correlation_ft must be >= 100 ft"),
    ("seed", -1, "seed must be an integer >= 0"),
    ("seed", 1.5, "seed must be an integer >= 0"),
])
def test_invalid_dispersions_are_refused_with_a_clear_message(field, value, message):
    with pytest.raises(ValueError, match="^" + re.escape(message)):
        Dispersions(**{field: value})
