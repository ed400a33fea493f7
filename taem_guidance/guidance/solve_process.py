"""The guidance's solves in a worker process of their own, so that a solve never delays a command.

In a thread (``guidance.SolveWorker``) a solve shares the node's GIL: numba's batched integrator
releases it, but SLSQP's Python loop and the code around each batch hold it, and the node's
command callbacks wait for it (bench/command_latency.py measures by how much). ``SolveProcess``
has the thread worker's interface and behaviour -- one solve at a time, a cancel that reaches a
running solve, the wall-clock watchdog of ``guidance.SolveLedger`` (TIMED_OUT, then LATE and
discarded), the injected faults of ``guidance.run_solver`` -- and runs the real optimizer
(``optimize_range``) in a child Python process:

* a fresh interpreter (``subprocess``: ``python -m taem_guidance.guidance.solve_process``), not a fork
  of the node's multi-threaded process, importing the numerical core only; every (re)started
  child first runs the warm-up solve, so numba is compiled (or loaded from its cache) there
  before the first real solve reaches it;
* requests and cancels go down one pipe, results come back up another, pickled by
  ``multiprocessing.connection``; the child reads its pipe in a thread, so a cancel reaches the
  optimizer between two trajectory batches;
* the plan check of a finished solve (``guidance.check_plan``: its prediction and max L/D's from
  the vehicle's state when the result arrived, a few ms) runs in the child too, so a plan costs
  the command path only a message; the node flies the plan from the call that collects the
  check. A check lost with its process rejects the plan;
* a child that exits (a crash, a kill) is restarted, the solve it was running reported RAISED;
  one that has not answered ``KILL_AFTER_LIMITS`` time limits (plus the watchdog's grace) after
  its solve started, long after the watchdog gave up on it, is stuck beyond any cancel: it is
  killed and restarted, its solve reported LOST. Meanwhile the fallback law flies, as for any
  solve without a plan;
* the child runs at the lowest CPU priority the kernel offers (``SCHED_IDLE``, guidance_node's
  ``solve_priority`` idle, the default): on 2 shared cores the simulator, the node and the
  recorder always win the CPU, and the solve runs on what they leave (bench/command_latency.py);
* the child runs on one CPU of its own if guidance_node's ``solve_cpu`` says so
  (bench/command_latency.py: on 2 cores a solve delays commands only by taking one of the two
  cores; with the others kept off its core it no longer does);
* the child ends as soon as its request pipe closes: at ``shutdown``, and when the node dies,
  however it dies. It ignores SIGINT: Ctrl-C in a terminal reaches the whole process group, and
  the node decides when its worker stops.

Wall times are ``time.monotonic()`` seconds given by the caller, as for ``SolveWorker``.
"""

import os
import queue
import signal
import subprocess
import sys
import threading
import time
from dataclasses import replace
from multiprocessing import Pipe
from multiprocessing.connection import Connection

from taem_guidance.guidance import (
    WARM_UP_TIME_LIMIT_S, WATCHDOG_GRACE_S, Finished, OutcomeKind, PlanCheck, SolveLedger, SolveOutcome, SolvePriority,
    SolveRequest, check_plan, predict_from, run_solver,
)
from taem_guidance.prediction.optimize import OptimizationResult

# A solve that has not answered this many time limits (plus WATCHDOG_GRACE_S) after it started is
# stuck: the optimizer looks at its cancel and its limit between trajectory batches of a few ms,
# so a solve that outlives its cancel this long will not come back. (More than the injected hang
# fault's HANG_FAULT_LIMITS, which returns late on purpose.)
KILL_AFTER_LIMITS = 5.0
# How long ``shutdown`` and a restart wait for a child to end before they kill it.
EXIT_GRACE_S = 1.0


class SolveProcessError(RuntimeError):
    """The solve process could not be started or warmed up."""


