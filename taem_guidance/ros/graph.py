"""The rclpy side of recording and playback: the TAEM topics' types, message classes by type name,
and QoS profiles to and from rosbag2's ``offered_qos_profiles`` YAML.

Used by ``recorder_node`` (what to subscribe, with which profile, what a channel says about its
publishers), ``taem play`` (the profile to republish with) and ``taem topics`` (a profile
compatible with a live topic's publishers).
"""

import importlib

import yaml
from rclpy.duration import Duration
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from taem_guidance.recording.definitions import MessageType, RecordingError
from taem_sim.ros.qos import (
    CLOCK_QOS, CLOCK_TOPIC, COMMAND_QOS, COMMAND_TOPIC, DIAGNOSTICS_QOS, DIAGNOSTICS_TOPIC, FOOTPRINT_QOS,
    FOOTPRINT_TOPIC, PLAN_QOS, PLAN_TOPIC, STATE_QOS, STATE_TOPIC, STATUS_QOS, STATUS_TOPIC, SUMMARY_QOS,
    SUMMARY_TOPIC,
)

# The TAEM topics: type and the profile their publishers use (taem_sim.ros.qos). Known in advance, so
# the recorder subscribes at once instead of waiting for discovery to name their types.
TAEM_TOPICS: dict[str, tuple[str, QoSProfile]] = {
    CLOCK_TOPIC: ("rosgraph_msgs/msg/Clock", CLOCK_QOS),
    STATE_TOPIC: ("taem_msgs/msg/VehicleState", STATE_QOS),
    COMMAND_TOPIC: ("taem_msgs/msg/AlphaCommand", COMMAND_QOS),
    PLAN_TOPIC: ("taem_msgs/msg/GuidancePlan", PLAN_QOS),
    STATUS_TOPIC: ("taem_msgs/msg/GuidanceStatus", STATUS_QOS),
    SUMMARY_TOPIC: ("taem_msgs/msg/FlightSummary", SUMMARY_QOS),
    DIAGNOSTICS_TOPIC: ("diagnostic_msgs/msg/DiagnosticArray", DIAGNOSTICS_QOS),
    FOOTPRINT_TOPIC: ("geometry_msgs/msg/PolygonStamped", FOOTPRINT_QOS),
}


def message_class(type_name: str) -> type:
    """The Python class of ``pkg/msg/Type`` (imports ``pkg.msg``)."""
    message_type = MessageType.parse(type_name)
    try:
        module = importlib.import_module(f"{message_type.package}.msg")
        return getattr(module, message_type.name)
    except (ImportError, AttributeError):
        raise RecordingError(f"message type {type_name} is not installed (no {message_type.package}.msg."
                             f"{message_type.name})") from None


def _duration_dict(duration: Duration) -> dict[str, int]:
    seconds, nanoseconds = divmod(duration.nanoseconds, 1_000_000_000)
    return {"sec": seconds, "nsec": nanoseconds}


def qos_to_dict(profile: QoSProfile) -> dict:
    """One entry of rosbag2's ``offered_qos_profiles`` YAML (Jazzy: policy names in lower case)."""
    return {
        "history": profile.history.name.lower(), "depth": profile.depth,
        "reliability": profile.reliability.name.lower(), "durability": profile.durability.name.lower(),
        "deadline": _duration_dict(profile.deadline), "lifespan": _duration_dict(profile.lifespan),
        "liveliness": profile.liveliness.name.lower(),
        "liveliness_lease_duration": _duration_dict(profile.liveliness_lease_duration),
        "avoid_ros_namespace_conventions": profile.avoid_ros_namespace_conventions,
    }


def offered_qos_yaml(endpoints) -> str:
    """rosbag2's ``offered_qos_profiles`` text for a topic's publishers (graph endpoint infos)."""
    return yaml.safe_dump([qos_to_dict(endpoint.qos_profile) for endpoint in endpoints], sort_keys=False) \
        if endpoints else ""


def _policy(enum_type, value, default):
    """An rclpy QoS policy from a YAML value (name or number); ``default`` when unusable or unknown."""
    try:
        policy = enum_type[value.upper()] if isinstance(value, str) else enum_type(value)
    except (KeyError, ValueError, AttributeError):
        return default
    return default if policy.name in ("UNKNOWN", "SYSTEM_DEFAULT") else policy


def recorded_qos(offered_qos_profiles: str, depth: int) -> QoSProfile | None:
    """A profile matching what the recorded publishers offered: their reliability and durability
    when all agree, keep-last ``depth``. None if the recording says nothing usable."""
    try:
        entries = yaml.safe_load(offered_qos_profiles) if offered_qos_profiles else None
    except yaml.YAMLError:
        return None
    if not isinstance(entries, list) or not entries or not all(isinstance(e, dict) for e in entries):
        return None
    reliabilities = {_policy(ReliabilityPolicy, e.get("reliability"), ReliabilityPolicy.RELIABLE) for e in entries}
    durabilities = {_policy(DurabilityPolicy, e.get("durability"), DurabilityPolicy.VOLATILE) for e in entries}
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=depth,
        reliability=reliabilities.pop() if len(reliabilities) == 1 else ReliabilityPolicy.BEST_EFFORT,
        durability=durabilities.pop() if len(durabilities) == 1 else DurabilityPolicy.VOLATILE)


def adapted_qos(endpoints, depth: int) -> QoSProfile:
    """A subscription profile compatible with every publisher (as ``ros2 topic echo`` adapts):
    reliable only if all offer reliable, transient_local only if all offer it."""
    offered = [endpoint.qos_profile for endpoint in endpoints]
    all_reliable = bool(offered) and all(q.reliability == ReliabilityPolicy.RELIABLE for q in offered)
    all_latched = bool(offered) and all(q.durability == DurabilityPolicy.TRANSIENT_LOCAL for q in offered)
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=depth,
        reliability=ReliabilityPolicy.RELIABLE if all_reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if all_latched else DurabilityPolicy.VOLATILE)


def with_depth(profile: QoSProfile, depth: int) -> QoSProfile:
    """``profile`` with keep-last ``depth`` (reliability and durability kept)."""
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth, reliability=profile.reliability,
                      durability=profile.durability)
