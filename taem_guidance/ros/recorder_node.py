"""recorder_node: records the TAEM topics, /clock and /diagnostics of a flight to a rosbag2 bag folder.

Parameters (``taem_guidance.recording.settings.PARAMETERS``, all read-only): ``output_path`` (the
bag folder to create, ``NAME/NAME_0.mcap`` and ``metadata.yaml``, or a bare MCAP file if it ends in
``.mcap``; never overwritten), ``topics`` (default every ``/taem/*`` topic plus ``/clock`` and
``/diagnostics``), ``discovery_period_s``, ``flush_period_s`` (bounds what a SIGKILL loses) and
``chunk_size_bytes``; ``live``, ``live_address``, ``live_port`` and ``live_backlog_messages``.
With ``live`` true, every recorded message is also streamed, the same CDR bytes with the same log
time, on the Foxglove WebSocket protocol (``taem_guidance.recording.live``): each topic is advertised
when it is subscribed, so a client connected before the flight starts gets every message, and the
clients' clock follows /clock. A slow client loses messages (the oldest first), never slows the recording.
The TAEM topics of ``taem_sim.ros.qos`` are subscribed at start-up (their types are known); others
are found by graph discovery, repeated every ``discovery_period_s``, so late publishers are caught.

A managed node (``taem_sim.ros.lifecycle``): configure checks the parameters, creates the
recording and subscribes; only an active recorder writes what it receives (deactivated, it flushes
and drops messages); cleanup closes the recording. Publishes /diagnostics
(``taem_guidance.recording.diagnostics``: messages written, file size) at 1 Hz.

Subscriptions are raw: the CDR bytes are stored as received. Each topic's channel is written at
its first message, when its publishers' QoS and type hash are known for the channel metadata. The
node always runs on sim time (``use_sim_time`` true): log time = sim time of receipt, publish time
= the message's header stamp (the clock value for /clock). SIGINT or SIGTERM closes the file with its summary and index.

The rclpy side of recording (the TAEM topics' types, QoS <-> rosbag2 YAML, message classes by type
name, adapted profiles) is ``taem_guidance.ros.graph``.
"""

import sys
from dataclasses import dataclass
from functools import partial
from pathlib import Path

from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType
from rclpy.exceptions import ParameterException
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile
from rclpy.timer import Timer

from taem_guidance.recording.definitions import (
    RecordingError, full_message_definition, leading_stamp_ns, starts_with_stamp,
)
from taem_guidance.recording.diagnostics import RecorderHealth, recorder_diagnosis
from taem_guidance.recording.live import LiveStream
from taem_guidance.recording.mcap_io import RecordingWriter, TopicInfo, open_writer
from taem_guidance.recording.settings import PARAMETERS, settings_from
from taem_guidance.ros.graph import TAEM_TOPICS, adapted_qos, message_class, offered_qos_yaml, with_depth
from taem_sim.ros.diagnostics import DiagnosticsPublisher
from taem_sim.ros.lifecycle import ManagedNode
from taem_sim.ros.parameters import declare_parameters, parameter_values
from taem_sim.ros.qos import CLOCK_TOPIC, DIAGNOSTICS_TOPIC
from taem_sim.ros.runner import run

NODE_NAME = "recorder_node"

DISCOVERED_PREFIX = "/taem/"
# A recorder must not lose samples when its callbacks lag a fast (lockstep) simulator: the reader
# queue is much deeper than the publishers' keep-last depth.
RECORD_DEPTH = 1000


@dataclass
class _RecordedTopic:
    """A topic being recorded: what its channel will say, and the channel once registered."""

    type_name: str
    definition: str
    stamped: bool           # publish time = the stamp the message starts with
    channel: int | None = None


