"""The live view: the Foxglove WebSocket stream (recording.live), `taem fly --live`, `taem play --live`,
and the shipped layout (recording.layout, config/foxglove_layout.json).

The client is one nobody here wrote: @foxglove/ws-protocol's FoxgloveClient, decoding with Foxglove's
own CDR reader from the advertised schemas (test/foxglove_client, installed by `make test` with npm
ci). The tests that need it skip, saying why, where Node or that install is missing.
"""

import json
import shutil
import socket
import subprocess
import time
from pathlib import Path

import pytest
from rclpy.serialization import serialize_message

from taem_msgs.msg import AlphaCommand, VehicleState

from taem_guidance.recording.definitions import full_message_definition
from taem_guidance.recording.layout import TABS, layout_json, message_paths, path_fields
from taem_guidance.recording.live import LiveError, LiveStream
from taem_guidance.recording.settings import PARAMETER_DEFAULTS, settings_from
from taem_guidance.ros.graph import TAEM_TOPICS
from test_fly import FLY_TIMEOUT_S, SHORT_FLIGHT, decoded_by_topic

ROOT = Path(__file__).resolve().parent.parent
CLIENT_DIR = ROOT / "test" / "foxglove_client"
CLIENT = CLIENT_DIR / "client.mjs"
LAYOUT = ROOT / "config" / "foxglove_layout.json"
CLIENT_TIMEOUT_S = 60

needs_client = pytest.mark.skipif(
    shutil.which("node") is None or not (CLIENT_DIR / "node_modules" / "@foxglove" / "ws-protocol").is_dir(),
    reason="needs Node.js and test/foxglove_client/node_modules (make test runs npm ci there when npm is installed)")


