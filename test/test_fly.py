"""`taem fly` end to end: real nodes as processes, the summary checked against the recording.

A shortened energy span (the A&L interface moved up to 60,000 ft) keeps the flight to ~160 s of
sim time, about 10 s of wall time in lockstep.
"""

import json
import math
import os
import signal
import subprocess
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.rosbag2 import Reader as Rosbag2Reader

from taem_msgs.msg import FlightSummary

from conftest import spin_until
from taem_sim.constants import FT_TO_M, M_TO_FT

pytestmark = [pytest.mark.ros, pytest.mark.slow]

SHORT_FLIGHT = ["--hf-ft", "60000"]
FLY_TIMEOUT_S = 300


def decoded_by_topic(path: Path) -> dict[str, list]:
    """Every message of the recording decoded by mcap_ros2 (an independent reader), by topic."""
    messages: dict[str, list] = {}
    with open(path, "rb") as stream:
        for _, channel, _, decoded in make_reader(stream, decoder_factories=[DecoderFactory()]).iter_decoded_messages():
            messages.setdefault(channel.topic, []).append(decoded)
    return messages


def processes_in_domain(domain_id: int) -> list[int]:
    """Pids of node processes (and guidance's solve processes) whose environment has this ROS_DOMAIN_ID."""
    pids = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit() or int(entry.name) == os.getpid():
            continue
        try:
            environ = (entry / "environ").read_bytes().split(b"\0")
            cmdline = (entry / "cmdline").read_bytes()
        except OSError:
            continue
        if f"ROS_DOMAIN_ID={domain_id}".encode() in environ and any(
                name in cmdline for name in (b"sim_node", b"guidance_node", b"recorder_node", b"solve_process")):
            pids.append(int(entry.name))
    return pids


def test_fly_json_summary_matches_the_recording(ros_env, tmp_path):
    out = tmp_path / "flight"
    # The thesis's problem: from this short case meeting the interface state costs more range than
    # max L/D (which misses it), so the comparison with max L/D below is the energy mode's.
    result = subprocess.run([ros_env.bin("taem"), "fly", "--json", "--out", str(out), *SHORT_FLIGHT,
                             "--interface-mode", "energy"],
                            env=ros_env, capture_output=True, text=True, timeout=FLY_TIMEOUT_S)
    assert result.returncode == 0, result.stderr
    summary = json.loads(result.stdout)
    assert summary["interface_mode"] == "energy"
    assert set(summary["interface_error"]) >= {"velocity_fps", "altitude_ft"}
    assert 0.5 < summary["final_estimate"]["lift_scale"] < 1.5
    # The nodes' lifecycle, as driven: configure all, then activate recorder, guidance, simulator.
    transitions = [line.split()[1:4] for line in result.stderr.splitlines() if line.startswith("lifecycle ")]
    assert transitions == [["/recorder_node", "configure", "->"], ["/guidance_node", "configure", "->"],
                           ["/sim_node", "configure", "->"], ["/recorder_node", "activate", "->"],
                           ["/guidance_node", "activate", "->"], ["/sim_node", "activate", "->"]]
    # A rosbag2 bag folder: rosbags' rosbag2 reader opens it through its metadata.yaml.
    bag = out / "flight"
    assert (Path(summary["bag"]), Path(summary["mcap"])) == (bag, bag / "flight_0.mcap")
    recorded = decoded_by_topic(bag / "flight_0.mcap")
    with Rosbag2Reader(bag) as reader:
        assert {c.topic: c.msgcount for c in reader.connections} == {t: len(m) for t, m in recorded.items()}

    end = recorded["/taem/flight_summary"][-1]
    assert end.end_reason == FlightSummary.END_INTERFACE_ENERGY
    assert summary["range_ft"] == pytest.approx(end.range / FT_TO_M, rel=1e-9)
    assert summary["time_s"] == pytest.approx(end.flight_time, abs=1e-6)
    assert end.final_energy_height == pytest.approx(end.target_energy_height, abs=0.01)
    # The last recorded state is within one state period of the end.
    last_state = recorded["/taem/state"][-1]
    assert end.range - last_state.downrange < 0.1 * last_state.velocity + 1.0
    assert summary["plans"] == len(recorded["/taem/plan"]) >= 2
    assert summary["replans"] == summary["plans"] - 1
    # Accepted plans' footprints (geometry_msgs/PolygonStamped, m, TAEM frame), stamped with their plan's
    # anchor: the first plan's, then in order some of the others' (a plan accepted while one is computed
    # waits, a newer one replaces it, and the last may still be computing when the flight ends); straight
    # ahead (wings level, so the far point on the x axis) the first one's far edge is its plan's range.
    plans, footprints = recorded["/taem/plan"], recorded["/taem/footprint"]
    anchors = [(p.anchor_stamp.sec, p.anchor_stamp.nanosec) for p in plans]
    stamps = [(f.header.stamp.sec, f.header.stamp.nanosec) for f in footprints]
    assert stamps[0] == anchors[0] and set(stamps) <= set(anchors) and stamps == sorted(set(stamps))
    assert all(f.header.frame_id == "taem" for f in footprints) and len(footprints[0].polygon.points) >= 24
    ahead = max(footprints[0].polygon.points, key=lambda point: point.x)
    assert (ahead.x, ahead.y) == (pytest.approx(plans[0].predicted_range, rel=1e-6), pytest.approx(0.0, abs=1e-3))
    assert summary["range_ft"] > summary["max_ld_range_ft"]
    assert sum(summary["time_on_law_s"].values()) == pytest.approx(summary["time_s"], abs=2.0)
    for figure in summary["figures"]:
        assert Path(figure).stat().st_size > 10_000
    assert {"/clock", "/taem/alpha_command", "/taem/guidance_status", "/diagnostics"} <= recorded.keys()
    names = {status.name for array in recorded["/diagnostics"] for status in array.status}
    assert names == {"sim_node: simulator", "guidance_node: guidance", "recorder_node: recorder"}
    assert processes_in_domain(ros_env.domain_id) == []


