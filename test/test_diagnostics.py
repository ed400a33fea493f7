"""Diagnoses of the simulator, guidance and recorder from their status (pure: no ROS), and
/diagnostics from the real guidance and recorder nodes over the middleware."""

from dataclasses import replace

import pytest

from conftest import spin_until
from guidance_probe import start_guidance, start_node
from taem_guidance.estimation.estimate import ModelEstimate
from taem_guidance.guidance import CommandSource, GuidanceCounters, StatusSnapshot, default_settings
from taem_guidance.guidance.diagnostics import SOURCE_NAMES, guidance_diagnosis
from taem_guidance.recording.diagnostics import RecorderHealth, recorder_diagnosis
from taem_sim.diagnostics import Level, SimHealth, SimPhase, diagnose, sim_diagnosis


def guidance_status(**changes) -> StatusSnapshot:
    status = StatusSnapshot(active_source=CommandSource.OPTIMAL_PLAN, active_plan_id=3, plan_age_s=12.5,
                            last_solve_time_s=0.21, counters=GuidanceCounters(plans_accepted=3),
                            state_stale=False, last_event="plan 3 accepted",
                            estimate=ModelEstimate(1.0, 0.1, 1.0, 0.1, 1.0, 0.1, 0.0, 0.0, 60000.0, 0.0, 5.0, 0))
    return replace(status, **changes)


def sim_health(**changes) -> SimHealth:
    health = SimHealth(wall_time_s=10.0, sim_time_s=100.0, phase=SimPhase.FLYING, lockstep=False,
                       real_time_factor=10.0, start_subscribers=3, command_timeout_s=1.0, on_backup=False,
                       steps=2000, command_timeouts=0, lockstep_timeouts=0, invalid_commands=0)
    return replace(health, **changes)


def test_worst_level_wins_and_every_reason_is_given_worst_first():
    diagnosis = diagnose("n: x", "fine", [(Level.WARN, "a"), (Level.OK, "ignored"), (Level.ERROR, "b")],
                         {"flag": True, "ratio": 0.5, "count": 3, "none": float("nan")})
    assert (diagnosis.level, diagnosis.message) == (Level.ERROR, "b; a")
    assert diagnosis.values == (("flag", "true"), ("ratio", "0.5"), ("count", "3"), ("none", "nan"))
    assert diagnose("n: x", "fine", [], {}).message == "fine"


def test_guidance_flying_its_plan_is_ok_with_its_numbers():
    diagnosis = guidance_diagnosis(guidance_status(), None)
    assert (diagnosis.name, diagnosis.level, diagnosis.message) == ("guidance_node: guidance", Level.OK,
                                                                     "flying plan 3")
    values = dict(diagnosis.values)
    assert values["active law"] == "optimal plan" and values["plan age [s]"] == "12.5"
    assert values["last solve time [s]"] == "0.21" and values["plans accepted"] == "3"
    assert values["state stale"] == "false" and values["last event"] == "plan 3 accepted"


def test_guidance_before_its_first_plan_is_ok_on_the_fallback():
    status = guidance_status(active_source=CommandSource.MAX_LD, active_plan_id=0, counters=GuidanceCounters())
    diagnosis = guidance_diagnosis(status, None)
    assert (diagnosis.level, diagnosis.message) == (Level.OK, "flying max-L/D until the first plan")


def test_guidance_back_on_the_fallback_after_a_plan_warns_with_the_reason():
    status = guidance_status(active_source=CommandSource.CDPQEG, last_event="plan 3 dropped: too old")
    diagnosis = guidance_diagnosis(status, guidance_status())
    assert diagnosis.level is Level.WARN
    assert diagnosis.message == "flying the CDPQEG fallback (plan 3 dropped: too old)"


def test_stale_state_is_an_error_and_new_trouble_counters_warn_once():
    before = guidance_status()
    troubled = guidance_status(state_stale=True, active_source=CommandSource.MAX_LD,
                               counters=GuidanceCounters(plans_accepted=3, invalid_states=4, solve_timeouts=1))
    diagnosis = guidance_diagnosis(troubled, before)
    assert diagnosis.level is Level.ERROR
    assert diagnosis.message.startswith("state stale: flying max-L/D from the last valid state; ")
    assert "4 invalid states ignored" in diagnosis.message and "1 solves timed out" in diagnosis.message
    # The same counters a period later: only what still holds is reported.
    again = guidance_diagnosis(replace(troubled, state_stale=False, active_source=CommandSource.OPTIMAL_PLAN),
                               troubled)
    assert (again.level, again.message) == (Level.OK, "flying plan 3")


