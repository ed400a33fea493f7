"""The recorder's parameters: the table recorder_node declares, and the settings it records by.

``PARAMETERS`` is the one source of recorder_node's defaults, bounds and units, checked by
``settings_from`` at start-up (all of them are read-only). No ROS here.
"""

import datetime
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

from taem_guidance.recording.live import DEFAULT_ADDRESS, DEFAULT_BACKLOG_MESSAGES, DEFAULT_PORT, address_problem
from taem_guidance.recording.mcap_io import DEFAULT_CHUNK_SIZE_BYTES
from taem_sim.parameters import ParameterSpec, ParameterValue, parameter_problems

_POSITIVE = {"low": 0.0, "low_open": True}

PARAMETERS: tuple[ParameterSpec, ...] = (
    ParameterSpec("output_path", "", "", "rosbag2 bag folder to create, or a bare MCAP file if the name ends in "
                  ".mcap (an existing one is never overwritten); empty: flight_<UTC date>_<time> in the working "
                  "directory", any_text=True, read_only=True),
    ParameterSpec("topics", (), "", "absolute names of the topics to record; empty: every /taem/* topic, "
                  "/clock and /diagnostics, found by graph discovery", read_only=True),
    ParameterSpec("discovery_period_s", 0.5, "s", "wall time between searches of the graph for new topics",
                  high=60.0, **_POSITIVE, read_only=True),
    ParameterSpec("flush_period_s", 1.0, "s", "wall time after which the open chunk is closed and written "
                  "through at the latest (what a SIGKILL can lose)", high=60.0, **_POSITIVE, read_only=True),
    ParameterSpec("chunk_size_bytes", DEFAULT_CHUNK_SIZE_BYTES, "bytes", "messages in a chunk after which it is "
                  "closed early", 1, 1 << 30, read_only=True),
    ParameterSpec("live", False, "", "also stream every recorded message live on the Foxglove WebSocket protocol "
                  "(recording.live), for Foxglove to show the flight as it flies", read_only=True),
    ParameterSpec("live_address", DEFAULT_ADDRESS, "", "IP address the live stream binds to (loopback unless you "
                  "name another)", any_text=True, read_only=True),
    ParameterSpec("live_port", DEFAULT_PORT, "", "TCP port of the live stream (0: any free port, logged)",
                  0, 65535, read_only=True),
    ParameterSpec("live_backlog_messages", DEFAULT_BACKLOG_MESSAGES, "messages", "messages queued per live "
                  "client; when full the oldest is dropped, so a slow client never delays the recording",
                  1, 1 << 20, read_only=True),
)
PARAMETER_DEFAULTS: dict[str, ParameterValue] = {spec.name: spec.default for spec in PARAMETERS}


@dataclass(frozen=True)
class RecorderSettings:
    """Validated recorder parameters; ``topics`` None: discover /taem/*, /clock and /diagnostics."""

    output_path: Path
    topics: tuple[str, ...] | None
    discovery_period_s: float
    flush_period_s: float
    chunk_size_bytes: int
    live: bool
    live_address: str
    live_port: int
    live_backlog_messages: int


def settings_from(values: Mapping[str, object], now: datetime.datetime | None = None) -> RecorderSettings:
    """Check every parameter value and build the settings; ValueError names what is wrong.
    ``now`` (UTC) names the file when ``output_path`` is empty."""
    problems = parameter_problems(PARAMETERS, values)
    if problems:
        raise ValueError("; ".join(problems))
    values = {spec.name: spec.convert(values[spec.name]) for spec in PARAMETERS}
    topics = values["topics"]
    if not all(topic.startswith("/") for topic in topics):
        raise ValueError(f"topics must list absolute topic names (/name), got {list(topics)}")
    if problem := address_problem(values["live_address"]):
        raise ValueError(problem)
    output_path = values["output_path"] or \
        (now or datetime.datetime.now(datetime.UTC)).strftime("flight_%Y%m%d_%H%M%S")
    return RecorderSettings(Path(output_path), topics or None, values["discovery_period_s"],
                            values["flush_period_s"], values["chunk_size_bytes"], values["live"],
                            values["live_address"], values["live_port"], values["live_backlog_messages"])
