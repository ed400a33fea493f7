"""guidance_node as a real process: its interface, what it publishes for states fed from the test,
its steady command timer, and its parameter checks at start-up and at run time."""

import math
import os
import signal
import subprocess
import time

import numpy as np
import pytest
import yaml
from taem_msgs.msg import AlphaCommand, GuidancePlan

from conftest import REPO, alive, child_pids, solve_process_pids
from guidance_probe import stamp_ns, start_node, stop, unsafe_commands
from taem_guidance.guidance import (
    PARAMETER_DEFAULTS, CommandSource, VehicleSample, default_settings, fallback_alpha_deg,
)
from taem_guidance.prediction.optimize import OptimizationStatus, OptimizerOptions, optimize_range
from taem_sim.case import FlightCase
from taem_sim.constants import DEG_TO_RAD, FT_TO_M
from taem_sim.ros.qos import PLAN_QOS, PLAN_TOPIC

CASE = FlightCase()
V0_MPS = CASE.velocity_fps * FT_TO_M
H0_M = CASE.altitude_ft * FT_TO_M
GAMMA0_RAD = CASE.flight_path_angle_rad

# How long a node's child processes may take to end after it (the resource tracker sees its pipe close).
CHILD_EXIT_GRACE_S = 5.0


def test_config_file_holds_the_declared_defaults():
    config = yaml.safe_load((REPO / "config" / "guidance_node.yaml").read_text())
    values = config["guidance_node"]["ros__parameters"]
    assert values.pop("use_sim_time") is True
    # NaN != NaN: compare the NaN-valued defaults (free terminal constraints) by their being NaN.
    nan_names = {name for name, value in PARAMETER_DEFAULTS.items() if isinstance(value, float) and math.isnan(value)}
    assert {name for name in nan_names if math.isnan(values.pop(name))} == nan_names
    assert values == {name: value for name, value in PARAMETER_DEFAULTS.items() if name not in nan_names}


def test_core_enums_are_the_message_constants():
    assert {s.name: s.value for s in CommandSource} == {
        "OPTIMAL_PLAN": AlphaCommand.SOURCE_OPTIMAL_PLAN, "MAX_LD": AlphaCommand.SOURCE_MAX_LD,
        "CDPQEG": AlphaCommand.SOURCE_CDPQEG, "CVQEG": AlphaCommand.SOURCE_CVQEG,
        "TRAINED": AlphaCommand.SOURCE_TRAINED}
    assert {s.name: s.value for s in OptimizationStatus} == {
        "CONVERGED": GuidancePlan.STATUS_CONVERGED, "ITERATION_LIMIT": GuidancePlan.STATUS_ITERATION_LIMIT,
        "TIME_LIMIT": GuidancePlan.STATUS_TIME_LIMIT, "FAILED": GuidancePlan.STATUS_FAILED}


