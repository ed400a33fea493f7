"""taem_sim.sim_core without ROS: pacing, lockstep, command hold and backup, the end and its counters;
and taem_sim.sim_settings, the parameter table and its unit conversions both ways.

Flights are short (interface energy ~29.6 km: ~12 s of sim time, ~240 steps) and compared with
the same vehicle flown step by step with ``taem_sim.truth``: the core only decides which command
is held when, so its flight must equal that one exactly.
"""

import math
from dataclasses import replace

import pytest

from taem_sim.case import FlightCase
from taem_sim.dispersions import Dispersions
from taem_sim.parameters import ParameterSpec
from taem_sim.sim_core import LINGER_S, MAX_CATCH_UP_WALL_S, CommandOutcome, EventKind, SimCore
from taem_sim.air_profile import Atmosphere
from taem_sim.sim_settings import (
    CORE_UNITS, PARAMETER_DEFAULTS, PARAMETERS, parameters_of, settings_from, to_core,
)
from taem_sim.stamps import stamp_ns
from taem_sim.truth import EndReason, TruthVehicle, max_ld_law

SHORTER = {"interface_altitude_m": 25000.0, "interface_velocity_mps": 300.0}
OFFSET_DEG = 2.0


def settings(**overrides):
    return settings_from({**PARAMETER_DEFAULTS, **SHORTER, **overrides})


def law(state) -> float:
    return max_ld_law(state) + OFFSET_DEG


def offline(settings_, answer_every_state: bool):
    """The same flight with taem_sim.truth: the law at every published state, or the held initial
    command then the backup after command_timeout_s; (final state, steps without a timely command)."""
    vehicle = TruthVehicle(settings_.case, settings_.dispersions, settings_.step_s, settings_.max_flight_time_s)
    steps_per_state = round(settings_.state_period_s / settings_.step_s)
    untimely = 0
    while vehicle.end_reason is None:
        if answer_every_state and vehicle.steps % steps_per_state == 0:
            vehicle.command(law(vehicle.state))
        elif not answer_every_state and vehicle.state.time_s > settings_.command_timeout_s:
            vehicle.command(max_ld_law(vehicle.state))
            untimely += 1
        vehicle.step()
    return vehicle.state, untimely


def test_lockstep_with_an_answering_law_is_the_offline_flight_and_publishes_every_state_period():
    core = SimCore(settings(lockstep=True))
    result = core.start(now_wall_s=0.0)
    assert result.publish_state and result.state.time_s == 0.0 and core.last_state_stamp_ns == 0
    states = [result.state]
    while core.flight_end is None:
        assert not core.may_step()  # waits for the answer
        assert core.command(law(result.state), core.last_state_stamp_ns).outcome is CommandOutcome.ANSWERED
        assert core.may_step()
        result = core.step_to_next_state(now_wall_s=0.0)
        states.append(result.state)
    final, untimely = offline(core.settings, answer_every_state=True)
    end = core.flight_end
    assert end.final == final and end.reason is EndReason.INTERFACE_ENERGY and untimely == 0
    assert (end.command_timeouts, end.lockstep_timeouts, end.invalid_commands) == (0, 0, 0)
    assert end.steps == core.vehicle.steps and end.case == core.settings.case
    assert [round(s.time_s, 9) for s in states[:-1]] == [round(0.1 * k, 9) for k in range(len(states) - 1)]
    assert result.flight_end is end and any(e.kind is EventKind.FLIGHT_END for e in result.events)


def test_without_commands_the_backup_flies_after_the_command_timeout_and_every_such_step_counts():
    core = SimCore(settings())
    core.start(0.0)
    results = []
    while core.flight_end is None:
        results.append(core.step(0.0))
    final, untimely = offline(core.settings, answer_every_state=False)
    assert core.flight_end.final == final and core.flight_end.command_timeouts == untimely > 0
    kinds = [e.kind for r in results for e in r.events]
    assert kinds.count(EventKind.BACKUP_ON) == 1 and kinds[-1] is EventKind.FLIGHT_END


