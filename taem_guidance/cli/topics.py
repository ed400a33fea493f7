"""``taem topics``: look at a live system (the ROS_DOMAIN_ID of the environment): ``list``, ``echo``, ``hz``.

A stand-in for ``ros2 topic`` (ros2cli is not on PyPI). ``echo`` and ``hz`` subscribe with a profile
compatible with every publisher of the topic (reliable / transient_local only if all offer it),
so latched topics such as /taem/plan print their last message at once.
"""

import argparse
import array
import math
import time
from dataclasses import dataclass

import numpy as np
import yaml

from taem_guidance.cli import UsageError
from taem_guidance.cli.ros_session import SPIN_STEP_S, RosSession

ECHO_DEPTH = 100
REPORT_PERIOD_S = 1.0   # hz prints its statistics this often


def add_parser(subparsers) -> None:
    parser = subparsers.add_parser("topics", help="list, echo, or measure the rate of live topics",
                                   description=__doc__)
    actions = parser.add_subparsers(dest="action", required=True, metavar="ACTION")

    listing = actions.add_parser("list", help="names (and types) of the topics in the graph")
    listing.add_argument("-t", "--show-types", action="store_true", help="also print each topic's type")
    # Without a ros2 daemon the graph starts empty; a participant whose first announcements were
    # missed shows up at the next periodic one (3 s in Fast DDS), hence not less than that.
    listing.add_argument("--wait", type=float, default=3.5, help="s to let discovery run first (default 3.5)")
    listing.set_defaults(func=run_list)

    echo = actions.add_parser("echo", help="print the messages of a topic as YAML")
    echo.add_argument("topic")
    count = echo.add_mutually_exclusive_group()
    count.add_argument("--once", action="store_const", const=1, dest="count", help="print one message and exit")
    count.add_argument("--count", type=int, help="print N messages and exit")
    echo.add_argument("--timeout", type=float, default=10.0,
                      help="s to wait for the topic to have a publisher (default 10)")
    echo.set_defaults(func=run_echo)

    hz = actions.add_parser("hz", help="print the rate at which a topic's messages arrive (wall clock)")
    hz.add_argument("topic")
    hz.add_argument("--window", type=int, default=10000, help="use the last N intervals (default 10000)")
    hz.add_argument("--duration", type=float, help="s to measure, then print the result and exit "
                                                   "(default: until interrupted)")
    hz.add_argument("--timeout", type=float, default=10.0,
                    help="s to wait for the topic to have a publisher (default 10)")
    hz.set_defaults(func=run_hz)


# ---------------------------------------------------------------------------------------------
# Pure helpers
# ---------------------------------------------------------------------------------------------

def message_to_dict(message) -> dict:
    """A ROS message as nested plain dicts/lists, in field order (arrays as lists)."""
    def plain(value):
        if hasattr(value, "get_fields_and_field_types"):
            return message_to_dict(value)
        if isinstance(value, (list, tuple, array.array, np.ndarray)):
            return [plain(item) for item in value]
        if isinstance(value, bytes):
            return list(value)
        if isinstance(value, np.generic):
            return value.item()
        return value

    return {name: plain(getattr(message, name)) for name in message.get_fields_and_field_types()}


def message_to_yaml(message) -> str:
    """The text ``taem topics echo`` prints for one message (like ``ros2 topic echo``)."""
    return yaml.safe_dump(message_to_dict(message), sort_keys=False, default_flow_style=False)


@dataclass(frozen=True)
class RateStatistics:
    """Rate of arrival from receipt times: mean rate and the spread of the intervals."""

    rate_hz: float
    min_interval_s: float
    max_interval_s: float
    std_interval_s: float
    intervals: int

    def line(self) -> str:
        return (f"average rate: {self.rate_hz:.3f} Hz  min: {self.min_interval_s:.4f} s  "
                f"max: {self.max_interval_s:.4f} s  std dev: {self.std_interval_s:.5f} s  "
                f"window: {self.intervals}")


def rate_statistics(receipt_times_s: list[float], window: int) -> RateStatistics | None:
    """Statistics of the last ``window`` intervals between receipts; None with fewer than 2 receipts."""
    if len(receipt_times_s) < 2:
        return None
    intervals = np.diff(np.asarray(receipt_times_s[-(window + 1):]))
    mean = float(intervals.mean())
    return RateStatistics(rate_hz=1.0 / mean if mean > 0 else math.inf, min_interval_s=float(intervals.min()),
                          max_interval_s=float(intervals.max()), std_interval_s=float(intervals.std()),
                          intervals=intervals.size)