def test_a_lockstep_flight_is_the_same_flight_every_time(ros_env, tmp_path):
    """In lockstep each plan flies 0.5 s of sim time after its state (its solve run while the simulator waits),
    and only states are answered: two flights of a glide through a noisy wind, in state mode with its terminal
    correction, are the same to the bit, command for command. Before, plans flew whenever the solve process
    got the CPU (a campaign's runway flight: 73 s late at most, 2,927 and 2,709 ft from its point), and the
    control timer's commands (the correction stepped again) were flown in place of answers (2,273 and 2,364 ft)."""
    flights = []
    for run in range(2):
        result = subprocess.run([ros_env.bin("taem"), "fly", "--json", "--out", str(tmp_path / f"flight{run}"),
                                 "--wind-noise-fps", "10", "--seed", "3"],
                                env=ros_env, capture_output=True, text=True, timeout=FLY_TIMEOUT_S)
        assert result.returncode == 0, result.stderr
        flights.append(json.loads(result.stdout))
    first, second = flights
    assert first["plan_latency_s"] == {"median": pytest.approx(0.5), "max": pytest.approx(0.5)}
    assert (first["range_ft"], first["final"]) == (second["range_ft"], second["final"])
    commands = [[(c.state_stamp.sec, c.state_stamp.nanosec, c.alpha, c.bank, c.source)
                 for c in decoded_by_topic(Path(flight["mcap"]))["/taem/alpha_command"]] for flight in flights]
    assert commands[0] == commands[1] and len(commands[0]) > 1000


def test_fly_to_a_runway_target_reports_its_miss_heading_error_and_reachability(ros_env, tmp_path):
    """The heading-to-target bank law (the baseline of a runway guidance): the glide banks towards the
    target, and the summary says how far from it, at what heading, and whether it was reachable."""
    result = subprocess.run([ros_env.bin("taem"), "fly", "--json", "--out", str(tmp_path / "flight"), *SHORT_FLIGHT,
                             "--interface-mode", "energy", "--replan-period-s", "10", "--target-downrange-ft", "140000",
                             "--target-crossrange-ft", "20000", "--target-heading-deg", "10",
                             "--bank-law", "heading_to_target"],
                            env=ros_env, capture_output=True, text=True, timeout=FLY_TIMEOUT_S)
    assert result.returncode == 0, result.stderr
    summary = json.loads(result.stdout)
    final = summary["final"]
    assert summary["runway_target"] == {"downrange_ft": pytest.approx(140000.0),
                                        "crossrange_ft": pytest.approx(20000.0), "heading_deg": pytest.approx(10.0)}
    assert final["crossrange_ft"] > 15000.0   # banked left, towards the target
    assert summary["target_miss_ft"] == pytest.approx(math.hypot(summary["range_ft"] - 140000.0,
                                                                 final["crossrange_ft"] - 20000.0))
    assert summary["heading_error_deg"] == pytest.approx(final["heading_deg"] - 10.0)
    assert summary["target_reachable"] is True
    assert math.isfinite(final["flight_path_angle_rate_deg_s"])
    recorded = decoded_by_topic(Path(summary["mcap"]))
    banks = [command.bank for command in recorded["/taem/alpha_command"]]
    assert min(banks) < -0.1 and max(banks) <= 30.0 * math.pi / 180.0 + 1e-12


