"""One closed-loop glide in process: ``GuidanceCore`` against ``SimCore``, without middleware.

The same decisions as ``guidance_node`` (the same ``GuidanceCore``: state checks, solver, plan
acceptance and envelope, fallback laws) fly the same simulator as ``sim_node`` (the same
``taem_sim.sim_core.SimCore`` in lockstep, with sim_node's defaults: RK4 at ``step_s``, the
command held over each step, a state every 1 / ``state_rate_hz`` of sim time and the final one
at the exact interface, the max-L/D backup without a timely command), each state answered by a
command before the next step.

Plan latency. Guidance solves while the vehicle flies on: in ``guidance_node`` a solve runs in a
thread and its plan flies from the first state after it ends. Here the solve runs at once, in
the caller, and ``DelayedSolveWorker`` hands its outcome to the core ``plan_latency_s`` of sim
time after the request (the core's clock is sim time, as a real-time flight's wall clock would
be). ``DEFAULT_PLAN_LATENCY_S`` is fixed, not measured, so that a flight is reproducible to the
bit on any machine under any load (``taem campaign rerun`` must give the same range); it bounds
what a real-time flight sees, the solve's wall time: a 17-node solve takes 13 ms on this
project's quiet machine and tens of ms under load (bench/optimizer_speed.py), so the margin is
for a slower flight computer. ``plan_latency_s=None`` uses each solve's
measured wall time instead (real-time factor 1: one wall second is one sim second). The check of
a finished solve's plan (``check_plan``, against the last valid state when the solve ended) runs
in guidance_node's solve process, and the plan flies from the first state after it; here it runs
at once unless ``check_latency_s`` delays it too. A recorded flight's two latencies per plan (its
``anchor_stamp`` minus its ``state_stamp``, and its first command's state minus its anchor) fly
the same plans from the same states as the recording.

Controllers (``LoopSettings.controller``, one of CONTROLLERS): ``guidance``, the guidance node's
receding horizon with its fallback law, or one of the fallback laws alone (``max_ld``, ``cdpqeg``,
``trained``: the guidance core's fallback command at every state, never a solve), to measure a
law by itself on the same flights.

Units: ft, ft/s, rad for gamma, deg for alpha, s (the flight model's).
"""

import math
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numpy as np

from taem_guidance.estimation.estimate import Estimator, ModelEstimate
from taem_guidance.guidance import (
    DEFAULT_PLAN_LATENCY_S, CommandSource, FallbackLaw, GuidanceCore, GuidanceSettings, Solver, Update, VehicleSample,
    default_settings, run_solver, state_problem,
)
from taem_guidance.guidance.delayed_worker import DelayedSolveWorker, PlanLatency
from taem_guidance.prediction.optimize import optimize_range
from taem_sim.case import FlightCase
from taem_sim.constants import RAD_TO_DEG
from taem_sim.dispersions import Dispersions
from taem_sim.handover import HANDOVER_SPAN_S, flight_path_angle_rate_deg_s
from taem_sim.sim_core import SimCore
from taem_sim.sim_settings import PARAMETER_DEFAULTS as SIM_PARAMETER_DEFAULTS
from taem_sim.sim_settings import SimSettings
from taem_sim.sim_settings import settings_from as sim_settings_from
from taem_sim.stamps import stamp_ns
from taem_sim.truth import DEFAULT_MAX_FLIGHT_TIME_S, DEFAULT_STEP_S, EndReason, TruthState, TruthVehicle, fly

# What flies the flights: the guidance (receding horizon and its fallback law), or a fallback law alone.
GUIDANCE_CONTROLLER = "guidance"
CONTROLLERS = (GUIDANCE_CONTROLLER, *(law.value for law in FallbackLaw))
class LawAlone:
    """A fallback law of ``core`` flying alone: at each state the core's command without a plan, from
    the last valid state, and never a solve (the law-alone controllers of CONTROLLERS)."""

    plan = None

    def __init__(self, core: GuidanceCore) -> None:
        self._core = core
        self._last_valid: VehicleSample | None = None

    def on_state(self, sample: VehicleSample, wall_now_s: float) -> Update:
        if state_problem(sample) is None:
            self._last_valid = sample
        if self._last_valid is None:
            return Update()
        return Update(self._core.command_for(self._last_valid, sample.stamp_ns, use_plan=False))

    def status(self):
        return self._core.status()

    def shutdown(self) -> None:
        self._core.shutdown()


