"""The footprint of each accepted plan, computed off the command path: guidance_node's /taem/footprint.

``FootprintWorker.submit(plan)`` hands the plan's anchor state, profile and model to a process of
its own at the lowest CPU priority the kernel offers (SCHED_IDLE, as the solve process), so that
its tenth of a second of numpy (``prediction.footprint``) never holds the node's GIL nor takes a
core from a command. One footprint at a time: a plan accepted while one is computed waits, and a
newer plan replaces a waiting one (only the newest plan's footprint is worth drawing).
``poll()`` returns the finished ones as ``PlanFootprint``: the edge ring in the TAEM frame (ft),
from the anchor's position and heading.

The footprint is that of the guidance's model (the plan's: what it has learnt, never the truth);
its wind, along the initial track, is seen from the anchor's heading.
"""

from concurrent.futures import Future, ProcessPoolExecutor
from dataclasses import dataclass
from multiprocessing import get_context

import numpy as np

from taem_guidance.guidance.plan import Plan
from taem_guidance.guidance.solve_process import settle_worker_process
from taem_guidance.prediction.footprint import footprint
from taem_guidance.prediction.optimize import OptimizationResult, OptimizationStatus
from taem_sim.case import FlightCase


@dataclass(frozen=True)
class PlanFootprint:
    """The footprint of plan ``plan_id``: the ring of its edge points (x, y) in the TAEM frame (ft)."""

    plan_id: int
    state_stamp_ns: int          # the anchor's stamp: where it was computed from
    points_ft: tuple[tuple[float, float], ...]
    compute_time_s: float


def plan_footprint(plan: Plan, final_energy_ft: float) -> PlanFootprint:
    """The footprint from ``plan``'s anchor with its profile and model (in this process)."""
    anchor = plan.anchor
    result = footprint(anchor.energy_ft, anchor.velocity_fps, anchor.flight_path_angle_rad, final_energy_ft,
                       plan=plan.result, model=plan.model, wind_direction_rad=-anchor.heading_rad)
    points = tuple(result.in_frame(anchor.range_ft, anchor.crossrange_ft, anchor.heading_rad))
    return PlanFootprint(plan.plan_id, anchor.stamp_ns, points, result.compute_time_s)


def warm_up_footprint() -> int:
    """A footprint of the nominal case flying max L/D (zero deviations): the process's imports and numba's
    cache loaded before the first plan; the edge points found."""
    case = FlightCase()
    nodes = np.array([case.final_energy_ft, case.initial_energy_ft])
    max_ld = OptimizationResult(OptimizationStatus.CONVERGED, "", nodes, np.zeros(2), 0.0, 0.0, 0.0, 0.0, 0.0,
                                0, 0, 0.0)
    return len(footprint(case.initial_energy_ft, case.velocity_fps, case.flight_path_angle_rad, case.final_energy_ft,
                         plan=max_ld).edge_points())


class FootprintWorker:
    """Footprints of accepted plans in a process of their own (module docstring)."""

    def __init__(self) -> None:
        self._pool = ProcessPoolExecutor(max_workers=1, mp_context=get_context("spawn"),
                                         initializer=settle_worker_process)
        self._running: Future | None = None
        self._waiting: tuple[Plan, float] | None = None
        self.errors = 0
        self.last_error = ""

    def warm_up(self) -> int:
        """Start the process and compute one footprint there, waiting for it (its imports and numba's cache)."""
        return self._pool.submit(warm_up_footprint).result()

    def submit(self, plan: Plan, final_energy_ft: float) -> None:
        """The footprint of ``plan`` down to ``final_energy_ft``, now or after the one being computed."""
        if self._running is None:
            self._running = self._pool.submit(plan_footprint, plan, final_energy_ft)
        else:
            self._waiting = (plan, final_energy_ft)

    def poll(self) -> list[PlanFootprint]:
        """The footprints finished since the last call (a failed one is counted in ``errors``, never raised)."""
        if self._running is None or not self._running.done():
            return []
        running, self._running = self._running, None
        finished = []
        try:
            finished.append(running.result())
        except Exception as error:  # noqa: BLE001 -- a footprint that fails leaves guidance flying
            self.errors += 1
            self.last_error = f"{type(error).__name__}: {error}"
        if self._waiting is not None:
            waiting, self._waiting = self._waiting, None
            self.submit(*waiting)
        return finished

    def shutdown(self) -> None:
        """End the process, waiting for a running footprint (a tenth of a second): with wait=False, CPython
        3.11's exit handler can wake the pool's pipe as its thread closes it (OSError at exit)."""
        self._pool.shutdown(wait=True, cancel_futures=True)
