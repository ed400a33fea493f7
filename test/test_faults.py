"""Faults during lockstep flights of sim_node + guidance_node (real processes).

Invalid states, a stale state (the simulator paused), a solver that raises, one that runs past its
limit, and the guidance process SIGKILLed and restarted mid-flight. Each time the vehicle keeps
getting finite commands within [-6, 21] deg, the flight ends at the A&L-interface energy, and
/taem/guidance_status says what happened.
"""

import math
import signal
import time

import pytest
from taem_msgs.msg import AlphaCommand, FlightSummary

from conftest import alive, solve_process_pids
from guidance_probe import stamp_ns, start_guidance, start_sim, stop, unsafe_commands
from taem_sim.constants import DEG_TO_RAD

pytestmark = [pytest.mark.ros, pytest.mark.slow, pytest.mark.timeout(300)]

# Where each fault is injected: well into the flight (~800 s of sim time), with plans active.
FAULT_TIME_S = 200.0
GAMMA_RAD = -5.0 * DEG_TO_RAD


def start_flight(ros_env, probe, log_dir, *guidance_parameters):
    """guidance_node (waited for) and then sim_node in lockstep; the sim's process."""
    guidance = start_guidance(ros_env, log_dir, *guidance_parameters)
    assert probe.wait_for_guidance(), "guidance_node did not come up"
    return guidance, start_sim(ros_env, log_dir)


def finish_flight(probe, sim) -> FlightSummary:
    summary = probe.wait_for_summary()
    stop(sim)
    assert summary.end_reason == FlightSummary.END_INTERFACE_ENERGY
    assert summary.final_energy_height == pytest.approx(summary.target_energy_height, abs=0.5)
    assert unsafe_commands(probe.commands) == []
    return summary


def test_invalid_states_are_counted_and_answered_with_the_fallback(ros_env, probe, tmp_path):
    _, sim = start_flight(ros_env, probe, tmp_path)
    assert probe.wait_for_sim_time(FAULT_TIME_S)
    # The simulator holds still meanwhile: at lockstep rates its own states could push the
    # injected ones out of the guidance's keep-last queue on a loaded machine.
    assert [r.successful for r in probe.set_parameters("sim_node", paused=True)] == [True]
    # Stamped in the past (1..3 ns), so the simulator ignores the answers as out of date.
    bad = [probe.publish_state(1e-9, math.nan, GAMMA_RAD, 15000.0),
           probe.publish_state(2e-9, 300.0, GAMMA_RAD, -500.0),         # below the ground
           probe.publish_state(3e-9, 5000.0, math.inf, 15000.0)]        # beyond the model's envelope
    assert probe.spin_until(lambda: all(probe.commands_answering(s) for s in bad)), "invalid states not answered"
    assert [r.successful for r in probe.set_parameters("sim_node", paused=False)] == [True]
    for stamp in bad:
        (answer,) = probe.commands_answering(stamp)[:1]
        assert answer.source == AlphaCommand.SOURCE_TRAINED and answer.plan_id == 0
    status = probe.status_where(lambda s: s.invalid_states == 3)
    assert status is not None
    assert any("invalid state at t = 0.00 s ignored (not finite: velocity)" in s.last_event for s in probe.statuses)
    finish_flight(probe, sim)
    # The plan flies on after the bad samples.
    assert probe.answer_to_last_state().source == AlphaCommand.SOURCE_OPTIMAL_PLAN


def test_stale_state_keeps_the_fallback_flowing_until_the_simulator_resumes(ros_env, probe, tmp_path):
    _, sim = start_flight(ros_env, probe, tmp_path, "state_timeout_s:=0.5")
    assert probe.wait_for_sim_time(FAULT_TIME_S)
    assert [r.successful for r in probe.set_parameters("sim_node", paused=True)] == [True]
    paused_at = time.monotonic()
    stale = probe.status_where(lambda s: s.state_stale, timeout_s=5.0)
    assert stale is not None and stale.stale_states == 1 and stale.last_event.startswith("state stale")
    probe.spin_for(2.0)
    during = [c for c, t in zip(probe.commands, probe.command_wall_s) if t > paused_at + 1.0]
    assert len(during) >= 10  # the 10 Hz steady timer, with sim time stopped
    assert len({stamp_ns(c.state_stamp) for c in during}) == 1
    assert {c.source for c in during} == {AlphaCommand.SOURCE_TRAINED}
    assert [r.successful for r in probe.set_parameters("sim_node", paused=False)] == [True]
    fresh = probe.status_where(lambda s: not s.state_stale and s.stale_states == 1)
    assert fresh is not None
    finish_flight(probe, sim)
    assert any(s.last_event.startswith("state fresh again") for s in probe.statuses)