@dataclass(frozen=True)
class LoopSettings:
    """How the in-process loop flies: the simulator's step, state rate and time limit, the plan and
    check latencies (``DelayedSolveWorker``), and the guidance settings (the guidance node's defaults
    unless given)."""

    step_s: float = DEFAULT_STEP_S
    state_rate_hz: float = SIM_PARAMETER_DEFAULTS["state_rate_hz"]
    max_flight_time_s: float = DEFAULT_MAX_FLIGHT_TIME_S
    plan_latency_s: PlanLatency = DEFAULT_PLAN_LATENCY_S
    check_latency_s: PlanLatency = 0.0
    guidance: GuidanceSettings = field(default_factory=default_settings)
    controller: str = GUIDANCE_CONTROLLER

    def __post_init__(self) -> None:
        if self.controller not in CONTROLLERS:
            raise ValueError(f"controller must be one of {', '.join(CONTROLLERS)}, got {self.controller!r}")
        if self.controller == FallbackLaw.TRAINED.value and self.guidance.trained_law is None:
            raise ValueError("controller trained needs a trained law (guidance parameter trained_law_file)")
        # sim_node's checks of step, state rate and time limit, and the worker's of the latency.
        sim_settings(FlightCase(), Dispersions(), self)
        DelayedSolveWorker(lambda request, cancel: None, self.plan_latency_s, self.check_latency_s)


@dataclass(frozen=True)
class FlightResult:
    """What one in-process closed-loop flight did."""

    final: TruthState
    end_reason: EndReason
    time_on_source_s: dict[str, float]   # CommandSource name -> sim time its commands were flown
    plans_accepted: int
    plans_rejected: int
    plans_dropped: int                   # accepted plans later dropped (too old, outside their envelope)
    solve_failures: int
    solve_timeouts: int
    solve_exceptions: int
    solve_times_s: tuple[float, ...]     # measured wall time of each solve
    final_flight_path_angle_target_rad: float  # NaN: free
    command_timeouts: int                # steps the simulator flew its own backup (no timely command)
    final_estimate: ModelEstimate        # what the guidance had learnt of the vehicle at the end
    # With a runway target: whether the guidance said at the end it could reach the point, and its last plan's
    # miss of it (ft; NaN without a runway plan).
    target_reachable: bool = True
    target_plan_miss_ft: float = math.nan
    final_flight_path_angle_rate_deg_s: float = math.nan   # the hand-over's (taem_sim.handover)

    @property
    def range_ft(self) -> float:
        return self.final.range_ft


def _sample(state: TruthState) -> VehicleSample:
    """The state guidance receives from ``sim_node`` (stamped with its sim time), with the dynamic
    pressure, the flown alpha and bank and the Mach number its estimator learns from, as guidance_node gets
    them."""
    return VehicleSample(stamp_ns(state.time_s), state.velocity_fps, state.flight_path_angle_rad,
                         state.altitude_ft, state.range_ft, state.time_s, state.dynamic_pressure_psf,
                         state.alpha_deg, state.mach, state.heading_rad, state.crossrange_ft, state.bank_deg)


def sim_settings(case: FlightCase, dispersions: Dispersions, settings: LoopSettings) -> SimSettings:
    """sim_node's settings for this flight: its defaults, in lockstep, with the loop's step, state rate
    and time limit (the case and dispersions as given, not round-tripped through SI parameters)."""
    values = {**SIM_PARAMETER_DEFAULTS, "step_s": settings.step_s, "state_rate_hz": settings.state_rate_hz,
              "max_flight_time_s": settings.max_flight_time_s, "lockstep": True}
    return replace(sim_settings_from(values), case=case, dispersions=dispersions)


