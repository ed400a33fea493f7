"""taem_sim.truth: the time-domain truth vehicle against the energy-domain predictor, its
termination, command handling and the effect of each dispersion."""

import math

import numpy as np
import pytest

from taem_guidance.laws.offline import fly as predict
from taem_sim.case import FlightCase
from taem_sim.constants import ALPHA_MAX_DEG, ALPHA_MIN_DEG
from taem_sim.dispersions import Dispersions
from taem_sim.dynamics import flight_condition
from taem_sim.truth import EndReason, TruthVehicle, fly, max_ld_law

# The energy-domain predictor (RK4, 500 ft energy steps) and the time-domain truth (RK4, alpha
# held over each step) fly the same equations; with max L/D commanded every step they differ by
# ~2 ft (3e-6) at 0.05-0.1 s steps (the predictor's own step error is ~1 ft). 2e-5 leaves margin
# while catching any real modelling difference (a 1 % lift error moves the range by ~1 %).
RANGE_REL_TOLERANCE = 2e-5
TIME_TOLERANCE_S = 0.05


@pytest.fixture(scope="module")
def predicted():
    return predict(FlightCase(), "max-ld").final()


@pytest.fixture(scope="module")
def nominal_range_ft():
    return fly(TruthVehicle(FlightCase(), step_s=0.1)).range_ft


def _range_ft(dispersions: Dispersions) -> float:
    return fly(TruthVehicle(FlightCase(), dispersions, step_s=0.1)).range_ft


@pytest.mark.parametrize("step_s", [0.05, 0.1])
def test_max_ld_truth_agrees_with_the_energy_height_predictor(predicted, step_s):
    vehicle = TruthVehicle(FlightCase(), step_s=step_s)
    final = fly(vehicle, max_ld_law)
    assert vehicle.end_reason is EndReason.INTERFACE_ENERGY
    assert final.range_ft == pytest.approx(predicted["range_ft"], rel=RANGE_REL_TOLERANCE)
    assert final.time_s == pytest.approx(predicted["time_s"], abs=TIME_TOLERANCE_S)
    assert final.velocity_fps == pytest.approx(predicted["velocity_fps"], abs=0.05)
    assert final.altitude_ft == pytest.approx(predicted["altitude_ft"], abs=0.5)
    assert final.flight_path_angle_rad == pytest.approx(predicted["flight_path_angle_rad"], abs=1e-4)


def test_max_ld_truth_matches_the_thesis_range_and_time():
    final = fly(TruthVehicle(FlightCase(), step_s=0.1))
    assert final.range_ft == pytest.approx(508991.2, rel=2e-5)  # thesis max-L/D, 508,991.2 ft
    assert final.time_s == pytest.approx(782.9, abs=0.05)


def test_flight_ends_exactly_on_the_interface_energy_between_steps():
    case = FlightCase()
    vehicle = TruthVehicle(case, step_s=0.1)
    final = fly(vehicle)
    assert final.energy_height_ft == pytest.approx(case.final_energy_ft, abs=1e-4)
    # the last step was shortened: the end time is not on the 0.1 s grid
    assert 0.0 < final.time_s - 0.1 * (vehicle.steps - 1) < 0.1
    assert abs(final.time_s / 0.1 - round(final.time_s / 0.1)) > 1e-6


def test_flight_ends_on_ground_contact_when_the_interface_is_below_reach():
    vehicle = TruthVehicle(FlightCase(final_velocity_fps=100.0, final_altitude_ft=0.0), step_s=0.1)
    final = fly(vehicle, lambda state: ALPHA_MIN_DEG)  # a dive: the ground comes first
    assert vehicle.end_reason is EndReason.GROUND_CONTACT
    assert final.altitude_ft == pytest.approx(0.0, abs=1e-6)
    assert final.energy_height_ft > 155.0


def test_flight_stops_at_the_time_limit():
    vehicle = TruthVehicle(FlightCase(), step_s=0.1, max_flight_time_s=10.0)
    final = fly(vehicle)
    assert vehicle.end_reason is EndReason.TIME_LIMIT
    assert final.time_s == pytest.approx(10.0)
    with pytest.raises(RuntimeError, match="the flight has ended"):
        vehicle.step()


def test_derived_state_uses_the_dispersed_density():
    vehicle = TruthVehicle(FlightCase(), Dispersions(density_scale=0.9))
    state = vehicle.state
    mach, nominal_qbar_psf, _, _ = flight_condition(state.velocity_fps, state.altitude_ft)
    assert state.dynamic_pressure_psf == pytest.approx(0.9 * nominal_qbar_psf)
    assert state.mach == pytest.approx(mach)
    assert state.energy_height_ft == pytest.approx(FlightCase().initial_energy_ft)


def test_commands_are_limited_and_non_finite_commands_are_refused():
    vehicle = TruthVehicle(FlightCase())
    assert vehicle.command(40.0) and vehicle.alpha_command_deg == ALPHA_MAX_DEG
    assert vehicle.command(-30.0) and vehicle.alpha_command_deg == ALPHA_MIN_DEG
    assert vehicle.command(7.5) and vehicle.alpha_command_deg == 7.5
    for bad in (math.nan, math.inf, -math.inf):
        assert not vehicle.command(bad)
        assert vehicle.alpha_command_deg == 7.5


def test_initial_command_and_alpha_are_max_ld():
    vehicle = TruthVehicle(FlightCase())
    assert vehicle.state.alpha_deg == pytest.approx(max_ld_law(vehicle.state))
    assert vehicle.alpha_command_deg == vehicle.state.alpha_deg


