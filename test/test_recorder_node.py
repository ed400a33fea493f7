"""recorder_node: what is published is what two independent readers find in the file.

An in-test node publishes known messages on every TAEM topic (a latched plan before the recorder
starts, a late /taem/* topic after), the recorder runs as its own process, and the closed file
is read back with mcap + mcap_ros2 and with rosbags. Also: a SIGKILLed recorder's bag folder (its
metadata.yaml, `taem mcap recover`, rosbags' rosbag2 reader), bad parameters, and a real flight of
the simulator node recorded by graph discovery into a bag folder.
"""

import signal
import subprocess
import time
from collections import Counter
from pathlib import Path

import pytest
import yaml
from mcap.exceptions import EndOfFile
from mcap.reader import make_reader
from mcap.records import Message
from mcap.stream_reader import StreamReader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader
from rosbags.rosbag2 import Reader as Rosbag2Reader

from conftest import spin_until
from taem_guidance.cli.main import main as taem
from taem_guidance.recording.definitions import RecordingError
from taem_guidance.recording.mcap_io import RecordingReader, load_recording

pytestmark = pytest.mark.ros

STATE_TOPIC, COMMAND_TOPIC, PLAN_TOPIC = "/taem/state", "/taem/alpha_command", "/taem/plan"
STATUS_TOPIC, SUMMARY_TOPIC, CLOCK_TOPIC = "/taem/guidance_status", "/taem/flight_summary", "/clock"
DIAGNOSTICS_TOPIC = "/diagnostics"   # recorded by default: the recorder's own status among them
EXTRA_TOPIC = "/taem/extra"   # not a TAEM topic: found by discovery
STEPS = 20
START_NS = 10_000_000_000
STEP_NS = 100_000_000


def start_recorder(ros_env, path: Path, *parameters: str) -> subprocess.Popen:
    args = [ros_env.bin("recorder_node"), "--ros-args", "-p", f"output_path:={path}"]
    for parameter in parameters:
        args += ["-p", parameter]
    return ros_env.popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def messages_so_far(path: Path) -> list:
    """Messages readable so far from a recording being written (none before its first chunk),
    without /diagnostics (the recorder publishes its own once a second)."""
    try:
        return [m for m in RecordingReader(path).messages() if m.topic != DIAGNOSTICS_TOPIC]
    except RecordingError:
        return []


def wait_for_messages(executor, path: Path, count: int, timeout: float = 10.0) -> int:
    """Spin until ``count`` messages can be read from the recorder's file; returns how many there are."""
    spin_until(executor, lambda: len(messages_so_far(path)) >= count, timeout=timeout, step=0.1)
    return len(messages_so_far(path))


def stop(process: subprocess.Popen, sig=signal.SIGINT) -> tuple[int, str, str]:
    process.send_signal(sig)
    out, err = process.communicate(timeout=15)
    return process.returncode, out, err


def stamp(ns: int):
    from builtin_interfaces.msg import Time
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


@pytest.fixture
def publisher_node(rclpy_context):
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    node = rclpy.create_node("test_publisher", context=rclpy_context)
    executor = SingleThreadedExecutor(context=rclpy_context)
    executor.add_node(node)
    yield node, executor
    executor.shutdown()
    node.destroy_node()


def make_plan(plan_id: int):
    from taem_msgs.msg import GuidancePlan
    plan = GuidancePlan(plan_id=plan_id, status=GuidancePlan.STATUS_ITERATION_LIMIT, message=f"plan {plan_id}",
                        energy_nodes=[4424.0, 20000.0, 31994.0], alpha_deviation_nodes=[0.01 * plan_id, 0.0, -0.02],
                        predicted_range=155000.0 + plan_id, solve_time=0.25 * plan_id, iterations=7)
    plan.header.stamp = stamp(START_NS + plan_id)
    return plan


