"""taem_sim.atmosphere against the U.S. Standard Atmosphere 1976, its own derivative, and atmos.m."""

import math

import numpy as np
import pytest

from taem_sim.atmosphere import (
    EXPONENTIAL_SCALE_HEIGHT_FT, EXPONENTIAL_SEA_LEVEL_DENSITY_SLUG_FT3, exponential, piecewise_thermal,
    piecewise_thermal_point,
)
from taem_sim.constants import FT_TO_M, M_TO_FT, SLUG_PER_FT3_TO_KG_PER_M3

# U.S. Standard Atmosphere, 1976 (NOAA-S/T 76-1562), typed here in SI, 5 significant digits:
# geometric altitude z (ft), the standard's geopotential altitude H = r0 z / (r0 + z) (m,
# r0 = 6,356,766 m), density (kg/m^3) and speed of sound (m/s) at z. Evaluated from the
# standard's defining constants (layer temperatures and base pressures, g0 = 9.80665 m/s^2,
# M0 = 28.9644, R* = 8314.32 J/(kmol K), gamma = 1.4) and consistent with its Table I
# (11,000 m: 0.36480 kg/m^3, 295.15 m/s; 15,000 m: 0.19476; 30,000 m: 0.018410).
US_STANDARD_1976 = [
    # z (ft)    H (m)     rho (kg/m^3)  a (m/s)
    (0.0,       0.0,      1.2250,       340.29),
    (10000.0,   3046.5,   0.90477,      328.39),
    (36089.24,  10981.0,  0.36480,      295.15),   # z = 11,000 m
    (50000.0,   15203.6,  0.18756,      295.07),
    (70000.0,   21264.6,  0.071742,     295.93),
    (100000.0,  30334.5,  0.017102,     302.03),
]


def _density_si(altitude_ft: float) -> float:
    density_slug_ft3, _, _ = piecewise_thermal(np.array([altitude_ft]))
    return float(density_slug_ft3[0]) * SLUG_PER_FT3_TO_KG_PER_M3


def _sound_speed_si(altitude_ft: float) -> float:
    _, sound_speed_fps, _ = piecewise_thermal(np.array([altitude_ft]))
    return float(sound_speed_fps[0]) * FT_TO_M


@pytest.mark.parametrize("geometric_ft, geopotential_m, density_kg_m3, sound_speed_mps", US_STANDARD_1976)
def test_piecewise_thermal_matches_us_standard_1976_at_geopotential_altitude(
        geometric_ft, geopotential_m, density_kg_m3, sound_speed_mps):
    """atmos.m's layers are the standard's in geopotential altitude.

    Measured: density within 0.025 % (atmos.m rounds the layer base densities to 4 digits and uses
    R = 287, g0 = 9.806), speed of sound within 0.001 % (gamma = 1.400253219). Tolerances 0.05 %
    and 0.01 %.
    """
    altitude_ft = geopotential_m / FT_TO_M
    assert _density_si(altitude_ft) == pytest.approx(density_kg_m3, rel=5e-4)
    assert _sound_speed_si(altitude_ft) == pytest.approx(sound_speed_mps, rel=1e-4)


@pytest.mark.parametrize("geometric_ft, geopotential_m, density_kg_m3, sound_speed_mps", US_STANDARD_1976)
def test_piecewise_thermal_at_geometric_altitude_is_low_by_the_geopotential_correction(
        geometric_ft, geopotential_m, density_kg_m3, sound_speed_mps):
    """Flat earth: atmos.m (and so the thesis) evaluates the standard at h as if it were geopotential.

    The density at the vehicle's geometric altitude is then too low by the density change over
    z - H: measured -0.02 % at 10,000 ft, -0.26 % at 36,089 ft, -0.59 % at 50,000 ft, -1.15 % at
    70,000 ft (TAEM start), -2.25 % at 100,000 ft. Pinned: never above the standard and within
    1.2 % up to 70,000 ft, 2.3 % at 100,000 ft; the speed of sound within 0.05 %.
    """
    relative_error = _density_si(geometric_ft) / density_kg_m3 - 1.0
    bound = 0.012 if geometric_ft <= 70000.0 else 0.023
    assert -bound <= relative_error <= 1e-4
    assert _sound_speed_si(geometric_ft) == pytest.approx(sound_speed_mps, rel=5e-4)


@pytest.mark.parametrize("altitude_ft", [5000.0, 40000.0, 60000.0, 80000.0, 120000.0, 160000.0, -500.0])
def test_density_gradient_matches_central_difference_of_density(altitude_ft):
    """d rho/dh inside each layer (and below sea level, extrapolated) vs a 1-ft central difference.

    The difference's truncation error is ~(1 ft / 20,000 ft)^2 / 6 ~ 1e-9 relative and its rounding
    ~1e-11: tolerance 1e-7.
    """
    step_ft = 1.0
    heights = np.array([altitude_ft - step_ft, altitude_ft + step_ft, altitude_ft])
    density, _, gradient = piecewise_thermal(heights)
    central_difference = (density[1] - density[0]) / (2.0 * step_ft)
    assert gradient[2] == pytest.approx(central_difference, rel=1e-7)
    assert gradient[2] < 0.0


