"""``taem play``: republish a flight recording live, with its recorded timing and its /clock.

Messages go out in log-time order at the recorded intervals divided by ``--rate``, as the CDR
bytes that were recorded (no re-serialization). The recorded /clock is republished with the rest,
so a node running with use_sim_time sees the flight as if it were live. Each topic is published
with the profile its live publisher uses (``taem_sim.ros.qos``), or, for other topics, with the
reliability and durability the recording says its publishers offered.

With ``--live`` the messages go to Foxglove instead, on the Foxglove WebSocket protocol
(``taem_guidance.recording.live``), with the same timing: every topic is advertised with its
recorded schema, and the clients' clock follows the recorded log times. No ROS graph is involved.
"""

import argparse
import time
from pathlib import Path

from taem_guidance.cli import UsageError
from taem_guidance.cli.live_args import add_live_options, live_endpoint
from taem_guidance.recording.definitions import RecordingError
from taem_guidance.recording.mcap_io import RecordedMessage, TopicInfo, load_recording
from taem_sim.stamps import seconds

SUBSCRIPTIONS_SETTLE_S = 1.0   # --live: quiet after a client's last subscription before playing
ACK_TIMEOUT_S = 2.0   # how long to wait at the end for reliable subscribers to acknowledge
MAX_SLEEP_S = 0.1     # sleep in slices so Ctrl-C is handled promptly
REPUBLISH_DEPTH = 10  # keep-last depth of the topics that are not the stack's own


