"""taem_sim.dynamics: EOM.m in time and in energy height, the energy-height identity, winds and
scale factors, each against forces computed here from App. B.5."""

import numpy as np
import pytest

from taem_sim.aero import polynomial_coefficients
from taem_sim.atmosphere import piecewise_thermal
from taem_sim.dynamics import (
    aerodynamic_forces, air_data_point, altitude_from_energy_ft, energy_height_ft, energy_rates, energy_rates_point,
    flight_condition, time_rates,
)

# RangeOpt.m, typed independently of constants.py.
G_FPS2 = 32.174
MASS_SLUG = 18000.0 / 32.174
WING_AREA_FT2 = 357.5

# States across the envelope: V (ft/s), gamma (rad), h (ft), alpha (deg), from TAEM start to A&L.
VELOCITY_FPS = np.array([1500.0, 1200.0, 900.0, 539.0, 400.0])
GAMMA_RAD = np.radians([-7.56, -3.0, 2.0, -6.9, -12.0])
ALTITUDE_FT = np.array([70000.0, 55000.0, 40000.0, 10000.0, 12000.0])
ALPHA_DEG = np.array([9.6, 8.0, 4.5, 3.9, 5.0])

# Pure arithmetic on identical inputs: only rounding separates the two sides.
RTOL = 1e-12


def _forces_from_eom_m(velocity_fps, altitude_ft, alpha_deg):
    """L and D (lbf) as EOM.m computes them: atmos -> Mach -> AeroX34Piece -> qbar S C."""
    density, sound_speed, _ = piecewise_thermal(altitude_ft)
    lift_coefficient, drag_coefficient = polynomial_coefficients(alpha_deg, velocity_fps / sound_speed)
    dynamic_pressure = 0.5 * density * velocity_fps**2
    return dynamic_pressure * WING_AREA_FT2 * lift_coefficient, dynamic_pressure * WING_AREA_FT2 * drag_coefficient


def test_energy_height_identity_and_its_inverse():
    """e = h + V^2/(2g): Table 3.1's 104,966.1 ft and 14,514.8 ft, and h recovered from (e, V)."""
    assert energy_height_ft(1500.0, 70000.0) == pytest.approx(104966.1, abs=0.05)
    assert energy_height_ft(539.0, 10000.0) == pytest.approx(14514.8, abs=0.05)
    energy = energy_height_ft(VELOCITY_FPS, ALTITUDE_FT)
    np.testing.assert_allclose(energy, ALTITUDE_FT + VELOCITY_FPS**2 / (2.0 * G_FPS2), rtol=1e-15)
    np.testing.assert_allclose(altitude_from_energy_ft(energy, VELOCITY_FPS), ALTITUDE_FT, rtol=1e-14)


def test_flight_condition_is_mach_and_dynamic_pressure_of_the_atmosphere():
    density, sound_speed, gradient = piecewise_thermal(ALTITUDE_FT)
    mach, dynamic_pressure, rho, drho_dh = flight_condition(VELOCITY_FPS, ALTITUDE_FT)
    np.testing.assert_allclose(mach, VELOCITY_FPS / sound_speed, rtol=RTOL)
    np.testing.assert_allclose(dynamic_pressure, 0.5 * density * VELOCITY_FPS**2, rtol=RTOL)
    np.testing.assert_array_equal(rho, density)
    np.testing.assert_array_equal(drho_dh, gradient)


def test_time_rates_are_the_equations_of_eom_m():
    """Vdot = -D/m - g sin(gamma), gammadot = L/(m V) - g cos(gamma)/V, hdot = V sin(gamma),
    Rdot = V cos(gamma)."""
    lift, drag = _forces_from_eom_m(VELOCITY_FPS, ALTITUDE_FT, ALPHA_DEG)
    velocity_rate, gamma_rate, altitude_rate, range_rate = time_rates(VELOCITY_FPS, GAMMA_RAD, ALTITUDE_FT, ALPHA_DEG)
    np.testing.assert_allclose(velocity_rate, -drag / MASS_SLUG - G_FPS2 * np.sin(GAMMA_RAD), rtol=RTOL)
    np.testing.assert_allclose(
        gamma_rate, lift / (MASS_SLUG * VELOCITY_FPS) - G_FPS2 / VELOCITY_FPS * np.cos(GAMMA_RAD), rtol=RTOL)
    np.testing.assert_array_equal(altitude_rate, VELOCITY_FPS * np.sin(GAMMA_RAD))
    np.testing.assert_array_equal(range_rate, VELOCITY_FPS * np.cos(GAMMA_RAD))


