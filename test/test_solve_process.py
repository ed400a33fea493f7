"""The solve worker process (taem_guidance.guidance.solve_process) without ROS: real child processes
running the real optimizer, with the thread worker's outcomes, a dead or stuck child restarted,
and no process left behind however its parent ends."""

import os
import signal
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

import pytest

from conftest import alive
from taem_guidance.estimation.estimate import PRIOR_ESTIMATE
from taem_guidance.guidance import solve_process
from taem_guidance.guidance import (
    HANG_FAULT_LIMITS, WATCHDOG_GRACE_S, CommandSource, GuidanceCore, OutcomeKind, PlanCheck,
    SolvePriority, SolveRequest, SolverFault, VehicleSample, check_plan, default_settings,
)
from taem_guidance.guidance.solve_process import KILL_AFTER_LIMITS, SolveProcess
from taem_guidance.prediction.optimize import OptimizationStatus, OptimizerOptions
from taem_sim.case import FlightCase

CASE = FlightCase()
SETTINGS = default_settings()
# A cold numba cache compiles the optimizer in each new child's warm-up (tens of seconds on a
# loaded machine); a warm one loads it in a few seconds.
RESTART_TIMEOUT_S = 240.0

pytestmark = [pytest.mark.slow, pytest.mark.timeout(600)]


def request(request_id: int, fault: SolverFault = SolverFault.NONE, time_limit_s: float = 10.0) -> SolveRequest:
    sample = VehicleSample(0, CASE.velocity_fps, CASE.flight_path_angle_rad, CASE.altitude_ft, 0.0, 0.0)
    return SolveRequest(request_id, sample, CASE.final_energy_ft,
                        OptimizerOptions(node_count=5, time_limit_s=time_limit_s), None, fault)


def outcomes_until(worker: SolveProcess, count: int, timeout_s: float = 60.0) -> list:
    """Poll (on the real clock) until ``count`` outcomes have come."""
    outcomes = []
    deadline = time.monotonic() + timeout_s
    while len(outcomes) < count:
        assert time.monotonic() < deadline, f"only {outcomes} after {timeout_s:g} s"
        outcomes += worker.poll(time.monotonic())
        time.sleep(0.01)
    return outcomes


def wait_until_idle(worker: SolveProcess) -> None:
    deadline = time.monotonic() + RESTART_TIMEOUT_S
    while worker.busy:
        assert time.monotonic() < deadline, "the solve process never came back"
        worker.poll(time.monotonic())
        time.sleep(0.05)


@pytest.fixture(scope="module")
def worker():
    worker = SolveProcess()
    GuidanceCore(SETTINGS, worker=worker).warm_up()
    yield worker
    worker.shutdown()


def test_the_process_runs_on_the_cpu_it_is_given():
    cpu = max(os.sched_getaffinity(0))
    pinned = SolveProcess(cpu=cpu)
    try:
        GuidanceCore(SETTINGS, worker=pinned).warm_up()
        assert os.sched_getaffinity(pinned.pid) == {cpu}
        assert all(os.sched_getaffinity(int(task.name)) == {cpu} for task in Path(f"/proc/{pinned.pid}/task").iterdir())
    finally:
        pinned.shutdown()


def test_the_process_runs_at_the_lowest_cpu_priority_by_default(worker):
    # SCHED_IDLE for the process and every thread it started (they inherit it): commands win the CPU.
    tasks = [int(task.name) for task in Path(f"/proc/{worker.pid}/task").iterdir()]
    assert all(os.sched_getscheduler(task) == os.SCHED_IDLE for task in tasks)
    normal = SolveProcess(priority=SolvePriority.NORMAL)
    try:
        GuidanceCore(SETTINGS, worker=normal).warm_up()
        assert os.sched_getscheduler(normal.pid) == os.SCHED_OTHER
    finally:
        normal.shutdown()


def test_a_solve_in_the_process_is_the_optimizer_s_own(worker):
    from taem_guidance.prediction.optimize import optimize_range

    first = request(1)
    assert worker.start(first, time.monotonic())
    (outcome,) = outcomes_until(worker, 1)
    assert outcome.kind is OutcomeKind.FINISHED and outcome.request == first
    assert outcome.result.status == OptimizationStatus.CONVERGED
    here = optimize_range(first.state.energy_ft, first.state.predictor_state, first.final_energy_ft, first.options)
    assert outcome.result.range_ft == pytest.approx(here.range_ft, abs=1e-6)
    assert not worker.busy


