"""Solving off the command path: the request, the solve job with its injected faults, the plan
check, the ledger of outstanding solves (watchdog, late results) and the thread worker
(``solve_process`` holds the process worker guidance_node uses)."""

import queue
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from enum import Enum
from typing import Protocol

import numpy as np

from taem_guidance.estimation.estimate import ModelEstimate
from taem_guidance.guidance.plan import Plan, PlanRejected, make_plan
from taem_guidance.guidance.sample import VehicleSample
from taem_guidance.guidance.settings import HANG_FAULT_LIMITS, InjectedSolverFault, SolverFault, WATCHDOG_GRACE_S
from taem_guidance.prediction.optimize import (
    OptimizationResult, OptimizerOptions, optimize_range,
)
from taem_guidance.prediction.predict import (
    NOMINAL_MODEL, PredictionModel,
)


Solver = Callable[..., OptimizationResult]


@dataclass(frozen=True)
class SolveRequest:
    """What one solve needs; ``warm_start`` is the last good plan (node energies, alpha deviations and, of a
    runway plan, banks; the optimizer resamples it)."""

    request_id: int
    state: VehicleSample
    final_energy_ft: float
    options: OptimizerOptions
    warm_start: tuple[np.ndarray, ...] | None
    fault: SolverFault
    estimate: ModelEstimate | None = None   # what the guidance had learnt when the solve started

    @property
    def model(self) -> PredictionModel:
        """What the solve and its plan predict with: the estimate's model (nominal without one)."""
        return NOMINAL_MODEL if self.estimate is None else self.estimate.model


def run_solver(request: SolveRequest, cancel: threading.Event, solver: Solver = optimize_range) -> OptimizationResult:
    """A worker's job: ``solver`` on ``request``, with the injected fault if any."""
    if request.fault is SolverFault.RAISE:
        raise InjectedSolverFault("solver_fault=raise: injected solver exception")
    if request.fault is SolverFault.HANG:
        time.sleep(HANG_FAULT_LIMITS * request.options.time_limit_s)  # deliberately deaf to ``cancel``
    state = request.state
    vector = state.predictor_state if request.options.target is None else state.banked_state
    return solver(state.energy_ft, vector, request.final_energy_ft, request.options,
                  request.warm_start, cancel, model=request.model)


class OutcomeKind(Enum):
    FINISHED = "finished"     # the job returned an OptimizationResult
    RAISED = "raised"         # the job raised (or the process running it died)
    TIMED_OUT = "timed out"   # the watchdog gave up on it and cancelled it
    LATE = "late"             # a job the watchdog had given up on returned after all: discarded
    LOST = "lost"             # a job the watchdog had given up on never returned: its process ended
    CHECKED = "checked"       # a finished solve's plan check (``check_plan``): its plan, or why there is none


@dataclass(frozen=True)
class SolveOutcome:
    kind: OutcomeKind
    request: SolveRequest
    elapsed_s: float
    result: OptimizationResult | None = None
    error: str = ""
    plan: Plan | None = None  # CHECKED: the accepted plan (None: rejected, ``error`` says why)


@dataclass(frozen=True)
class PlanCheck:
    """A FINISHED solve to check (``make_plan``) against ``anchor``, the last valid state when it arrived.

    The check predicts the plan and max L/D from the anchor (a few ms): a worker with a process of
    its own runs it there, off the command path, and reports it CHECKED from a later ``poll``.
    """

    plan_id: int
    solved: SolveOutcome
    anchor: VehicleSample
    beat_max_ld: bool


def check_plan(check: PlanCheck) -> SolveOutcome:
    """The CHECKED outcome of ``check``: ``make_plan``'s plan, or its rejection in ``error``."""
    solved = check.solved
    try:
        plan, rejection = make_plan(check.plan_id, solved.request.state, solved.result, check.anchor,
                                    solved.request.final_energy_ft, beat_max_ld=check.beat_max_ld,
                                    model=solved.request.model), ""
    except PlanRejected as error:
        plan, rejection = None, str(error)
    return replace(solved, kind=OutcomeKind.CHECKED, plan=plan, error=rejection)


# What a worker reports when a job ends: the request, its result (None if it raised), the error
# ("Type: message") and the job's own duration (s).
Finished = tuple[SolveRequest, OptimizationResult | None, str, float]