def test_offered_qos_yaml_round_trips_to_a_playback_profile():
    from rclpy.qos import DurabilityPolicy, ReliabilityPolicy
    from taem_guidance.ros.graph import qos_to_dict, recorded_qos
    from taem_sim.ros import qos

    latched = yaml.safe_dump([qos_to_dict(qos.PLAN_QOS)])
    assert yaml.safe_load(latched)[0]["durability"] == "transient_local"
    profile = recorded_qos(latched, depth=5)
    assert (profile.reliability, profile.durability, profile.depth) == (
        ReliabilityPolicy.RELIABLE, DurabilityPolicy.TRANSIENT_LOCAL, 5)
    best_effort = dict(qos_to_dict(qos.STATE_QOS), reliability="best_effort")
    mixed = recorded_qos(yaml.safe_dump([qos_to_dict(qos.PLAN_QOS), best_effort]), depth=5)
    assert (mixed.reliability, mixed.durability) == (ReliabilityPolicy.BEST_EFFORT, DurabilityPolicy.VOLATILE)
    unknown = recorded_qos(yaml.safe_dump([dict(qos_to_dict(qos.STATE_QOS), reliability="unknown")]), depth=5)
    assert unknown.reliability == ReliabilityPolicy.RELIABLE
    assert recorded_qos("", 5) is None and recorded_qos("{not: [yaml", 5) is None and recorded_qos("3", 5) is None


