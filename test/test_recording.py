"""taem_guidance.recording.mcap_io and ``taem mcap``: files in rosbag2's MCAP layout that two independent
readers (mcap + mcap_ros2, rosbags) open, decode and agree on; truncated and damaged files read up
to their last good chunk and recovered whole; rosbag2 bag folders whose metadata.yaml is what
rosbags' own rosbag2 writer writes for the same content. No ROS runtime: CDR comes from mcap_ros2's
encoder.
"""

import json
import shutil
from pathlib import Path

import pytest
from mcap.exceptions import EndOfFile
from mcap.reader import make_reader
from mcap.records import Message
from mcap.stream_reader import StreamReader
from mcap.writer import Writer
from mcap_ros2._dynamic import serialize_dynamic
from mcap_ros2.decoder import DecoderFactory
import yaml
from rosbags.highlevel import AnyReader
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
from rosbags.rosbag2 import Reader as Rosbag2Reader
from rosbags.rosbag2 import StoragePlugin
from rosbags.rosbag2 import Writer as Rosbag2Writer
from rosbags.typesys import Stores, get_typestore, get_types_from_msg

from conftest import REPO
from taem_guidance.cli.main import main as taem
from taem_guidance.recording.definitions import (
    DEFINITION_SEPARATOR, RecordingError, full_message_definition, leading_stamp_ns, message_constants,
    package_share_directory, starts_with_stamp,
)
from taem_guidance.recording.mcap_io import (
    BagWriter, ReadEnd, RecordingReader, RecordingWriter, TopicInfo, load_recording, open_writer,
    recover_recording,
)

TAEM_TYPES = ["taem_msgs/msg/AlphaCommand", "taem_msgs/msg/FlightSummary", "taem_msgs/msg/GuidancePlan",
              "taem_msgs/msg/GuidanceStatus", "taem_msgs/msg/VehicleState"]
STATE, PLAN, CLOCK = "taem_msgs/msg/VehicleState", "taem_msgs/msg/GuidancePlan", "rosgraph_msgs/msg/Clock"


def share_directory(package: str) -> Path:
    """taem_msgs from the source tree (no build needed), everything else installed."""
    return REPO / "msg_defs" if package == "taem_msgs" else package_share_directory(package)


def definition(type_name: str) -> str:
    return full_message_definition(type_name, share_directory)


# What a reliable keep-last-10 publisher offers, in rosbag2's v9 YAML (as taem_guidance.ros.graph writes it).
OFFERED_QOS = [{"history": "keep_last", "depth": 10, "reliability": "reliable", "durability": "volatile",
                "deadline": {"sec": 0, "nsec": 0}, "lifespan": {"sec": 0, "nsec": 0}, "liveliness": "automatic",
                "liveliness_lease_duration": {"sec": 0, "nsec": 0}, "avoid_ros_namespace_conventions": False}]


def type_hash(type_name: str) -> str:
    """The REP-2011 hash of a type, computed by rosbags from its definition."""
    typestore = get_typestore(Stores.EMPTY)
    typestore.register(get_types_from_msg(definition(type_name), type_name))
    return typestore.hash_rihs01(type_name)


def topic_info(topic: str, type_name: str) -> TopicInfo:
    return TopicInfo(topic, type_name, definition(type_name), yaml.safe_dump(OFFERED_QOS), type_hash(type_name))


def encoder(type_name: str):
    return serialize_dynamic(type_name, definition(type_name))[type_name]


def state(i: int) -> dict:
    """A VehicleState with values that identify message ``i``."""
    return {"header": {"stamp": {"sec": i, "nanosec": 250_000_000}, "frame_id": "taem"},
            "velocity": 450.0 - i, "flight_path_angle": -0.1 - 0.001 * i, "altitude": 21000.0 - 10 * i,
            "downrange": 100.0 * i, "energy_height": 31000.0 - 20 * i, "mach": 1.5 - 0.01 * i,
            "dynamic_pressure": 7000.0 + i, "alpha": 0.1, "time_since_start": float(i)}


