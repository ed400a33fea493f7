"""Closed loop with real processes: sim_node and guidance_node in lockstep, faster than real time.

Each flight is compared with the simulator flying alone (its max-L/D backup, same dispersions)
and, for the nominal case, with the open-loop 17-node optimum from the initial state
(thesis: +3.10 % over max L/D, ~524,800 ft). The measured numbers are printed (``pytest -s``)
and recorded as junit properties.
"""

import time
from collections import Counter

import numpy as np
import pytest
from taem_msgs.msg import AlphaCommand, FlightSummary

from guidance_probe import start_guidance, start_sim, stop, unsafe_commands
from taem_guidance.prediction.optimize import optimize_range
from taem_sim.case import FlightCase
from taem_sim.constants import FT_TO_M, M_TO_FT

CASE = FlightCase()
REPLAN_PERIOD_S = 60.0
# thesis-style dispersion: 50 ft/s headwind, 5 % less lift
HEADWIND = ("tailwind_mps:=-15.24", "lift_scale:=0.95")


def fly_closed_loop(ros_env, probe, log_dir, *sim_parameters, guidance_parameters: tuple[str, ...] = ()):
    """Guidance first, then the simulator in lockstep; the summary and the flight's wall time."""
    start_guidance(ros_env, log_dir, *guidance_parameters)
    assert probe.wait_for_guidance(), "guidance_node did not come up"
    count = len(probe.summaries) + 1
    started = time.monotonic()
    sim = start_sim(ros_env, log_dir, *sim_parameters)
    summary = probe.wait_for_summary(count)
    wall_s = time.monotonic() - started
    stop(sim)
    return summary, wall_s


def report(record_property, **values):
    for name, value in values.items():
        record_property(name, value)
    print(" ".join(f"{name}={value:.6g}" if isinstance(value, float) else f"{name}={value}"
                   for name, value in values.items()))


def assert_reached_interface(summary: FlightSummary):
    assert summary.end_reason == FlightSummary.END_INTERFACE_ENERGY
    assert summary.final_energy_height == pytest.approx(summary.target_energy_height, abs=0.5)


@pytest.mark.ros
@pytest.mark.slow
@pytest.mark.timeout(400)
def test_nominal_lockstep_flight_nearly_reaches_the_optimum_and_beats_max_ld(ros_env, probe, tmp_path,
                                                                             record_property):
    max_ld = probe.fly_alone(ros_env, tmp_path)
    assert_reached_interface(max_ld)
    # The thesis's problem (the interface energy only), against its open-loop optimum.
    summary, wall_s = fly_closed_loop(ros_env, probe, tmp_path, guidance_parameters=("interface_mode:=energy",))
    optimum = optimize_range(CASE.initial_energy_ft, np.array([CASE.velocity_fps, CASE.flight_path_angle_rad, 0, 0]),
                             CASE.final_energy_ft)
    range_ft = summary.range * M_TO_FT
    sources = Counter(c.source for c in probe.commands)
    report(record_property, range_ft=range_ft, optimum_ft=optimum.range_ft, max_ld_ft=max_ld.range * M_TO_FT,
           percent_of_optimum=100 * range_ft / optimum.range_ft,
           percent_over_max_ld=100 * (summary.range / max_ld.range - 1), plans=len(probe.plans),
           flight_time_s=summary.flight_time, wall_s=wall_s, command_timeouts=summary.command_timeouts,
           plan_commands=sources[AlphaCommand.SOURCE_OPTIMAL_PLAN], max_ld_commands=sources[AlphaCommand.SOURCE_MAX_LD])

    assert_reached_interface(summary)
    assert optimum.converged and optimum.range_ft > 524_000.0
    assert summary.range >= 0.995 * optimum.range_ft * FT_TO_M
    assert summary.range >= 1.025 * max_ld.range
    # One plan per replan period of flight (the first at t = 0), give or take a few; fewer when the
    # machine is loaded: in lockstep sim time runs ~40x the wall clock, so a solve that takes 2 s of
    # wall time (CI once, beside other work) spans more than one replan period of flight.
    expected_plans = summary.flight_time / REPLAN_PERIOD_S + 1
    assert expected_plans / 2 <= len(probe.plans) <= expected_plans + 3, (len(probe.plans), expected_plans)
    assert [p.plan_id for p in probe.plans] == list(range(1, len(probe.plans) + 1))
    assert unsafe_commands(probe.commands) == []
    # The plan flies nearly all of the glide (0.95 on a quiet machine; the first plan comes later when
    # the machine is loaded: 0.898 in CI beside a campaign).
    assert sources[AlphaCommand.SOURCE_OPTIMAL_PLAN] > 0.85 * len(probe.commands)
    status = probe.latest_status()
    assert status.plans_accepted == len(probe.plans)
    assert (status.solve_exceptions, status.solve_timeouts, status.invalid_states) == (0, 0, 0)


@pytest.mark.ros
@pytest.mark.slow
@pytest.mark.timeout(400)
def test_headwind_and_lift_loss_flight_ends_at_the_interface_beating_max_ld(ros_env, probe, tmp_path,
                                                                            record_property):
    max_ld = probe.fly_alone(ros_env, tmp_path, *HEADWIND)
    assert_reached_interface(max_ld)
    summary, wall_s = fly_closed_loop(ros_env, probe, tmp_path, *HEADWIND)
    report(record_property, range_ft=summary.range * M_TO_FT, max_ld_ft=max_ld.range * M_TO_FT,
           percent_over_max_ld=100 * (summary.range / max_ld.range - 1), plans=len(probe.plans),
           flight_time_s=summary.flight_time, wall_s=wall_s, last_event=probe.latest_status().last_event)

    assert_reached_interface(summary)
    assert summary.range > 1.01 * max_ld.range
    assert unsafe_commands(probe.commands) == []
    # The default interface mode is the state: altitude and velocity met at the interface energy.
    assert abs(summary.final_altitude - summary.target_altitude) * M_TO_FT <= 500.0
    assert abs(summary.final_velocity - summary.target_velocity) * M_TO_FT <= 30.0
