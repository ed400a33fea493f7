"""``GuidanceCore``: the guidance node's state machine, every decision of the node without ROS."""

import math
import threading
from dataclasses import dataclass, field, replace

import numpy as np

from taem_guidance.estimation.estimate import Estimator, ModelEstimate, ModelEstimator
from taem_guidance.estimation.terminal import (
    RUNWAY_CORRECTION_MAX_PLAN_MISS_FT, TerminalCorrection, runway_terminal_correction, terminal_correction,
)
from taem_guidance.estimation.tracking import (
    DEFAULT_TRACKING_FREQUENCY_RAD_S, tracked_command_point, tracking_gains,
)
from taem_guidance.guidance.bank import Target, bank_deg
from taem_guidance.guidance.plan import (
    Plan, TrackedCommand, in_terminal_correction, in_terminal_span, plan_drift, plan_problem, predict_from,
    profile_alpha_deg,
)
from taem_guidance.guidance.sample import VehicleSample, fallback_alpha_deg, state_problem
from taem_guidance.guidance.settings import (
    TARGET_REACHED_MISS_FT, CommandSource, ENERGY_TO_GO_REPLAN_FRACTION, FallbackLaw, GuidanceSettings,
    InterfaceMode, MAX_SATURATED_S,
    SolverFault, WARM_UP_FLIGHT_PATH_ANGLE_RAD, WARM_UP_SPAN_FT, WARM_UP_TIME_LIMIT_S,
    WARM_UP_VELOCITY_FPS,
)
from taem_guidance.guidance.solving import (
    OutcomeKind, PlanCheck, SolveOutcome, SolveRequest, SolveWorker, Solver, Worker, run_solver,
)
from taem_guidance.prediction.optimize import (
    OptimizationResult, OptimizationStatus, OptimizerOptions, optimize_range,
)
from taem_sim.aero import limit_alpha_deg
from taem_sim.constants import (
    FT_TO_M, GRAVITY_FPS2,
)


@dataclass(frozen=True)
class Command:
    """An angle-of-attack and bank command answering the state stamped ``state_stamp_ns``; the bank is a runway
    plan's (closed on its ground track), else the bank law's (``guidance.bank``: wings level unless
    heading_to_target is chosen), whichever law made the alpha."""

    alpha_deg: float
    source: CommandSource
    plan_id: int
    state_stamp_ns: int
    bank_deg: float = 0.0


@dataclass
class GuidanceCounters:
    """The counters of GuidanceStatus."""

    plans_accepted: int = 0
    plans_rejected: int = 0
    solve_failures: int = 0
    solve_timeouts: int = 0
    solve_exceptions: int = 0
    invalid_states: int = 0
    stale_states: int = 0


@dataclass(frozen=True)
class StatusSnapshot:
    active_source: CommandSource
    active_plan_id: int
    plan_age_s: float           # sim time since the active plan's state; -1 when none
    last_solve_time_s: float    # wall time of the last solve that ended (or was given up on)
    counters: GuidanceCounters
    state_stale: bool
    last_event: str
    estimate: ModelEstimate
    # The active plan's tracking at the last command: V - V_plan (ft/s), gamma - gamma_plan (rad) at
    # the same energy; NaN without a plan.
    plan_velocity_error_fps: float = math.nan
    plan_flight_path_angle_error_rad: float = math.nan
    # The terminal correction at the last command (``terminal``): its alpha offset (deg) and the
    # interface velocity it predicted (ft/s); NaN outside its span or without a plan.
    terminal_offset_deg: float = math.nan
    terminal_predicted_velocity_fps: float = math.nan
    # How much faster than the interface velocity a plan solved now above the terminal span aims
    # (ft/s, ``GuidanceSettings.interface_reserve_fps``).
    interface_reserve_fps: float = 0.0
    # A runway target's: how far from its point the last accepted plan ends (ft; NaN before one, or
    # without a target), and whether that is within TARGET_REACHED_MISS_FT (the point is in reach).
    target_plan_miss_ft: float = math.nan
    target_reachable: bool = True


@dataclass(frozen=True)
class Event:
    text: str
    warning: bool = False


