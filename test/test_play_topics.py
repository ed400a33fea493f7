"""``taem play`` and ``taem topics``: against a live graph of in-test nodes on the test's own domain.

Play republishes a recording (written here with known messages) and a node with use_sim_time
receives every message in order with the recorded bytes and follows the recorded /clock.
"""

import itertools
import subprocess

import pytest
import yaml

from conftest import spin_until
from taem_guidance.cli.main import main as taem
from taem_guidance.cli.play import playback_offsets_s
from taem_guidance.cli.topics import message_to_yaml, rate_statistics
from taem_guidance.recording.definitions import full_message_definition
from taem_guidance.recording.mcap_io import RecordedMessage, RecordingWriter, TopicInfo, load_recording

pytestmark = pytest.mark.ros

STEP_NS = 50_000_000
TICKS = 21


def test_playback_offsets_are_log_time_intervals_over_rate():
    messages = [RecordedMessage("/a", "std_msgs/msg/String", t, t, b"") for t in (5_000_000_000, 5_500_000_000,
                                                                                  7_000_000_000)]
    assert playback_offsets_s(messages, 2.0) == [0.0, 0.25, 1.0]
    assert playback_offsets_s([], 1.0) == []


def test_rate_statistics_of_regular_and_irregular_arrivals():
    regular = rate_statistics([0.0, 0.1, 0.2, 0.3, 0.4], window=100)
    assert regular.rate_hz == pytest.approx(10.0) and regular.std_interval_s == pytest.approx(0.0, abs=1e-12)
    last_two = rate_statistics([0.0, 1.0, 1.5, 1.75], window=2)
    assert (last_two.intervals, last_two.min_interval_s, last_two.max_interval_s) == (2, 0.25, 0.5)
    assert rate_statistics([3.0], window=10) is None


def test_messages_print_as_yaml_in_field_order():
    from taem_msgs.msg import GuidancePlan
    plan = GuidancePlan(plan_id=3, message="ok", energy_nodes=[1.0, 2.5])
    plan.header.stamp.sec = 12
    text = message_to_yaml(plan)
    assert text.startswith("header:\n  stamp:\n    sec: 12\n    nanosec: 0\n  frame_id: ''\nplan_id: 3\n")
    assert yaml.safe_load(text)["energy_nodes"] == [1.0, 2.5]
    assert list(yaml.safe_load(text)) == list(plan.get_fields_and_field_types())


def serialized(message) -> bytes:
    from rclpy.serialization import serialize_message
    return serialize_message(message)


def write_recording(path):
    """/clock every 50 ms from t = 100 s, a state per tick, one latched plan halfway."""
    from rosgraph_msgs.msg import Clock
    from taem_msgs.msg import GuidancePlan, VehicleState

    topics = {"/clock": "rosgraph_msgs/msg/Clock", "/taem/state": "taem_msgs/msg/VehicleState",
              "/taem/plan": "taem_msgs/msg/GuidancePlan"}
    with RecordingWriter(path) as writer:
        channels = {topic: writer.add_topic(TopicInfo(topic, type_name, full_message_definition(type_name)))
                    for topic, type_name in topics.items()}
        for i in range(TICKS):
            now_ns = 100_000_000_000 + i * STEP_NS
            clock = Clock()
            clock.clock.sec, clock.clock.nanosec = divmod(now_ns, 1_000_000_000)
            writer.write(channels["/clock"], serialized(clock), now_ns, now_ns)
            state = VehicleState(velocity=400.0 + i, time_since_start=i * 0.05)
            state.header.stamp = clock.clock
            writer.write(channels["/taem/state"], serialized(state), now_ns, now_ns)
            if i == TICKS // 2:
                plan = GuidancePlan(plan_id=7, message="replayed", alpha_deviation_nodes=[0.5, -0.5])
                writer.write(channels["/taem/plan"], serialized(plan), now_ns, now_ns)