@pytest.mark.ros
@pytest.mark.parametrize("parameter, says", [
    ("fallback_law:=cvqeg", "fallback_law = 'cvqeg' is not allowed; choose one of max_ld, cdpqeg, trained"),
    ("lambda_cl_per_s:=0.5", "lambda_cl_per_s out of range"),
    ("node_count:=17.5", "'node_count' to '17.5' of type 'DOUBLE', expecting type 'INTEGER'"),
])
def test_bad_start_up_parameter_exits_2_with_one_line(ros_env, parameter, says):
    done = subprocess.run([ros_env.bin("guidance_node"), "--ros-args", "-p", parameter], env=ros_env,
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 2
    assert "Traceback" not in done.stderr
    error_lines = [line for line in done.stderr.splitlines() if line.startswith("guidance_node: error:")]
    assert len(error_lines) == 1 and says in error_lines[0], done.stderr


def default_fallback_alpha_rad(velocity_mps, flight_path_angle_rad, altitude_m):
    """The alpha of the node's default fallback law (the shipped trained law) at this state."""
    settings = default_settings()
    sample = VehicleSample(0, velocity_mps / FT_TO_M, flight_path_angle_rad, altitude_m / FT_TO_M, 0.0, 0.0)
    return fallback_alpha_deg(settings.fallback_law, sample, settings.lambda_cl_per_s, settings.trained_law) * DEG_TO_RAD


@pytest.mark.ros
@pytest.mark.slow
def test_answers_each_state_publishes_a_latched_plan_then_flies_it(ros_env, probe, tmp_path):
    start_node(ros_env, tmp_path, "guidance_node", "state_timeout_s:=30.0")
    assert probe.wait_for_guidance()
    first = probe.publish_state(1.0, V0_MPS, GAMMA0_RAD, H0_M)
    (answer,) = probe.spin_until(lambda: probe.commands_answering(first)[:1])
    assert answer.source == AlphaCommand.SOURCE_TRAINED and answer.plan_id == 0  # no plan yet
    assert answer.alpha == pytest.approx(default_fallback_alpha_rad(V0_MPS, GAMMA0_RAD, H0_M))

    assert probe.spin_until(lambda: probe.plans, 60.0), "no plan"
    (plan,) = probe.plans
    # The node's default problem: the interface state (its altitude at its energy).
    reference = optimize_range(CASE.initial_energy_ft, np.array([CASE.velocity_fps, GAMMA0_RAD, 0.0, 1.0]),
                               CASE.final_energy_ft,
                               OptimizerOptions(terminal=default_settings().optimizer_options.terminal))
    assert plan.plan_id == 1 and plan.status == GuidancePlan.STATUS_CONVERGED
    assert stamp_ns(plan.state_stamp) == stamp_ns(plan.anchor_stamp) == first  # checked against the only state
    # SI on the wire: nodes in m, deviations in rad, range in m.
    assert len(plan.energy_nodes) == 17
    assert plan.energy_nodes[0] == pytest.approx(CASE.final_energy_ft * FT_TO_M)
    assert plan.energy_nodes[-1] == pytest.approx(CASE.initial_energy_ft * FT_TO_M)
    # With the terminal altitude constraint SLSQP stops within its tolerance of the optimum: the SI
    # round trip of the state message moves a node by ~1e-6 rad (the range by far less than 1e-6).
    assert np.array(plan.alpha_deviation_nodes) == pytest.approx(reference.deviations_deg * DEG_TO_RAD, abs=1e-5)
    assert plan.predicted_range == pytest.approx(reference.range_ft * FT_TO_M, rel=1e-6)
    assert plan.predicted_flight_time == pytest.approx(reference.flight_time_s, rel=1e-6)
    # The predicted track: ascending energy from the interface to the anchor, ending at the predicted end state.
    track_e = np.array(plan.predicted_energy_height)
    assert len(track_e) == len(plan.predicted_velocity) == len(plan.predicted_flight_path_angle) > 17
    assert np.all(np.diff(track_e) > 0)
    assert track_e[0] == pytest.approx(CASE.final_energy_ft * FT_TO_M)
    assert track_e[-1] == pytest.approx(CASE.initial_energy_ft * FT_TO_M)
    assert plan.predicted_velocity[0] == pytest.approx(plan.predicted_final_velocity)
    assert plan.predicted_flight_path_angle[0] == pytest.approx(plan.predicted_final_flight_path_angle)

    # A late joiner still gets the plan (transient_local).
    late = probe.node.create_subscription(GuidancePlan, PLAN_TOPIC, probe.plans.append, PLAN_QOS)
    assert probe.spin_until(lambda: len(probe.plans) == 2)
    assert probe.plans[1].plan_id == 1
    probe.node.destroy_subscription(late)

    second = probe.publish_state(2.0, V0_MPS - 0.3, GAMMA0_RAD, H0_M - 60.0)
    (flown,) = probe.spin_until(lambda: probe.commands_answering(second)[:1])
    assert flown.source == AlphaCommand.SOURCE_OPTIMAL_PLAN and flown.plan_id == 1
    status = probe.status_where(lambda s: s.plans_accepted == 1 and s.active_source == flown.source)
    assert status is not None and status.active_plan_id == 1 and not status.state_stale
    assert status.last_event.startswith("plan 1 accepted")

    # No more states: the steady timer keeps commanding, the fallback (the trained law) from the last state.
    assert [r.successful for r in probe.set_parameters("guidance_node", state_timeout_s=0.5)] == [True]
    stale = probe.status_where(lambda s: s.state_stale, timeout_s=5.0)
    assert stale is not None and stale.stale_states == 1 and stale.last_event.startswith("state stale")
    count = len(probe.commands)
    probe.spin_for(1.0)
    timer_commands = probe.commands[count:]
    assert len(timer_commands) >= 5  # 10 Hz nominal; generous for a loaded machine
    assert {stamp_ns(c.state_stamp) for c in timer_commands} == {second}
    assert {c.source for c in timer_commands} == {AlphaCommand.SOURCE_TRAINED}
    assert unsafe_commands(probe.commands) == []


@pytest.mark.ros
def test_parameters_are_validated_at_run_time(ros_env, probe, tmp_path):
    # The thread worker here (the process one everywhere else): the same outcomes.
    start_node(ros_env, tmp_path, "guidance_node", "control_rate_hz:=2.0", "replan_period_s:=3600.0",
               "solve_worker:=thread")
    assert probe.wait_for_guidance()
    (result,) = probe.set_parameters("guidance_node", solve_worker="process")
    assert not result.successful and "read-only" in result.reason
    (result,) = probe.set_parameters("guidance_node", lambda_cl_per_s=0.1)
    assert not result.successful and "lambda_cl_per_s" in result.reason
    assert probe.get_parameter("guidance_node", "lambda_cl_per_s") == -0.05
    (result,) = probe.set_parameters("guidance_node", fallback_law="cvqeg")
    assert not result.successful and "choose one of max_ld, cdpqeg" in result.reason
    (result,) = probe.set_parameters("guidance_node", interface_velocity_mps=150.0)
    assert not result.successful and "read-only" in result.reason
    results = probe.set_parameters("guidance_node", solver_fault="raise", fallback_law="cdpqeg")
    assert [r.successful for r in results] == [True, True]

    stamp = probe.publish_state(1.0, V0_MPS, GAMMA0_RAD, H0_M)
    (answer,) = probe.spin_until(lambda: probe.commands_answering(stamp)[:1])
    assert answer.source == AlphaCommand.SOURCE_CDPQEG
    raised = probe.status_where(lambda s: s.solve_exceptions == 1)
    assert raised is not None and "InjectedSolverFault" in raised.last_event

    # The command timer follows control_rate_hz: 2 Hz, then 20 Hz.
    count = len(probe.commands)
    probe.spin_for(2.0)
    slow = len(probe.commands) - count
    (result,) = probe.set_parameters("guidance_node", control_rate_hz=20.0)
    assert result.successful
    probe.spin_for(0.5)
    count = len(probe.commands)
    probe.spin_for(2.0)
    fast = len(probe.commands) - count
    assert fast > 3 * slow, (slow, fast)
    assert all(math.isfinite(c.alpha) for c in probe.commands)


@pytest.mark.ros
@pytest.mark.slow
@pytest.mark.timeout(300)
def test_a_killed_solve_process_is_restarted_and_none_outlives_the_node(ros_env, probe, tmp_path):
    guidance = start_node(ros_env, tmp_path, "guidance_node", "state_timeout_s:=30.0", "replan_period_s:=1.0")
    assert probe.wait_for_guidance()
    (first,) = probe.spin_until(lambda: solve_process_pids(guidance.pid), 30.0)
    first_state = probe.publish_state(1.0, V0_MPS, GAMMA0_RAD, H0_M)
    os.kill(first, signal.SIGKILL)  # mid-solve or just before it
    (answer,) = probe.spin_until(lambda: probe.commands_answering(first_state)[:1])
    assert answer.source == AlphaCommand.SOURCE_TRAINED
    # A new solve process; a state a replan period later gets its solve, and the plan is flown.
    (second,) = probe.spin_until(lambda: [pid for pid in solve_process_pids(guidance.pid) if pid != first], 30.0)
    deadline = time.monotonic() + 240.0
    time_s = 2.0
    while not probe.plans and time.monotonic() < deadline:
        probe.publish_state(time_s, V0_MPS - 0.3, GAMMA0_RAD, H0_M - 60.0)
        probe.spin_for(1.0)
        time_s += 1.0
    assert probe.plans, "no plan after the restart"
    assert not alive(first)
    children = child_pids(guidance.pid)   # the solve process, the footprint process and its resource tracker
    assert second in children, children
    stop(guidance)
    assert guidance.returncode == 0
    # The children end with it: the resource tracker reads its pipe's end a moment after the node exits.
    deadline = time.monotonic() + CHILD_EXIT_GRACE_S
    while any(alive(child) for child in children) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not any(alive(child) for child in children), [child for child in children if alive(child)]
    assert "Traceback" not in (tmp_path / "guidance_node.log").read_text()