@dataclass(frozen=True)
class Update:
    """What the node has to publish after a call into the core."""

    command: Command | None = None
    new_plan: Plan | None = None
    events: tuple[Event, ...] = ()


@dataclass
class _Pending:
    """Output gathered during one call."""

    new_plan: Plan | None = None
    events: list[Event] = field(default_factory=list)


class GuidanceCore:
    """The guidance node's state machine; call it from one thread (the node's executor)."""

    def __init__(self, settings: GuidanceSettings, solver: Solver = optimize_range,
                 worker: Worker | None = None, estimator: Estimator | None = None) -> None:
        """``solver`` runs in a ``SolveWorker`` thread, unless a ``worker`` (which has its own) is given;
        ``estimator`` learns the model from the state stream (a ``ModelEstimator`` unless given: only the
        campaigns' perfect-knowledge oracle hands another in, ``taem_guidance.campaign.reference``)."""
        self._settings = settings
        self._worker = worker or SolveWorker(lambda request, cancel: run_solver(request, cancel, solver))
        self._plan: Plan | None = None
        self._last_good_plan: Plan | None = None
        self._last_valid: VehicleSample | None = None
        self._last_valid_wall_s: float | None = None
        self._stale = False
        self._in_invalid_run = False
        self._counters = GuidanceCounters()
        self._next_plan_id = 1
        self._next_request_id = 1
        self._last_request_stamp_s: float | None = None
        self._last_request_energy_to_go_ft = math.inf
        self._replan_now = True
        # A runway solve's result stopped by the iteration limit: the next solve's start (_retry_from).
        self._retry_start: OptimizationResult | None = None
        self._busy_reported = False
        self._last_solve_time_s = 0.0
        self._active_source = settings.fallback_law.source
        self._last_event = "guidance started, no plan yet"
        self._estimator = estimator or ModelEstimator(settings.model_air, settings.density_memory_ft,
                                                      settings.wind_departure_depth_ft, settings.final_altitude_ft)
        self._tracking: TrackedCommand | None = None
        self._saturated_since_s: float | None = None
        self._drift_replanned = False
        self._checking = False  # a finished solve's plan check is in the worker
        self._terminal: TerminalCorrection | None = None
        self._terminal_plan_id = 0
        self._terminal_offset_deg = 0.0
        self._target_plan_miss_ft = math.nan

    @property
    def settings(self) -> GuidanceSettings:
        return self._settings

    def update_settings(self, settings: GuidanceSettings) -> None:
        """New settings; they apply from the next command and the next solve."""
        self._settings = settings

    @property
    def plan(self) -> Plan | None:
        return self._plan

    def on_state(self, sample: VehicleSample, wall_now_s: float) -> Update:
        """A state arrived: check it, collect solves, maybe start one, and answer it with a command."""
        pending = _Pending()
        problem = state_problem(sample)
        if problem is not None:
            self._counters.invalid_states += 1
            if not self._in_invalid_run:  # one event per run of invalid states; all are counted
                self._in_invalid_run = True
                self._emit(pending, f"invalid state at t = {sample.stamp_s:.2f} s ignored ({problem}); "
                                    "fallback from the last valid state", warning=True)
            self._collect(pending, wall_now_s)
            if self._last_valid is None:
                return self._update(pending, None)
            return self._update(pending, self.command_for(self._last_valid, sample.stamp_ns, use_plan=False))
        self._last_valid = sample
        self._last_valid_wall_s = wall_now_s
        self._in_invalid_run = False
        self._estimator.update(sample.measurement)
        if self._stale:
            self._stale = False
            self._emit(pending, f"state fresh again at t = {sample.stamp_s:.2f} s")
        self._collect(pending, wall_now_s)
        self._check_plan(pending, sample)
        self._maybe_request(pending, sample, wall_now_s)
        # A plan still here has just passed its check at this state (``_check_plan`` drops it otherwise).
        return self._update(pending, self._command(sample, sample.stamp_ns, self._plan))

    def on_timer(self, wall_now_s: float) -> Update:
        """The steady control timer: staleness, solve outcomes, and a command from the last valid state."""
        pending = _Pending()
        if (self._last_valid_wall_s is not None and not self._stale
                and wall_now_s - self._last_valid_wall_s > self._settings.state_timeout_s):
            self._stale = True
            self._counters.stale_states += 1
            self._emit(pending, f"state stale: no valid state for {wall_now_s - self._last_valid_wall_s:.2f} s "
                                f"(limit {self._settings.state_timeout_s:g} s); fallback from the last valid state",
                       warning=True)
        self._collect(pending, wall_now_s)
        if self._last_valid is None:
            return self._update(pending, None)
        return self._update(pending, self.command_for(self._last_valid, self._last_valid.stamp_ns,
                                                      use_plan=not self._stale))

    def command_for(self, sample: VehicleSample, state_stamp_ns: int, use_plan: bool) -> Command:
        """The command at ``sample``: the active plan if allowed and usable there (tracked, or with the
        terminal correction in its span), else the fallback law."""
        plan = self._plan if use_plan else None
        if plan is not None and plan_problem(plan, sample, self._settings) is not None:
            plan = None
        return self._command(sample, state_stamp_ns, plan)

    def _command(self, sample: VehicleSample, state_stamp_ns: int, plan: Plan | None) -> Command:
        """``command_for`` with ``plan`` the plan to fly, already checked at ``sample`` (None: the fallback law)."""
        self._tracking = None
        self._terminal = None
        bank = bank_deg(self._settings.bank_law, self._settings.target, sample)
        if plan is not None:
            if in_terminal_correction(sample, self._settings):
                tracked = self._terminal_command(plan, sample)
            else:
                tracked = plan.tracked(sample, self._settings.tracking_frequency_rad_s)
            if math.isfinite(tracked.alpha_deg):
                self._tracking = tracked
                if plan.result.banks_deg is not None:
                    bank = plan.bank_deg(sample)
                return Command(limit_alpha_deg(tracked.alpha_deg), CommandSource.OPTIMAL_PLAN, plan.plan_id,
                               state_stamp_ns, bank)
        law = self._settings.fallback_law
        alpha = fallback_alpha_deg(law, sample, self._settings.lambda_cl_per_s, self._settings.trained_law)
        if not math.isfinite(alpha):
            law = FallbackLaw.MAX_LD
            alpha = fallback_alpha_deg(law, sample, self._settings.lambda_cl_per_s)
        return Command(limit_alpha_deg(alpha), law.source, 0, state_stamp_ns, bank)

    def _terminal_command(self, plan: Plan, sample: VehicleSample) -> TrackedCommand:
        """The plan's profile at ``sample`` with the terminal correction (``terminal``), its offset carried
        from the last command of the same plan (a new plan aims at the interface itself: from zero),
        predicted with what the guidance has learnt by now; to a runway, toward its point as well unless the
        plan ends out of the correction's reach of it."""
        settings = self._settings
        offset_deg = self._terminal_offset_deg if self._terminal_plan_id == plan.plan_id else 0.0
        result, model, target = plan.result, self._estimator.estimate().model, settings.runway_target
        if (target is not None and result.banks_deg is not None
                and self._plan_ends_within(RUNWAY_CORRECTION_MAX_PLAN_MISS_FT)):
            correction = runway_terminal_correction(sample.energy_ft, sample.banked_state, settings.final_energy_ft,
                                                    settings.final_velocity_fps, target, result.node_energies_ft,
                                                    result.deviations_deg, result.banks_deg, offset_deg, model)
        else:
            correction = terminal_correction(sample.energy_ft, sample.predictor_state, settings.final_energy_ft,
                                             settings.final_velocity_fps, result.node_energies_ft,
                                             result.deviations_deg, offset_deg, model)
        self._terminal = correction
        self._terminal_plan_id, self._terminal_offset_deg = plan.plan_id, correction.offset_deg
        velocity_fps, gamma_rad = plan.predicted_at(sample.energy_ft)
        return TrackedCommand(plan.alpha_deg(sample) + correction.offset_deg, correction.saturated,
                              sample.velocity_fps - velocity_fps, sample.flight_path_angle_rad - gamma_rad)

    def status(self) -> StatusSnapshot:
        plan = self._plan
        age = -1.0
        if plan is not None and self._last_valid is not None:
            age = self._last_valid.stamp_s - plan.state.stamp_s
        tracking = self._tracking if plan is not None else None
        terminal = self._terminal if tracking is not None else None
        estimate = self._estimator.estimate()
        return StatusSnapshot(self._active_source, plan.plan_id if plan else 0, age, self._last_solve_time_s,
                              replace(self._counters), self._stale, self._last_event, estimate,
                              tracking.velocity_error_fps if tracking else math.nan,
                              tracking.flight_path_angle_error_rad if tracking else math.nan,
                              terminal.offset_deg if terminal else math.nan,
                              terminal.predicted_final_velocity_fps if terminal else math.nan,
                              self._settings.interface_reserve_fps(estimate), self._target_plan_miss_ft,
                              self._plan_ends_within(TARGET_REACHED_MISS_FT))

    def estimate(self) -> ModelEstimate:
        """What the guidance has learnt about the vehicle and its air so far."""
        return self._estimator.estimate()

    def warm_up(self) -> None:
        """Run every numba function of the command path and of a solve once, on a made-up state.

        numba compiles a function (or loads it from its cache) at the first call: without this
        the first state would wait for it, and the first solve could overrun its time limit.
        """
        settings = self._settings
        velocity_fps = WARM_UP_VELOCITY_FPS
        sample = VehicleSample(0, velocity_fps, WARM_UP_FLIGHT_PATH_ANGLE_RAD,
                               settings.final_energy_ft + WARM_UP_SPAN_FT - velocity_fps**2 / (2.0 * GRAVITY_FPS2),
                               0.0, 0.0)
        for law in FallbackLaw:
            if law is not FallbackLaw.TRAINED or settings.trained_law is not None:
                fallback_alpha_deg(law, sample, settings.lambda_cl_per_s, settings.trained_law)
        options = OptimizerOptions(node_count=2, max_iterations=1, time_limit_s=WARM_UP_TIME_LIMIT_S)
        request = SolveRequest(0, sample, settings.final_energy_ft, options, None, SolverFault.NONE)
        # The solve once here first: a cold numba cache is compiled in this process, where the
        # caller can watch it (``taem_sim.kernels.CompileReport``); a solve process then loads it.
        run_solver(request, threading.Event())
        result = self._worker.warm_up(request)
        prediction = predict_from(sample, settings.final_energy_ft, result.node_energies_ft, result.deviations_deg)
        profile_alpha_deg(sample, result.node_energies_ft, result.deviations_deg)
        tracking_gains(sample.energy_ft, velocity_fps, sample.flight_path_angle_rad, 0.0,
                       DEFAULT_TRACKING_FREQUENCY_RAD_S)
        tracked_command_point(sample.energy_ft, velocity_fps, sample.flight_path_angle_rad, prediction.energy_ft,
                              prediction.velocity_fps, prediction.flight_path_angle_rad, result.node_energies_ft,
                              result.deviations_deg, DEFAULT_TRACKING_FREQUENCY_RAD_S)
        terminal_correction(sample.energy_ft, sample.predictor_state, settings.final_energy_ft,
                            settings.final_velocity_fps, result.node_energies_ft, result.deviations_deg, 0.0)
        # A runway solve and its plan's prediction: the banked predictor, after every kernel above (its
        # fast-math compile must not be the first of the callees they share).
        runway = replace(request, options=replace(options, target=Target(sample.range_ft, 0.0, 0.0)))
        result = run_solver(runway, threading.Event())
        predict_from(sample, settings.final_energy_ft, result.node_energies_ft, result.deviations_deg,
                     banks_deg=result.banks_deg)
        estimator = ModelEstimator()
        for k in range(3):  # three states 0.1 s apart: the force fit's differences too
            estimator.update(replace(sample, stamp_ns=k * 100_000_000, dynamic_pressure_psf=1.0,
                                     alpha_deg=0.0).measurement)

    def shutdown(self) -> None:
        self._worker.shutdown()

    # -- internals ----------------------------------------------------------------------------

    def _emit(self, pending: _Pending, text: str, warning: bool = False) -> None:
        pending.events.append(Event(text, warning))
        self._last_event = text

    def _update(self, pending: _Pending, command: Command | None) -> Update:
        if command is not None:
            self._active_source = command.source
        return Update(command, pending.new_plan, tuple(pending.events))

    def _check_plan(self, pending: _Pending, sample: VehicleSample) -> None:
        plan = self._plan
        if plan is None:
            return
        problem = plan_problem(plan, sample, self._settings)
        if problem is None:
            problem = self._saturation_problem(plan, sample)
        if problem is not None:
            self._emit(pending, f"plan {plan.plan_id} dropped: {problem}; replanning", warning=True)
            self._plan = None
            self._replan_now = True
            return
        drift = plan_drift(plan, sample, self._settings)
        if drift is not None and not self._drift_replanned:
            self._drift_replanned = True
            self._replan_now = True
            self._emit(pending, f"plan {plan.plan_id} drifting ({drift}): replanning, the plan keeps flying tracked")

    def _saturation_problem(self, plan: Plan, sample: VehicleSample) -> str | None:
        """Why the plan cannot recover: its tracking correction has been at its limit MAX_SATURATED_S
        (not in the terminal span, where no plan could replace it)."""
        tracking = self._tracking
        if tracking is None or not tracking.saturated or in_terminal_span(sample, self._settings):
            self._saturated_since_s = None
            return None
        if self._saturated_since_s is None:
            self._saturated_since_s = sample.stamp_s
        saturated_s = sample.stamp_s - self._saturated_since_s
        if saturated_s < MAX_SATURATED_S:
            return None
        return f"its tracking correction has been at its limit for {saturated_s:.1f} s: the plan cannot recover"

    def _maybe_request(self, pending: _Pending, sample: VehicleSample, wall_now_s: float) -> None:
        last = self._last_request_stamp_s
        energy_to_go_ft = sample.energy_ft - self._settings.final_energy_ft
        period_s, min_span_ft = self._settings.replan_schedule(energy_to_go_ft)
        # A clock that went backwards (a restarted simulator) also makes a solve due.
        due = (self._replan_now or last is None or sample.stamp_s < last
               or sample.stamp_s - last >= period_s
               or energy_to_go_ft <= ENERGY_TO_GO_REPLAN_FRACTION * self._last_request_energy_to_go_ft)
        # In the terminal correction's span a plan flies on with the correction, spending the interface
        # reserve it was solved with: a solve starts there only when no plan flies. A runway plan is solved
        # on there: its point drifts with the wind the correction does not see.
        correcting = (self._plan is not None and in_terminal_correction(sample, self._settings)
                      and self._settings.runway_target is None)
        if not due or self._checking or energy_to_go_ft < min_span_ft or correcting:
            return
        settings = self._settings
        good = self._last_good_plan
        estimate = self._estimator.estimate()
        start = self._retry_start or (good.result if good else None)
        request = SolveRequest(self._next_request_id, sample, settings.final_energy_ft,
                               settings.plan_options(estimate, sample),
                               (start.node_energies_ft, start.deviations_deg, start.banks_deg) if start else None,
                               settings.solver_fault, estimate)
        if not self._worker.start(request, wall_now_s):
            if not self._busy_reported:
                self._busy_reported = True
                self._emit(pending, "replan due but the previous solve has not ended yet; waiting", warning=True)
            return
        self._busy_reported = False
        self._next_request_id += 1
        self._last_request_stamp_s = sample.stamp_s
        self._last_request_energy_to_go_ft = energy_to_go_ft
        self._replan_now = False
        self._retry_start = None

    def _collect(self, pending: _Pending, wall_now_s: float) -> None:
        for outcome in self._worker.poll(wall_now_s):
            self._handle(pending, outcome)

    def _handle(self, pending: _Pending, outcome: SolveOutcome) -> None:
        t0 = outcome.request.state.stamp_s
        if outcome.kind is OutcomeKind.LATE:
            self._emit(pending, f"late result of the solve from t = {t0:.2f} s discarded "
                                f"(returned after {outcome.elapsed_s:.2f} s)", warning=True)
            return
        if outcome.kind is OutcomeKind.LOST:
            self._emit(pending, f"the solve from t = {t0:.2f} s never returned: {outcome.error}", warning=True)
            return
        self._last_solve_time_s = outcome.elapsed_s
        if outcome.kind is OutcomeKind.TIMED_OUT:
            self._counters.solve_timeouts += 1
            self._emit(pending, f"solve from t = {t0:.2f} s still running after {outcome.elapsed_s:.2f} s "
                                f"(limit {outcome.request.options.time_limit_s:g} s): cancelled, result will be "
                                "discarded", warning=True)
            return
        if outcome.kind is OutcomeKind.RAISED:
            self._counters.solve_exceptions += 1
            self._emit(pending, f"solve from t = {t0:.2f} s raised {outcome.error}", warning=True)
            return
        result = outcome.result
        if outcome.kind is OutcomeKind.FINISHED:
            if result.status == OptimizationStatus.FAILED:
                self._counters.solve_failures += 1
            elif result.status == OptimizationStatus.TIME_LIMIT:
                self._counters.solve_timeouts += 1
            # Checked against the vehicle's state now, in the worker if it can (off the command path).
            checked = self._worker.check(PlanCheck(self._next_plan_id, outcome, self._last_valid,
                                                   self._settings.interface_mode is InterfaceMode.ENERGY))
            self._checking = checked is None
            if checked is not None:
                self._handle(pending, checked)
            return
        self._checking = False
        plan = outcome.plan
        if plan is None:
            self._counters.plans_rejected += 1
            self._emit(pending, f"plan from t = {t0:.2f} s rejected: {outcome.error}", warning=True)
            self._retry_from(outcome.result)
            return
        self._next_plan_id += 1
        self._counters.plans_accepted += 1
        self._plan = plan
        self._last_good_plan = plan
        self._drift_replanned = False
        self._saturated_since_s = None
        pending.new_plan = plan
        self._note_target_reach(pending, plan)
        self._emit(pending, f"plan {plan.plan_id} accepted: solved from t = {t0:.2f} s, flown from "
                            f"t = {plan.anchor.stamp_s:.2f} s, predicted range "
                            f"{plan.prediction.range_ft * FT_TO_M:.0f} m (max L/D {plan.max_ld_range_ft * FT_TO_M:.0f} "
                            f"m), {result.iterations} iterations in {outcome.elapsed_s:.2f} s")

    def _retry_from(self, result: OptimizationResult | None) -> None:
        """A runway solve the iteration limit stopped is solved on at once, from where it stopped: it is
        usually nearly there, and waiting a replan period flies the fallback law (wings level) meanwhile
        (runway campaign flight 71: the first two solves met the point to 7 and 50 ft, were rejected, and
        after 120 s of max L/D straight ahead the point was 12 kft out of reach)."""
        if (self._settings.runway_target is None or result is None
                or result.status is not OptimizationStatus.ITERATION_LIMIT or result.banks_deg is None
                or not (np.all(np.isfinite(result.deviations_deg)) and np.all(np.isfinite(result.banks_deg)))):
            return
        self._retry_start = result
        self._replan_now = True

    def _plan_ends_within(self, distance_ft: float) -> bool:
        """Whether the runway plan flown ends within ``distance_ft`` of its point (true without one: NaN)."""
        return not self._target_plan_miss_ft > distance_ft

    def _note_target_reach(self, pending: _Pending, plan: Plan) -> None:
        """A runway plan's miss of its point; a warning when the point goes out of reach (the plan then flies
        to the nearest point it can reach) and a note when it comes back."""
        target = self._settings.runway_target
        if target is None or plan.result.banks_deg is None:
            return
        was_reachable = self._plan_ends_within(TARGET_REACHED_MISS_FT)
        prediction = plan.prediction
        self._target_plan_miss_ft = target.miss_ft(prediction.range_ft, prediction.final_crossrange_ft)
        reachable = self._plan_ends_within(TARGET_REACHED_MISS_FT)
        if was_reachable and not reachable:
            self._emit(pending, f"target out of reach: plan {plan.plan_id} flies to the nearest point it can reach, "
                                f"{self._target_plan_miss_ft * FT_TO_M:.0f} m from the target", warning=True)
        elif reachable and not was_reachable:
            self._emit(pending, f"target in reach again: plan {plan.plan_id} ends "
                                f"{self._target_plan_miss_ft * FT_TO_M:.0f} m from it")