def free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def start_client(url: str, out: Path, topics, *flags: str) -> subprocess.Popen:
    return subprocess.Popen(["node", str(CLIENT), *flags, url, str(out), *topics],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def client_lines(client: subprocess.Popen, out: Path) -> tuple[list[dict], dict]:
    """The messages the client decoded and its final counts, once the server has closed."""
    _, stderr = client.communicate(timeout=CLIENT_TIMEOUT_S)
    assert client.returncode == 0, stderr
    lines = [json.loads(line) for line in out.read_text().splitlines()]
    assert lines[-1]["done"], stderr
    return lines[:-1], lines[-1]["counts"]


def _fields(type_name: str) -> set[str]:
    """The field names of a message type (the first section of its ros2msg definition)."""
    main = full_message_definition(type_name).split("\n===")[0]
    lines = (line.split("#")[0].split() for line in main.splitlines())
    return {words[1] for words in lines if len(words) >= 2 and "=" not in words[1]}


# -- the layout (no ROS, no Node) -----------------------------------------------------------------

def test_the_layout_file_is_generated_from_the_views_and_holds_the_panels():
    assert LAYOUT.read_text() == layout_json(), "config/foxglove_layout.json is stale: run make docs"
    layout = json.loads(LAYOUT.read_text())

    def panels(node):
        if node.get("type") == "panel":
            yield node
        for child in [*node.get("tabs", []), *node.get("items", [])]:
            yield from panels(child["content"])

    found = list(panels(layout["content"]))
    by_type: dict[str, list[dict]] = {}
    for panel in found:
        by_type.setdefault(panel["panelType"], []).append(panel)
    plotted = {path["value"] for panel in by_type["Plot"] for path in panel["config"]["paths"]}
    assert {"/taem/state.altitude", "/taem/state.velocity", "/taem/state.flight_path_angle",
            "/taem/alpha_command.alpha", "/taem/state.alpha", "/taem/guidance_status.lift_scale",
            "/taem/guidance_status.density_scale", "/taem/guidance_status.tailwind",
            "/taem/plan.predicted_velocity[:]"} <= plotted
    sources = {path["value"] for panel in by_type["StateTransitions"] for path in panel["config"]["paths"]}
    assert "/taem/alpha_command.source" in sources
    assert [panel["config"]["topicPath"] for panel in by_type["RawMessages"]] == ["/taem/guidance_status"]
    assert {"DiagnosticsSummary", "DiagnosticsDetail"} <= set(by_type)
    # The energy profile: the latest plan's predicted track against the flown one, both in energy height.
    (profile,) = [panel for panel in by_type["Plot"] if panel["title"].startswith("energy profile")]
    assert [(p["value"], p["xValuePath"], p["timeRange"]) for p in profile["config"]["paths"]] == [
        ("/taem/plan.predicted_velocity[:]", "/taem/plan.predicted_energy_height[:]", "latest"),
        ("/taem/state.velocity", "/taem/state.energy_height", "all")]
    assert len([view for _, views in TABS for view in views]) + 3 == len(found)


def test_every_path_of_the_layout_names_a_field_of_its_topics_message():
    assert len(message_paths()) >= 15
    for topic, fields in path_fields().items():
        type_name, _ = TAEM_TOPICS[topic]
        assert fields <= _fields(type_name), f"{topic}: {sorted(fields - _fields(type_name))} not in {type_name}"


# -- the stream itself ------------------------------------------------------------------------------

def test_a_bad_address_or_a_port_in_use_is_one_line():
    with pytest.raises(LiveError, match=r"^live_address must be an IPv4 or IPv6 address .* got 'localhost'$"):
        LiveStream("localhost", 0)
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        with pytest.raises(LiveError, match=rf"^cannot stream live on 127.0.0.1 port {port}: .*in use"):
            LiveStream("127.0.0.1", port)
    with pytest.raises(ValueError, match="live_address must be an IPv4 or IPv6 address"):
        settings_from({**PARAMETER_DEFAULTS, "live_address": "not an address"})
    with pytest.raises(ValueError, match="live_port = 70000 .* outside the allowed range"):
        settings_from({**PARAMETER_DEFAULTS, "live_port": 70000})
    assert settings_from(PARAMETER_DEFAULTS).live is False  # off unless asked for
    assert PARAMETER_DEFAULTS["live_address"] == "127.0.0.1"


@needs_client
def test_a_foxglove_client_decodes_what_the_stream_sends_and_a_client_sending_garbage_is_answered(tmp_path):
    stream = LiveStream("127.0.0.1", 0)
    try:
        for topic in ("/taem/state", "/taem/alpha_command"):
            type_name = TAEM_TOPICS[topic][0]
            stream.add_topic(topic, type_name, full_message_definition(type_name))
        good = start_client(stream.url, tmp_path / "good.jsonl", ["/taem/state", "/taem/alpha_command"])
        bad = start_client(stream.url, tmp_path / "bad.jsonl", ["/taem/state"], "--garbage")
        deadline = time.monotonic() + CLIENT_TIMEOUT_S
        while stream.health.clients < 2:
            assert time.monotonic() < deadline, stream.health
            time.sleep(0.05)
        time.sleep(0.2)  # both subscriptions of the good client
        sent = []
        for i in range(200):
            state = VehicleState(velocity=450.0 - i, altitude=21336.0 - 0.5 * i, alpha=0.1 + 1e-4 * i)
            state.header.stamp.sec, state.header.stamp.nanosec = i // 10, (i % 10) * 100_000_000
            command = AlphaCommand(alpha=0.2 - 1e-4 * i, source=AlphaCommand.SOURCE_OPTIMAL_PLAN, plan_id=i)
            log_time_ns = 1_000_000_000 + i * 100_000_000
            stream.send("/taem/state", serialize_message(state), log_time_ns)
            stream.send("/taem/alpha_command", serialize_message(command), log_time_ns)
            stream.set_time(log_time_ns)
            sent.append((log_time_ns, state, command))
        time.sleep(0.5)
        health = stream.health
    finally:
        stream.close()
    lines, counts = client_lines(good, tmp_path / "good.jsonl")
    assert counts == {"/taem/state": 200, "/taem/alpha_command": 200}
    states = [line for line in lines if line["topic"] == "/taem/state"]
    commands = [line for line in lines if line["topic"] == "/taem/alpha_command"]
    for (log_time_ns, state, command), got_state, got_command in zip(sent, states, commands):
        assert int(got_state["log_time_ns"]) == log_time_ns == int(got_command["log_time_ns"])
        assert got_state["schema"] == "taem_msgs/msg/VehicleState"
        assert (got_state["message"]["velocity"], got_state["message"]["altitude"], got_state["message"]["alpha"]) \
            == (state.velocity, state.altitude, state.alpha)
        assert got_state["message"]["header"]["stamp"] == {"sec": state.header.stamp.sec,
                                                           "nanosec": state.header.stamp.nanosec}
        assert (got_command["message"]["alpha"], got_command["message"]["source"], got_command["message"]["plan_id"]) \
            == (command.alpha, command.source, command.plan_id)
    # The garbage was answered and counted; the client that sent it was still served.
    assert health.client_errors == 3 and "Invalid message" in health.last_client_error
    assert health.messages_sent == 400
    _, bad_counts = client_lines(bad, tmp_path / "bad.jsonl")
    assert bad_counts == {"/taem/state": 200}


# -- taem fly --live and taem play --live ------------------------------------------------------------

def test_fly_live_refuses_a_port_in_use_before_starting_anything(ros_env, tmp_path):
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        result = subprocess.run([ros_env.bin("taem"), "fly", "--live", "--live-port", str(port),
                                 "--out", str(tmp_path / "f")], env=ros_env, capture_output=True, text=True,
                                timeout=60)
    assert result.returncode == 2
    assert result.stderr.splitlines() == [f"taem fly: error: cannot stream live on 127.0.0.1 port {port}: "
                                          "Address already in use"]
    assert not (tmp_path / "f").exists()


@pytest.mark.ros
@pytest.mark.slow
@needs_client
def test_fly_live_streams_every_recorded_message_and_play_live_streams_the_recording(ros_env, tmp_path):
    port = free_port()
    url = f"ws://127.0.0.1:{port}"
    watched = ["/taem/state", "/taem/alpha_command", "/taem/plan"]
    # Started first: they retry until the recorder's stream is up, and subscribe before the flight starts.
    good = start_client(url, tmp_path / "good.jsonl", watched)
    bad = start_client(url, tmp_path / "bad.jsonl", ["/taem/state"], "--garbage")
    stalled = start_client(url, tmp_path / "stalled.jsonl", watched, "--stall")
    out = tmp_path / "flight"
    result = subprocess.run([ros_env.bin("taem"), "fly", "--json", "--live", "--live-port", str(port),
                             "--out", str(out), *SHORT_FLIGHT, "--interface-mode", "energy"],
                            env=ros_env, capture_output=True, text=True, timeout=FLY_TIMEOUT_S)
    assert result.returncode == 0, result.stderr
    summary = json.loads(result.stdout)
    assert summary["live_url"] == url and f"live           {url}" in result.stderr
    assert summary["end_reason"] == "INTERFACE_ENERGY"

    lines, counts = client_lines(good, tmp_path / "good.jsonl")
    recorded = decoded_by_topic(out / "flight" / "flight_0.mcap")
    assert counts == {topic: len(recorded[topic]) for topic in watched}, "the live view lost messages"
    assert counts["/taem/state"] > 1000
    live_states = [line["message"] for line in lines if line["topic"] == "/taem/state"]
    for live, state in zip(live_states, recorded["/taem/state"]):
        assert (live["altitude"], live["velocity"], live["energy_height"], live["header"]["stamp"]["nanosec"]) == \
            (state.altitude, state.velocity, state.energy_height, state.header.stamp.nanosec)
    live_commands = [line["message"] for line in lines if line["topic"] == "/taem/alpha_command"]
    assert [(c["alpha"], c["source"]) for c in live_commands] == \
        [(c.alpha, c.source) for c in recorded["/taem/alpha_command"]]
    live_plans = [line["message"] for line in lines if line["topic"] == "/taem/plan"]
    assert [p["predicted_velocity"] for p in live_plans] == [list(p.predicted_velocity) for p in recorded["/taem/plan"]]
    # The client that sent garbage was answered, served, and reported as a WARN of the recorder.
    _, bad_counts = client_lines(bad, tmp_path / "bad.jsonl")
    assert bad_counts == {"/taem/state": len(recorded["/taem/state"])}
    warnings = [status.message for array in recorded["/diagnostics"] for status in array.status
                if status.name.startswith("recorder_node") and status.level == 1]
    assert warnings and "invalid messages from live clients ignored" in warnings[0]
    # The stalled client did not hold anything up; it lost what did not fit its queue, oldest first.
    stalled.communicate(timeout=CLIENT_TIMEOUT_S)

    # The recording, streamed by taem play --live at 2x, reaches a client whole. (A client that falls a
    # queue of 1,024 behind loses the oldest, as a live view should: beside a second test worker a Node
    # client once got 1,533 of 1,601 states at 20x, about 1,000 messages a second, and 1,548 of 1,602 at
    # 5x on a clean clone's `make test`. 2x, ~80 messages a second, leaves the queue 13 s of slack.)
    player_port = free_port()
    replay = start_client(f"ws://127.0.0.1:{player_port}", tmp_path / "replay.jsonl", watched)
    played = subprocess.run([ros_env.bin("taem"), "play", str(out / "flight"), "--live", "--live-port",
                             str(player_port), "--rate", "2", "--delay", "3", "--wait-for-subscribers", "30"],
                            env=ros_env, capture_output=True, text=True, timeout=FLY_TIMEOUT_S)
    assert played.returncode == 0, played.stderr
    assert f"streaming live on ws://127.0.0.1:{player_port}" in played.stdout
    _, replay_counts = client_lines(replay, tmp_path / "replay.jsonl")
    assert replay_counts == counts