def add_parser(subparsers) -> None:
    parser = subparsers.add_parser("play", help="republish a recording with its timing and /clock",
                                   description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("file", type=Path, help="recording: bag folder or MCAP file")
    parser.add_argument("--rate", type=float, default=1.0, help="playback speed factor (default 1: recorded timing)")
    parser.add_argument("--topics", nargs="+", metavar="TOPIC", help="republish only these topics")
    parser.add_argument("--loop", action="store_true", help="start again at the end until interrupted")
    parser.add_argument("--delay", type=float, default=0.5,
                        help="s to wait after creating the publishers, for subscribers to discover them "
                             "(default 0.5)")
    parser.add_argument("--wait-for-subscribers", type=float, metavar="TIMEOUT",
                        help="first wait (at most TIMEOUT s) until every republished topic has a subscriber "
                             "(with --live: until a client has subscribed, and 1 s has passed since its last "
                             "subscription)")
    add_live_options(parser, "the recording, instead of republishing it on ROS,")
    parser.set_defaults(func=run)


def playback_offsets_s(messages: list[RecordedMessage], rate: float) -> list[float]:
    """Wall-clock offset (s) of each message from the first: recorded log-time intervals / rate."""
    if not messages:
        return []
    first_ns = messages[0].log_time_ns
    return [seconds(message.log_time_ns - first_ns) / rate for message in messages]


def _sleep_until(deadline: float) -> None:
    while (remaining := deadline - time.monotonic()) > 0:
        time.sleep(min(remaining, MAX_SLEEP_S))


def _wait_for_subscribers(publishers: dict, timeout_s: float) -> None:
    """Wait until every publisher has a matched subscription; UsageError naming those without."""
    deadline = time.monotonic() + timeout_s
    while missing := sorted(topic for topic, publisher in publishers.items() if not publisher.get_subscription_count()):
        if time.monotonic() >= deadline:
            raise UsageError(f"no subscriber on {', '.join(missing)} after {timeout_s:g} s")
        time.sleep(MAX_SLEEP_S)


def _playback_qos(info: TopicInfo):
    """The profile to republish ``info.topic`` with."""
    from rclpy.qos import QoSProfile

    from taem_guidance.ros.graph import TAEM_TOPICS, recorded_qos

    if info.topic in TAEM_TOPICS:
        return TAEM_TOPICS[info.topic][1]
    return recorded_qos(info.offered_qos_profiles, REPUBLISH_DEPTH) or QoSProfile(depth=REPUBLISH_DEPTH)


def run(args: argparse.Namespace) -> int:
    if not args.rate > 0:
        raise UsageError(f"--rate must be positive, got {args.rate:g}")
    if not args.delay >= 0:
        raise UsageError(f"--delay must be zero or positive, got {args.delay:g}")
    if args.wait_for_subscribers is not None and not args.wait_for_subscribers >= 0:
        raise UsageError(f"--wait-for-subscribers must be zero or positive, got {args.wait_for_subscribers:g}")
    try:
        recording = load_recording(args.file)
    except RecordingError as error:
        raise UsageError(str(error)) from None
    selected = set(args.topics) if args.topics else set(recording.topics)
    unknown = sorted(selected - set(recording.topics))
    if unknown:
        raise UsageError(f"{', '.join(unknown)} not in {args.file}; it has {', '.join(sorted(recording.topics))}")
    # Stable sort: messages with equal log times keep the order they were received in.
    messages = sorted((m for m in recording.messages if m.topic in selected), key=lambda m: m.log_time_ns)
    if not messages:
        raise UsageError(f"{args.file} has no messages on {', '.join(sorted(selected))}")
    offsets_s = playback_offsets_s(messages, args.rate)
    if args.live:
        return _play_live(args, recording, selected, messages, offsets_s)

    # Imported here, not at the top: `taem` starts without ROS for every other subcommand.
    import rclpy
    from rclpy.duration import Duration
    from rclpy.qos import ReliabilityPolicy

    from taem_guidance.ros.graph import message_class
    from taem_sim.ros.signals import init_rclpy

    init_rclpy(args=[])
    try:
        node = rclpy.create_node("player")
        try:
            publishers = {}
            for topic in sorted(selected):
                info = recording.topics[topic]
                try:
                    msg_type = message_class(info.type_name)
                except RecordingError as error:
                    raise UsageError(f"cannot republish {topic}: {error}") from None
                publishers[topic] = node.create_publisher(msg_type, topic, _playback_qos(info))
            if args.wait_for_subscribers is not None:
                _wait_for_subscribers(publishers, args.wait_for_subscribers)
            time.sleep(args.delay)
            _play(messages, offsets_s, args.loop, lambda message: publishers[message.topic].publish(message.data))
            for publisher in publishers.values():
                if publisher.qos_profile.reliability == ReliabilityPolicy.RELIABLE:
                    publisher.wait_for_all_acked(Duration(seconds=ACK_TIMEOUT_S))
            _say_played(messages, len(publishers), offsets_s, args)
        finally:
            node.destroy_node()
    finally:
        rclpy.try_shutdown()
    return 0


def _play(messages: list[RecordedMessage], offsets_s: list[float], loop: bool, send) -> None:
    """``send`` each message at its offset from the start, again from the start with ``loop``."""
    while True:
        start = time.monotonic()
        for message, offset_s in zip(messages, offsets_s):
            _sleep_until(start + offset_s)
            send(message)
        if not loop:
            return


def _say_played(messages: list[RecordedMessage], topics: int, offsets_s: list[float], args) -> None:
    print(f"played {len(messages)} messages on {topics} topics ({offsets_s[-1]:.3f} s at rate {args.rate:g}) "
          f"from {args.file}", flush=True)


def _play_live(args: argparse.Namespace, recording, selected: set[str], messages: list[RecordedMessage],
               offsets_s: list[float]) -> int:
    """Stream the messages to Foxglove clients with their timing; the clients' clock is the log time."""
    from taem_guidance.recording.live import LiveError, LiveStream

    address, port = live_endpoint(args)
    try:
        stream = LiveStream(address, port)
    except LiveError as error:
        raise UsageError(str(error)) from None
    try:
        for topic in sorted(selected):
            info = recording.topics[topic]
            stream.add_topic(topic, info.type_name, info.definition)
        print(f"streaming live on {stream.url} (Foxglove: open connection > Foxglove WebSocket)", flush=True)
        if args.wait_for_subscribers is not None:
            deadline = time.monotonic() + args.wait_for_subscribers
            # Until a client has subscribed, and its burst of subscriptions (one per panel's topic) is over.
            while not (stream.health.clients and stream.subscribed_for_s() >= SUBSCRIPTIONS_SETTLE_S):
                if time.monotonic() >= deadline:
                    raise UsageError(f"no client subscribed on {stream.url} after {args.wait_for_subscribers:g} s")
                time.sleep(MAX_SLEEP_S)
        time.sleep(args.delay)

        def send(message: RecordedMessage) -> None:
            stream.send(message.topic, message.data, message.log_time_ns)
            stream.set_time(message.log_time_ns)

        _play(messages, offsets_s, args.loop, send)
        time.sleep(args.delay)  # the last messages leave the server's queues
        _say_played(messages, len(selected), offsets_s, args)
    finally:
        stream.close()
    return 0
