"""The recorder's diagnosis (``taem_sim.diagnostics``), no ROS: what it has written.

Kept apart from ``taem_guidance.guidance.diagnostics`` so that the recorder does not import the guidance
(scipy, numba: seconds of start-up).
"""

from dataclasses import dataclass

from taem_sim.diagnostics import Diagnosis, diagnose, increase


@dataclass(frozen=True)
class RecorderHealth:
    """What the recorder knows about its recording."""

    location: str               # the bag folder or file
    messages_written: int
    topics: int
    size_bytes: int             # handed to the operating system so far


def recorder_diagnosis(now: RecorderHealth, before: RecorderHealth | None,
                       name: str = "recorder_node: recorder") -> Diagnosis:
    """Always OK while the node runs (a failed write ends the node): what was written, and how fast."""
    written = increase(now.messages_written, before and before.messages_written)
    return diagnose(name, f"recording {now.topics} topics to {now.location}", [], {
        "recording": now.location, "messages written": now.messages_written,
        "messages since last diagnosis": written, "topics": now.topics, "file size [bytes]": now.size_bytes,
    })
