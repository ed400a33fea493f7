"""Interface targeting: the state mode's optimum (altitude and velocity met at the interface energy),
its range cost, the flight-path-angle window, and convergence from states the guidance meets."""

import numpy as np
import pytest

from taem_guidance.guidance import InterfaceMode, VehicleSample, default_settings
from taem_guidance.optimize import OptimizerOptions, TerminalConstraints, optimize_case, optimize_range
from taem_sim.case import FlightCase
from taem_sim.dispersions import Dispersions
from taem_sim.aero import max_ld_alpha_deg
from taem_sim.truth import TruthVehicle

CASE = FlightCase()
STATE = TerminalConstraints(altitude_ft=CASE.final_altitude_ft)


def test_state_mode_optimum_meets_the_interface_for_a_stated_range_cost():
    free = optimize_case(CASE)
    state = optimize_case(CASE, OptimizerOptions(terminal=STATE))
    assert state.converged
    assert state.final_altitude_ft == pytest.approx(CASE.final_altitude_ft, abs=1.0)
    assert state.final_velocity_fps == pytest.approx(CASE.final_velocity_fps, abs=0.1)
    # The figure: 521,423 ft, 0.64 % below the free optimum.
    assert state.range_ft == pytest.approx(521423.0, abs=5.0)
    assert 1.0 - state.range_ft / free.range_ft == pytest.approx(0.0064, abs=0.0002)


def test_state_modes_default_window_costs_the_nominal_optimum_nothing():
    """The open-loop state-mode optimum ends at -16.25 deg, inside -15 +- 5 deg: the window only
    binds where a receding-horizon plan would dive harder into the interface."""
    state = optimize_case(CASE, OptimizerOptions(terminal=STATE))
    windowed = optimize_case(CASE, default_settings().optimizer_options)
    assert windowed.converged
    assert windowed.range_ft == pytest.approx(state.range_ft, abs=1.0)
    assert -20.0 < np.degrees(windowed.final_flight_path_angle_rad) < -10.0


def test_a_flight_path_angle_window_is_met_as_inequalities():
    window = TerminalConstraints(altitude_ft=CASE.final_altitude_ft, flight_path_angle_deg=-7.0,
                                 flight_path_angle_tolerance_deg=2.0)
    result = optimize_case(CASE, OptimizerOptions(terminal=window))
    assert result.converged
    assert -9.0 - 1e-3 <= np.degrees(result.final_flight_path_angle_rad) <= -5.0 + 1e-3
    assert result.final_altitude_ft == pytest.approx(CASE.final_altitude_ft, abs=1.0)
    with pytest.raises(ValueError, match="flight_path_angle_tolerance_deg must be >= 0"):
        TerminalConstraints(flight_path_angle_deg=-7.0, flight_path_angle_tolerance_deg=-1.0)


def test_default_guidance_targets_the_interface_state():
    settings = default_settings()
    assert settings.interface_mode is InterfaceMode.STATE
    terminal = settings.optimizer_options.terminal
    assert terminal.altitude_ft == pytest.approx(10000.0) and terminal.velocity_fps is None
    # In state mode's own window unless told otherwise.
    assert terminal.flight_path_angle_deg == pytest.approx(-15.0)
    assert terminal.flight_path_angle_tolerance_deg == pytest.approx(5.0)


@pytest.mark.parametrize("dispersions", [
    Dispersions(tailwind_fps=-100.0, lift_scale=0.9, drag_scale=1.1, density_scale=0.9),
    Dispersions(tailwind_fps=80.0, lift_scale=1.1, drag_scale=0.9, density_scale=1.1),
], ids=["headwind-low-ld", "tailwind-high-ld"])
def test_state_mode_converges_from_states_of_dispersed_flights(dispersions):
    """Receding-horizon solves from where a dispersed max-L/D flight actually is (the guidance's
    situation after drifting), down to 3,000 ft of energy above the interface."""
    vehicle = TruthVehicle(CASE, dispersions)
    final_energy_ft = CASE.final_energy_ft
    starts = []
    next_time_s = 0.0
    while vehicle.end_reason is None:
        state = vehicle.state
        if state.time_s >= next_time_s and state.energy_height_ft - final_energy_ft > 3000.0:
            starts.append(state)
            next_time_s += 120.0
        vehicle.command(float(max_ld_alpha_deg(state.mach)))
        vehicle.step()
    assert len(starts) >= 4
    for state in starts:
        sample = VehicleSample(0, state.velocity_fps, state.flight_path_angle_rad, state.altitude_ft,
                               state.range_ft, state.time_s)
        result = optimize_range(sample.energy_ft, sample.predictor_state, final_energy_ft,
                                OptimizerOptions(terminal=STATE, time_limit_s=120.0))
        assert result.converged, (state.time_s, result.message)
        assert result.final_altitude_ft == pytest.approx(CASE.final_altitude_ft, abs=1.0)
