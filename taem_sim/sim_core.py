"""The simulator's decisions without ROS: stepping, pacing, which command is flown, the flight's end.

``SimCore`` flies one ``TruthVehicle`` by its ``SimSettings`` (``taem_sim.sim_settings``). The
node (``taem_sim.ros.sim_node``) only translates: it passes in wall-clock times and commands and
publishes what the core returns; an in-process closed loop drives the same core directly::

    core = SimCore(settings)                      # settings.lockstep: each state waits for its answer
    result = core.start(now_wall_s=0.0)
    while core.flight_end is None:
        core.command(law(result.state), core.last_state_stamp_ns)
        result = core.step_to_next_state(now_wall_s=0.0)

What it decides:

* pacing: in real time, sim time advances ``real_time_factor`` x the wall time passed in to
  ``tick`` (at most ``MAX_CATCH_UP_WALL_S`` of it at once after falling behind); in lockstep,
  after each state the core waits for the command whose state stamp is that state's, at most
  ``lockstep_timeout_s`` of wall time, then steps on with the held command (counted);
* the start: once ``start_subscribers`` have matched the state (and, in lockstep, someone to
  answer the first state, or ``lockstep_timeout_s``);
* the command: the latest valid one is held; non-finite ones are ignored (counted), as are those
  answering an older state than the one held; after ``command_timeout_s`` of sim time without a
  valid command the vehicle flies its own backup, alpha*(Mach) (max L/D); every step flown on the
  backup or after a missed lockstep answer is counted in ``FlightEnd.command_timeouts``;
* which states are published: every ``state_period_s`` of sim time, and the final one;
* the end: at the interface energy, on the ground or at ``max_flight_time_s`` (``FlightEnd``).

No clock is read here: every wall time is an argument (``time.monotonic()`` seconds in the
node). Stamps are integer nanoseconds of sim time (``taem_sim.stamps``). Units: the flight
model's (ft, ft/s, rad for gamma, deg for alpha).
"""

from dataclasses import dataclass, field, replace
from enum import Enum

from taem_sim.case import FlightCase
from taem_sim.diagnostics import SimHealth, SimPhase
from taem_sim.sim_settings import SimSettings
from taem_sim.stamps import stamp_ns
from taem_sim.truth import EndReason, TruthState, TruthVehicle, max_ld_law

# Sim time the real-time pacing may catch up at once after falling behind (in wall seconds).
MAX_CATCH_UP_WALL_S = 0.1
# After the flight end, with exit_on_finish, the node stays up this long so that the summary is delivered.
LINGER_S = 1.0
# Two sim times closer than this are the same instant (float steps vs state periods).
_TIME_EPSILON_S = 1e-9


class EventKind(Enum):
    """What happened, for the node's log (warnings: BACKUP_ON, INVALID_COMMAND, LOCKSTEP_TIMEOUT)."""

    BACKUP_ON = "backup_on"
    BACKUP_OFF = "backup_off"
    INVALID_COMMAND = "invalid_command"
    LOCKSTEP_TIMEOUT = "lockstep_timeout"
    FLIGHT_END = "flight_end"

    @property
    def warning(self) -> bool:
        return self in (EventKind.BACKUP_ON, EventKind.INVALID_COMMAND, EventKind.LOCKSTEP_TIMEOUT)


@dataclass(frozen=True)
class Event:
    kind: EventKind
    text: str


@dataclass(frozen=True)
class FlightEnd:
    """How the flight ended: what the FlightSummary message says (and the ignored commands)."""

    reason: EndReason
    final: TruthState
    case: FlightCase
    steps: int
    command_timeouts: int      # steps flown on the backup or after a missed lockstep answer
    lockstep_timeouts: int     # states whose answer did not come within lockstep_timeout_s
    invalid_commands: int      # non-finite commands ignored
    atmosphere: str = ""       # the truth's atmosphere in words (AirTable.source)


@dataclass(frozen=True)
class StepResult:
    """One step (or the start): the state reached, whether it is published, the end if it came.

    Every result is an instant of sim time for /clock; ``publish_state`` says a VehicleState is due.
    """

    state: TruthState
    publish_state: bool
    flight_end: FlightEnd | None = None
    events: tuple[Event, ...] = ()


class CommandOutcome(Enum):
    HELD = "held"                  # valid: flown from now on
    ANSWERED = "answered"          # held, and it answers the state lockstep waits for: steps may go on
    OUT_OF_ORDER = "out_of_order"  # answers an older state than the held command: ignored
    INVALID = "invalid"            # not finite: ignored, the last valid command stays held


