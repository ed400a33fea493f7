"""Topic names and QoS profiles of the TAEM stack: the one place they live.

Every node (simulator, guidance, recorder) and every test imports these, so a
publisher and its subscribers can never disagree on a name or on a policy.

Why each profile looks the way it does:

* STATE_QOS / COMMAND_QOS: reliable, keep-last. The lockstep simulator waits
  for the command that answers each state, so a dropped state or command would
  stall a step until the lockstep timeout; reliable delivery avoids that. Only
  the newest samples matter to a controller, hence keep-last with a small
  depth rather than keep-all.
* PLAN_QOS: reliable + transient_local, depth 1. A plan is the guidance
  node's latest decision; a late joiner (the recorder, a test) must get the
  active plan at once instead of waiting for the next solve. The footprint of
  the latest plan (FOOTPRINT_QOS) likewise.
* STATUS_QOS: reliable keep-last, periodic health; a late joiner waits one
  period.
* SUMMARY_QOS: reliable + transient_local, depth 1. The flight summary is
  published once at the end; a subscriber that joins after the flight still
  receives it.
* DIAGNOSTICS_QOS: reliable keep-last 10, what diagnostic aggregators and
  rqt_robot_monitor subscribe with; every node publishes its own status at 1 Hz
  and on change, so a late joiner waits at most a second.
* CLOCK_QOS: reliable keep-last 10. rclpy's own /clock subscriber
  (use_sim_time) is best-effort depth 1, which is compatible with a reliable
  publisher; other reliable subscribers (recorders) get every tick.
* *_PUBLISHER_QOS: the same policies with a deep writer history, for the
  publishers of the streams. A reliable keep-last writer overwrites samples a
  reader has not acknowledged yet once its history is full; a lockstep
  simulator publishes thousands of samples per wall second, so with depth 10 a
  recorder falling behind on a loaded machine lost some (measured: 13 % of the
  states of one flight). The subscriptions of the controllers stay shallow:
  they want only the newest samples.
"""

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

CLOCK_TOPIC = '/clock'
STATE_TOPIC = '/taem/state'
COMMAND_TOPIC = '/taem/alpha_command'
PLAN_TOPIC = '/taem/plan'
STATUS_TOPIC = '/taem/guidance_status'
SUMMARY_TOPIC = '/taem/flight_summary'
DIAGNOSTICS_TOPIC = '/diagnostics'
FOOTPRINT_TOPIC = '/taem/footprint'


def _reliable(depth: int, *, latched: bool = False) -> QoSProfile:
    """Reliable keep-last profile; ``latched`` adds transient_local durability."""
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=depth,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=(DurabilityPolicy.TRANSIENT_LOCAL if latched
                    else DurabilityPolicy.VOLATILE),
    )


STATE_QOS = _reliable(10)
COMMAND_QOS = _reliable(10)
PLAN_QOS = _reliable(1, latched=True)
FOOTPRINT_QOS = _reliable(1, latched=True)
STATUS_QOS = _reliable(10)
SUMMARY_QOS = _reliable(1, latched=True)
CLOCK_QOS = _reliable(10)
DIAGNOSTICS_QOS = _reliable(10)

PUBLISHER_HISTORY_DEPTH = 1000  # ~100 s of states and commands at lockstep rates
STATE_PUBLISHER_QOS = _reliable(PUBLISHER_HISTORY_DEPTH)
COMMAND_PUBLISHER_QOS = _reliable(PUBLISHER_HISTORY_DEPTH)
STATUS_PUBLISHER_QOS = _reliable(PUBLISHER_HISTORY_DEPTH)
CLOCK_PUBLISHER_QOS = _reliable(PUBLISHER_HISTORY_DEPTH)
