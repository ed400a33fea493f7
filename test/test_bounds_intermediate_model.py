"""taem_guidance.prediction.intermediate_model: the seed's intermediate vehicle model of the X-34 (level-flight drag,
flight-path angle as the control) and its maximum-range path, checked against independent
computations: the lift balance through the aerodynamic model itself, the gradient against finite
differences, and the path flown in time with solve_ivp.
"""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from taem_guidance.prediction.intermediate_model import (
    Aerodynamics, _Transcription, ceilings_ft, energy_state_path, level_flight_alpha_deg, level_flight_lift_to_drag,
    solve,
)
from taem_sim.aero import drag_polar_coefficients, polynomial_coefficients
from taem_sim.case import FlightCase
from taem_sim.constants import ALPHA_MAX_DEG, GRAVITY_FPS2, WEIGHT_LBF, WING_AREA_FT2
from taem_sim.dynamics import flight_condition, time_rates

CASE = FlightCase()


@pytest.fixture(scope="module")
def optimum():
    return solve(CASE, 64)


@pytest.fixture(scope="module")
def polar_optimum():
    return solve(CASE, 64, Aerodynamics.DRAG_POLAR)


def test_level_flight_alpha_makes_lift_equal_the_weight():
    energy = np.full(5, 60000.0)
    altitude = np.array([20000.0, 35000.0, 45000.0, 50000.0, 55000.0])
    velocity = np.sqrt(2.0 * GRAVITY_FPS2 * (energy - altitude))
    mach, qbar, _, _ = flight_condition(velocity, altitude)
    for aerodynamics in Aerodynamics:
        alpha = level_flight_alpha_deg(energy, altitude, aerodynamics)
        if aerodynamics is Aerodynamics.MACH_DEPENDENT:
            lift, drag = polynomial_coefficients(alpha, mach)
        else:
            lift, drag = drag_polar_coefficients(alpha)
        # Lift = weight to 1e-9 lbf-relative; a = L / D with that drag.
        np.testing.assert_allclose(qbar * WING_AREA_FT2 * lift, WEIGHT_LBF, rtol=1e-9)
        np.testing.assert_allclose(level_flight_lift_to_drag(energy, altitude, aerodynamics), lift / drag, rtol=1e-12)


def test_ceiling_is_where_level_flight_needs_the_largest_alpha_of_the_data():
    energies = np.array([20000.0, 60000.0, CASE.initial_energy_ft])
    tops = ceilings_ft(energies)
    np.testing.assert_allclose(level_flight_alpha_deg(energies, tops), ALPHA_MAX_DEG, atol=1e-4)
    assert np.all(level_flight_alpha_deg(energies, tops - 100.0) < ALPHA_MAX_DEG)


def test_range_gradient_matches_finite_differences(optimum):
    problem = _Transcription(optimum.energy_ft, CASE.altitude_ft, Aerodynamics.DRAG_POLAR)
    rng = np.random.default_rng(1)
    x = optimum.altitude_ft[:-1] / 1000.0 + rng.uniform(-0.3, 0.3, optimum.energy_ft.size - 1)
    step = 1e-5
    numeric = np.array([(problem.range_ft(x + step * unit) - problem.range_ft(x - step * unit)) / (2.0 * step)
                        for unit in np.eye(x.size)])
    # ft per kft of node altitude; the central difference is good to ~1e-6 of the largest entry.
    np.testing.assert_allclose(problem.range_gradient(x), numeric, atol=1e-5 * np.max(np.abs(numeric)))


def test_optimum_range_time_and_path_angles(optimum):
    # Measured (taem bounds --segments 64): 524,677.3 ft, 812.5 s; 128 and 256 segments agree within 1 ft.
    assert optimum.converged
    assert optimum.range_ft == pytest.approx(524_677.3, abs=5.0)
    assert optimum.flight_time_s == pytest.approx(812.5, abs=1.0)
    # gamma is the control: it jumps from the case's -7.56 deg into a climb towards the locus, and
    # levels off towards the free end (gamma(e_f) = 0 in the limit; -5.9 deg on 64 segments).
    assert optimum.initial_flight_path_angle_rad * 180.0 / math.pi == pytest.approx(20.1, abs=1.0)
    assert -8.0 < optimum.final_flight_path_angle_rad * 180.0 / math.pi < 0.0