def test_a_command_after_the_backup_takes_over_again():
    core = SimCore(settings(command_timeout_s=0.2))
    core.start(0.0)
    for _ in range(10):  # 0.5 s: on the backup since 0.25 s
        core.step(0.0)
    timeouts = core.counters.command_timeouts
    result = core.command(12.0, core.last_state_stamp_ns)
    assert result.outcome is CommandOutcome.HELD and [e.kind for e in result.events] == [EventKind.BACKUP_OFF]
    core.step(0.0)
    assert core.vehicle.alpha_command_deg == 12.0 and core.counters.command_timeouts == timeouts


def test_invalid_and_out_of_order_commands_are_ignored_and_the_held_one_stays():
    core = SimCore(settings(lockstep=True))
    core.start(0.0)
    assert core.command(10.0, 0).outcome is CommandOutcome.ANSWERED
    core.step_to_next_state(0.0)
    stamp = core.last_state_stamp_ns
    nan = core.command(math.nan, stamp)
    assert nan.outcome is CommandOutcome.INVALID and nan.events[0].kind is EventKind.INVALID_COMMAND
    assert core.vehicle.alpha_command_deg == 10.0 and not core.may_step()
    assert core.command(11.0, stamp).outcome is CommandOutcome.ANSWERED
    assert core.command(12.0, stamp - 1).outcome is CommandOutcome.OUT_OF_ORDER  # older than the one held
    assert core.vehicle.alpha_command_deg == 11.0
    while core.flight_end is None:
        core.command(11.0, core.last_state_stamp_ns)
        core.step_to_next_state(0.0)
    assert core.flight_end.invalid_commands == 1


def test_a_missed_lockstep_answer_times_out_and_its_steps_count():
    core = SimCore(settings(lockstep=True, lockstep_timeout_s=0.5))
    core.start(now_wall_s=100.0)
    assert core.tick(100.5, 0.5) == () and not core.may_step()  # not yet: the limit itself still waits
    events = core.tick(100.51, 0.01)
    assert [e.kind for e in events] == [EventKind.LOCKSTEP_TIMEOUT] and core.may_step()
    result = core.step_to_next_state(100.51)  # two steps with the held command, both counted
    assert result.state.time_s == pytest.approx(0.1)
    assert core.counters.command_timeouts == 2 and core.counters.lockstep_timeouts == 1
    assert core.command(5.0, core.last_state_stamp_ns).outcome is CommandOutcome.ANSWERED
    core.step(100.6)
    assert core.counters.command_timeouts == 2  # the next state's answer came: no longer counted


def test_real_time_pacing_owes_sim_time_by_the_wall_clock_and_catches_up_only_so_far():
    core = SimCore(settings(real_time_factor=2.0))
    core.start(0.0)
    core.tick(0.02, 0.02)  # 0.04 s of sim time owed: less than a step
    assert not core.may_step()
    core.tick(0.04, 0.02)
    steps = 0
    while core.may_step():
        core.step(0.04)
        steps += 1
    assert steps == 1
    core.tick(10.0, 9.96)  # far behind: catch up at most MAX_CATCH_UP_WALL_S of wall time (+ a step)
    steps = 0
    while core.may_step():
        core.step(10.0)
        steps += 1
    assert steps == round((2.0 * MAX_CATCH_UP_WALL_S + 0.05) / 0.05) == 5  # 2 x 0.1 s of wall time + a step


def test_paused_stands_still_and_the_start_waits_for_subscribers_and_a_lockstep_listener():
    core = SimCore(settings(start_subscribers=2))
    assert not core.ready_to_start(1, 1.0) and core.ready_to_start(2, 0.01)
    lockstep = SimCore(settings(lockstep=True, lockstep_timeout_s=0.5))
    assert not lockstep.ready_to_start(0, 0.3) and not lockstep.ready_to_start(0, 0.2)
    assert lockstep.ready_to_start(0, 0.01) and lockstep.ready_to_start(1, 0.0)
    core.start(0.0)
    core.update_settings(settings(start_subscribers=2, paused=True))
    assert core.idle and core.tick(1.0, 1.0) == () and not core.may_step()
    core.update_settings(settings(start_subscribers=2))
    core.tick(1.01, 0.01)
    assert not core.may_step()  # the pause owed nothing