def fly_to(ros_env, tmp_path, downrange_ft: float, crossrange_ft: float, heading_deg: float, *extra: str) -> dict:
    """`taem fly --json` of the short case to a target (the runway law, the default; energy mode: from 70,000 ft
    down to 60,000 ft, state mode's -8 deg at the interface cannot be flown steadily; a solve every 10 s of its
    two minutes, as the nominal glide's 60 s period gives its ten)."""
    result = subprocess.run([ros_env.bin("taem"), "fly", "--json", "--out", str(tmp_path / "flight"), *SHORT_FLIGHT,
                             "--interface-mode", "energy", "--replan-period-s", "10",
                             "--target-downrange-ft", str(downrange_ft), "--target-crossrange-ft", str(crossrange_ft),
                             "--target-heading-deg", str(heading_deg), *extra],
                            env=ros_env, capture_output=True, text=True, timeout=FLY_TIMEOUT_S)
    assert result.returncode == 0, result.stderr
    return json.loads(result.stdout)


def test_fly_to_a_runway_inside_the_footprint_meets_it_and_records_the_footprint(ros_env, tmp_path):
    """The runway guidance over real nodes in lockstep, nominal truth: the point (<= 500 ft) and the runway
    heading (<= 5 deg) on a steady hand-over (0.25 deg/s here: the nominal glide's box and +-0.2 deg/s are
    test_banked's, in state mode); /taem/footprint recorded, read back by mcap's own decoder: rings in
    metres in the TAEM frame."""
    summary = fly_to(ros_env, tmp_path, 120000.0, 30000.0, 20.0)
    assert summary["end_reason"] == "INTERFACE_ENERGY"
    assert summary["target_miss_ft"] <= 500.0 and abs(summary["heading_error_deg"]) <= 5.0, summary
    assert abs(summary["final"]["flight_path_angle_rate_deg_s"]) <= 0.5
    assert summary["target_reachable"] is True
    recorded = decoded_by_topic(Path(summary["mcap"]))
    footprints = recorded["/taem/footprint"]
    # From the first plan a ring (22 edge points in this short glide's 36 directions); it narrows to a
    # sliver of two near the interface, where the glide can reach little but the point ahead.
    assert footprints and all(m.header.frame_id == "taem" and len(m.polygon.points) >= 2 for m in footprints)
    assert len(footprints[0].polygon.points) >= 12
    first = np.array([(p.x, p.y) for p in footprints[0].polygon.points]) / FT_TO_M
    assert first[:, 0].max() > 120000.0 and first[:, 1].min() < 0.0 < first[:, 1].max()  # around the target
    banks = [command.bank for command in recorded["/taem/alpha_command"]]
    assert min(banks) < -0.01   # the plans bank left, towards the target
    plans = recorded["/taem/plan"]
    assert plans and all(len(plan.bank_nodes) == len(plan.energy_nodes) for plan in plans)
    # How late the plans flew (sim time from their state to their anchor), as the summary says.
    latencies = [(plan.anchor_stamp.sec - plan.state_stamp.sec) + (plan.anchor_stamp.nanosec
                                                                  - plan.state_stamp.nanosec) * 1e-9
                 for plan in plans]
    assert summary["plan_latency_s"]["max"] == pytest.approx(max(latencies))
    assert 0.0 <= summary["plan_latency_s"]["median"] <= summary["plan_latency_s"]["max"]
    statuses = recorded["/taem/guidance_status"]
    assert statuses[-1].target_reachable and 0.0 <= statuses[-1].target_plan_miss * M_TO_FT <= 500.0


def test_fly_to_a_runway_out_of_reach_warns_and_flies_to_the_nearest_point(ros_env, tmp_path):
    """A point 150,000 ft beyond the far edge straight ahead: the guidance says so (a WARN in /diagnostics),
    every command is finite, and the glide goes as far as the interface state lets it (the far edge). Paced at
    10x real time: in lockstep (about 50x here) the whole flight is 3 s of wall time, and in a run beside two
    busy campaign workers the guidance's out-of-reach WARN never reached the recording (only a late rejection's)."""
    summary = fly_to(ros_env, tmp_path, 300000.0, 0.0, 0.0, "--real-time-factor", "10")
    assert summary["end_reason"] == "INTERFACE_ENERGY" and summary["target_reachable"] is False
    assert summary["range_ft"] > 0.95 * 155989.0   # the footprint's far edge straight ahead (taem footprint)
    recorded = decoded_by_topic(Path(summary["mcap"]))
    warnings = [status.message for array in recorded["/diagnostics"] for status in array.status
                if status.name == "guidance_node: guidance" and status.level in (1, b"\x01")]
    assert any("target out of reach" in message for message in warnings), warnings
    assert recorded["/taem/guidance_status"][-1].target_reachable is False
    assert all(math.isfinite(c.alpha) and math.isfinite(c.bank) for c in recorded["/taem/alpha_command"])