def test_recorded_file_holds_what_was_published_for_both_readers(ros_env, publisher_node, tmp_path):
    from rclpy.duration import Duration
    from rosgraph_msgs.msg import Clock
    from std_msgs.msg import String
    from taem_msgs.msg import AlphaCommand, GuidanceStatus, VehicleState
    from taem_sim.ros import qos

    node, executor = publisher_node
    publishers = {
        # The profiles of the stack's own publishers (deep writer histories, see taem_sim.ros.qos).
        CLOCK_TOPIC: node.create_publisher(Clock, CLOCK_TOPIC, qos.CLOCK_PUBLISHER_QOS),
        STATE_TOPIC: node.create_publisher(VehicleState, STATE_TOPIC, qos.STATE_PUBLISHER_QOS),
        COMMAND_TOPIC: node.create_publisher(AlphaCommand, COMMAND_TOPIC, qos.COMMAND_PUBLISHER_QOS),
        PLAN_TOPIC: node.create_publisher(type(make_plan(1)), PLAN_TOPIC, qos.PLAN_QOS),
        STATUS_TOPIC: node.create_publisher(GuidanceStatus, STATUS_TOPIC, qos.STATUS_PUBLISHER_QOS),
    }
    # Latched before the recorder exists: transient_local must bring it in.
    publishers[PLAN_TOPIC].publish(make_plan(1))

    path = tmp_path / "flight.mcap"
    recorder = start_recorder(ros_env, path, "discovery_period_s:=0.2", "flush_period_s:=0.2")
    assert spin_until(executor, lambda: all(p.get_subscription_count() for p in publishers.values()), timeout=15)
    # Transient local with the whole test in its history: the recorder's reader may match this writer a
    # moment after the writer has matched it (CI lost the first message of a volatile one), and then
    # still gets every message on matching.
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    publishers[EXTRA_TOPIC] = node.create_publisher(String, EXTRA_TOPIC, QoSProfile(
        depth=STEPS, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL))
    assert spin_until(executor, lambda: publishers[EXTRA_TOPIC].get_subscription_count(), timeout=10), \
        "the recorder did not discover a late /taem/* topic"

    # The plan topic keeps only its last message for a late reader (latched, depth 1): the recorder's reader
    # may match its writer a moment after the writer has matched it, and must have plan 1, before the first
    # /clock (its log time 0), before plan 2 replaces it (CI once recorded 85 of 86, one plan: this).
    assert spin_until(executor, lambda: any(m.topic == PLAN_TOPIC for m in messages_so_far(path)), timeout=15,
                      step=0.1), "the latched plan never reached the recording"
    clock_ns = [START_NS + i * STEP_NS for i in range(STEPS)]
    for i, now_ns in enumerate(clock_ns):
        publishers[CLOCK_TOPIC].publish(Clock(clock=stamp(now_ns)))
        state = VehicleState(velocity=450.0 - i, altitude=21000.0 - 5.0 * i, energy_height=31000.0 - 9.0 * i,
                             mach=1.5, time_since_start=i * 0.1)
        state.header.stamp = stamp(now_ns)
        publishers[STATE_TOPIC].publish(state)
        command = AlphaCommand(alpha=0.1 + 0.001 * i, source=AlphaCommand.SOURCE_MAX_LD, state_stamp=stamp(now_ns))
        command.header.stamp = stamp(now_ns + 1000)
        publishers[COMMAND_TOPIC].publish(command)
        publishers[EXTRA_TOPIC].publish(String(data=f"extra {i}"))
        if i % 5 == 0:
            status = GuidanceStatus(active_source=AlphaCommand.SOURCE_MAX_LD, last_event=f"step {i}")
            status.header.stamp = stamp(now_ns)
            publishers[STATUS_TOPIC].publish(status)
    publishers[PLAN_TOPIC].publish(make_plan(2))
    for publisher in publishers.values():
        publisher.wait_for_all_acked(Duration(seconds=5))
    total = 1 + 4 * STEPS + STEPS // 5 + 1
    recorded = wait_for_messages(executor, path, total)
    # (Were one lost, which topic lost it says whether discovery, latching or a flush did.)
    assert recorded == total, f"{recorded} of {total} recorded: {Counter(m.topic for m in messages_so_far(path))}"

    returncode, out, err = stop(recorder)
    assert returncode == 0, err

    # Reader 1: mcap + mcap_ros2.
    with open(path, "rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        assert reader.get_header().profile == "ros2"
        summary = reader.get_summary()
        decoded = list(reader.iter_decoded_messages(log_time_order=False))
    by_topic: dict[str, list] = {}
    for item in decoded:
        by_topic.setdefault(item.channel.topic, []).append(item)
    own_diagnostics = [d.decoded_message.status[0] for d in by_topic.pop(DIAGNOSTICS_TOPIC)]
    assert own_diagnostics and {s.name for s in own_diagnostics} == {"recorder_node: recorder"}
    assert f"recorded {total + len(own_diagnostics)} messages on 7 topics to {path}" in out
    assert sum(map(len, by_topic.values())) == total
    assert [d.decoded_message.velocity for d in by_topic[STATE_TOPIC]] == [450.0 - i for i in range(STEPS)]
    assert [d.message.publish_time for d in by_topic[STATE_TOPIC]] == clock_ns
    assert [d.message.publish_time for d in by_topic[COMMAND_TOPIC]] == [ns + 1000 for ns in clock_ns]
    assert [d.decoded_message.clock.nanosec for d in by_topic[CLOCK_TOPIC]] == [ns % 10**9 for ns in clock_ns]
    assert [d.decoded_message.data for d in by_topic[EXTRA_TOPIC]] == [f"extra {i}" for i in range(STEPS)]
    plans = [d.decoded_message for d in by_topic[PLAN_TOPIC]]
    assert [(p.plan_id, p.message, list(p.alpha_deviation_nodes)) for p in plans] == [
        (1, "plan 1", [0.01, 0.0, -0.02]), (2, "plan 2", [0.02, 0.0, -0.02])]
    # Log time is the recorder's sim time at receipt: 0 before the first /clock, then a clock value.
    log_times = [d.message.log_time for d in decoded]
    assert set(log_times) <= {0, *clock_ns} and log_times == sorted(log_times)
    assert by_topic[PLAN_TOPIC][0].message.log_time == 0
    assert by_topic[STATE_TOPIC][-1].message.log_time >= clock_ns[-2]

    channels = {c.topic: c for c in summary.channels.values()}
    plan_qos = yaml.safe_load(channels[PLAN_TOPIC].metadata["offered_qos_profiles"])
    assert (plan_qos[0]["reliability"], plan_qos[0]["durability"]) == ("reliable", "transient_local")
    assert yaml.safe_load(channels[STATE_TOPIC].metadata["offered_qos_profiles"])[0]["durability"] == "volatile"

    # Reader 2: rosbags, which also recomputes each type's hash from the recorded schema text.
    with AnyReader([path]) as bag:
        assert {topic: info.msgtype for topic, info in bag.topics.items()} == {
            CLOCK_TOPIC: "rosgraph_msgs/msg/Clock", STATE_TOPIC: "taem_msgs/msg/VehicleState",
            COMMAND_TOPIC: "taem_msgs/msg/AlphaCommand", PLAN_TOPIC: "taem_msgs/msg/GuidancePlan",
            STATUS_TOPIC: "taem_msgs/msg/GuidanceStatus", EXTRA_TOPIC: "std_msgs/msg/String",
            DIAGNOSTICS_TOPIC: "diagnostic_msgs/msg/DiagnosticArray"}
        for topic, channel in channels.items():
            assert channel.metadata["topic_type_hash"] == bag.typestore.hash_rihs01(bag.topics[topic].msgtype)
        messages = [(c.topic, bag.deserialize(raw, c.msgtype)) for c, _, raw in bag.messages()
                    if c.topic != DIAGNOSTICS_TOPIC]
    assert len(messages) == total
    assert [m.alpha for t, m in messages if t == COMMAND_TOPIC] == [0.1 + 0.001 * i for i in range(STEPS)]
    assert [m.last_event for t, m in messages if t == STATUS_TOPIC] == [f"step {i}" for i in range(0, STEPS, 5)]


def bag_message_count(folder: Path) -> int:
    """The message count the bag folder's metadata.yaml states."""
    return yaml.safe_load((folder / "metadata.yaml").read_text())["rosbag2_bagfile_information"]["message_count"]


def test_sigkilled_recorder_leaves_a_bag_readable_to_its_last_chunk(ros_env, publisher_node, tmp_path, capsys):
    from rclpy.duration import Duration
    from taem_msgs.msg import VehicleState
    from taem_sim.ros import qos

    node, executor = publisher_node
    publisher = node.create_publisher(VehicleState, STATE_TOPIC, qos.STATE_PUBLISHER_QOS)
    bag = tmp_path / "killed"
    recorder = start_recorder(ros_env, bag, "flush_period_s:=0.2", f"topics:=['{STATE_TOPIC}']")
    assert spin_until(executor, lambda: publisher.get_subscription_count(), timeout=15)
    assert bag_message_count(bag) == 0  # metadata.yaml from the start
    for i in range(30):
        state = VehicleState(velocity=float(i))
        state.header.stamp = stamp(START_NS + i * STEP_NS)
        publisher.publish(state)
    publisher.wait_for_all_acked(Duration(seconds=5))
    assert wait_for_messages(executor, bag, 30) == 30
    # metadata.yaml follows each closed chunk.
    assert spin_until(executor, lambda: bag_message_count(bag) == 30, timeout=5)
    returncode, _, _ = stop(recorder, signal.SIGKILL)
    assert returncode == -signal.SIGKILL

    messages = []
    with open(bag / "killed_0.mcap", "rb") as stream, pytest.raises(EndOfFile):
        for record in StreamReader(stream).records:  # no footer: ends in EndOfFile
            if isinstance(record, Message):
                messages.append(record)
    assert len(messages) == 30
    with pytest.raises(RecordingError, match="without the MCAP footer"):
        load_recording(bag)

    recovered = tmp_path / "recovered"
    assert taem(["mcap", "recover", str(bag), str(recovered)]) == 0
    assert "recovered 30 messages on 1 topics" in capsys.readouterr().out
    with open(recovered / "recovered_0.mcap", "rb") as stream:
        decoded = list(make_reader(stream, decoder_factories=[DecoderFactory()]).iter_decoded_messages())
    assert [d.decoded_message.velocity for d in decoded] == [float(i) for i in range(30)]
    with Rosbag2Reader(recovered) as reader:  # through metadata.yaml
        assert reader.message_count == 30
        assert {c.topic: c.msgcount for c in reader.connections} == {STATE_TOPIC: 30}
        offered = reader.connections[0].ext.offered_qos_profiles[0]  # the graph tells policies, not depths
        assert (offered.reliability.name, offered.durability.name) == ("RELIABLE", "VOLATILE")


def test_bad_parameters_exit_2_with_one_line(ros_env, tmp_path):
    existing = tmp_path / "existing.mcap"
    existing.write_bytes(b"precious")
    cases = [
        ((existing,), "already exists"),
        ((tmp_path / "a.mcap", "flush_period_s:=-1.0"), "flush_period_s = -1.0 s is not allowed: it must be > 0"),
        ((tmp_path / "b.mcap", "topics:=['taem/state']"), "absolute topic names"),
        ((tmp_path / "no_such_dir" / "c.mcap",), "cannot create"),
    ]
    processes = [start_recorder(ros_env, path, *parameters) for (path, *parameters), _ in cases]
    for process, (_, message) in zip(processes, cases):
        out, err = process.communicate(timeout=30)
        assert process.returncode == 2, err
        assert message in err and "Traceback" not in err and err.strip().count("\n") == 0, err
    assert existing.read_bytes() == b"precious"
    assert not (tmp_path / "a.mcap").exists() and not (tmp_path / "b.mcap").exists()


@pytest.mark.slow
def test_a_simulated_flight_is_recorded_whole(ros_env, tmp_path, capsys):
    """The simulator alone (it flies its max-L/D backup without guidance) over a short energy span,
    recorded by discovery with the default topics into a bag folder; then reported."""
    path = tmp_path / "flight"
    recorder = start_recorder(ros_env, path, "discovery_period_s:=0.2")
    # The flight takes half a second of wall time: it starts once the recorder has matched the
    # simulator's state publisher (start_subscribers), as in `taem fly`.
    sim = ros_env.popen([ros_env.bin("sim_node"), "--ros-args", "-p", "real_time_factor:=100.0",
                         "-p", "start_subscribers:=1", "-p", "exit_on_finish:=true",
                         "-p", "interface_velocity_mps:=396.0", "-p", "interface_altitude_m:=20117.0"],
                        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    sim_out, _ = sim.communicate(timeout=60)
    assert sim.returncode == 0, sim_out
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline and not any(m.topic == SUMMARY_TOPIC for m in messages_so_far(path)):
        time.sleep(0.2)
    returncode, out, err = stop(recorder)
    assert returncode == 0, err

    recording = load_recording(path)
    counts = recording.message_counts()
    assert set(counts) == {CLOCK_TOPIC, STATE_TOPIC, SUMMARY_TOPIC, DIAGNOSTICS_TOPIC} and counts[SUMMARY_TOPIC] == 1, \
        (out, sim_out)
    with open(path / "flight_0.mcap", "rb") as stream:
        decoded = list(make_reader(stream, decoder_factories=[DecoderFactory()]).iter_decoded_messages())
    summary = next(d.decoded_message for d in decoded if d.channel.topic == SUMMARY_TOPIC)
    states = [d for d in decoded if d.channel.topic == STATE_TOPIC]
    clocks = [d.decoded_message.clock for d in decoded if d.channel.topic == CLOCK_TOPIC]
    assert summary.end_reason == 0  # END_INTERFACE_ENERGY
    # No gaps: consecutive states one state period apart, the first within the first second, the
    # last at the end of the flight.
    times = [d.decoded_message.time_since_start for d in states]
    assert times[0] < 1.0 and times[-1] == pytest.approx(summary.flight_time)
    assert max(b - a for a, b in zip(times, times[1:])) < 0.1 + 1e-6
    assert all(d.message.publish_time == d.decoded_message.header.stamp.sec * 10**9 +
               d.decoded_message.header.stamp.nanosec for d in states)
    assert states[-1].decoded_message.energy_height == pytest.approx(summary.final_energy_height, rel=1e-9)
    assert len(clocks) >= summary.steps - 20
    with Rosbag2Reader(path) as bag:
        assert bag.message_count == len(decoded)
        assert {c.topic: c.msgcount for c in bag.connections} == counts

    report = tmp_path / "report"
    assert taem(["report", str(path), "--out", str(report)]) == 0
    capsys.readouterr()
    assert (report / "summary.json").exists() and (report / "energy_profiles.png").stat().st_size > 10_000