@dataclass(frozen=True)
class CommandResult:
    outcome: CommandOutcome
    events: tuple[Event, ...] = ()


@dataclass
class Counters:
    """What went wrong so far (``FlightEnd`` carries the final counts)."""

    command_timeouts: int = 0
    lockstep_timeouts: int = 0
    invalid_commands: int = 0


@dataclass
class _Lockstep:
    awaited_stamp_ns: int | None = None   # the state whose answer is awaited
    awaiting_since_s: float = 0.0         # wall time
    answer_missed: bool = False           # the current state's answer timed out
    listener_wait_s: float = 0.0          # wall time waited for a first subscriber


@dataclass
class _Command:
    last_time_s: float = 0.0              # sim time of the last valid command (the start counts)
    last_state_stamp_ns: int = -1         # the state it answered
    on_backup: bool = False


@dataclass
class _Pacing:
    started: bool = False
    next_state_time_s: float = 0.0
    last_state_stamp_ns: int = -1
    budget_s: float = 0.0                 # sim time owed by the real-time pacing
    finished_at_s: float | None = None    # wall time of the flight end
    lockstep: _Lockstep = field(default_factory=_Lockstep)


class SimCore:
    """Flies the truth vehicle of ``settings`` (see the module docstring); every wall time is passed in."""

    def __init__(self, settings: SimSettings) -> None:
        self._settings = settings
        self.vehicle = TruthVehicle(settings.case, settings.dispersions, settings.step_s, settings.max_flight_time_s)
        self._pacing = _Pacing()
        self._command = _Command()
        self._counters = Counters()
        self._flight_end: FlightEnd | None = None

    # -- what the node asks ------------------------------------------------------------------

    @property
    def settings(self) -> SimSettings:
        return self._settings

    @property
    def state(self) -> TruthState:
        return self.vehicle.state

    @property
    def started(self) -> bool:
        return self._pacing.started

    @property
    def flight_end(self) -> FlightEnd | None:
        return self._flight_end

    @property
    def counters(self) -> Counters:
        """A copy of the counts so far."""
        return replace(self._counters)

    @property
    def last_state_stamp_ns(self) -> int:
        """Stamp of the last published state (-1 before the start)."""
        return self._pacing.last_state_stamp_ns

    @property
    def idle(self) -> bool:
        """True when sim time cannot move: paused or ended."""
        return self._settings.paused or self._flight_end is not None

    def describe(self) -> str:
        settings, case = self._settings, self._settings.case
        return (f"flight from V={case.velocity_fps:.1f} ft/s h={case.altitude_ft:.0f} ft to "
                f"e_f={case.final_energy_ft:.0f} ft, step {settings.step_s:g} s, "
                + ("lockstep" if settings.lockstep else f"real time x{settings.real_time_factor:g}")
                + (", paused" if settings.paused else ""))

    def health(self, now_wall_s: float) -> SimHealth:
        """What ``taem_sim.diagnostics.sim_diagnosis`` judges: phase, pacing, backup, counters."""
        settings, counters = self._settings, self._counters
        if self._flight_end is not None:
            phase = SimPhase.FINISHED
        elif settings.paused:
            phase = SimPhase.PAUSED
        else:
            phase = SimPhase.FLYING if self._pacing.started else SimPhase.WAITING
        return SimHealth(now_wall_s, self.vehicle.state.time_s, phase, settings.lockstep, settings.real_time_factor,
                         settings.start_subscribers, settings.command_timeout_s, self._command.on_backup,
                         self.vehicle.steps, counters.command_timeouts, counters.lockstep_timeouts,
                         counters.invalid_commands, self._flight_end.reason.name if self._flight_end else "")

    def may_step(self) -> bool:
        """True when the next step is due: started, not idle, and in lockstep no answer awaited,
        in real time a whole step owed."""
        pacing = self._pacing
        if not pacing.started or self.idle:
            return False
        if self._settings.lockstep:
            return pacing.lockstep.awaited_stamp_ns is None
        return pacing.budget_s >= self._settings.step_s

    def exit_due(self, now_wall_s: float) -> bool:
        """True once the flight has ended LINGER_S ago and ``exit_on_finish`` is set."""
        finished = self._pacing.finished_at_s
        return self._settings.exit_on_finish and finished is not None and now_wall_s - finished >= LINGER_S

    # -- inputs ------------------------------------------------------------------------------

    def update_settings(self, settings: SimSettings) -> None:
        """Run-time parameter changes (the read-only ones, flight case and step, never change)."""
        previous, self._settings = self._settings, settings
        if settings.state_period_s != previous.state_period_s and self._pacing.started:
            self._pacing.next_state_time_s = self.vehicle.state.time_s + settings.state_period_s
        if not settings.lockstep:
            self._pacing.lockstep.awaited_stamp_ns = None

    def ready_to_start(self, subscribers: int, elapsed_wall_s: float) -> bool:
        """Before the start, on every tick: may the flight start with ``subscribers`` matched to the
        state? ``elapsed_wall_s`` since the last call counts towards the lockstep wait for a listener."""
        settings, lockstep = self._settings, self._pacing.lockstep
        if subscribers < settings.start_subscribers:
            return False
        lockstep.listener_wait_s += elapsed_wall_s
        # In lockstep the first state waits (at most lockstep_timeout_s) for someone to answer it.
        return not (settings.lockstep and subscribers == 0 and lockstep.listener_wait_s <= settings.lockstep_timeout_s)

    def start(self, now_wall_s: float) -> StepResult:
        """The first state (time 0), published."""
        self._pacing.started = True
        state = self.vehicle.state
        self._state_published(state, now_wall_s)
        return StepResult(state, True)

    def tick(self, now_wall_s: float, elapsed_wall_s: float) -> tuple[Event, ...]:
        """The pacing's view of wall time: in lockstep, give up waiting for an answer after
        ``lockstep_timeout_s``; in real time, owe ``elapsed_wall_s`` x ``real_time_factor`` of sim time."""
        settings, pacing = self._settings, self._pacing
        if not pacing.started or self.idle:
            return ()
        if not settings.lockstep:
            catch_up_s = settings.real_time_factor * MAX_CATCH_UP_WALL_S + settings.step_s
            pacing.budget_s = min(pacing.budget_s + elapsed_wall_s * settings.real_time_factor, catch_up_s)
            return ()
        lockstep = pacing.lockstep
        if lockstep.awaited_stamp_ns is None or now_wall_s - lockstep.awaiting_since_s <= settings.lockstep_timeout_s:
            return ()
        lockstep.awaited_stamp_ns = None
        lockstep.answer_missed = True
        self._counters.lockstep_timeouts += 1
        return (Event(EventKind.LOCKSTEP_TIMEOUT,
                      f"no AlphaCommand for the state at t={self.vehicle.state.time_s:.2f} s within "
                      f"{settings.lockstep_timeout_s:g} s: stepping on with the held command "
                      f"({self._counters.lockstep_timeouts} so far)"),)

    def command(self, alpha_deg: float, state_stamp_ns: int, bank_deg: float = 0.0) -> CommandResult:
        """A command (alpha and bank, deg) answering the state stamped ``state_stamp_ns``."""
        held = self._command
        if state_stamp_ns < held.last_state_stamp_ns:
            return CommandResult(CommandOutcome.OUT_OF_ORDER)
        vehicle = self.vehicle
        if not vehicle.command(alpha_deg, bank_deg):
            self._counters.invalid_commands += 1
            return CommandResult(CommandOutcome.INVALID, (Event(
                EventKind.INVALID_COMMAND, f"ignored non-finite AlphaCommand alpha={alpha_deg!r} deg "
                f"bank={bank_deg!r} deg ({self._counters.invalid_commands} so far)"),))
        held.last_state_stamp_ns = state_stamp_ns
        held.last_time_s = vehicle.state.time_s
        events = ()
        if held.on_backup:
            held.on_backup = False
            events = (Event(EventKind.BACKUP_OFF, f"AlphaCommand received at t={vehicle.state.time_s:.2f} s: "
                            "guidance flies again"),)
        lockstep = self._pacing.lockstep
        if state_stamp_ns == self._pacing.last_state_stamp_ns:
            lockstep.answer_missed = False
        if state_stamp_ns == lockstep.awaited_stamp_ns:
            lockstep.awaited_stamp_ns = None
            return CommandResult(CommandOutcome.ANSWERED, events)
        return CommandResult(CommandOutcome.HELD, events)

    # -- stepping ----------------------------------------------------------------------------

    def step(self, now_wall_s: float) -> StepResult:
        """Fly one step (the caller asks ``may_step`` first, or drives time itself)."""
        settings, vehicle, held = self._settings, self.vehicle, self._command
        state = vehicle.state
        events: tuple[Event, ...] = ()
        if state.time_s - held.last_time_s > settings.command_timeout_s:
            if not held.on_backup:
                held.on_backup = True
                events = (Event(EventKind.BACKUP_ON,
                                f"no valid AlphaCommand for {settings.command_timeout_s:g} s of sim time at "
                                f"t={state.time_s:.2f} s: flying the max-L/D backup alpha*(Mach), wings level"),)
            vehicle.command(max_ld_law(state))
        if held.on_backup or self._pacing.lockstep.answer_missed:
            self._counters.command_timeouts += 1
        if not settings.lockstep:
            self._pacing.budget_s -= settings.step_s
        state = vehicle.step()
        if vehicle.end_reason is not None:
            self._state_published(state, now_wall_s)
            end = self._finish(state, now_wall_s)
            return StepResult(state, True, end, events + (Event(EventKind.FLIGHT_END, self._end_text(end)),))
        if state.time_s >= self._pacing.next_state_time_s - _TIME_EPSILON_S:
            self._state_published(state, now_wall_s)
            return StepResult(state, True, None, events)
        return StepResult(state, False, None, events)

    def step_to_next_state(self, now_wall_s: float) -> StepResult:
        """Step until a state is published (or the flight ends), whatever the pacing: for a caller
        that owns time, e.g. an in-process closed loop. The events of every step are kept."""
        events: tuple[Event, ...] = ()
        while True:
            result = self._held_steps(now_wall_s) or self.step(now_wall_s)
            events += result.events
            if result.publish_state:
                return StepResult(result.state, True, result.flight_end, events)

    def _held_steps(self, now_wall_s: float) -> StepResult | None:
        """The steps up to the next state that need no decision of ``step`` (the command held and not
        timed out, the flight not ending) in one compiled call (``TruthVehicle.fly_held``), with
        ``step``'s bookkeeping; None when there was none to fly."""
        settings, pacing, held = self._settings, self._pacing, self._command
        publish_time_s = pacing.next_state_time_s - _TIME_EPSILON_S
        flown = self.vehicle.fly_held(publish_time_s, held.last_time_s, settings.command_timeout_s)
        if flown == 0:
            return None
        if held.on_backup or pacing.lockstep.answer_missed:
            self._counters.command_timeouts += flown
        if not settings.lockstep:
            for _ in range(flown):  # as ``step`` spends it, a step at a time
                pacing.budget_s -= settings.step_s
        state = self.vehicle.state
        if state.time_s >= publish_time_s:
            self._state_published(state, now_wall_s)
            return StepResult(state, True)
        return StepResult(state, False)

    # -- internals ---------------------------------------------------------------------------

    def _state_published(self, state: TruthState, now_wall_s: float) -> None:
        pacing = self._pacing
        pacing.last_state_stamp_ns = stamp_ns(state.time_s)
        pacing.lockstep.answer_missed = False
        while pacing.next_state_time_s <= state.time_s + _TIME_EPSILON_S:
            pacing.next_state_time_s += self._settings.state_period_s
        if self._settings.lockstep and self.vehicle.end_reason is None:
            pacing.lockstep.awaited_stamp_ns = pacing.last_state_stamp_ns
            pacing.lockstep.awaiting_since_s = now_wall_s

    def _finish(self, state: TruthState, now_wall_s: float) -> FlightEnd:
        counters = self._counters
        self._pacing.finished_at_s = now_wall_s
        self._flight_end = FlightEnd(self.vehicle.end_reason, state, self._settings.case, self.vehicle.steps,
                                     counters.command_timeouts, counters.lockstep_timeouts, counters.invalid_commands,
                                     self.vehicle.air.source)
        return self._flight_end

    @staticmethod
    def _end_text(end: FlightEnd) -> str:
        final = end.final
        return (f"flight ended ({end.reason.name}) at t={final.time_s:.2f} s: range {final.range_ft:.1f} ft, "
                f"V={final.velocity_fps:.1f} ft/s, h={final.altitude_ft:.1f} ft; {end.steps} steps, "
                f"{end.command_timeouts} without a timely command ({end.lockstep_timeouts} lockstep timeouts), "
                f"{end.invalid_commands} invalid commands ignored")