def plan(i: int) -> dict:
    return {"header": {"stamp": {"sec": i, "nanosec": 0}, "frame_id": ""}, "plan_id": i, "status": 0,
            "message": f"plan {i}", "state_stamp": {"sec": i, "nanosec": 0},
            "energy_nodes": [4000.0, 20000.0, 32000.0], "alpha_deviation_nodes": [0.01 * i, 0.0, -0.02],
            "predicted_range": 150000.0 + i, "predicted_final_velocity": 164.0,
            "predicted_final_altitude": 3048.0, "predicted_final_flight_path_angle": -0.1,
            "predicted_flight_time": 780.0, "solve_time": 0.5, "iterations": 20}


def write_flight(path: Path, states: int = 60, flush_every: int = 10, chunk_size_bytes: int = 1 << 20) -> None:
    """Clock, states (one chunk per ``flush_every`` states) and a plan every 20 states."""
    encode_state, encode_plan, encode_clock = encoder(STATE), encoder(PLAN), encoder(CLOCK)
    with open_writer(path, chunk_size_bytes=chunk_size_bytes) as writer:  # a bag folder unless *.mcap
        clock = writer.add_topic(topic_info("/clock", CLOCK))
        states_channel = writer.add_topic(topic_info("/taem/state", STATE))
        plans = writer.add_topic(topic_info("/taem/plan", PLAN))
        for i in range(states):
            stamp_ns = i * 1_000_000_000 + 250_000_000
            writer.write(clock, encode_clock({"clock": {"sec": i, "nanosec": 250_000_000}}), stamp_ns, stamp_ns)
            writer.write(states_channel, encode_state(state(i)), stamp_ns, stamp_ns)
            if i % 20 == 0:
                writer.write(plans, encode_plan(plan(i)), stamp_ns, i * 1_000_000_000)
            if (i + 1) % flush_every == 0:
                writer.flush()


def mcap_decoded(path: Path) -> list:
    with open(path, "rb") as stream:
        return list(make_reader(stream, decoder_factories=[DecoderFactory()]).iter_decoded_messages())


def rosbags_messages(path: Path) -> list[tuple[str, object]]:
    with AnyReader([path]) as reader:
        return [(connection.topic, reader.deserialize(raw, connection.msgtype))
                for connection, _, raw in reader.messages()]


# ---------------------------------------------------------------------------------------------
# Schema text
# ---------------------------------------------------------------------------------------------

def test_schema_text_is_root_then_each_dependency_once_after_80_equals():
    text = definition("taem_msgs/msg/AlphaCommand")
    sections = text.split(f"\n{DEFINITION_SEPARATOR}\n")
    assert sections[0] == (REPO / "msg_defs/msg/AlphaCommand.msg").read_text()
    headers = [section.split("\n", 1)[0] for section in sections[1:]]
    # Header's own Time dependency is already listed: each type appears once.
    assert headers == ["MSG: builtin_interfaces/Time", "MSG: std_msgs/Header"]
    assert sections[2].split("\n", 1)[1] == (package_share_directory("std_msgs") / "msg/Header.msg").read_text()
    assert all(len(line) == 80 for line in text.splitlines() if set(line) == {"="})


@pytest.mark.parametrize("type_name", TAEM_TYPES)
def test_schema_text_hashes_to_the_type_hash_rosidl_generated(type_name):
    """rosbags computes the REP-2011 type hash from our text; the build computed it from the .msg."""
    package, _, name = type_name.split("/")
    description = REPO / "install" / package / "share" / package / "msg" / f"{name}.json"
    if not description.exists():
        pytest.skip("taem_msgs not built (make build)")
    hashes = {h["type_name"]: h["hash_string"] for h in json.loads(description.read_text())["type_hashes"]}
    typestore = get_typestore(Stores.EMPTY)
    typestore.register(get_types_from_msg(definition(type_name), type_name))
    assert typestore.hash_rihs01(type_name) == hashes[type_name]