def _alpha_after_step_command(dispersions: Dispersions, elapsed_s: float, step_s: float = 0.05) -> tuple:
    vehicle = TruthVehicle(FlightCase(), dispersions, step_s=step_s)
    start = vehicle.state.alpha_deg
    vehicle.command(start + 5.0)
    for _ in range(round(elapsed_s / step_s)):
        vehicle.step()
    return start, vehicle.state.alpha_deg


def test_alpha_lag_gives_a_first_order_step_response_in_flight():
    start, alpha = _alpha_after_step_command(Dispersions(alpha_time_constant_s=1.0), 1.0)
    assert alpha - start == pytest.approx(5.0 * (1 - math.exp(-1.0)), rel=1e-9)


def test_alpha_rate_limit_ramps_the_flown_alpha_in_flight():
    start, alpha = _alpha_after_step_command(Dispersions(alpha_rate_limit_deg_s=2.0), 1.0)
    assert alpha - start == pytest.approx(2.0, rel=1e-9)
    start, alpha = _alpha_after_step_command(Dispersions(alpha_rate_limit_deg_s=2.0), 3.0)
    assert alpha - start == pytest.approx(5.0)


def test_without_alpha_dynamics_the_command_is_flown_at_once():
    start, alpha = _alpha_after_step_command(Dispersions(), 0.05)
    assert alpha - start == pytest.approx(5.0)


def test_headwind_reduces_range_and_tailwind_increases_it(nominal_range_ft):
    # A constant wind moves the ground track by W t and changes nothing else: ~50 ft/s x 783 s.
    assert _range_ft(Dispersions(tailwind_fps=-50.0)) == pytest.approx(nominal_range_ft - 50.0 * 782.9, rel=1e-4)
    assert _range_ft(Dispersions(tailwind_fps=50.0)) == pytest.approx(nominal_range_ft + 50.0 * 782.9, rel=1e-4)


def test_headwind_growing_with_altitude_reduces_range(nominal_range_ft):
    assert _range_ft(Dispersions(tailwind_shear_per_s=-0.001)) < nominal_range_ft - 10000.0


def test_lift_five_percent_low_reduces_range(nominal_range_ft):
    assert _range_ft(Dispersions(lift_scale=0.95)) < 0.96 * nominal_range_ft


def test_drag_five_percent_high_reduces_range(nominal_range_ft):
    assert _range_ft(Dispersions(drag_scale=1.05)) < 0.97 * nominal_range_ft


def test_wind_noise_flights_are_reproducible_with_the_seed(nominal_range_ft):
    first = _range_ft(Dispersions(wind_noise_sigma_fps=30.0, seed=7))
    assert _range_ft(Dispersions(wind_noise_sigma_fps=30.0, seed=7)) == first
    assert _range_ft(Dispersions(wind_noise_sigma_fps=30.0, seed=8)) != first
    assert first != nominal_range_ft


@pytest.mark.parametrize("kwargs, message", [
    ({"step_s": 0.0}, "step_s must be a finite number > 0 s"),
    ({"step_s": math.nan}, "step_s must be a finite number > 0 s"),
    ({"max_flight_time_s": -1.0}, "max_flight_time_s must be a finite number > 0 s"),
])
def test_invalid_vehicle_settings_are_refused(kwargs, message):
    with pytest.raises(ValueError, match=message):
        TruthVehicle(FlightCase(), **kwargs)


def test_the_hand_over_rate_is_the_least_squares_slope_of_gamma_over_the_last_second():
    from taem_sim.handover import flight_path_angle_rate_deg_s

    time_s = np.arange(0.0, 10.01, 0.1)
    gamma_deg = np.where(time_s < 9.0, -8.0, -8.0 + 0.5 * (time_s - 9.0))  # a pull-up in the last second
    assert flight_path_angle_rate_deg_s(time_s, gamma_deg) == pytest.approx(0.5)
    assert flight_path_angle_rate_deg_s(time_s, gamma_deg, span_s=10.0) < 0.1  # the whole flight: mostly level
    # States sparser than the span: the last two.
    assert flight_path_angle_rate_deg_s(np.array([0.0, 5.0]), np.array([-8.0, -7.0])) == pytest.approx(0.2)
    assert math.isnan(flight_path_angle_rate_deg_s(np.array([1.0]), np.array([-8.0])))


def test_held_steps_in_one_compiled_call_are_the_python_steps_to_the_bit():
    """``fly_held``: the held command's steps up to a time, short of the step that ends the flight and while the
    hold is valid, are ``step``'s, state for state."""
    dispersions = Dispersions(tailwind_fps=30.0, wind_noise_sigma_fps=8.0, lift_scale=0.97, alpha_time_constant_s=0.3,
                              alpha_rate_limit_deg_s=6.0)
    stepped, held = TruthVehicle(FlightCase(), dispersions), TruthVehicle(FlightCase(), dispersions)
    for vehicle in (stepped, held):
        vehicle.command(9.0, -20.0)
    while stepped.state.time_s < 30.0:
        stepped.step()
    assert held.fly_held(30.0, 0.0, math.inf) == stepped.steps
    assert held.state == stepped.state and held.steps == stepped.steps
    # A hold that has lapsed flies nothing (the simulator decides the next step), nor does a flight at its end.
    assert held.fly_held(60.0, 0.0, 29.0) == 0
    fly(held)
    assert held.end_reason is EndReason.INTERFACE_ENERGY and held.fly_held(math.inf, 0.0, math.inf) == 0