def test_play_republishes_in_order_with_the_recorded_clock(ros_env, rclpy_context, tmp_path):
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter
    from rclpy.serialization import deserialize_message
    from taem_msgs.msg import GuidancePlan, VehicleState
    from taem_sim.ros import qos

    path = tmp_path / "flight.mcap"
    write_recording(path)
    node = rclpy.create_node("listener", context=rclpy_context,
                             parameter_overrides=[Parameter("use_sim_time", value=True)])
    executor = SingleThreadedExecutor(context=rclpy_context)
    executor.add_node(node)
    received = []   # (message, listener's sim time at receipt)
    node.create_subscription(VehicleState, "/taem/state", lambda m: received.append((m, node.get_clock().now())),
                             qos.STATE_QOS)
    plans = []
    node.create_subscription(GuidancePlan, "/taem/plan", plans.append, qos.PLAN_QOS)

    player = ros_env.popen([ros_env.bin("taem"), "play", str(path), "--rate", "2", "--wait-for-subscribers", "10"],
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    spin_until(executor, lambda: len(received) == TICKS and plans and player.poll() is not None, timeout=20)
    out, err = player.communicate(timeout=10)
    last_clock_ns = 100_000_000_000 + (TICKS - 1) * STEP_NS
    spin_until(executor, lambda: node.get_clock().now().nanoseconds == last_clock_ns, timeout=2)
    final_clock_ns = node.get_clock().now().nanoseconds
    executor.shutdown()
    node.destroy_node()

    assert player.returncode == 0, err
    assert f"played {2 * TICKS + 1} messages on 3 topics (0.500 s at rate 2)" in out
    assert [m.velocity for m, _ in received] == [400.0 + i for i in range(TICKS)]
    # Field by field (CDR padding bytes are not defined, so the bytes themselves may differ).
    recorded = [deserialize_message(m.data, VehicleState) for m in load_recording(path, {"/taem/state"}).messages]
    assert [m for m, _ in received] == recorded
    assert [(p.plan_id, p.message, list(p.alpha_deviation_nodes)) for p in plans] == [(7, "replayed", [0.5, -0.5])]
    # The listener's clock is the recorded /clock: it runs through the recorded times, ends at the last.
    clock_ns = [now.nanoseconds for _, now in received]
    assert clock_ns == sorted(clock_ns) and 100_000_000_000 <= clock_ns[-1] <= last_clock_ns
    assert final_clock_ns == last_clock_ns


def test_play_bad_input_exits_2(ros_env, monkeypatch, tmp_path, capsys):
    monkeypatch.setenv("ROS_DOMAIN_ID", str(ros_env.domain_id))  # the in-process player's domain
    path = tmp_path / "flight.mcap"
    write_recording(path)
    for args, message in ((["--topics", "/taem/nope"], "/taem/nope not in"), (["--rate", "0"], "--rate must be"),
                          (["--delay", "-1"], "--delay must be"),
                          (["--wait-for-subscribers", "1"], "no subscriber on /clock, /taem/plan, /taem/state")):
        assert taem(["play", str(path), *args]) == 2
        err = capsys.readouterr().err
        assert message in err and err.count("\n") == 1
    assert taem(["play", str(tmp_path / "missing.mcap")]) == 2
    assert "does not exist" in capsys.readouterr().err


@pytest.fixture
def live_publishers(rclpy_context):
    """A 20 Hz (wall) VehicleState publisher and a latched plan; yields (executor, spin_while(proc))."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from taem_msgs.msg import GuidancePlan, VehicleState
    from taem_sim.ros import qos

    node = rclpy.create_node("live", context=rclpy_context)
    executor = SingleThreadedExecutor(context=rclpy_context)
    executor.add_node(node)
    states = node.create_publisher(VehicleState, "/taem/state", qos.STATE_QOS)
    count = itertools.count()

    def publish_state():
        state = VehicleState(velocity=float(next(count)))
        state.header.frame_id = "taem"
        states.publish(state)

    node.create_timer(0.05, publish_state)
    node.create_publisher(GuidancePlan, "/taem/plan", qos.PLAN_QOS).publish(
        GuidancePlan(plan_id=4, message="latched", energy_nodes=[1.0, 2.0]))

    def run(ros_env, *args) -> tuple[int, str, str]:
        """Run ``taem topics ARGS`` while this process keeps publishing."""
        process = ros_env.popen([ros_env.bin("taem"), "topics", *args], stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True)
        spin_until(executor, lambda: process.poll() is not None, timeout=25)
        out, err = process.communicate(timeout=5)
        return process.returncode, out, err

    yield run
    executor.shutdown()
    node.destroy_node()


def test_topics_list_shows_names_and_types(ros_env, live_publishers):
    returncode, out, err = live_publishers(ros_env, "list", "-t")
    assert returncode == 0, err
    assert "/taem/state [taem_msgs/msg/VehicleState]" in out.splitlines()
    assert "/taem/plan [taem_msgs/msg/GuidancePlan]" in out.splitlines()


def test_topics_echo_prints_live_and_latched_messages(ros_env, live_publishers):
    returncode, out, err = live_publishers(ros_env, "echo", "/taem/state", "--count", "3")
    assert returncode == 0, err
    documents = [d for d in yaml.safe_load_all(out) if d]
    assert len(documents) == 3
    assert [d["header"]["frame_id"] for d in documents] == ["taem"] * 3
    velocities = [d["velocity"] for d in documents]
    assert velocities == [velocities[0] + i for i in range(3)]

    returncode, out, err = live_publishers(ros_env, "echo", "/taem/plan", "--once")
    assert returncode == 0, err
    plan = next(d for d in yaml.safe_load_all(out) if d)
    assert (plan["plan_id"], plan["message"], plan["energy_nodes"]) == (4, "latched", [1.0, 2.0])


def test_topics_hz_measures_the_publishing_rate(ros_env, live_publishers):
    returncode, out, err = live_publishers(ros_env, "hz", "/taem/state", "--duration", "2")
    assert returncode == 0, err
    final = out.strip().splitlines()[-1]
    assert final.startswith("/taem/state: average rate: ")
    assert 10.0 < float(final.split("average rate: ")[1].split()[0]) < 30.0   # a 20 Hz timer, loosely


def test_topics_bad_input_exits_2(ros_env):
    cases = ((["echo", "/taem/nothing_here", "--timeout", "0.5"], "no publisher on /taem/nothing_here"),
             (["echo", "taem/state"], "must be an absolute name"),
             (["echo", "/taem/state", "--count", "0"], "--count must be at least 1"),
             (["hz", "/taem/state", "--window", "0"], "--window must be at least 1"))
    processes = [ros_env.popen([ros_env.bin("taem"), "topics", *args], stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True) for args, _ in cases]
    for process, (_, message) in zip(processes, cases):
        _, err = process.communicate(timeout=30)
        assert process.returncode == 2 and message in err and err.count("\n") == 1, err