class SolveProcess:
    """One solve at a time in a child process; ``poll`` collects outcomes, enforces the limit and
    restarts a child that died or hung. Call it from one thread (the node's executor)."""

    def __init__(self, cpu: int = -1, priority: SolvePriority = SolvePriority.IDLE) -> None:
        """``cpu``: the one CPU the child runs on, -1 for this process's CPUs."""
        self._cpu = cpu
        self._priority = priority
        self._ledger = SolveLedger()
        self._process: subprocess.Popen | None = None
        # To the child: ("warm_up" | "solve", request), ("check", PlanCheck) or ("cancel", request id);
        # from it: (job kind, request id, result or CHECKED outcome, error, elapsed s).
        self._requests: Connection | None = None
        self._results: Connection | None = None
        self._warm_up_request: SolveRequest | None = None
        self._warming_since_s: float | None = None  # a (re)started child runs the warm-up first
        self._warm_up_answer: tuple[OptimizationResult | None, str] = (None, "")
        self._running: SolveRequest | None = None   # sent to the child and not answered yet
        self._running_since_s = 0.0                 # the caller's wall time at its start
        self._running_started_s = 0.0               # time.monotonic() at its start
        self._checking: PlanCheck | None = None     # sent to the child and not answered yet
        self._finished: list[Finished] = []
        self._checked: list[SolveOutcome] = []
        self._lost: list[SolveOutcome] = []
        self._closed = False

    @property
    def pid(self) -> int | None:
        """The child's process id (None before the warm-up and after ``shutdown``)."""
        return None if self._process is None else self._process.pid

    @property
    def busy(self) -> bool:
        self._receive()
        return (self._process is None or self._warming_since_s is not None or self._running is not None
                or self._checking is not None)

    def warm_up(self, request: SolveRequest) -> OptimizationResult:
        """Start the child and run ``request`` there, waiting for it (up to ``WARM_UP_TIME_LIMIT_S``);
        every restarted child runs it again before it takes a solve."""
        self._warm_up_request = request
        self._spawn()
        deadline_s = time.monotonic() + WARM_UP_TIME_LIMIT_S
        while self._warming_since_s is not None:
            remaining_s = deadline_s - time.monotonic()
            if remaining_s <= 0 or not self._results.poll(remaining_s):
                self.shutdown()
                raise SolveProcessError(f"the solve process did not warm up in {WARM_UP_TIME_LIMIT_S:g} s")
            self._receive()
            if self._process is None:
                raise SolveProcessError("the solve process exited while warming up (its error is in this log)")
        result, error = self._warm_up_answer
        if result is None:
            raise SolveProcessError(f"the warm-up solve in the solve process raised {error}")
        return result

    def start(self, request: SolveRequest, wall_now_s: float) -> bool:
        """Send ``request`` to the child unless it is busy (solving, warming up or restarting); True if sent."""
        if self._closed or self.busy:
            return False
        if not self._send(("solve", request)):
            return False
        self._running = request
        self._running_since_s = wall_now_s
        self._running_started_s = time.monotonic()
        self._ledger.begin(request, wall_now_s)
        return True

    def check(self, check: PlanCheck) -> SolveOutcome | None:
        """Send ``check`` to the child (a later ``poll`` reports it); checked here at once if the child
        cannot take it (restarting or gone)."""
        if self._closed or self.busy or not self._send(("check", check)):
            return check_plan(check)
        self._checking = check
        return None

    def poll(self, wall_now_s: float) -> list[SolveOutcome]:
        """Outcomes since the last poll (TIMED_OUT when the running solve is past its limit); a dead
        child is restarted, a stuck one killed and restarted."""
        if self._closed:
            return []
        self._receive()
        if self._process is None:
            self._spawn()
        elif (self._running is not None and self._running.request_id in self._ledger.abandoned
              and wall_now_s - self._running_since_s
              > KILL_AFTER_LIMITS * self._running.options.time_limit_s + WATCHDOG_GRACE_S):
            self._end_child(f"its process did not answer in {wall_now_s - self._running_since_s:.2f} s and was "
                            "killed; restarted")
            self._spawn()
        elif self._warming_since_s is not None and time.monotonic() - self._warming_since_s > WARM_UP_TIME_LIMIT_S:
            self._end_child("")
            self._spawn()
        finished, self._finished = self._finished, []
        outcomes, overdue = self._ledger.settle(finished, wall_now_s)
        if overdue and self._running is not None:
            self._send(("cancel", self._running.request_id))
        lost, self._lost = self._lost, []
        checked, self._checked = self._checked, []
        return lost + checked + outcomes

    def shutdown(self, timeout_s: float = EXIT_GRACE_S) -> None:
        """Stop the child (closing its pipe ends it, mid-solve too); no restart after this."""
        self._closed = True
        if self._process is not None:
            self._end_child("", timeout_s)

    # -- internals ----------------------------------------------------------------------------

    def _spawn(self) -> None:
        requests_read, self._requests = Pipe(duplex=False)
        self._results, results_write = Pipe(duplex=False)
        child_fds = (requests_read.fileno(), results_write.fileno())
        try:
            self._process = subprocess.Popen(
                [sys.executable, "-m", "taem_guidance.guidance.solve_process", *map(str, child_fds), str(self._cpu),
                 self._priority.value],
                pass_fds=child_fds, stdin=subprocess.DEVNULL)
        finally:
            requests_read.close()  # the child's ends: this process keeps only its own
            results_write.close()
        if self._warm_up_request is not None:
            self._warming_since_s = time.monotonic()
            self._send(("warm_up", self._warm_up_request))

    def _send(self, message: tuple) -> bool:
        """False when the child is gone (it is then restarted by the next ``poll``)."""
        try:
            self._requests.send(message)
            return True
        except OSError:
            self._child_ended()
            return False

    def _receive(self) -> None:
        """Take every answer the child has sent; notice a child that has ended."""
        if self._process is None:
            return
        try:
            while self._results.poll(0):
                kind, request_id, answer, error, elapsed_s = self._results.recv()
                if kind == "warm_up":
                    self._warming_since_s = None
                    self._warm_up_answer = (answer, error)
                elif kind == "check" and self._checking is not None:
                    self._checked.append(answer or _rejected(self._checking, f"its check raised {error}"))
                    self._checking = None
                elif kind == "solve" and self._running is not None and self._running.request_id == request_id:
                    self._finished.append((self._running, answer, error, elapsed_s))
                    self._running = None
        except (EOFError, OSError):
            self._child_ended()
            return
        if self._process.poll() is not None:
            self._child_ended()

    def _child_ended(self) -> None:
        # Its pipe closes a moment before the kernel reports its exit (CI saw "status None"): wait for
        # the status as _end_child would (a child still alive then is killed there).
        try:
            returncode = self._process.wait(EXIT_GRACE_S)
        except subprocess.TimeoutExpired:
            returncode = None
        self._end_child(f"its process exited with status {returncode}; restarted")

    def _end_child(self, reason: str, timeout_s: float = EXIT_GRACE_S) -> None:
        """Close the pipes, end the child (killed if it does not exit), report its solve if any."""
        process, self._process = self._process, None
        self._requests.close()
        self._results.close()
        try:
            process.wait(timeout_s)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()
        request, self._running = self._running, None
        check, self._checking = self._checking, None
        if check is not None and not self._closed:
            self._checked.append(_rejected(check, f"its check was lost: {reason}"))
        if request is None or self._closed:
            return
        elapsed_s = time.monotonic() - self._running_started_s
        if request.request_id in self._ledger.abandoned:
            self._ledger.abandoned.discard(request.request_id)
            self._lost.append(SolveOutcome(OutcomeKind.LOST, request, elapsed_s, error=reason))
        else:
            self._finished.append((request, None, f"SolveProcessError: {reason}", elapsed_s))