def test_simulator_levels_backup_missed_answers_invalid_commands_and_pacing():
    before = sim_health()
    on_time = sim_health(wall_time_s=11.0, sim_time_s=110.0)
    assert sim_diagnosis(on_time, before).level is Level.OK
    assert dict(sim_diagnosis(on_time, before).values)["achieved real-time factor"] == "10"
    slow = sim_diagnosis(replace(on_time, sim_time_s=105.0), before)
    assert (slow.level, slow.message) == (Level.WARN, "behind real time: x5 of x10")
    troubled = replace(on_time, on_backup=True, lockstep_timeouts=2, invalid_commands=1, command_timeouts=40)
    diagnosis = sim_diagnosis(troubled, before)
    assert diagnosis.level is Level.WARN
    assert diagnosis.message == ("flying the max-L/D backup: no valid command for 1 s; "
                                 "2 lockstep waits for a command timed out; 1 non-finite commands ignored")
    # Lockstep: the guidance sets the pace, no pacing warning.
    assert sim_diagnosis(replace(on_time, lockstep=True, sim_time_s=100.5), replace(before, lockstep=True)).level \
        is Level.OK


def test_simulator_phases_say_what_it_does():
    assert sim_diagnosis(sim_health(phase=SimPhase.WAITING), None).message == "waiting for 3 /taem/state subscribers"
    assert sim_diagnosis(sim_health(phase=SimPhase.PAUSED), None).message == "paused"
    ended = sim_diagnosis(sim_health(phase=SimPhase.FINISHED, end_reason="INTERFACE_ENERGY"), sim_health())
    assert (ended.level, ended.message) == (Level.OK, "flight ended: INTERFACE_ENERGY")


def test_recorder_says_what_it_wrote():
    before = RecorderHealth("flights/x/flight", 100, 5, 20_000)
    diagnosis = recorder_diagnosis(RecorderHealth("flights/x/flight", 350, 6, 61_440), before)
    assert (diagnosis.level, diagnosis.message) == (Level.OK, "recording 6 topics to flights/x/flight")
    assert dict(diagnosis.values)["messages since last diagnosis"] == "250"
    assert dict(diagnosis.values)["file size [bytes]"] == "61440"


@pytest.mark.ros
def test_guidance_and_recorder_publish_diagnostics(ros_env, probe, tmp_path):
    """The real nodes: guidance OK on its default fallback before its first plan, ERROR once its
    state is stale; the recorder with its counts; both at about 1 Hz."""
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
    from taem_sim.ros import qos

    received: list = []
    probe.node.create_subscription(DiagnosticArray, qos.DIAGNOSTICS_TOPIC,
                                   lambda message: received.extend(message.status), qos.DIAGNOSTICS_QOS)
    start_guidance(ros_env, tmp_path, "use_sim_time:=false", "state_timeout_s:=0.3")
    start_node(ros_env, tmp_path, "recorder_node", f"output_path:={tmp_path / 'bag'}")

    def by(name: str) -> list:
        return [s for s in received if s.name == name]

    assert spin_until(probe.executor, lambda: by("guidance_node: guidance") and len(by("recorder_node: recorder")) >= 2,
                      timeout=90)
    first = by("guidance_node: guidance")[0]
    fallback = SOURCE_NAMES[default_settings().fallback_law.source]
    assert first.level == DiagnosticStatus.OK and first.message == f"flying {fallback} until the first plan"
    assert first.hardware_id == "taem" and {v.key for v in first.values} >= {"active law", "plan age [s]",
                                                                             "last solve time [s]", "state stale"}
    recorder = by("recorder_node: recorder")[-1]
    assert recorder.level == DiagnosticStatus.OK and "messages written" in {v.key for v in recorder.values}

    assert probe.wait_for_guidance()
    probe.publish_state(0.0, 457.2, -0.132, 21336.0)  # one valid state, then none: stale after 0.3 s
    assert spin_until(probe.executor, lambda: any(s.level == DiagnosticStatus.ERROR
                                                  for s in by("guidance_node: guidance")), timeout=15)
    stale = next(s for s in by("guidance_node: guidance") if s.level == DiagnosticStatus.ERROR)
    assert stale.message.startswith("state stale")


def test_sim_core_health_feeds_the_diagnosis_through_a_flight_without_commands():
    """SimCore.health: waiting, then flying on time, then on its backup law (no commands), then ended."""
    from taem_sim.sim_core import SimCore
    from taem_sim.sim_settings import PARAMETER_DEFAULTS, settings_from

    core = SimCore(settings_from({**PARAMETER_DEFAULTS, "start_subscribers": 1, "real_time_factor": 100.0,
                                  "interface_velocity_mps": 396.0, "interface_altitude_m": 20117.0}))
    waiting = core.health(0.0)
    assert sim_diagnosis(waiting, None).message == "waiting for 1 /taem/state subscribers"
    core.start(0.0)
    before = core.health(0.0)
    for _ in range(40):  # 2 s of sim time in 0.02 s of wall time: x100
        core.step(0.0)
    flying = replace(core.health(0.02), wall_time_s=0.02)
    diagnosis = sim_diagnosis(flying, before)
    assert (diagnosis.level, diagnosis.message) == (
        Level.WARN, "flying the max-L/D backup: no valid command for 1 s")
    assert dict(diagnosis.values)["achieved real-time factor"] == "100"
    while core.flight_end is None:
        core.step(1.0)
    ended = sim_diagnosis(core.health(1.0), flying)
    assert ended.message.startswith("flying the max-L/D backup")  # still on it at the end
    assert dict(ended.values)["phase"] == "finished" and int(dict(ended.values)["command timeouts (steps)"]) > 0