def test_fly_in_a_profile_file_atmosphere_records_the_air_it_flew(ros_env, tmp_path):
    """The truth flies the file's air: every recorded state's density (2 qbar / V^2) is the file's,
    interpolated log-linearly by numpy from the CSV rows; the bag, the JSON and the report say so.
    The guidance is handed the same file as its forecast, so the density factor it learns against
    it is 1."""
    profile = tmp_path / "cape_july.csv"
    written = subprocess.run([ros_env.bin("taem"), "atmosphere", "--msis", "28.5", "-80.6", "2026-07-15T12:00",
                              "--out", str(profile)], env=ros_env, capture_output=True, text=True, timeout=60)
    assert written.returncode == 0, written.stderr
    out = tmp_path / "flight"
    result = subprocess.run([ros_env.bin("taem"), "fly", "--json", "--out", str(out), *SHORT_FLIGHT,
                             "--atmosphere-file", str(profile), "--guidance-atmosphere-file", str(profile)],
                            env=ros_env, capture_output=True, text=True, timeout=FLY_TIMEOUT_S)
    assert result.returncode == 0, result.stderr
    summary = json.loads(result.stdout)
    assert summary["atmosphere"] == summary["guidance_atmosphere"] == str(profile)
    assert summary["final_estimate"]["density_scale"] == pytest.approx(1.0, abs=0.005)
    recorded = decoded_by_topic(Path(summary["mcap"]))
    assert recorded["/taem/flight_summary"][-1].atmosphere == str(profile)
    rows = np.loadtxt(profile, delimiter=",", skiprows=1)
    states = recorded["/taem/state"]
    altitude_m = np.array([state.altitude for state in states])
    met = np.array([2.0 * state.dynamic_pressure / state.velocity**2 for state in states])
    assert met == pytest.approx(np.exp(np.interp(altitude_m, rows[:, 0], np.log(rows[:, 1]))), rel=1e-4)
    assert str(out / "report" / "atmosphere.png") in summary["figures"]


def test_fly_refuses_bad_input_before_starting_anything(ros_env, tmp_path):
    result = subprocess.run([ros_env.bin("taem"), "fly", "--out", str(tmp_path / "x"), "--lift-scale", "-1"],
                            env=ros_env, capture_output=True, text=True, timeout=60)
    assert result.returncode == 2
    assert result.stderr == ("taem fly: error: --lift-scale -1 is not allowed: it must be > 0 and <= 10 "
                             "(sim_node parameter lift_scale)\n")
    assert "Traceback" not in result.stderr
    assert not (tmp_path / "x").exists()
    bad = tmp_path / "bad.csv"
    bad.write_text("altitude_m,density_kg_m3,temperature_k\n0,1.2,288\n1000,-1,280\n")
    result = subprocess.run([ros_env.bin("taem"), "fly", "--out", str(tmp_path / "x"), "--atmosphere-file", str(bad)],
                            env=ros_env, capture_output=True, text=True, timeout=60)
    assert (result.returncode, result.stderr) == (2, f"taem fly: error: {bad} line 3: density_kg_m3 = -1 is not "
                                                     "allowed: it must be > 0\n")
    assert not (tmp_path / "x").exists()


@pytest.mark.parametrize("number", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_ctrl_c_or_sigterm_stops_every_node_and_keeps_a_readable_recording(ros_env, rclpy_context, tmp_path, number):
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from taem_msgs.msg import VehicleState

    from taem_sim.ros import qos

    watcher = Node("ctrl_c_watcher", context=rclpy_context)
    states = []
    watcher.create_subscription(VehicleState, qos.STATE_TOPIC, states.append, qos.STATE_QOS)
    executor = SingleThreadedExecutor(context=rclpy_context)
    executor.add_node(watcher)
    out = tmp_path / "flight"
    fly = subprocess.Popen([ros_env.bin("taem"), "fly", "--out", str(out), "--real-time-factor", "5"],
                           env=ros_env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    # Interrupt mid-flight: 20 s of sim time (4 s of wall time) after the first state.
    assert spin_until(executor, lambda: states and states[-1].time_since_start > 20.0, timeout=FLY_TIMEOUT_S)
    fly.send_signal(number)
    _, stderr = fly.communicate(timeout=60)
    assert fly.returncode == 128 + number, stderr
    assert "interrupted" in stderr and "Traceback" not in stderr
    assert processes_in_domain(ros_env.domain_id) == []
    recorded = decoded_by_topic(out / "flight" / "flight_0.mcap")
    assert len(recorded["/taem/state"]) > 10