def test_stamp_detection_and_reading():
    for type_name in TAEM_TYPES + [CLOCK]:
        assert starts_with_stamp(type_name, definition(type_name)), type_name
    assert not starts_with_stamp("std_msgs/msg/String", definition("std_msgs/msg/String"))
    assert not starts_with_stamp("builtin_interfaces/msg/Time", definition("builtin_interfaces/msg/Time"))
    little = encoder(STATE)(state(7))
    assert leading_stamp_ns(little) == 7_250_000_000
    big = b"\x00\x00\x00\x00" + (7).to_bytes(4, "big") + (250_000_000).to_bytes(4, "big")
    assert leading_stamp_ns(big) == 7_250_000_000
    assert leading_stamp_ns(b"\x00\x01\x00") is None


def test_constants_come_from_the_root_definition():
    assert message_constants(definition("taem_msgs/msg/AlphaCommand")) == {
        "SOURCE_OPTIMAL_PLAN": 0, "SOURCE_MAX_LD": 1, "SOURCE_CDPQEG": 2, "SOURCE_CVQEG": 3, "SOURCE_TRAINED": 4}
    assert message_constants(definition(STATE)) == {}


def test_unknown_package_or_type_is_a_clear_error():
    with pytest.raises(RecordingError, match="no message definitions of package 'no_such_msgs'"):
        full_message_definition("no_such_msgs/msg/Thing")
    with pytest.raises(RecordingError, match="no definition of std_msgs/msg/NoSuchType"):
        full_message_definition("std_msgs/msg/NoSuchType")
    with pytest.raises(RecordingError, match="not of the form pkg/msg/Type"):
        full_message_definition("VehicleState")


# ---------------------------------------------------------------------------------------------
# Complete files: two independent readers
# ---------------------------------------------------------------------------------------------

def test_file_has_rosbag2_layout(tmp_path):
    path = tmp_path / "flight.mcap"
    write_flight(path, states=30)
    with open(path, "rb") as stream:
        reader = make_reader(stream)
        assert reader.get_header().profile == "ros2"
        summary = reader.get_summary()
    assert {s.name: s.encoding for s in summary.schemas.values()} == {CLOCK: "ros2msg", STATE: "ros2msg",
                                                                      PLAN: "ros2msg"}
    assert summary.schemas[1].data.decode() == definition(CLOCK)
    assert {c.topic: c.message_encoding for c in summary.channels.values()} == {
        "/clock": "cdr", "/taem/state": "cdr", "/taem/plan": "cdr"}
    assert all(set(c.metadata) == {"offered_qos_profiles", "topic_type_hash"} for c in summary.channels.values())
    assert summary.statistics.message_count == 30 + 30 + 2
    assert len(summary.chunk_indexes) == 3 and {c.compression for c in summary.chunk_indexes} == {"lz4"}


def test_every_message_decodes_with_mcap_ros2_and_rosbags_to_what_was_written(tmp_path):
    path = tmp_path / "flight.mcap"
    write_flight(path, states=25)
    decoded = mcap_decoded(path)
    assert len(decoded) == 25 + 25 + 2
    states = [d.decoded_message for d in decoded if d.channel.topic == "/taem/state"]
    assert [s.velocity for s in states] == [state(i)["velocity"] for i in range(25)]
    assert [s.header.stamp.sec for s in states] == list(range(25))
    plans = [d for d in decoded if d.channel.topic == "/taem/plan"]
    assert [list(p.decoded_message.alpha_deviation_nodes) for p in plans] == [[0.0, 0.0, -0.02], [0.2, 0.0, -0.02]]
    assert [p.message.publish_time for p in plans] == [0, 20_000_000_000]
    assert [p.message.log_time for p in plans] == [250_000_000, 20_250_000_000]

    by_rosbags = rosbags_messages(path)
    assert [m.velocity for topic, m in by_rosbags if topic == "/taem/state"] == [s.velocity for s in states]
    assert [m.message for topic, m in by_rosbags if topic == "/taem/plan"] == ["plan 0", "plan 20"]
    assert [m.clock.sec for topic, m in by_rosbags if topic == "/clock"] == list(range(25))