def test_energy_rates_are_time_rates_divided_by_the_energy_rate():
    """dX/de = Xdot / edot with edot = -D V / (m g) from independently computed drag."""
    energy = ALTITUDE_FT + VELOCITY_FPS**2 / (2.0 * G_FPS2)
    _, drag = _forces_from_eom_m(VELOCITY_FPS, ALTITUDE_FT, ALPHA_DEG)
    energy_rate = -drag * VELOCITY_FPS / (MASS_SLUG * G_FPS2)
    velocity_rate, gamma_rate, _, range_rate = time_rates(VELOCITY_FPS, GAMMA_RAD, ALTITUDE_FT, ALPHA_DEG)
    dv_de, dgamma_de, drange_de, dt_de = energy_rates(energy, VELOCITY_FPS, GAMMA_RAD, ALPHA_DEG)
    np.testing.assert_allclose(dv_de, velocity_rate / energy_rate, rtol=RTOL)
    np.testing.assert_allclose(dgamma_de, gamma_rate / energy_rate, rtol=RTOL)
    np.testing.assert_allclose(drange_de, range_rate / energy_rate, rtol=RTOL)
    np.testing.assert_allclose(dt_de, 1.0 / energy_rate, rtol=RTOL)
    assert np.all(dt_de < 0.0)


def test_time_rates_conserve_the_energy_identity():
    """d/dt (h + V^2/2g) = hdot + V Vdot / g equals -D V/(m g): gravity does no net work."""
    _, drag = _forces_from_eom_m(VELOCITY_FPS, ALTITUDE_FT, ALPHA_DEG)
    velocity_rate, _, altitude_rate, _ = time_rates(VELOCITY_FPS, GAMMA_RAD, ALTITUDE_FT, ALPHA_DEG)
    np.testing.assert_allclose(altitude_rate + VELOCITY_FPS * velocity_rate / G_FPS2,
                               -drag * VELOCITY_FPS / (MASS_SLUG * G_FPS2), rtol=1e-10)


def test_wind_terms_vanish_with_zero_wind():
    still = time_rates(VELOCITY_FPS, GAMMA_RAD, ALTITUDE_FT, ALPHA_DEG)
    zero_wind = time_rates(VELOCITY_FPS, GAMMA_RAD, ALTITUDE_FT, ALPHA_DEG, 0.0, 0.0, 1.0, 1.0, 1.0)
    for value, expected in zip(zero_wind, still):
        np.testing.assert_array_equal(value, expected)


def test_steady_tailwind_adds_exactly_its_speed_to_the_ground_speed():
    still = time_rates(VELOCITY_FPS, GAMMA_RAD, ALTITUDE_FT, ALPHA_DEG)
    windy = time_rates(VELOCITY_FPS, GAMMA_RAD, ALTITUDE_FT, ALPHA_DEG, 50.0, 0.0, 1.0, 1.0, 1.0)
    for value, expected in zip(windy[:3], still[:3]):
        np.testing.assert_array_equal(value, expected)
    np.testing.assert_allclose(windy[3], still[3] + 50.0, rtol=1e-15)


def test_wind_shear_adds_the_inertial_terms():
    """With dW/dh = k, Wdot = k hdot; Vdot gains -Wdot cos(gamma), gammadot +Wdot sin(gamma)/V."""
    shear_per_s = 0.004
    still = time_rates(VELOCITY_FPS, GAMMA_RAD, ALTITUDE_FT, ALPHA_DEG)
    sheared = time_rates(VELOCITY_FPS, GAMMA_RAD, ALTITUDE_FT, ALPHA_DEG, 0.0, shear_per_s, 1.0, 1.0, 1.0)
    wind_rate = shear_per_s * VELOCITY_FPS * np.sin(GAMMA_RAD)
    np.testing.assert_allclose(sheared[0], still[0] - wind_rate * np.cos(GAMMA_RAD), rtol=1e-12)
    np.testing.assert_allclose(sheared[1], still[1] + wind_rate * np.sin(GAMMA_RAD) / VELOCITY_FPS, rtol=1e-12)


