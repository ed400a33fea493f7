"""The in-process loop's solve worker: a solve's outcome after its plan latency, its check after the check latency."""

import numpy as np
import pytest

from taem_guidance.campaign.flight import DelayedSolveWorker, LoopSettings
from taem_guidance.guidance import OutcomeKind, PlanCheck, SolveRequest, SolverFault, VehicleSample
from taem_guidance.prediction.optimize import OptimizationResult, OptimizationStatus, OptimizerOptions

STATE = VehicleSample(0, 1500.0, 0.0, 70000.0, 0.0, 0.0)
ANCHOR = VehicleSample(2_000_000_000, 1490.0, 0.0, 69900.0, 3000.0, 2.0)
FAILED = OptimizationResult(OptimizationStatus.FAILED, "no solve", np.zeros(3), np.zeros(3), *[np.nan] * 5, 0, 0,
                            0.0)


def _finished(worker: DelayedSolveWorker):
    assert worker.start(SolveRequest(1, STATE, 4424.0, OptimizerOptions(), None, SolverFault.NONE), 0.0)
    assert worker.poll(1.0 - 1e-9) == [] and worker.busy
    (outcome,) = worker.poll(1.0)
    return outcome


def test_a_check_latency_of_zero_checks_at_once():
    worker = DelayedSolveWorker(lambda request, cancel: FAILED, latency_s=1.0)
    outcome = _finished(worker)
    assert outcome.kind is OutcomeKind.FINISHED and not worker.busy
    checked = worker.check(PlanCheck(1, outcome, ANCHOR, beat_max_ld=True))
    assert checked.kind is OutcomeKind.CHECKED and checked.plan is None and "FAILED" in checked.error


def test_a_check_latency_delays_the_check_and_keeps_the_worker_busy():
    worker = DelayedSolveWorker(lambda request, cancel: FAILED, latency_s=1.0, check_latency_s=(0.5, 0.2))
    outcome = _finished(worker)
    assert worker.check(PlanCheck(1, outcome, ANCHOR, beat_max_ld=True)) is None
    assert worker.busy and worker.poll(1.4) == []
    assert not worker.start(SolveRequest(2, ANCHOR, 4424.0, OptimizerOptions(), None, SolverFault.NONE), 1.4)
    (checked,) = worker.poll(1.5)
    assert checked.kind is OutcomeKind.CHECKED and not worker.busy


@pytest.mark.parametrize("latency", [-0.1, float("nan"), (), ("0.5",)])
def test_a_bad_check_latency_is_refused_naming_it(latency):
    with pytest.raises(ValueError, match="check latency must be a finite number >= 0 s"):
        LoopSettings(check_latency_s=latency)