def test_the_solve_in_the_process_predicts_with_the_request_s_estimate(worker):
    """The estimate crosses the pipe with its request: the child optimizes with its model, not the nominal one."""
    from taem_guidance.prediction.optimize import optimize_range

    learnt = replace(PRIOR_ESTIMATE, lift_scale=0.9, lift_scale_sigma=1e-4, drag_scale=1.1, drag_scale_sigma=1e-4,
                     surface_tailwind_fps=-60.0, tailwind_sigma_fps=0.5)
    solve = replace(request(20), estimate=learnt)
    assert solve.model.lift_scale == pytest.approx(0.9, abs=1e-3)
    assert worker.start(solve, time.monotonic())
    (outcome,) = outcomes_until(worker, 1)
    assert outcome.kind is OutcomeKind.FINISHED
    here = optimize_range(solve.state.energy_ft, solve.state.predictor_state, solve.final_energy_ft, solve.options,
                          model=solve.model)
    nominal = optimize_range(solve.state.energy_ft, solve.state.predictor_state, solve.final_energy_ft, solve.options)
    assert outcome.result.range_ft == pytest.approx(here.range_ft, abs=1e-6)
    assert abs(outcome.result.range_ft - nominal.range_ft) > 10000.0


def solved(worker: SolveProcess, request_id: int):
    assert worker.start(request(request_id), time.monotonic())
    (outcome,) = outcomes_until(worker, 1)
    assert outcome.kind is OutcomeKind.FINISHED
    return outcome


# Where the vehicle is when the result arrives: lower on the same glide, and above the plan's span.
MOVED = VehicleSample(5 * 10**9, 1490.0, -0.15, 69500.0, 7400.0, 5.0)
ABOVE = VehicleSample(5 * 10**9, CASE.velocity_fps, CASE.flight_path_angle_rad, CASE.altitude_ft + 200.0, 0.0, 5.0)


@pytest.mark.parametrize("anchor", [MOVED, ABOVE], ids=["accepted", "rejected"])
def test_a_plan_is_checked_in_the_process_with_the_decision_of_make_plan_here(worker, anchor):
    check = PlanCheck(7, solved(worker, 10), anchor, beat_max_ld=True)
    assert worker.check(check) is None  # sent: the command path does not wait for it
    (outcome,) = outcomes_until(worker, 1)
    here = check_plan(check)
    assert outcome.kind is OutcomeKind.CHECKED and not worker.busy
    assert (outcome.request.request_id, outcome.error) == (10, here.error)
    if here.plan is None:
        assert outcome.plan is None and "outside the plan's span" in outcome.error
    else:
        assert (outcome.plan.plan_id, outcome.plan.anchor.stamp_ns, outcome.plan.state.stamp_ns) == (7, 5 * 10**9, 0)
        assert outcome.plan.max_ld_range_ft == here.plan.max_ld_range_ft
        assert outcome.plan.prediction.range_ft == here.plan.prediction.range_ft
        assert (outcome.plan.prediction.velocity_fps == here.plan.prediction.velocity_fps).all()


def test_a_check_lost_with_its_process_rejects_the_plan(worker):
    check = PlanCheck(1, solved(worker, 12), MOVED, beat_max_ld=True)
    pid = worker.pid
    os.kill(pid, signal.SIGSTOP)  # the check waits in the pipe
    assert worker.check(check) is None
    os.kill(pid, signal.SIGKILL)
    (outcome,) = outcomes_until(worker, 1)
    assert outcome.kind is OutcomeKind.CHECKED and outcome.plan is None
    assert outcome.error == "its check was lost: its process exited with status -9; restarted"
    wait_until_idle(worker)


def test_the_core_flies_a_plan_checked_in_the_process_from_a_later_call(worker):
    """The call that collects the solve only sends the check; the plan, anchored at that call's state,
    commands from the call that collects the check."""
    core = GuidanceCore(SETTINGS, worker=worker)
    start = VehicleSample(0, CASE.velocity_fps, CASE.flight_path_angle_rad, CASE.altitude_ft, 0.0, 0.0)
    assert core.on_state(start, time.monotonic()).command.source is SETTINGS.fallback_law.source
    deadline = time.monotonic() + 60.0
    while worker.busy:  # the solve runs; then its result waits for the core's next call
        assert time.monotonic() < deadline
        time.sleep(0.005)
    collecting = core.on_state(MOVED, time.monotonic())
    assert collecting.new_plan is None and core.plan is None  # the check went to the process
    assert collecting.command.source is SETTINGS.fallback_law.source
    while (update := core.on_timer(time.monotonic())).new_plan is None:
        assert time.monotonic() < deadline
        time.sleep(0.005)
    assert (update.new_plan.anchor.stamp_ns, update.new_plan.state.stamp_ns) == (MOVED.stamp_ns, 0)
    assert update.command.source is CommandSource.OPTIMAL_PLAN and update.command.plan_id == 1
    assert core.status().counters.plans_accepted == 1


