"""Health of a node as ROS diagnostics see it (``diagnostic_msgs/DiagnosticStatus``), without ROS.

A ``Diagnosis`` is one status: a level (OK / WARN / ERROR, the message's constants), one line of
reasons, and key-value pairs. Each node builds it from its core's status with a pure function
(``sim_diagnosis`` here; the guidance and recorder ones in ``taem_guidance.guidance.diagnostics``), which
gets the previous snapshot too, so that counters can be judged by what happened since the last
diagnosis; ``taem_sim.ros.diagnostics`` publishes it on ``/diagnostics`` at 1 Hz and on change.
"""

import math
from dataclasses import dataclass
from enum import Enum, IntEnum

# DiagnosticStatus.hardware_id of every status of this stack.
HARDWARE_ID = "taem"
# Real-time pacing below this fraction of the requested factor is a warning.
PACING_WARN_FRACTION = 0.8


class Level(IntEnum):
    """``diagnostic_msgs/DiagnosticStatus`` levels (same values)."""

    OK = 0
    WARN = 1
    ERROR = 2
    STALE = 3


@dataclass(frozen=True)
class Diagnosis:
    """One ``DiagnosticStatus``: the worst level of its checks, their reasons, key-value pairs."""

    name: str                               # "<node>: <what>", the convention of diagnostic aggregators
    level: Level
    message: str                            # the reasons of every check not OK, "; "-joined, or the OK summary
    values: tuple[tuple[str, str], ...]     # (key, value) in display order
    hardware_id: str = HARDWARE_ID

    @property
    def signature(self) -> tuple[Level, str]:
        """What a change is: a new level or a new message (values such as times move all the time)."""
        return self.level, self.message


def diagnose(name: str, ok_message: str, problems: list[tuple[Level, str]],
             values: dict[str, object]) -> Diagnosis:
    """A Diagnosis from its problems (level, reason): the worst level, the reasons worst first."""
    problems = sorted((p for p in problems if p[0] is not Level.OK), key=lambda p: -p[0])
    level = problems[0][0] if problems else Level.OK
    message = "; ".join(reason for _, reason in problems) if problems else ok_message
    return Diagnosis(name, level, message, tuple((key, _text(value)) for key, value in values.items()))


def _text(value: object) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return "nan" if math.isnan(value) else f"{value:.6g}"
    return str(value)


def increase(now: int, before: int | None) -> int:
    """How much a counter grew since the previous snapshot (all of it without one)."""
    return now - (before or 0)


class SimPhase(Enum):
    WAITING = "waiting"       # for the subscribers that start the flight
    FLYING = "flying"
    PAUSED = "paused"
    FINISHED = "finished"


@dataclass(frozen=True)
class SimHealth:
    """What the simulator knows about its own health at one instant."""

    wall_time_s: float          # monotonic clock
    sim_time_s: float
    phase: SimPhase
    lockstep: bool
    real_time_factor: float     # requested (real-time mode)
    start_subscribers: int
    command_timeout_s: float
    on_backup: bool             # flying the max-L/D backup: no valid command for command_timeout_s
    steps: int
    command_timeouts: int       # steps flown on the backup or after a missed lockstep answer
    lockstep_timeouts: int      # lockstep waits for an answer that timed out
    invalid_commands: int       # non-finite commands ignored
    end_reason: str = ""


def sim_diagnosis(now: SimHealth, before: SimHealth | None, name: str = "sim_node: simulator") -> Diagnosis:
    """The simulator's diagnosis: backup law, missed lockstep answers, ignored commands, pacing.

    Pacing is the sim time flown per wall second since ``before`` (real-time mode only: in
    lockstep the guidance sets the pace).
    """
    problems: list[tuple[Level, str]] = []
    missed = increase(now.lockstep_timeouts, before and before.lockstep_timeouts)
    invalid = increase(now.invalid_commands, before and before.invalid_commands)
    achieved = math.nan
    if before is not None and now.wall_time_s > before.wall_time_s:
        achieved = (now.sim_time_s - before.sim_time_s) / (now.wall_time_s - before.wall_time_s)
    if now.on_backup:
        problems.append((Level.WARN, f"flying the max-L/D backup: no valid command for {now.command_timeout_s:g} s"))
    if missed:
        problems.append((Level.WARN, f"{missed} lockstep waits for a command timed out"))
    if invalid:
        problems.append((Level.WARN, f"{invalid} non-finite commands ignored"))
    flying = now.phase is SimPhase.FLYING and before is not None and before.phase is SimPhase.FLYING
    if (flying and not now.lockstep and math.isfinite(achieved)
            and achieved < PACING_WARN_FRACTION * now.real_time_factor):
        problems.append((Level.WARN, f"behind real time: x{achieved:.3g} of x{now.real_time_factor:g}"))
    ok = {SimPhase.WAITING: f"waiting for {now.start_subscribers} /taem/state subscribers",
          SimPhase.FLYING: "flying, " + ("lockstep" if now.lockstep else f"real time x{now.real_time_factor:g}"),
          SimPhase.PAUSED: "paused",
          SimPhase.FINISHED: f"flight ended: {now.end_reason}"}[now.phase]
    return diagnose(name, ok, problems, {
        "phase": now.phase.value,
        "pacing": "lockstep" if now.lockstep else f"real time x{now.real_time_factor:g}",
        "achieved real-time factor": achieved,
        "sim time [s]": now.sim_time_s,
        "steps": now.steps,
        "on backup law": now.on_backup,
        "command timeouts (steps)": now.command_timeouts,
        "lockstep timeouts": now.lockstep_timeouts,
        "invalid commands": now.invalid_commands,
    })