def test_reader_reads_back_topics_and_times(tmp_path):
    path = tmp_path / "flight.mcap"
    write_flight(path, states=12)
    recording = load_recording(path)
    assert recording.message_counts() == {"/clock": 12, "/taem/state": 12, "/taem/plan": 1}
    assert recording.topics["/taem/state"].definition == definition(STATE)
    assert recording.log_time_span_ns() == (250_000_000, 11_250_000_000)
    assert load_recording(path, topics={"/taem/plan"}).message_counts()["/taem/plan"] == 1


def test_writer_closes_chunks_by_size(tmp_path):
    path = tmp_path / "flight.mcap"
    write_flight(path, states=40, flush_every=10_000, chunk_size_bytes=1000)
    with open(path, "rb") as stream:
        summary = make_reader(stream).get_summary()
    # ~130 bytes per state and 16 per clock tick: a chunk every ~7 steps, none above the limit by much.
    assert len(summary.chunk_indexes) > 4
    assert len(mcap_decoded(path)) == 40 + 40 + 2


def test_writer_never_overwrites(tmp_path):
    path = tmp_path / "flight.mcap"
    path.write_bytes(b"keep me")
    with pytest.raises(RecordingError, match="already exists"):
        RecordingWriter(path)
    assert path.read_bytes() == b"keep me"


# ---------------------------------------------------------------------------------------------
# Killed recorder, truncation, damage, recovery
# ---------------------------------------------------------------------------------------------

def killed_recording(tmp_path: Path, flushed: int, unflushed: int, bag: bool = False) -> Path:
    """What a SIGKILL leaves: the bytes the writer had handed to the OS, no summary, no footer (and
    of a bag folder also its metadata.yaml as of the last closed chunk)."""
    encode_state = encoder(STATE)
    writer = open_writer(tmp_path / ("live" if bag else "live.mcap"))
    channel = writer.add_topic(topic_info("/taem/state", STATE))
    for i in range(flushed + unflushed):
        writer.write(channel, encode_state(state(i)), i, i)
        if i % 10 == 9 and i < flushed:
            writer.flush()
    if bag:
        killed = tmp_path / "killed"
        shutil.copytree(writer.location, killed)
    else:
        killed = tmp_path / "killed.mcap"
        killed.write_bytes(writer.path.read_bytes())
    writer.close()
    return killed


def test_killed_file_reads_to_its_last_chunk_with_mcaps_stream_reader(tmp_path):
    killed = killed_recording(tmp_path, flushed=30, unflushed=7)
    messages = []
    with open(killed, "rb") as stream, pytest.raises(EndOfFile):
        for record in StreamReader(stream).records:
            if isinstance(record, Message):
                messages.append(record)
    assert len(messages) == 30


def test_killed_file_is_refused_with_a_hint_and_recovered_whole(tmp_path, capsys):
    killed = killed_recording(tmp_path, flushed=30, unflushed=7)
    with pytest.raises(RecordingError, match="without the MCAP footer after 30 messages.*taem mcap recover"):
        load_recording(killed)
    assert taem(["mcap", "info", str(killed)]) == 2
    assert "taem mcap recover" in capsys.readouterr().err

    recovered = tmp_path / "recovered.mcap"
    assert taem(["mcap", "recover", str(killed), str(recovered)]) == 0
    assert capsys.readouterr().out.startswith(f"recovered 30 messages on 1 topics into {recovered}")
    assert [m.decoded_message.velocity for m in mcap_decoded(recovered)] == [state(i)["velocity"] for i in range(30)]
    assert len(rosbags_messages(recovered)) == 30
    assert load_recording(recovered).message_counts() == {"/taem/state": 30}