class RecorderNode(ManagedNode):
    """Subscribes raw to the recorded topics and writes every message to a RecordingWriter."""

    configuration_errors = (RecordingError, ValueError)  # LiveError is a RecordingError

    def __init__(self):
        # Log times are sim times: a recording of a simulated flight is timed by the simulator.
        super().__init__(NODE_NAME, parameter_overrides=[Parameter("use_sim_time", value=True)])
        declare_parameters(self, PARAMETERS)
        self.add_on_set_parameters_callback(self._refuse_changes)
        self._writer: RecordingWriter | None = None
        self._live: LiveStream | None = None
        self._topics: dict[str, _RecordedTopic] = {}
        self._entities: list = []   # subscriptions and timers, destroyed by cleanup
        self._last_recording = "recorded nothing (never configured)"

    # -- lifecycle -----------------------------------------------------------------------------

    def configure(self) -> None:
        settings = settings_from(parameter_values(self, PARAMETERS))
        self._requested = set(settings.topics) if settings.topics is not None else None
        # The TAEM types are installed with this package: a missing one is an error at startup.
        known = {topic: (type_name, profile) for topic, (type_name, profile) in TAEM_TOPICS.items()
                 if self._wanted(topic)}
        recorded = {topic: self._recorded_topic(type_name) for topic, (type_name, _) in known.items()}
        # The live stream first: a port in use fails configure before any file is made.
        if settings.live:
            self._live = LiveStream(settings.live_address, settings.live_port, settings.live_backlog_messages)
            self.get_logger().info(f"streaming live on {self._live.url} (Foxglove WebSocket protocol)")
        self._writer = open_writer(settings.output_path, chunk_size_bytes=settings.chunk_size_bytes)
        self.get_logger().info(f"recording to {self._writer.location}")
        for topic, (type_name, profile) in known.items():
            self._subscribe(topic, recorded[topic], with_depth(profile, RECORD_DEPTH))

        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._entities += [self.create_timer(settings.discovery_period_s, self._discover, clock=steady),
                           self.create_timer(settings.flush_period_s, self._writer.flush, clock=steady)]
        self._diagnostics = DiagnosticsPublisher(self, self._health, recorder_diagnosis)
        self._discover()

    def deactivate(self) -> None:
        self._writer.flush()

    def cleanup(self) -> None:
        for entity in self._entities:
            (self.destroy_timer if isinstance(entity, Timer) else self.destroy_subscription)(entity)
        self._entities.clear()
        if self._writer is not None:
            self._diagnostics.destroy()
            self.get_logger().info(self.close())
            self._writer = None
        if self._live is not None:
            self._live.close()
            self._live = None
        self._topics.clear()

    @property
    def output_path(self) -> Path:
        return self._writer.location

    def _health(self) -> RecorderHealth:
        writer = self._writer
        return RecorderHealth(str(writer.location), writer.message_count, len(writer.topics), writer.size_bytes,
                              self._live.health if self._live is not None else None)

    def _refuse_changes(self, parameters) -> SetParametersResult:
        return SetParametersResult(successful=False, reason="recorder parameters cannot change while recording")

    def _wanted(self, topic: str) -> bool:
        if self._requested is not None:
            return topic in self._requested
        return topic in (CLOCK_TOPIC, DIAGNOSTICS_TOPIC) or topic.startswith(DISCOVERED_PREFIX)

    @staticmethod
    def _recorded_topic(type_name: str) -> _RecordedTopic:
        definition = full_message_definition(type_name)
        return _RecordedTopic(type_name, definition, starts_with_stamp(type_name, definition))

    def _discover(self) -> None:
        """Subscribe to wanted topics that have appeared, once a publisher says what it offers."""
        for topic, types in self.get_topic_names_and_types():
            if topic in self._topics or not self._wanted(topic):
                continue
            publishers = self.get_publishers_info_by_topic(topic)
            if len(types) != 1 or not publishers:
                continue  # no publisher yet, or an ambiguous type: the graph settles it later
            try:
                self._subscribe(topic, self._recorded_topic(types[0]), adapted_qos(publishers, RECORD_DEPTH))
            except RecordingError as error:
                self.get_logger().warning(f"not recording {topic}: {error}", once=True)

    def _subscribe(self, topic: str, recorded: _RecordedTopic, profile: QoSProfile) -> None:
        msg_type = message_class(recorded.type_name)
        self._entities.append(self.create_subscription(msg_type, topic, partial(self._on_message, topic), profile,
                                                       raw=True))
        self._topics[topic] = recorded
        if self._live is not None:
            self._live.add_topic(topic, recorded.type_name, recorded.definition)

    def _channel(self, topic: str) -> int:
        """Channel of ``topic``, registered at its first message, when its publishers are known."""
        recorded = self._topics[topic]
        if recorded.channel is None:
            publishers = [p for p in self.get_publishers_info_by_topic(topic) if p.topic_type == recorded.type_name]
            hashes = {str(p.topic_type_hash) for p in publishers}
            recorded.channel = self._writer.add_topic(TopicInfo(
                topic=topic, type_name=recorded.type_name, definition=recorded.definition,
                offered_qos_profiles=offered_qos_yaml(publishers),
                type_hash=hashes.pop() if len(hashes) == 1 else ""))
        return recorded.channel

    def _on_message(self, topic: str, data: bytes) -> None:
        if not self.active:
            return
        log_time_ns = self.get_clock().now().nanoseconds
        stamp = leading_stamp_ns(data) if self._topics[topic].stamped else None
        self._writer.write(self._channel(topic), data, log_time_ns, log_time_ns if stamp is None else stamp)
        if self._live is not None:
            self._live.send(topic, data, log_time_ns)
            if topic == CLOCK_TOPIC:
                self._live.set_time(log_time_ns)

    def close(self) -> str:
        """Write the summary and index and close the recording (if open); returns what was
        recorded, as one line. (Said by the caller on stdout at exit: after a SIGINT/SIGTERM the
        context, and so /rosout, is gone.)"""
        writer = self._writer
        if writer is not None and not writer.closed:
            writer.close()
            channels = sum(recorded.channel is not None for recorded in self._topics.values())
            self._last_recording = f"recorded {writer.message_count} messages on {channels} topics to {writer.location}"
        return self._last_recording


def main(args: list[str] | None = None) -> int:
    return run(RecorderNode, NODE_NAME, args=args,
               startup_errors=(RecordingError, ValueError, ParameterException),
               on_exit=lambda node: print(f"recorder_node: {node.close()}", flush=True))


if __name__ == "__main__":
    sys.exit(main())
