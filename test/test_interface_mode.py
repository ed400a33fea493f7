"""Interface targeting: the state mode's optimum (altitude and velocity met at the interface energy),
its range cost, the flight-path-angle window, and convergence from states the guidance meets."""

import numpy as np
import pytest

from taem_guidance.campaign.flight import fly_closed_loop, final_errors
from taem_guidance.guidance import InterfaceMode, VehicleSample, default_settings
from taem_guidance.prediction.optimize import OptimizerOptions, TerminalConstraints, optimize_case, optimize_range
from taem_sim.aero import max_ld_alpha_deg
from taem_sim.case import FlightCase
from taem_sim.dispersions import Dispersions
from taem_sim.truth import EndReason, TruthVehicle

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


def test_state_modes_default_window_costs_the_open_loop_optimum_a_stated_range():
    """The open-loop state-mode optimum ends at -16.25 deg; in the default window of -8 +- 3 deg it ends
    at the window's steep edge, 7,563 ft (1.45 %) shorter: its 17 nodes are 6,000 ft of energy apart,
    so the last interval's alpha bends the whole last minute. The receding horizon re-places its
    nodes near the interface and loses much less (0.2 % of median gain over 500 dispersed flights,
    docs/robust-guidance.md)."""
    state = optimize_case(CASE, OptimizerOptions(terminal=STATE))
    windowed = optimize_case(CASE, default_settings().optimizer_options)
    assert windowed.converged
    assert np.degrees(state.final_flight_path_angle_rad) == pytest.approx(-16.25, abs=0.01)
    assert np.degrees(windowed.final_flight_path_angle_rad) == pytest.approx(-11.0, abs=1e-3)
    assert windowed.range_ft == pytest.approx(513860.0, abs=5.0)
    assert 1.0 - windowed.range_ft / state.range_ft == pytest.approx(0.0145, abs=0.0002)


def test_the_nominal_closed_loop_keeps_the_open_loop_optimum_of_its_interface_conditions_and_meets_them():
    """The issue's nominal target: state mode >= 99.5 % of the open-loop 17-node optimum with the same
    terminal conditions (the guidance's defaults), in process with the node's decisions (plans 0.5 s
    late, the terminal correction), handing over inside 500 ft and 30 ft/s of the interface state."""
    optimum = optimize_case(CASE, default_settings().optimizer_options)
    flown = fly_closed_loop(CASE)
    assert optimum.converged and flown.end_reason is EndReason.INTERFACE_ENERGY
    assert flown.range_ft >= 0.995 * optimum.range_ft
    errors = final_errors(flown, CASE)
    assert abs(errors["final_altitude_error_ft"]) <= 500.0 and abs(errors["final_velocity_error_fps"]) <= 30.0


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
    assert terminal.flight_path_angle_deg == pytest.approx(-8.0)
    assert terminal.flight_path_angle_tolerance_deg == pytest.approx(3.0)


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
