"""A solve worker for a clock that stands still while it solves: campaigns' flights and lockstep simulation.

``DelayedSolveWorker`` runs each solve at once, in the caller, and hands its outcome to ``GuidanceCore``
a fixed latency later on the core's clock, which is then sim time: the in-process flights of campaigns
(``taem_guidance.campaign.flight``) and guidance_node with ``plan_latency_s`` (lockstep simulation: the
simulator waits for the answer while the node solves). A flight so flown is the same to the bit on a
machine of any speed and load. In real time the node's ``SolveProcess`` solves off the command path
instead, and its plans fly when their solves end.
"""

import math
import threading
import time
from collections.abc import Callable
from dataclasses import replace

from taem_guidance.guidance.settings import DEFAULT_PLAN_LATENCY_S, WATCHDOG_GRACE_S, SolverFault
from taem_guidance.guidance.solving import OutcomeKind, PlanCheck, SolveOutcome, SolveRequest, check_plan
from taem_guidance.prediction.optimize import OptimizationResult

SolveJob = Callable[[SolveRequest, threading.Event], OptimizationResult]


# Sim time from a solve's request to its outcome: fixed (s), None (the solve's measured wall time),
# or one value per solve in order (the last repeats), e.g. the latencies a recorded flight saw.
PlanLatency = float | None | tuple[float, ...]


def _latency_values(latency_s: PlanLatency, name: str) -> tuple[float | None, ...]:
    """``latency_s`` as a tuple of latencies; ValueError names ``name`` and what is allowed."""
    values = latency_s if isinstance(latency_s, tuple) else (latency_s,)
    if not values or not all(value is None or (isinstance(value, (int, float)) and math.isfinite(value)
                                               and value >= 0.0) for value in values):
        raise ValueError(f"{name} must be a finite number >= 0 s, None (measured) or a non-empty tuple of such "
                         f"numbers, got {latency_s!r}")
    return values


def _kth_latency(values: tuple[float | None, ...], k: int) -> float | None:
    """The k-th (from 1) latency of ``values``, whose last one repeats (None: measured)."""
    return values[min(k, len(values)) - 1]


def _kth_latency_s(values: tuple[float | None, ...], k: int, measured_s: float) -> float:
    """``_kth_latency``, ``measured_s`` for a measured one."""
    latency_s = _kth_latency(values, k)
    return measured_s if latency_s is None else latency_s


def _without_wall_clock_limit(request: SolveRequest) -> SolveRequest:
    """``request`` with no wall-clock limit on its solve: the iteration limit alone bounds it. An injected
    hang keeps its request: it sleeps its time limit's multiple."""
    if request.fault is SolverFault.HANG:
        return request
    return replace(request, options=replace(request.options, time_limit_s=math.inf))


class DelayedSolveWorker:
    """Runs each solve at once in the caller's thread; its outcome becomes visible to ``poll``
    ``latency_s`` (``PlanLatency``) later on the caller's clock, and the check of its plan
    ``check_latency_s`` after that (0: ``check`` returns it at once).

    A solve with a fixed latency has no wall-clock limit (the iteration limit bounds it): its plan arrives
    after that latency however long it ran, so the flight is the same on a machine of any speed and load
    (with the limit, a rerun starved of CPU beside a two-worker campaign had a solve stopped at 10 s and
    its range 160 ft off). A measured latency keeps the limit, as the node's solves have it.

    The watchdog of ``SolveWorker`` is kept: a latency beyond the time limit plus
    ``WATCHDOG_GRACE_S`` gives a TIMED_OUT outcome at that deadline and the result LATE after it.
    ``busy`` is true until the outcome has been handed over, as the node's thread is alive until
    its solve ends (and its process until the check ends).
    """

    def __init__(self, job: SolveJob, latency_s: PlanLatency = DEFAULT_PLAN_LATENCY_S,
                 check_latency_s: PlanLatency = 0.0) -> None:
        self._job = job
        self._latencies_s = _latency_values(latency_s, "plan latency")
        self._check_latencies_s = _latency_values(check_latency_s, "check latency")
        self._queue: list[tuple[float, SolveOutcome]] = []  # (due on the caller's clock, outcome)
        self._now_s = -math.inf
        self._checks = 0
        self.solve_times_s: list[float] = []  # measured wall time of every solve started

    @property
    def busy(self) -> bool:
        return any(due > self._now_s for due, _ in self._queue)

    def warm_up(self, request: SolveRequest) -> OptimizationResult:
        """Run ``request`` at once (numba compiles at a function's first call); no outcome."""
        return self._job(request, threading.Event())

    def start(self, request: SolveRequest, wall_now_s: float) -> bool:
        self._now_s = wall_now_s
        if self.busy:
            return False
        fixed = _kth_latency(self._latencies_s, len(self.solve_times_s) + 1) is not None
        started = time.perf_counter()
        try:
            result, error = self._job(_without_wall_clock_limit(request) if fixed else request,
                                      threading.Event()), ""
        except Exception as exception:  # noqa: BLE001 -- as SolveWorker: a solver failure is an outcome
            result, error = None, f"{type(exception).__name__}: {exception}"
        elapsed_s = time.perf_counter() - started
        self.solve_times_s.append(elapsed_s)
        latency_s = _kth_latency_s(self._latencies_s, len(self.solve_times_s), elapsed_s)
        deadline_s = request.options.time_limit_s + WATCHDOG_GRACE_S
        if latency_s > deadline_s:
            self._queue.append((wall_now_s + deadline_s, SolveOutcome(OutcomeKind.TIMED_OUT, request, deadline_s)))
            self._queue.append((wall_now_s + latency_s, SolveOutcome(OutcomeKind.LATE, request, latency_s, result,
                                                                     error)))
        else:
            kind = OutcomeKind.RAISED if result is None else OutcomeKind.FINISHED
            self._queue.append((wall_now_s + latency_s, SolveOutcome(kind, request, elapsed_s, result, error)))
        return True

    def check(self, check: PlanCheck) -> SolveOutcome | None:
        """At once (a check latency of 0), as the node's thread worker; else None, and a later ``poll``
        reports it, as the node's solve process does."""
        self._checks += 1
        started = time.perf_counter()
        checked = check_plan(check)
        latency_s = _kth_latency_s(self._check_latencies_s, self._checks, time.perf_counter() - started)
        if latency_s == 0.0:
            return checked
        self._queue.append((self._now_s + latency_s, checked))
        return None

    def poll(self, wall_now_s: float) -> list[SolveOutcome]:
        self._now_s = wall_now_s
        if not self._queue:  # most states: no solve under way
            return []
        ready = [outcome for due, outcome in self._queue if due <= wall_now_s]
        self._queue = [(due, outcome) for due, outcome in self._queue if due > wall_now_s]
        return ready

    def shutdown(self, timeout_s: float = 1.0) -> None:
        self._queue.clear()