def test_energy_state_range_bounds_the_intermediate_model(optimum):
    # sqrt(a^2 - u^2) <= a <= max_h a: 530,040.6 ft on 65 energies, 530,058 ft on 257.
    assert optimum.locus.range_ft == pytest.approx(530_040.6, abs=5.0)
    assert optimum.locus.range_ft > optimum.range_ft
    fine = energy_state_path(CASE.initial_energy_ft, CASE.final_energy_ft, 257)
    assert fine.range_ft == pytest.approx(optimum.locus.range_ft, abs=50.0)


def test_interior_arc_is_the_level_flight_max_ld_locus(optimum, polar_optimum):
    # Mach-dependent aerodynamics: on the locus (within 500 ft) from the interface energy to 82,353 ft
    # (75 % of the energy span), the initial transient above it.
    low, high, deviation = optimum.interior_arc()
    span = CASE.initial_energy_ft - CASE.final_energy_ft
    assert low == pytest.approx(CASE.final_energy_ft)
    assert (high - low) / span >= 0.70
    assert deviation <= 500.0
    # The seed's picture with a smooth drag polar: on the locus over 97 % of the span.
    low, high, _ = polar_optimum.interior_arc()
    assert (high - low) / span >= 0.95


def test_discrete_optimum_meets_the_seeds_euler_lagrange_equation(optimum, polar_optimum):
    # Eq. 19 in energy form at the smooth nodes; the drag polar has no kinks at all.
    assert optimum.euler_lagrange_residual < 0.01
    assert polar_optimum.euler_lagrange_residual < 1e-3
    assert polar_optimum.kinked_nodes == 0
    assert polar_optimum.range_ft == pytest.approx(596_506.0, abs=5.0)


def test_path_flown_in_time_gives_the_same_range_and_time(optimum):
    # Independent of the energy-domain transcription: the point-mass Vdot, hdot and Rdot of
    # taem_sim.dynamics with the level-flight alpha (so L = W, D = level-flight drag) and the
    # solution's gamma, constant on each energy segment, integrated in time segment by segment.
    state, elapsed_s = [CASE.velocity_fps, CASE.altitude_ft, 0.0], 0.0
    for segment in range(optimum.energy_ft.size - 2, -1, -1):
        gamma = optimum.flight_path_angle_rad[segment]
        target_ft = optimum.energy_ft[segment]

        def rates(_, y, gamma=gamma):
            velocity, altitude = np.array([y[0]]), np.array([y[1]])
            alpha = level_flight_alpha_deg(altitude + velocity ** 2 / (2.0 * GRAVITY_FPS2), altitude)
            velocity_rate, _, altitude_rate, range_rate = time_rates(velocity, np.array([gamma]), altitude, alpha)
            return [velocity_rate[0], altitude_rate[0], range_rate[0]]

        def reached(_, y, target_ft=target_ft):
            return y[1] + y[0] ** 2 / (2.0 * GRAVITY_FPS2) - target_ft

        reached.terminal = True
        flown = solve_ivp(rates, (0.0, 600.0), state, events=reached, rtol=1e-8, atol=1e-6)
        state, elapsed_s = flown.y[:, -1], elapsed_s + flown.t[-1]
    # The transcription takes h linear on a segment with a at its midpoint; flown, h is not quite
    # linear: measured -149 ft (0.03 %) and +0.30 s on 64 segments.
    assert state[2] == pytest.approx(optimum.range_ft, abs=250.0)
    assert elapsed_s == pytest.approx(optimum.flight_time_s, abs=0.5)


def test_refuses_bad_segment_counts():
    for segments in (3, 5, True, 64.0):
        with pytest.raises(ValueError, match="segments"):
            solve(CASE, segments)