def _rejected(check: PlanCheck, reason: str) -> SolveOutcome:
    """The CHECKED outcome of a check the child did not answer: no plan."""
    return replace(check.solved, kind=OutcomeKind.CHECKED, error=reason)


# -- the child --------------------------------------------------------------------------------

def _warm_up(request: SolveRequest, cancel: threading.Event) -> OptimizationResult:
    """The solve, then the plan check's predictor, so that neither compiles on a real job."""
    result = run_solver(request, cancel)
    predict_from(request.state, request.final_energy_ft, result.node_energies_ft, result.deviations_deg)
    return result


_JOBS = {"warm_up": _warm_up, "solve": run_solver, "check": lambda check, cancel: check_plan(check)}


def settle_worker_process(cpu: int = -1, priority: SolvePriority = SolvePriority.IDLE) -> None:
    """What a guidance node's worker process (a solve's, a footprint's) does first: Ctrl-C is the node's to
    handle, ``cpu`` (unless -1) pins it, ``priority`` sets its scheduling policy. Before any thread starts:
    threads inherit them."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the node decides when its worker ends
    if cpu >= 0:
        os.sched_setaffinity(0, {cpu})
    if priority is SolvePriority.IDLE:
        os.sched_setscheduler(0, os.SCHED_IDLE, os.sched_param(0))


def serve(requests_fd: int, results_fd: int, cpu: int = -1, priority: SolvePriority = SolvePriority.IDLE) -> None:
    """The child's main loop: run each job received (a solve or a plan check), one at a time, and send
    back its answer; ``cpu`` (unless -1) pins it first, ``priority`` sets its scheduling policy."""
    settle_worker_process(cpu, priority)
    requests = Connection(requests_fd, writable=False)
    results = Connection(results_fd, readable=False)
    jobs: queue.SimpleQueue = queue.SimpleQueue()
    cancels: dict[int, threading.Event] = {}

    def read() -> None:
        while True:
            try:
                kind, payload = requests.recv()
            except (EOFError, OSError):
                os._exit(0)  # the node closed the pipe, or is gone: stop at once, mid-solve too
            if kind == "cancel":
                if payload in cancels:
                    cancels[payload].set()
                continue
            cancel = threading.Event()
            if kind != "check":
                cancels[payload.request_id] = cancel
            jobs.put((kind, payload, cancel))

    threading.Thread(target=read, name="requests", daemon=True).start()
    while True:
        kind, payload, cancel = jobs.get()
        request_id = payload.solved.request.request_id if kind == "check" else payload.request_id
        started_s = time.monotonic()
        try:
            answer, error = _JOBS[kind](payload, cancel), ""
        except Exception as exception:  # noqa: BLE001 -- any solver failure is an answer, never a crash
            answer, error = None, f"{type(exception).__name__}: {exception}"
        if kind != "check":
            cancels.pop(request_id, None)
        results.send((kind, request_id, answer, error, time.monotonic() - started_s))


if __name__ == "__main__":
    serve(*map(int, sys.argv[1:4]), SolvePriority(sys.argv[4]))