def fly_closed_loop(case: FlightCase, dispersions: Dispersions = Dispersions(), settings: LoopSettings = LoopSettings(),
                    solver: Solver = optimize_range,
                    on_state: Callable[[TruthState], None] | None = None,
                    estimator: Estimator | None = None) -> FlightResult:
    """Fly ``case`` on the dispersed truth with the guidance core, to the end of the flight.

    The simulator is sim_node's ``SimCore`` in lockstep, driven state by state; both cores' clocks
    are sim time. The guidance's interface (energy and, in state mode, altitude) is the case's, as
    `taem fly` gives both nodes the same interface; ``settings.controller`` says whether the guidance
    or a fallback law alone flies. ``on_state`` sees each state. ``estimator`` replaces the guidance's
    own (the PERFECT-KNOWLEDGE oracle of ``campaign.reference`` only).
    """
    guidance = replace(settings.guidance, final_energy_ft=case.final_energy_ft,
                       final_altitude_ft=case.final_altitude_ft)
    worker = DelayedSolveWorker(lambda request, cancel: run_solver(request, cancel, solver), settings.plan_latency_s,
                                settings.check_latency_s)
    if settings.controller == GUIDANCE_CONTROLLER:
        core = GuidanceCore(guidance, solver, worker=worker, estimator=estimator)
    else:
        guidance = replace(guidance, fallback_law=FallbackLaw(settings.controller))
        core = LawAlone(GuidanceCore(guidance, solver, worker=worker))
    sim = SimCore(sim_settings(case, dispersions, settings))
    time_on = {source.name: 0.0 for source in CommandSource}
    plans_dropped = 0
    source = guidance.fallback_law.source
    last_time_s = 0.0
    # The states of the hand-over's span, for its flight-path angle rate (and the final one, at the exact interface).
    recent = deque(maxlen=math.ceil(HANDOVER_SPAN_S * settings.state_rate_hz) + 2)
    step = sim.start(now_wall_s=0.0)
    try:
        while True:
            # A published state: the command answering it is held until the next one (lockstep).
            state = step.state
            if on_state is not None:
                on_state(state)
            time_on[source.name] += state.time_s - last_time_s
            last_time_s = state.time_s
            recent.append((state.time_s, state.flight_path_angle_rad * RAD_TO_DEG))
            if step.flight_end is not None:
                break
            had_plan = core.plan
            update = core.on_state(_sample(state), wall_now_s=state.time_s)
            if core.plan is None and (had_plan is not None or update.new_plan is not None):
                plans_dropped += 1
            if update.command is not None:
                sim.command(update.command.alpha_deg, update.command.state_stamp_ns, update.command.bank_deg)
                source = update.command.source
            step = sim.step_to_next_state(now_wall_s=state.time_s)
    finally:
        core.shutdown()
    status, end = core.status(), step.flight_end
    counters = status.counters
    return FlightResult(end.final, end.reason, time_on, counters.plans_accepted, counters.plans_rejected,
                        plans_dropped, counters.solve_failures, counters.solve_timeouts, counters.solve_exceptions,
                        tuple(worker.solve_times_s), guidance.flight_path_angle_target[0], end.command_timeouts,
                        status.estimate, status.target_reachable, status.target_plan_miss_ft,
                        flight_path_angle_rate_deg_s(*np.array(recent).T))


def max_ld_range_ft(case: FlightCase, dispersions: Dispersions, step_s: float = DEFAULT_STEP_S) -> float:
    """Range (ft) of the same truth vehicle flying max L/D only (the baseline of the gain)."""
    return fly(TruthVehicle(case, dispersions, step_s)).range_ft


def final_errors(result: FlightResult, case: FlightCase) -> dict[str, float]:
    """The final state's differences from the A&L interface: V (ft/s), h (ft), gamma (deg; NaN when free)."""
    final = result.final
    target = result.final_flight_path_angle_target_rad
    return {"final_velocity_error_fps": final.velocity_fps - case.final_velocity_fps,
            "final_altitude_error_ft": final.altitude_ft - case.final_altitude_ft,
            "final_flight_path_angle_error_deg": (final.flight_path_angle_rad - target) * RAD_TO_DEG
            if math.isfinite(target) else math.nan}


def estimate_errors(result: FlightResult, dispersions: Dispersions) -> dict[str, float]:
    """The guidance's final estimates and their errors from the truth at the final estimate's altitude: lift
    and drag factors, the density factor (the truth's: its density over the thesis atmosphere's, so a profile's
    ratio there times the density scale), and the tailwind (ft/s; the truth's includes its profile noise, the
    profile's own wind and a jet stream); and the wind's scatter about its line (ft/s; the truth's profile
    noise is ``wind_noise_sigma_fps``)."""
    estimate = result.final_estimate
    altitude_ft = estimate.altitude_ft
    truth_wind_fps, _ = dispersions.wind_profile().at(altitude_ft)
    air = dispersions.air_table()
    _, _, air_wind_fps = air.at(altitude_ft)
    density_ratio = float(air.against_thesis(altitude_ft)[0][0]) * dispersions.density_scale
    return {"lift_scale_estimate": estimate.lift_scale,
            "lift_scale_estimate_error": estimate.lift_scale - dispersions.lift_scale,
            "drag_scale_estimate": estimate.drag_scale,
            "drag_scale_estimate_error": estimate.drag_scale - dispersions.drag_scale,
            "density_scale_estimate": estimate.density_scale,
            "density_scale_estimate_error": estimate.density_scale - density_ratio,
            "tailwind_estimate_fps": estimate.tailwind_fps,
            "tailwind_estimate_error_fps": estimate.tailwind_fps - float(truth_wind_fps) - float(air_wind_fps[0]),
            "wind_scatter_estimate_fps": estimate.wind_scatter_fps}


def solve_time_stats(times_s: tuple[float, ...]) -> dict[str, float]:
    """Count, mean, median and largest solve wall time (s); NaN without solves."""
    times = np.asarray(times_s, dtype=float)
    if times.size == 0:
        return {"solves": 0, "solve_time_mean_s": math.nan, "solve_time_median_s": math.nan,
                "solve_time_max_s": math.nan}
    return {"solves": int(times.size), "solve_time_mean_s": float(times.mean()),
            "solve_time_median_s": float(np.median(times)), "solve_time_max_s": float(times.max())}