def test_injected_raise_fault_is_an_exception_outcome(worker):
    assert worker.start(request(3, SolverFault.RAISE), time.monotonic())
    (outcome,) = outcomes_until(worker, 1)
    assert outcome.kind is OutcomeKind.RAISED
    assert outcome.error == "InjectedSolverFault: solver_fault=raise: injected solver exception"


def test_a_solve_past_its_limit_times_out_and_its_late_result_is_discarded(worker):
    # Hangs HANG_FAULT_LIMITS (3) s; the watchdog gives up at 1 + 1 s; killed only at 5 + 1 s.
    assert HANG_FAULT_LIMITS < KILL_AFTER_LIMITS
    pid = worker.pid
    hung = request(4, SolverFault.HANG, time_limit_s=1.0)
    started = time.monotonic()
    assert worker.start(hung, started)
    assert not worker.start(request(2), time.monotonic())  # one at a time (this one sleeps for seconds first)
    timed_out, late = outcomes_until(worker, 2, timeout_s=30.0)
    assert timed_out.kind is OutcomeKind.TIMED_OUT and timed_out.elapsed_s > 1.0 + WATCHDOG_GRACE_S
    assert late.kind is OutcomeKind.LATE and late.request == hung and late.elapsed_s >= HANG_FAULT_LIMITS * 1.0
    assert worker.pid == pid  # the same process: a late answer is not a stuck process


def test_a_killed_process_is_restarted_and_its_solve_reported_raised(worker):
    pid = worker.pid
    assert worker.start(request(5, SolverFault.HANG, time_limit_s=5.0), time.monotonic())
    os.kill(pid, signal.SIGKILL)
    (outcome,) = outcomes_until(worker, 1)
    assert outcome.kind is OutcomeKind.RAISED
    assert outcome.error == "SolveProcessError: its process exited with status -9; restarted"
    assert worker.pid not in (None, pid) and not alive(pid)
    wait_until_idle(worker)
    assert worker.start(request(6), time.monotonic())
    (outcome,) = outcomes_until(worker, 1)
    assert outcome.kind is OutcomeKind.FINISHED and outcome.result.status == OptimizationStatus.CONVERGED


def test_a_stuck_process_is_killed_after_its_limits_and_restarted(worker):
    pid = worker.pid
    limit_s = 0.2
    started = time.monotonic()
    assert worker.start(request(7, SolverFault.HANG, time_limit_s=limit_s), started)
    os.kill(pid, signal.SIGSTOP)  # stuck: it will never answer
    timed_out, lost = outcomes_until(worker, 2, timeout_s=30.0)
    assert timed_out.kind is OutcomeKind.TIMED_OUT
    assert lost.kind is OutcomeKind.LOST and lost.request.request_id == 7
    assert time.monotonic() - started >= KILL_AFTER_LIMITS * limit_s + WATCHDOG_GRACE_S
    assert "did not answer" in lost.error and "killed; restarted" in lost.error
    assert not alive(pid) and worker.pid != pid
    wait_until_idle(worker)
    assert worker.start(request(8), time.monotonic())
    assert [o.kind for o in outcomes_until(worker, 1)] == [OutcomeKind.FINISHED]


def test_ctrl_c_of_the_process_group_leaves_the_worker_to_its_node(worker):
    pid = worker.pid
    os.kill(pid, signal.SIGINT)
    assert worker.start(request(9), time.monotonic())
    assert [o.kind for o in outcomes_until(worker, 1)] == [OutcomeKind.FINISHED]
    assert worker.pid == pid


def test_shutdown_ends_the_process_at_once_even_mid_solve():
    worker = SolveProcess()
    GuidanceCore(SETTINGS, worker=worker).warm_up()
    pid = worker.pid
    assert worker.start(request(1, SolverFault.HANG, time_limit_s=60.0), time.monotonic())
    started = time.monotonic()
    worker.shutdown()
    assert time.monotonic() - started < solve_process.EXIT_GRACE_S
    assert not alive(pid) and worker.pid is None
    assert worker.poll(time.monotonic() + 1000.0) == [] and not worker.start(request(2), time.monotonic())


def test_the_process_ends_when_its_parent_is_killed(tmp_path):
    """However the node dies (here SIGKILL), its solve process sees its pipe close and exits."""
    script = ("import time\n"
              "from taem_guidance.guidance import GuidanceCore, default_settings\n"
              "from taem_guidance.guidance.solve_process import SolveProcess\n"
              "worker = SolveProcess()\n"
              "GuidanceCore(default_settings(), worker=worker).warm_up()\n"
              "print(worker.pid, flush=True)\n"
              "time.sleep(600)\n")
    parent = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True)
    try:
        child = int(parent.stdout.readline())
        assert alive(child)
    finally:
        parent.kill()
        parent.wait()
    deadline = time.monotonic() + 10.0
    while alive(child) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not alive(child)