def test_recovery_keeps_exactly_the_complete_chunks_at_every_cut(tmp_path):
    path = tmp_path / "flight.mcap"
    write_flight(path, states=40, flush_every=10)
    data = path.read_bytes()
    with open(path, "rb") as stream:
        chunks = make_reader(stream).get_summary().chunk_indexes
    ends = [c.chunk_start_offset + c.chunk_length for c in chunks]
    # Each chunk: 10 clock ticks, 10 states, and a plan in chunks 0 and 2.
    per_chunk = [21, 20, 21, 20]
    for cut in range(60, ends[-1] + 200, 331):
        cut_path = tmp_path / f"cut_{cut}.mcap"
        cut_path.write_bytes(data[:cut])
        out = tmp_path / f"recovered_{cut}.mcap"
        result = recover_recording(cut_path, out)
        expected = sum(n for n, end in zip(per_chunk, ends) if end <= cut)
        assert result.messages == expected, cut
        assert result.input_end in (ReadEnd.TRUNCATED, ReadEnd.COMPLETE)
        assert len(mcap_decoded(out)) == expected
        if expected:
            assert len(rosbags_messages(out)) == expected


def test_damaged_chunk_is_skipped_and_the_rest_recovered(tmp_path):
    path = tmp_path / "flight.mcap"
    write_flight(path, states=40, flush_every=10)
    with open(path, "rb") as stream:
        second = make_reader(stream).get_summary().chunk_indexes[1]
    data = bytearray(path.read_bytes())
    middle = second.chunk_start_offset + second.chunk_length // 2
    data[middle:middle + 8] = bytes(8)
    damaged = tmp_path / "damaged.mcap"
    damaged.write_bytes(bytes(data))

    reader = RecordingReader(damaged)
    assert len(list(reader.messages())) == 82 - 20  # the second chunk: 10 ticks, 10 states
    assert reader.report.damaged_chunks == 1 and reader.report.end is ReadEnd.COMPLETE
    with pytest.raises(RecordingError, match="1 damaged chunks"):
        load_recording(damaged)
    result = recover_recording(damaged, tmp_path / "recovered.mcap")
    assert (result.messages, result.damaged_chunks) == (62, 1)
    assert len(rosbags_messages(tmp_path / "recovered.mcap")) == 62


# ---------------------------------------------------------------------------------------------
# Bad input: one clear line, exit 2
# ---------------------------------------------------------------------------------------------

def _wrong_profile(path: Path) -> None:
    with open(path, "wb") as stream:
        writer = Writer(stream)
        writer.start(profile="", library="test")
        writer.finish()


@pytest.mark.parametrize("make, message", [
    (lambda p: None, "does not exist"),
    (lambda p: p.write_bytes(b""), "is empty"),
    (lambda p: p.mkdir(), "is a folder without metadata.yaml"),
    (lambda p: p.write_text("time,alpha\n0,5\n"), "is not an MCAP file"),
    (lambda p: p.write_bytes(b"\x89MCAP0\r\n\x01"), "no MCAP header record"),
    (_wrong_profile, "has MCAP profile ''"),
], ids=["missing", "empty", "directory", "csv", "magic-only", "profile"])
def test_bad_files_give_one_line_and_exit_2(tmp_path, capsys, make, message):
    path = tmp_path / "bad.mcap"
    make(path)
    for command in (["mcap", "info", str(path)], ["mcap", "recover", str(path), str(tmp_path / "out.mcap")],
                    ["report", str(path), "--out", str(tmp_path / "report")]):
        assert taem(command) == 2
        err = capsys.readouterr().err
        assert message in err and err.count("\n") == 1 and "Traceback" not in err
    assert not (tmp_path / "out.mcap").exists()


def test_recover_refuses_an_existing_output(tmp_path, capsys):
    path = tmp_path / "flight.mcap"
    write_flight(path, states=5)
    assert taem(["mcap", "recover", str(path), str(path)]) == 2
    assert "already exists" in capsys.readouterr().err
    assert len(mcap_decoded(path)) == 11