def test_a_new_state_rate_counts_from_now_and_the_exit_waits_for_the_linger():
    core = SimCore(settings(exit_on_finish=True))
    core.start(0.0)
    assert not core.step(0.0).publish_state and core.state.time_s == pytest.approx(0.05)
    core.update_settings(settings(exit_on_finish=True, state_rate_hz=2.0))
    times = []
    while core.flight_end is None:
        result = core.step(50.0)
        if result.publish_state and result.flight_end is None:
            times.append(result.state.time_s)
    assert times[:2] == pytest.approx([0.55, 1.05])
    assert not core.exit_due(50.0 + LINGER_S - 0.01) and core.exit_due(50.0 + LINGER_S)


def test_stamps_identify_states_exactly():
    assert stamp_ns(0.1 * 3) == 300_000_000 and stamp_ns(819.95) == 819_950_000_000


# -- the parameter table ----------------------------------------------------------------------

def test_the_core_units_convert_both_ways():
    case = FlightCase(1400.0, 65000.0, -5.0, 520.0, 11000.0)
    dispersions = Dispersions(tailwind_fps=-50.0, tailwind_shear_per_s=0.001, wind_noise_sigma_fps=20.0,
                              wind_noise_correlation_ft=3000.0, lift_scale=0.95, drag_scale=1.05,
                              density_scale=0.98, alpha_time_constant_s=0.3, alpha_rate_limit_deg_s=5.0, seed=7,
                              atmosphere=Atmosphere("msis", latitude_deg=34.9, longitude_deg=-117.9,
                                                    time_utc="2026-01-15T12:00"),
                              density_perturbation_sigma=0.02, temperature_perturbation_sigma_k=3.0,
                              perturbation_correlation_ft=12_000.0, jet_peak_tailwind_fps=-140.0,
                              jet_altitude_ft=33_000.0, jet_thickness_ft=5_000.0)
    values = {**PARAMETER_DEFAULTS, **parameters_of(case, dispersions)}
    assert set(values) == set(PARAMETER_DEFAULTS)
    back = settings_from(values)
    assert vars(back.case) == pytest.approx(vars(case), rel=1e-14)
    assert back.dispersions.atmosphere == dispersions.atmosphere
    numbers = {name: value for name, value in vars(dispersions).items() if name != "atmosphere"}
    assert {name: getattr(back.dispersions, name) for name in numbers} == pytest.approx(numbers, rel=1e-14)
    assert values["tailwind_mps"] == -50.0 * 0.3048 and values["random_seed"] == 7
    assert vars(settings_from(PARAMETER_DEFAULTS).case) == pytest.approx(vars(FlightCase()), rel=1e-15)
    assert "lift_scale" not in CORE_UNITS and to_core("lift_scale", 2) == 2
    assert to_core("initial_altitude_m", 3048.0) == pytest.approx(10000.0)


def test_a_value_converted_to_si_meets_its_bound_exactly():
    # The largest velocity of the envelope, 3000 ft/s, is allowed as a parameter too.
    assert PARAMETERS[0].problem(3000.0 * CORE_UNITS["initial_velocity_mps"].to_si) is None


def test_a_spec_in_another_unit_says_what_it_allows_there():
    tailwind = next(spec for spec in PARAMETERS if spec.name == "tailwind_mps")
    headwind = tailwind.in_unit("--headwind-fps", "ft/s", -CORE_UNITS["tailwind_mps"].to_core)
    assert headwind.allowed == "[-492.1259843, 492.1259843] ft/s"
    assert "--headwind-fps = 600.0 ft/s is outside the allowed range" in headwind.problem(600.0)


def test_in_unit_keeps_the_kind_of_a_spec():
    spec = ParameterSpec("n", 17, "", "count", 2, 65)
    assert replace(spec, name="--nodes") == spec.in_unit("--nodes", "", 1.0)
    with pytest.raises(ValueError, match="open lower bound"):
        ParameterSpec("x", 1.0, "s", "", low=0.0, high=1.0, low_open=True).in_unit("y", "s", -1.0)