@pytest.mark.parametrize("layer_base_km", [11.0, 20.0])
def test_density_is_continuous_at_layer_bases_below_32_km(layer_base_km):
    """Across the 11 and 20 km layer bases the density jumps by 0.013 % and 0.016 % (atmos.m's
    rounded base densities); tolerance 0.02 %.

    Not pinned: at 32 km (105,000 ft) atmos.m's base density 1.332e-2 kg/m^3 (the standard has
    1.3225e-2) makes a +0.75 % jump, and -0.73 % at 47 km; the TAEM envelope stays below.
    """
    base_ft = layer_base_km * 1000.0 / FT_TO_M
    density, sound_speed, _ = piecewise_thermal(np.array([np.nextafter(base_ft, 0.0), base_ft]))
    assert density[1] == pytest.approx(density[0], rel=2e-4)
    assert sound_speed[1] == pytest.approx(sound_speed[0], rel=1e-12)


def test_piecewise_thermal_scalar_equals_vectorized():
    heights = np.array([0.0, 12345.0, 36089.0, 65000.0, 99000.0])
    vectorized = piecewise_thermal(heights)
    for i, altitude_ft in enumerate(heights):
        scalar = piecewise_thermal(float(altitude_ft))
        for scalar_value, vector_values in zip(scalar, vectorized):
            assert scalar_value == vector_values[i]


def test_the_scalar_form_equals_the_array_form_to_the_bit_in_every_layer_and_at_its_bases():
    from taem_sim.atmosphere import piecewise_thermal_scalar

    bases_ft = np.array([0.0, 11e3, 20e3, 32e3, 47e3]) * M_TO_FT
    heights = np.concatenate([np.random.default_rng(3).uniform(-2000.0, 180000.0, 20000), bases_ft,
                              np.nextafter(bases_ft, -np.inf), np.nextafter(bases_ft, np.inf)])
    arrays = piecewise_thermal(heights)
    scalars = np.array([piecewise_thermal_scalar(float(h)) for h in heights]).T
    for array_values, scalar_values in zip(arrays, scalars):
        assert np.array_equal(array_values, scalar_values)


def test_exponential_model_has_the_thesis_sea_level_density_and_scale_height():
    """atmos.m, atmosflag 1: rho0 = 0.00237717347417292 slug/ft^3, beta = 1/30,500 ft^-1 (exact)."""
    assert EXPONENTIAL_SEA_LEVEL_DENSITY_SLUG_FT3 == 0.00237717347417292
    assert EXPONENTIAL_SCALE_HEIGHT_FT == 30500.0
    heights = np.array([0.0, 30500.0, 61000.0])
    density, gradient = exponential(heights)
    expected = 0.00237717347417292 * np.exp(-heights / 30500.0)
    np.testing.assert_allclose(density, expected, rtol=1e-15)
    assert density[1] == pytest.approx(0.00237717347417292 / math.e, rel=1e-15)
    np.testing.assert_allclose(gradient, -expected / 30500.0, rtol=1e-15)


# Across every layer, both sides of the layer bases and below sea level.
POINT_ALTITUDES_FT = np.array([-500.0, 0.0, 12345.0, 36089.0, 36090.0, 52000.0, 65616.8, 70000.0, 99000.0, 105000.0,
                               150000.0, 160000.0])


def test_piecewise_thermal_point_equals_the_array_model():
    """The lean one-altitude form of the predictor's inner loop: the same numbers to round-off."""
    density, sound_speed, gradient = piecewise_thermal(POINT_ALTITUDES_FT)
    for i, altitude_ft in enumerate(POINT_ALTITUDES_FT):
        point = piecewise_thermal_point(float(altitude_ft))
        assert point[0] == pytest.approx(density[i], rel=1e-13)
        assert point[1] == pytest.approx(sound_speed[i], rel=1e-15)
        assert point[2] == pytest.approx(gradient[i], rel=1e-13)


@pytest.mark.parametrize("altitude_ft", [5000.0, 45000.0, 80000.0, 140000.0, 160000.0])
def test_sound_speed_gradient_is_the_derivative_of_the_sound_speed(altitude_ft):
    """da/dh = k R lapse / (2 a) against a central difference (zero in the isothermal layers)."""
    step_ft = 1.0
    slope = (piecewise_thermal_point(altitude_ft + step_ft)[1] - piecewise_thermal_point(altitude_ft - step_ft)[1]) \
        / (2.0 * step_ft)
    assert piecewise_thermal_point(altitude_ft)[3] == pytest.approx(slope, rel=1e-7, abs=1e-12)