def test_info_lists_topics_types_and_counts(tmp_path, capsys):
    path = tmp_path / "flight.mcap"
    write_flight(path, states=21)
    assert taem(["mcap", "info", str(path)]) == 0
    out = capsys.readouterr().out
    assert "messages    44 on 3 topics" in out
    assert "log time    0.250 .. 20.250 s (span 20.000 s)" in out
    lines = {line.split()[0]: line.split()[1:] for line in out.splitlines() if line.startswith("  /")}
    assert lines == {"/clock": ["21", CLOCK], "/taem/plan": ["2", PLAN], "/taem/state": ["21", STATE]}


# ---------------------------------------------------------------------------------------------
# rosbag2 bag folders
# ---------------------------------------------------------------------------------------------

def rosbags_bag_like(folder: Path, source: Path) -> Path:
    """The same messages as the recording ``source``, written by rosbags' rosbag2 writer (v9, MCAP)."""
    recording = load_recording(source)
    qos = [Qos(QosHistory.KEEP_LAST, 10, QosReliability.RELIABLE, QosDurability.VOLATILE, QosTime(0, 0),
               QosTime(0, 0), QosLiveliness.AUTOMATIC, QosTime(0, 0), False)]
    with Rosbag2Writer(folder, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        connections = {topic: writer.add_connection(topic, info.type_name, msgdef=info.definition,
                                                    rihs01=info.type_hash, offered_qos_profiles=qos)
                       for topic, info in recording.topics.items()}
        for message in recording.messages:
            writer.write(connections[message.topic], message.log_time_ns, message.data)
    return folder


def bag_information(folder: Path) -> dict:
    return yaml.safe_load((folder / "metadata.yaml").read_text())["rosbag2_bagfile_information"]


def test_bag_folder_metadata_is_what_rosbag2_writes_for_the_same_content(tmp_path):
    bag = tmp_path / "flight"
    write_flight(bag, states=30)
    assert sorted(p.name for p in bag.iterdir()) == ["flight_0.mcap", "metadata.yaml"]
    assert "&id" not in (bag / "metadata.yaml").read_text()  # plain YAML, no anchors
    ours = bag_information(bag)
    theirs = bag_information(rosbags_bag_like(tmp_path / "by_rosbags", bag))
    assert ours["ros_distro"] == "jazzy" and theirs["ros_distro"] == "rosbags"
    assert ours["relative_file_paths"] == ["flight_0.mcap"] and ours["files"][0]["path"] == "flight_0.mcap"
    by_topic = {entry["topic_metadata"]["name"]: entry for entry in theirs["topics_with_message_count"]}
    # Everything else is the same: version 9, storage mcap, topics (type, cdr, QoS, hash, count),
    # message count, start and duration, the file entry.
    for info in (ours, theirs):
        del info["ros_distro"], info["relative_file_paths"], info["files"][0]["path"]
    assert [entry["topic_metadata"]["name"] for entry in ours["topics_with_message_count"]] == [
        "/clock", "/taem/state", "/taem/plan"]
    ours["topics_with_message_count"] = {entry["topic_metadata"]["name"]: entry
                                         for entry in ours["topics_with_message_count"]}
    theirs["topics_with_message_count"] = by_topic
    assert ours == theirs
    assert ours["message_count"] == 62 and ours["storage_identifier"] == "mcap" and ours["version"] == 9
    assert ours["starting_time"] == {"nanoseconds_since_epoch": 250_000_000}
    assert ours["duration"] == {"nanoseconds": 29_000_000_000}


def test_rosbag2_reader_opens_the_folder_through_its_metadata(tmp_path):
    bag = tmp_path / "flight"
    write_flight(bag, states=25)
    with Rosbag2Reader(bag) as reader:
        assert reader.message_count == 25 + 25 + 2
        assert reader.duration == 24_000_000_001  # rosbags: last - first + 1 ns
        assert {c.topic: (c.msgtype, c.msgcount) for c in reader.connections} == {
            "/clock": (CLOCK, 25), "/taem/state": (STATE, 25), "/taem/plan": (PLAN, 2)}
        assert all(c.ext.offered_qos_profiles[0].reliability == QosReliability.RELIABLE for c in reader.connections)
        assert all(c.digest == type_hash(c.msgtype) for c in reader.connections)
        assert sum(c.topic == "/taem/state" for c, _, _ in reader.messages()) == 25
    with AnyReader([bag]) as reader:  # rosbags' high-level reader takes the folder too
        assert [m.velocity for c, _, raw in reader.messages() if c.topic == "/taem/state"
                for m in [reader.deserialize(raw, c.msgtype)]] == [state(i)["velocity"] for i in range(25)]


def test_every_command_reads_a_bag_folder(tmp_path, capsys):
    bag = tmp_path / "flight"
    write_flight(bag, states=21)
    assert load_recording(bag).message_counts() == {"/clock": 21, "/taem/state": 21, "/taem/plan": 2}
    assert taem(["mcap", "info", str(bag)]) == 0
    out = capsys.readouterr().out
    assert f"bag folder  {bag}  (metadata.yaml agrees with the file)" in out
    assert f"file        {bag / 'flight_0.mcap'}" in out and "messages    44 on 3 topics" in out
    assert taem(["mcap", "info", str(bag / "flight_0.mcap")]) == 0  # the bare file too
    assert "bag folder" not in capsys.readouterr().out


def test_bag_folder_is_never_overwritten_and_a_bad_one_is_one_line(tmp_path, capsys):
    bag = tmp_path / "flight"
    bag.mkdir()
    with pytest.raises(RecordingError, match="already exists"):
        BagWriter(bag)
    assert list(bag.iterdir()) == []
    (bag / "metadata.yaml").write_text("rosbag2_bagfile_information:\n  version: 9\n  storage_identifier: sqlite3\n"
                                       "  relative_file_paths: [flight_0.db3]\n")
    assert taem(["mcap", "info", str(bag)]) == 2
    err = capsys.readouterr().err
    assert "storage 'sqlite3'; only 'mcap'" in err and err.count("\n") == 1
    (bag / "metadata.yaml").write_text("[1, 2]")
    assert taem(["mcap", "info", str(bag)]) == 2
    assert "is not rosbag2 metadata" in capsys.readouterr().err


def test_killed_bag_metadata_counts_its_readable_part_and_recovers_to_a_consistent_bag(tmp_path, capsys):
    killed = killed_recording(tmp_path, flushed=30, unflushed=7, bag=True)
    information = bag_information(killed)
    assert information["message_count"] == 30  # what the closed chunks hold
    assert information["topics_with_message_count"][0]["message_count"] == 30
    assert information["duration"] == {"nanoseconds": 29}
    assert taem(["mcap", "info", str(killed)]) == 2
    assert "without the MCAP footer after 30 messages" in capsys.readouterr().err

    recovered = tmp_path / "recovered"
    assert taem(["mcap", "recover", str(killed), str(recovered)]) == 0
    assert capsys.readouterr().out.startswith(f"recovered 30 messages on 1 topics into {recovered}")
    assert sorted(p.name for p in recovered.iterdir()) == ["metadata.yaml", "recovered_0.mcap"]
    assert sorted(p.name for p in killed.iterdir()) == ["live_0.mcap", "metadata.yaml"]
    with Rosbag2Reader(recovered) as reader:
        assert reader.message_count == 30
        assert [c.msgcount for c in reader.connections] == [30]
    assert taem(["mcap", "info", str(recovered)]) == 0
    assert "metadata.yaml agrees with the file" in capsys.readouterr().out
    # A bare file out of a bag, and a bag out of a bare file.
    assert recover_recording(killed, tmp_path / "bare.mcap").messages == 30
    assert recover_recording(tmp_path / "bare.mcap", tmp_path / "again").messages == 30
    assert bag_information(tmp_path / "again")["message_count"] == 30