class SolveLedger:
    """The bookkeeping every solve worker shares: which solve the watchdog watches, since when,
    which ones it gave up on, and the outcomes that follows from the jobs that ended."""

    def __init__(self) -> None:
        self.request: SolveRequest | None = None  # the watched solve; None once ended or given up on
        self.started_wall_s = 0.0
        self.abandoned: set[int] = set()

    def begin(self, request: SolveRequest, wall_now_s: float) -> None:
        self.request = request
        self.started_wall_s = wall_now_s

    def settle(self, finished: list[Finished], wall_now_s: float) -> tuple[list[SolveOutcome], bool]:
        """The outcomes of the ``finished`` jobs, then TIMED_OUT for a watched solve past its limit
        (the second value: True when the caller must cancel it)."""
        outcomes = []
        for request, result, error, elapsed_s in finished:
            if request.request_id in self.abandoned:
                self.abandoned.discard(request.request_id)
                outcomes.append(SolveOutcome(OutcomeKind.LATE, request, elapsed_s, result, error))
                continue
            # (A newer solve may have started already: it began after this one ended.)
            if self.request is not None and self.request.request_id == request.request_id:
                self.request = None
            kind = OutcomeKind.RAISED if result is None else OutcomeKind.FINISHED
            outcomes.append(SolveOutcome(kind, request, elapsed_s, result, error))
        request = self.request
        if request is not None:
            elapsed_s = wall_now_s - self.started_wall_s
            if elapsed_s > request.options.time_limit_s + WATCHDOG_GRACE_S:
                self.abandoned.add(request.request_id)
                self.request = None
                outcomes.append(SolveOutcome(OutcomeKind.TIMED_OUT, request, elapsed_s))
                return outcomes, True
        return outcomes, False


class SolveWorker:
    """Runs one solve at a time in a daemon thread; ``poll`` collects outcomes and enforces the limit.

    ``job(request, cancel)`` runs in the thread. The watchdog (in ``poll``) cancels a solve still
    running ``WATCHDOG_GRACE_S`` after its time limit and reports it TIMED_OUT; if it returns later
    its result is reported LATE and never used. A new solve starts only when the thread has ended,
    so a solver that ignores ``cancel`` delays the next plan but never piles up threads.

    The thread shares the GIL with the caller: a node's callbacks wait while the solve holds it
    (``taem_guidance.guidance.solve_process.SolveProcess`` runs the solve in a process of its own instead).
    """

    def __init__(self, job: Callable[[SolveRequest, threading.Event], OptimizationResult]) -> None:
        self._job = job
        self._done: queue.SimpleQueue = queue.SimpleQueue()
        self._thread: threading.Thread | None = None
        self._cancel = threading.Event()
        self._ledger = SolveLedger()

    @property
    def busy(self) -> bool:
        return self._thread is not None and self._thread.is_alive()

    def warm_up(self, request: SolveRequest) -> OptimizationResult:
        """Run ``request`` at once in the calling thread (numba compiles at a function's first call)."""
        return self._job(request, threading.Event())

    def start(self, request: SolveRequest, wall_now_s: float) -> bool:
        """Start ``request`` unless a thread is still running; True if started."""
        if self.busy:
            return False
        self._cancel = threading.Event()
        self._ledger.begin(request, wall_now_s)
        self._thread = threading.Thread(target=self._run, args=(request, self._cancel),
                                        name=f"solve-{request.request_id}", daemon=True)
        self._thread.start()
        return True

    def _run(self, request: SolveRequest, cancel: threading.Event) -> None:
        started = time.monotonic()
        try:
            result = self._job(request, cancel)
        except Exception as error:  # noqa: BLE001 -- any solver failure becomes an outcome, never a crash
            self._done.put((request, None, f"{type(error).__name__}: {error}", time.monotonic() - started))
        else:
            self._done.put((request, result, "", time.monotonic() - started))

    def check(self, check: PlanCheck) -> SolveOutcome | None:
        """Check at once, in the caller's thread: a thread would share the GIL with it anyway."""
        return check_plan(check)

    def poll(self, wall_now_s: float) -> list[SolveOutcome]:
        """Outcomes since the last poll, and a TIMED_OUT one when the running solve is past its limit."""
        finished = []
        while True:
            try:
                finished.append(self._done.get_nowait())
            except queue.Empty:
                break
        outcomes, overdue = self._ledger.settle(finished, wall_now_s)
        if overdue:
            self._cancel.set()
        return outcomes

    def shutdown(self, timeout_s: float = 1.0) -> None:
        """Cancel the running solve and wait up to ``timeout_s`` for its thread."""
        self._cancel.set()
        if self._thread is not None:
            self._thread.join(timeout_s)


class Worker(Protocol):
    """What ``GuidanceCore`` needs of a solve worker: ``SolveWorker`` (a thread, the default) or
    ``taem_guidance.guidance.solve_process.SolveProcess`` (a process of its own, what guidance_node uses)."""

    @property
    def busy(self) -> bool: ...

    def warm_up(self, request: SolveRequest) -> OptimizationResult: ...

    def start(self, request: SolveRequest, wall_now_s: float) -> bool: ...

    def check(self, check: PlanCheck) -> SolveOutcome | None:
        """The CHECKED outcome at once, or None: a later ``poll`` reports it (the worker is busy until then)."""

    def poll(self, wall_now_s: float) -> list[SolveOutcome]: ...

    def shutdown(self, timeout_s: float = 1.0) -> None: ...