# ---------------------------------------------------------------------------------------------
# Commands
# ---------------------------------------------------------------------------------------------

class _Session(RosSession):
    """A RosSession that finds a topic's publishers and subscribes compatibly."""

    def __init__(self) -> None:
        super().__init__("taem_topics")

    def wait_for_publisher(self, topic: str, timeout_s: float):
        """(type name, publishers) of ``topic`` once it has a publisher; UsageError after the timeout."""
        deadline = time.monotonic() + timeout_s
        while True:
            types = dict(self.node.get_topic_names_and_types()).get(topic, [])
            publishers = self.node.get_publishers_info_by_topic(topic)
            if publishers and len(types) == 1:
                return types[0], publishers
            if time.monotonic() >= deadline:
                if len(types) > 1:
                    raise UsageError(f"{topic} has several types ({', '.join(types)}); cannot subscribe")
                raise UsageError(f"no publisher on {topic} after {timeout_s:g} s "
                                 f"(ROS_DOMAIN_ID and ROS_AUTOMATIC_DISCOVERY_RANGE as in this shell)")
            self.spin_for(SPIN_STEP_S)

    def subscribe(self, topic: str, timeout_s: float, callback, raw: bool = False):
        """Subscribe to ``topic`` with a profile compatible with all its publishers."""
        from taem_guidance.ros.graph import adapted_qos, message_class
        from taem_guidance.recording.definitions import RecordingError

        type_name, publishers = self.wait_for_publisher(topic, timeout_s)
        try:
            msg_type = message_class(type_name)
        except RecordingError as error:
            raise UsageError(str(error)) from None
        return self.node.create_subscription(msg_type, topic, callback, adapted_qos(publishers, ECHO_DEPTH), raw=raw)


def _check_topic(topic: str) -> None:
    if not topic.startswith("/"):
        raise UsageError(f"topic {topic!r} must be an absolute name starting with '/'")


def run_list(args: argparse.Namespace) -> int:
    if not args.wait >= 0:
        raise UsageError(f"--wait must be zero or positive, got {args.wait:g}")
    with _Session() as session:
        session.spin_for(args.wait)
        for topic, types in sorted(session.node.get_topic_names_and_types()):
            print(f"{topic} [{', '.join(types)}]" if args.show_types else topic)
    return 0


def run_echo(args: argparse.Namespace) -> int:
    _check_topic(args.topic)
    if args.count is not None and args.count < 1:
        raise UsageError(f"--count must be at least 1, got {args.count}")
    printed = 0

    def show(message) -> None:
        nonlocal printed
        if args.count is None or printed < args.count:
            print(message_to_yaml(message) + "---", flush=True)
            printed += 1

    with _Session() as session:
        session.subscribe(args.topic, args.timeout, show)
        while args.count is None or printed < args.count:
            session.executor.spin_once(timeout_sec=SPIN_STEP_S)
    return 0


def run_hz(args: argparse.Namespace) -> int:
    _check_topic(args.topic)
    if args.window < 1:
        raise UsageError(f"--window must be at least 1, got {args.window}")
    if args.duration is not None and not args.duration > 0:
        raise UsageError(f"--duration must be positive, got {args.duration:g}")
    receipts: list[float] = []

    with _Session() as session:
        # Raw: only the arrival matters, deserializing would only slow a fast topic's count.
        session.subscribe(args.topic, args.timeout, lambda _: receipts.append(time.monotonic()), raw=True)
        start = time.monotonic()
        next_report = start + REPORT_PERIOD_S
        while args.duration is None or time.monotonic() < start + args.duration:
            session.executor.spin_once(timeout_sec=SPIN_STEP_S)
            if time.monotonic() >= next_report:
                next_report += REPORT_PERIOD_S
                statistics = rate_statistics(receipts, args.window)
                print(statistics.line() if statistics else "no new messages", flush=True)
    statistics = rate_statistics(receipts, args.window)
    if statistics is None:
        raise UsageError(f"fewer than 2 messages on {args.topic} in {args.duration:g} s: no rate")
    print(f"{args.topic}: {statistics.line()} ({len(receipts)} messages)", flush=True)
    return 0
