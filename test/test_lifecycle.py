"""Managed (lifecycle) nodes with real processes: `taem lifecycle` drives a simulator through every
transition (an invalid parameter fails configure with its reason, publishing only when active),
and a guidance deactivated mid-flight leaves the simulator on its backup law until it is
activated again."""

import subprocess

import pytest

from conftest import spin_until
from guidance_probe import start_guidance, start_sim, stop

pytestmark = [pytest.mark.ros, pytest.mark.slow]

# The A&L interface moved up to 60,000 ft: a flight of ~160 s of sim time.
SHORT = ("interface_velocity_mps:=164.2872", "interface_altitude_m:=18288.0")


def taem(ros_env, *arguments: str) -> subprocess.CompletedProcess:
    return subprocess.run([ros_env.bin("taem"), *arguments], env=ros_env, capture_output=True, text=True,
                          timeout=120)


def test_taem_lifecycle_drives_the_simulator_through_its_states(ros_env, probe, tmp_path):
    from taem_msgs.msg import VehicleState
    from taem_sim.ros import qos

    states: list = []
    probe.node.create_subscription(VehicleState, qos.STATE_TOPIC, states.append, qos.STATE_QOS)
    # 100 states/s cannot be published with 0.05 s steps: each value is allowed alone, configure
    # sees the combination.
    sim = start_sim(ros_env, tmp_path, "autostart:=false", "state_rate_hz:=100.0", "real_time_factor:=10.0",
                    *SHORT, lockstep=False)
    assert taem(ros_env, "lifecycle", "get", "sim_node", "--timeout", "60").stdout == "unconfigured [1]\n"
    failed = taem(ros_env, "lifecycle", "set", "sim_node", "configure")
    assert failed.returncode == 1
    assert "Transitioning failed: /sim_node configure from unconfigured, now unconfigured" in failed.stderr
    assert "state_rate_hz = 100 is not allowed" in failed.stderr  # the reason, from the node's log
    refused = taem(ros_env, "lifecycle", "set", "sim_node", "activate")
    assert refused.returncode == 2 and "available: configure, shutdown" in refused.stderr

    assert probe.set_parameters("sim_node", state_rate_hz=10.0)[0].successful
    configured = taem(ros_env, "lifecycle", "set", "sim_node", "configure")
    assert configured.returncode == 0, configured.stderr
    assert configured.stdout.startswith("Transitioning successful: /sim_node unconfigured -> inactive")
    probe.spin_for(2.0)
    publishers = probe.node.get_publishers_info_by_topic(qos.STATE_TOPIC)
    assert [p.node_name for p in publishers if p.node_name != probe.node.get_name()] == ["sim_node"] and not states
    assert taem(ros_env, "lifecycle", "set", "sim_node", "activate").returncode == 0
    assert probe.spin_until(lambda: states, 30)
    assert taem(ros_env, "lifecycle", "set", "sim_node", "deactivate").returncode == 0
    probe.spin_for(1.0)
    held = len(states)
    probe.spin_for(2.0)
    assert len(states) == held  # inactive: sim time stands still, nothing published
    assert taem(ros_env, "lifecycle", "get", "sim_node").stdout == "inactive [2]\n"
    assert taem(ros_env, "lifecycle", "set", "sim_node", "cleanup").returncode == 0
    assert taem(ros_env, "lifecycle", "nodes").stdout == "/sim_node\n"
    assert taem(ros_env, "lifecycle", "set", "sim_node", "shutdown").returncode == 0
    assert taem(ros_env, "lifecycle", "get", "sim_node").stdout == "finalized [4]\n"
    stop(sim)


def test_guidance_deactivated_mid_flight_leaves_the_simulator_on_its_backup_until_reactivated(
        ros_env, probe, tmp_path):
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
    from taem_guidance.ros.lifecycle_client import LifecycleClient
    from taem_sim.ros import qos

    simulator: list = []
    probe.node.create_subscription(DiagnosticArray, qos.DIAGNOSTICS_TOPIC, lambda m: simulator.extend(
        s for s in m.status if s.name == "sim_node: simulator"), qos.DIAGNOSTICS_QOS)
    start_guidance(ros_env, tmp_path, *SHORT)
    guidance = LifecycleClient(probe.node, "guidance_node", lambda done, timeout: probe.spin_until(done, timeout))
    assert guidance.wait_for_services(60)
    # It answers once it spins: after its autostart (configure with the numba warm-up, activate).
    assert guidance.state(timeout_s=180)[0] == "active"
    start_sim(ros_env, tmp_path, "real_time_factor:=4.0", "start_subscribers:=1", *SHORT, lockstep=False)
    assert probe.wait_for_sim_time(20.0)
    assert probe.commands and not simulator[-1].message.startswith("flying the max-L/D backup")

    assert guidance.change_state("deactivate").success
    probe.spin_for(0.5)
    stopped_at = len(probe.commands)
    assert probe.spin_until(lambda: simulator and simulator[-1].level == DiagnosticStatus.WARN, 30)
    assert simulator[-1].message.startswith("flying the max-L/D backup")
    assert len(probe.commands) == stopped_at  # an inactive guidance commands nothing

    assert guidance.change_state("activate").success
    assert probe.spin_until(lambda: len(probe.commands) > stopped_at + 10, 30)
    assert probe.spin_until(lambda: simulator[-1].level == DiagnosticStatus.OK, 30)
    summary = probe.wait_for_summary()
    assert summary.end_reason == summary.END_INTERFACE_ENERGY and summary.command_timeouts > 0
