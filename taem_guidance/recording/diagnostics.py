"""The recorder's diagnosis (``taem_sim.diagnostics``), no ROS: what it has written.

Kept apart from ``taem_guidance.guidance.diagnostics`` so that the recorder does not import the guidance
(scipy, numba: seconds of start-up).
"""

from dataclasses import dataclass

from taem_guidance.recording.live import LiveHealth
from taem_sim.diagnostics import Diagnosis, Level, diagnose, increase


@dataclass(frozen=True)
class RecorderHealth:
    """What the recorder knows about its recording."""

    location: str               # the bag folder or file
    messages_written: int
    topics: int
    size_bytes: int             # handed to the operating system so far
    live: LiveHealth | None = None  # the live stream, if one is on


def recorder_diagnosis(now: RecorderHealth, before: RecorderHealth | None,
                       name: str = "recorder_node: recorder") -> Diagnosis:
    """What was written, and how fast; OK while the node runs (a failed write ends the node), but
    WARN while live clients send messages the protocol does not allow (they are answered and ignored)."""
    written = increase(now.messages_written, before and before.messages_written)
    values: dict[str, object] = {
        "recording": now.location, "messages written": now.messages_written,
        "messages since last diagnosis": written, "topics": now.topics, "file size [bytes]": now.size_bytes,
    }
    problems: list[tuple[Level, str]] = []
    ok = f"recording {now.topics} topics to {now.location}"
    if now.live is not None:
        live = now.live
        bad = increase(live.client_errors, before and before.live and before.live.client_errors)
        if bad:
            problems.append((Level.WARN, f"{bad} invalid messages from live clients ignored: {live.last_client_error}"))
        ok += f", live on {live.url} ({live.clients} clients)"
        values |= {"live": live.url, "live clients": live.clients, "live messages sent": live.messages_sent,
                   "live client errors": live.client_errors}
    return diagnose(name, ok, problems, values)
