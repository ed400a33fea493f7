"""The in-process loop's solve worker: a solve's outcome after its plan latency, its check after the check latency."""

import math
from dataclasses import replace

import numpy as np
import pytest

from taem_guidance.campaign.flight import LoopSettings, fly_closed_loop
from taem_guidance.guidance.delayed_worker import DelayedSolveWorker
from taem_guidance.guidance import (OutcomeKind, PlanCheck, SolveRequest, SolverFault, VehicleSample,
                                    default_settings)
from taem_guidance.prediction.optimize import OptimizationResult, OptimizationStatus, OptimizerOptions
from taem_sim.case import FlightCase
from taem_sim.dispersions import Dispersions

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


@pytest.mark.parametrize("latency, fault, limit_s", [(1.0, SolverFault.NONE, math.inf),
                                                     ((0.5, None), SolverFault.NONE, 2.0),
                                                     (1.0, SolverFault.HANG, 2.0)])
def test_a_fixed_latency_solves_without_the_wall_clock_limit(latency, fault, limit_s):
    """A fixed latency's solve has none (the iteration limit bounds it); a measured one (the second solve
    here) keeps it, and so does an injected hang, which sleeps its multiple."""
    limits = []
    worker = DelayedSolveWorker(lambda request, cancel: limits.append(request.options.time_limit_s) or FAILED,
                                latency_s=latency)
    options = OptimizerOptions(time_limit_s=2.0)
    for stamp_s in (0.0, 10.0):
        worker.poll(stamp_s)
        assert worker.start(SolveRequest(1, STATE, 4424.0, options, None, fault if stamp_s else SolverFault.NONE),
                            stamp_s)
    assert limits == [math.inf, limit_s]


def test_a_campaign_flight_is_the_same_whatever_the_solves_wall_clock_limit():
    """A limit every solve would meet (0.1 ms) flies the flight of the default one: with the limit, the solves
    stopped at TIME_LIMIT and the plans were those of a few iterations."""
    truth = Dispersions(tailwind_fps=-20.0, lift_scale=0.97)
    flights = [fly_closed_loop(FlightCase(), truth, LoopSettings(guidance=replace(default_settings(),
                                                                                  solve_time_limit_s=limit_s)))
               for limit_s in (1e-4, default_settings().solve_time_limit_s)]
    assert flights[0].solve_timeouts == 0 and flights[0].plans_accepted > 10
    assert flights[0].range_ft == flights[1].range_ft