def test_solver_exceptions_leave_the_fallback_flying_until_the_solver_works_again(ros_env, probe, tmp_path):
    _, sim = start_flight(ros_env, probe, tmp_path, "solver_fault:=raise")
    assert probe.wait_for_sim_time(FAULT_TIME_S)
    status = probe.status_where(lambda s: s.solve_exceptions >= 3)
    assert status is not None and "raised InjectedSolverFault" in status.last_event
    assert status.plans_accepted == 0 and not probe.plans
    assert {c.source for c in probe.commands} == {AlphaCommand.SOURCE_TRAINED}
    assert [r.successful for r in probe.set_parameters("guidance_node", solver_fault="none")] == [True]
    finish_flight(probe, sim)
    assert probe.plans, "no plan once the solver worked again"
    assert probe.answer_to_last_state().source == AlphaCommand.SOURCE_OPTIMAL_PLAN


def test_solver_past_its_limit_is_cancelled_and_commands_keep_flowing(ros_env, probe, tmp_path):
    _, sim = start_flight(ros_env, probe, tmp_path, "solve_time_limit_s:=3.0")
    assert probe.wait_for_sim_time(FAULT_TIME_S)
    assert [r.successful for r in probe.set_parameters("guidance_node", solver_fault="hang")] == [True]
    # Watchdog at 3 + 1 s; the hung solve returns after 9 s, when its result is discarded.
    # (On a loaded machine a solve before the fault can end at its own limit, TIME_LIMIT, which
    # also counts as a timeout: look for the watchdog's event.)
    timed_out = probe.status_where(lambda s: "cancelled, result will be discarded" in s.last_event, timeout_s=60.0)
    assert timed_out is not None and timed_out.solve_timeouts >= 1
    plans_at_timeout = len(probe.plans)
    summary = finish_flight(probe, sim)
    late = probe.status_where(lambda s: s.last_event.startswith("late result of the solve"), timeout_s=30.0)
    assert late is not None
    assert len(probe.plans) == plans_at_timeout  # no result of a hung solve was ever flown
    # The lockstep answers kept coming while the solver hung. Had they stopped, the 9 s hang would make
    # 18 states of the 0.5 s lockstep timeout, 36 steps without a timely command; a quiet machine makes 0,
    # a clean clone's loaded CI once 12 (6 answers later than 0.5 s).
    assert summary.command_timeouts <= 20, f"{summary.command_timeouts} steps without a timely command"


def test_guidance_killed_and_restarted_mid_flight(ros_env, probe, tmp_path):
    guidance, sim = start_flight(ros_env, probe, tmp_path)
    assert probe.wait_for_sim_time(FAULT_TIME_S)
    # The solve process may be between a restart's exit and its successor (a loaded machine).
    assert probe.spin_until(lambda: len(solve_process_pids(guidance.pid)) == 1, 30.0), "no solve process"
    (solve_process,) = solve_process_pids(guidance.pid)
    guidance.send_signal(signal.SIGKILL)
    guidance.wait()
    killed_at = probe.latest_state_time_s()
    probe.spin_for(2.0)
    assert probe.spin_until(lambda: not alive(solve_process), 10.0), "the solve process outlived its node"
    statuses_before = len(probe.statuses)
    start_guidance(ros_env, tmp_path, name="guidance_node_restarted")
    restarted = probe.spin_until(
        lambda: next((s for s in probe.statuses[statuses_before:] if s.plans_accepted >= 1), None), 60.0)
    assert restarted is not None, "the restarted guidance never accepted a plan"
    summary = finish_flight(probe, sim)
    # The new process plans from the vehicle's state at its start. (Which of its plans and statuses
    # the probe sees first depends on when it discovers the new node: the plan topic's latched
    # sample is only the newest, and in lockstep a second of discovery is tens of seconds of sim time.)
    assert stamp_ns(probe.plans[-1].state_stamp) > killed_at * 1e9
    assert summary.command_timeouts > 0  # the steps without guidance
    assert probe.answer_to_last_state().source == AlphaCommand.SOURCE_OPTIMAL_PLAN