def test_scale_factors_scale_lift_drag_and_density():
    lift, drag = aerodynamic_forces(VELOCITY_FPS, ALTITUDE_FT, ALPHA_DEG)
    scaled_lift, scaled_drag = aerodynamic_forces(VELOCITY_FPS, ALTITUDE_FT, ALPHA_DEG, 1.1, 0.8, 1.0)
    np.testing.assert_allclose(scaled_lift, 1.1 * lift, rtol=1e-15)
    np.testing.assert_allclose(scaled_drag, 0.8 * drag, rtol=1e-15)
    dense_lift, dense_drag = aerodynamic_forces(VELOCITY_FPS, ALTITUDE_FT, ALPHA_DEG, 1.0, 1.0, 1.05)
    np.testing.assert_allclose(dense_lift, 1.05 * lift, rtol=1e-14)  # Mach unchanged: only qbar scales
    np.testing.assert_allclose(dense_drag, 1.05 * drag, rtol=1e-14)
    velocity_rate, gamma_rate, _, _ = time_rates(VELOCITY_FPS, GAMMA_RAD, ALTITUDE_FT, ALPHA_DEG, 0.0, 0.0, 1.1, 0.8, 1.0)
    np.testing.assert_allclose(velocity_rate, -0.8 * drag / MASS_SLUG - G_FPS2 * np.sin(GAMMA_RAD), rtol=RTOL)
    np.testing.assert_allclose(
        gamma_rate, 1.1 * lift / (MASS_SLUG * VELOCITY_FPS) - G_FPS2 / VELOCITY_FPS * np.cos(GAMMA_RAD), rtol=RTOL)


# Lift, drag and density factors and a sheared headwind W(h) = W0 + k h, as the guidance may estimate them.
MODEL = dict(lift_scale=0.95, drag_scale=1.07, density_scale=0.9, tailwind_fps=-40.0, tailwind_shear_per_s=-0.0012)


def test_energy_rates_with_wind_and_scale_factors_are_time_rates_over_the_air_relative_energy_rate():
    """With the model's factors and wind, dX/de = Xdot / edot where edot = hdot + V Vdot / g is the
    rate of the air-relative energy height (the one the truth vehicle's flight ends at)."""
    energy = ALTITUDE_FT + VELOCITY_FPS**2 / (2.0 * G_FPS2)
    wind_fps = MODEL["tailwind_fps"] + MODEL["tailwind_shear_per_s"] * ALTITUDE_FT
    velocity_rate, gamma_rate, altitude_rate, range_rate = time_rates(
        VELOCITY_FPS, GAMMA_RAD, ALTITUDE_FT, ALPHA_DEG, wind_fps,
        MODEL["tailwind_shear_per_s"], MODEL["lift_scale"], MODEL["drag_scale"], MODEL["density_scale"])
    energy_rate = altitude_rate + VELOCITY_FPS * velocity_rate / G_FPS2
    rates = energy_rates(energy, VELOCITY_FPS, GAMMA_RAD, ALPHA_DEG, **MODEL)
    for value, time_rate in zip(rates, (velocity_rate, gamma_rate, range_rate, np.ones_like(energy))):
        np.testing.assert_allclose(value, time_rate / energy_rate, rtol=1e-10)


@pytest.mark.parametrize("index", range(VELOCITY_FPS.size))
def test_energy_rate_partials_are_central_differences(index):
    """energy_rates_point's partial derivatives (V at fixed e and alpha, gamma, alpha), which the
    predictor's exact gradients are built from, against central differences of its rates."""
    energy = float(ALTITUDE_FT[index] + VELOCITY_FPS[index] ** 2 / (2.0 * G_FPS2))
    state = [float(VELOCITY_FPS[index]), float(GAMMA_RAD[index]), float(ALPHA_DEG[index])]
    scales = (MODEL["lift_scale"], MODEL["drag_scale"], MODEL["tailwind_fps"], MODEL["tailwind_shear_per_s"])

    def rates(velocity, gamma, alpha):
        return np.array(energy_rates_point(velocity, gamma, alpha, *air_data_point(energy, velocity,
                                                                                   MODEL["density_scale"]), *scales))

    point = rates(*state)
    for argument, step in enumerate((1e-3, 1e-6, 1e-5)):
        plus, minus = list(state), list(state)
        plus[argument] += step
        minus[argument] -= step
        central = (rates(*plus)[:4] - rates(*minus)[:4]) / (2.0 * step)
        np.testing.assert_allclose(point[4 + argument::3], central, rtol=1e-6, atol=1e-14)
