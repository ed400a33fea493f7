"""The guidance core without ROS: settings, state checks, command selection, plan envelope,
staleness and the solve worker's life cycle (with fake solvers injected, and the real one)."""

import math
import threading
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from taem_guidance import guidance
from taem_guidance.estimation.estimate import PRIOR_ESTIMATE
from taem_guidance.estimation.terminal import (
    DEFAULT_TERMINAL_SPAN_FT, RUNWAY_CORRECTION_MAX_PLAN_MISS_FT, runway_terminal_correction, terminal_correction,
)
from taem_guidance.guidance import (
    DEFAULT_INTERFACE_RESERVE_PER_WIND_SCATTER, HANDOVER_MAX_FLIGHT_PATH_ANGLE_RATE_DEG_S, MAX_INTERFACE_RESERVE_FPS,
    PARAMETERS, CommandSource, FallbackLaw,
    GuidanceCore, GuidanceSettings, InjectedSolverFault, InterfaceMode, OutcomeKind, STATE_FLIGHT_PATH_ANGLE_DEG,
    STATE_FLIGHT_PATH_ANGLE_WINDOW_DEG, SettingsError, SolveRequest, SolverFault, SolveWorker, VehicleSample,
    default_settings, run_solver, state_problem,
)
from taem_guidance.laws.qeg import QegMode, qeg_alpha_command_deg
from taem_guidance.prediction.optimize import (
    OptimizationResult, OptimizationStatus, OptimizerOptions, TerminalConstraints, optimize_range,
)
from taem_guidance.prediction.predict import NOMINAL_MODEL, predict_profile
from taem_guidance.prediction.profile import node_energies_ft
from taem_sim.aero import alpha_star_deg, limit_alpha_deg
from taem_sim.case import ALTITUDE_RANGE_FT, FLIGHT_PATH_ANGLE_RANGE_DEG, VELOCITY_RANGE_FPS, FlightCase
from taem_sim.constants import ALPHA_MAX_DEG, ALPHA_MIN_DEG, DEG_TO_RAD, FT_TO_M, INTERFACE_VELOCITY_FPS
from taem_sim.dynamics import energy_height_ft, flight_condition

CASE = FlightCase()
NS = 1_000_000_000
SHIPPED_LAW = Path(__file__).resolve().parent.parent / "config" / "trained_law.json"


def nominal_sample(t_s: float = 0.0, **changes) -> VehicleSample:
    values = dict(stamp_ns=int(t_s * NS), velocity_fps=CASE.velocity_fps,
                  flight_path_angle_rad=CASE.flight_path_angle_rad, altitude_ft=CASE.altitude_ft, range_ft=0.0,
                  time_s=t_s)
    values.update(changes)
    return VehicleSample(**values)


def settings(**changes) -> GuidanceSettings:
    """The defaults, but with the max-L/D fallback, whose commands (alpha*(Mach)) these tests check by hand;
    the trained default fallback commands through the same ``fallback_alpha_deg`` (test_command_path)."""
    values = {**guidance.PARAMETER_DEFAULTS, "fallback_law": FallbackLaw.MAX_LD.value}
    values.update(changes)
    return GuidanceSettings.from_parameters(values)


def profile_result(energy_ft, state, final_energy_ft, options, deviation_deg=0.0,
                   status=OptimizationStatus.CONVERGED, model=NOMINAL_MODEL) -> OptimizationResult:
    """What an optimizer returning a constant-deviation profile would report (finals predicted with ``model``)."""
    nodes = node_energies_ft(energy_ft, final_energy_ft, options.node_count)
    deviations = np.full(nodes.size, deviation_deg)
    final = predict_profile(energy_ft, final_energy_ft, state, nodes, deviations, model=model).final()
    return OptimizationResult(status, "fake", nodes, deviations, final["range_ft"], final["velocity_fps"],
                              final["altitude_ft"], final["flight_path_angle_rad"], final["time_s"], 3, 10, 0.0)


class FakeSolver:
    """Records its calls; answers with ``profile_result`` (max L/D by default)."""

    def __init__(self, deviation_deg=0.0, status=OptimizationStatus.CONVERGED):
        self.deviation_deg = deviation_deg
        self.status = status
        self.calls = []

    def __call__(self, energy_ft, state, final_energy_ft, options, warm_start, cancel, model=NOMINAL_MODEL):
        self.calls.append({"energy_ft": energy_ft, "state": state.copy(), "warm_start": warm_start,
                           "cancel": cancel, "model": model})
        return profile_result(energy_ft, state, final_energy_ft, options, self.deviation_deg, self.status, model)


def run_until(core, predicate, wall_s, timeout_s=120.0):
    """Call the control timer (at ``wall_s``, real time passing) until ``predicate(update)``.

    The generous limit covers a cold numba cache: accepting a plan re-predicts it, and the first
    prediction in a fresh checkout compiles the flight model (tens of seconds on a loaded machine)."""
    deadline = time.monotonic() + timeout_s
    events = []
    while time.monotonic() < deadline:
        update = core.on_timer(wall_s)
        if predicate(update):
            return update
        events += [event.text for event in update.events]
        time.sleep(0.005)
    raise AssertionError(f"the core never produced the expected update in {timeout_s:g} s; its events: {events}, "
                         f"its status: {core.status()}")


def new_plan(update):
    return update.new_plan is not None


def event_containing(text):
    return lambda update: any(text in event.text for event in update.events)


# -- settings ----------------------------------------------------------------------------------

def test_default_settings_target_the_thesis_interface_energy():
    assert default_settings().final_energy_ft == pytest.approx(CASE.final_energy_ft, abs=1e-6)
    assert default_settings().node_count == 17
    assert default_settings().fallback_law is FallbackLaw.TRAINED


def test_every_default_is_inside_its_own_range():
    for spec in PARAMETERS:
        assert spec.problem(spec.default) is None, spec.name


@pytest.mark.parametrize("name, value, says", [
    ("lambda_cl_per_s", 0.0, "lambda_cl_per_s = 0.0 1/s is outside the allowed range [-10, -0.0001] 1/s"),
    ("lambda_cl_per_s", 0.05, "outside the allowed range"),
    ("replan_period_s", math.nan, "replan_period_s = nan s is outside"),
    ("node_count", 17.0, "node_count must be an integer"),
    ("node_count", 1, "node_count = 1 is outside the allowed range [2, 65]"),
    ("fallback_law", "cvqeg", "fallback_law = 'cvqeg' is not allowed; choose one of max_ld, cdpqeg, trained"),
    ("solver_fault", "sometimes", "choose one of none, raise, hang"),
    ("state_timeout_s", "1", "state_timeout_s must be a number"),
    ("max_iterations", True, "max_iterations must be an integer"),
    ("interface_flight_path_angle_rad", 1.0, "outside the allowed range [-1.5, 0.5] rad"),
    ("solve_cpu", 1023, "solve_cpu = 1023 is not a CPU of this machine; choose -1 (any) or 0 .. "),
])
def test_invalid_parameter_is_rejected_naming_what_is_allowed(name, value, says):
    with pytest.raises(SettingsError) as error:
        settings(**{name: value})
    assert says in str(error.value)


def test_missing_parameter_is_named():
    values = dict(guidance.PARAMETER_DEFAULTS)
    del values["state_timeout_s"]
    with pytest.raises(SettingsError, match="missing parameter state_timeout_s"):
        GuidanceSettings.from_parameters(values)


def test_settings_convert_si_parameters_to_model_units():
    s = settings(plan_envelope_velocity_mps=3.048, interface_velocity_mps=600 * FT_TO_M,
                 interface_altitude_m=12000 * FT_TO_M)
    assert s.plan_envelope_velocity_fps == pytest.approx(10.0)
    assert s.final_energy_ft == pytest.approx(FlightCase(final_velocity_fps=600, final_altitude_ft=12000)
                                              .final_energy_ft)


def test_interface_flight_path_angle_is_free_by_default_and_a_terminal_constraint_when_set():
    assert settings(interface_mode="energy").optimizer_options.terminal is None
    terminal = settings(interface_mode="energy", interface_flight_path_angle_rad=-7.0 * DEG_TO_RAD
                        ).optimizer_options.terminal
    assert terminal.flight_path_angle_deg == pytest.approx(-7.0)
    assert terminal.altitude_ft is None and terminal.velocity_fps is None


def test_state_mode_is_the_default_and_fixes_the_interface_altitude_in_its_flight_path_angle_window():
    assert default_settings().interface_mode is InterfaceMode.STATE
    terminal = settings(interface_altitude_m=12000 * FT_TO_M).optimizer_options.terminal
    assert terminal.altitude_ft == pytest.approx(12000.0)
    assert terminal.flight_path_angle_deg == pytest.approx(STATE_FLIGHT_PATH_ANGLE_DEG) == pytest.approx(-8.0)
    assert terminal.flight_path_angle_tolerance_deg == pytest.approx(STATE_FLIGHT_PATH_ANGLE_WINDOW_DEG) == 3.0
    both = settings(interface_flight_path_angle_rad=-7.0 * DEG_TO_RAD).optimizer_options.terminal
    assert both.altitude_ft == pytest.approx(10000.0) and both.flight_path_angle_deg == pytest.approx(-7.0)
    assert both.flight_path_angle_tolerance_deg == 0.0  # a given angle alone is an equality
    window = settings(interface_flight_path_angle_tolerance_rad=2.0 * DEG_TO_RAD).optimizer_options.terminal
    assert window.flight_path_angle_deg == pytest.approx(STATE_FLIGHT_PATH_ANGLE_DEG)
    assert window.flight_path_angle_tolerance_deg == pytest.approx(2.0)
    energy = settings(interface_mode="energy", interface_flight_path_angle_tolerance_rad=2.0 * DEG_TO_RAD)
    assert energy.optimizer_options.terminal is None  # energy mode's own angle is free: no window to widen
    # The mode's window is resolved where it is used: the settings with another mode get that mode's.
    assert replace(default_settings(), interface_mode=InterfaceMode.ENERGY).optimizer_options.terminal is None


def test_the_hand_over_rate_limit_is_a_runway_s_by_default_and_a_terminal_constraint_when_set():
    assert default_settings().optimizer_options.terminal.max_flight_path_angle_rate_deg_s is None  # maximum range
    runway = settings(target_downrange_m=100_000.0)
    runway_rate_deg_s = runway.optimizer_options.terminal.max_flight_path_angle_rate_deg_s
    assert runway_rate_deg_s == HANDOVER_MAX_FLIGHT_PATH_ANGLE_RATE_DEG_S
    limited = settings(handover_max_flight_path_angle_rate_rad_s=0.3 * DEG_TO_RAD).optimizer_options.terminal
    assert limited.max_flight_path_angle_rate_deg_s == pytest.approx(0.3)
    assert replace(limited, max_flight_path_angle_rate_deg_s=None) == default_settings().optimizer_options.terminal
    off = settings(target_downrange_m=100_000.0, handover_max_flight_path_angle_rate_rad_s=0.0)
    assert off.optimizer_options.terminal.max_flight_path_angle_rate_deg_s is None
    energy = settings(interface_mode="energy", handover_max_flight_path_angle_rate_rad_s=0.3 * DEG_TO_RAD)
    assert replace(energy.optimizer_options.terminal, max_flight_path_angle_rate_deg_s=None) == TerminalConstraints()


def test_the_wind_departure_is_carried_to_a_runway_by_default_and_as_deep_as_set():
    assert default_settings().wind_departure_depth_ft == 0.0   # maximum range: the line alone
    assert settings(target_downrange_m=100_000.0).wind_departure_depth_ft == guidance.RUNWAY_WIND_DEPARTURE_DEPTH_FT
    assert settings(wind_departure_depth_m=300.0).wind_departure_depth_ft == pytest.approx(300.0 / FT_TO_M)
    assert settings(target_downrange_m=100_000.0, wind_departure_depth_m=0.0).wind_departure_depth_ft == 0.0
    with pytest.raises(SettingsError, match="wind_departure_depth_m"):
        settings(wind_departure_depth_m=-1.0)
    # The guidance's estimator is given it, with the interface altitude as the floor.
    core = GuidanceCore(settings(target_downrange_m=100_000.0), worker=RecordingWorker([]))
    core.on_state(nominal_sample(0.0), 0.0)
    estimate = core.estimate()
    assert (estimate.wind_departure_depth_ft, estimate.wind_departure_floor_ft) == (
        guidance.RUNWAY_WIND_DEPARTURE_DEPTH_FT, core.settings.final_altitude_ft)


def test_a_plan_aims_faster_and_lower_by_the_interface_reserve_of_the_wind_scatter():
    gusty = replace(PRIOR_ESTIMATE, wind_scatter_fps=10.0)
    s = settings()
    assert s.interface_reserve_fps(gusty) == pytest.approx(DEFAULT_INTERFACE_RESERVE_PER_WIND_SCATTER * 10.0)
    terminal = s.plan_options(gusty, nominal_sample()).terminal
    aimed_fps = INTERFACE_VELOCITY_FPS + s.interface_reserve_fps(gusty)
    # The interface energy, held at the reserve's extra speed: lower by (V_aim^2 - V_i^2) / 2g (517 ft).
    assert energy_height_ft(aimed_fps, terminal.altitude_ft) == pytest.approx(s.final_energy_ft)
    assert s.final_altitude_ft - terminal.altitude_ft == pytest.approx(516.6, abs=0.1)
    assert replace(terminal, altitude_ft=s.final_altitude_ft) == s.optimizer_options.terminal  # nothing else moves
    assert s.plan_options(PRIOR_ESTIMATE, nominal_sample()) == s.optimizer_options  # calm air, or nothing learnt
    # Within the terminal correction's span a plan aims at the interface state itself.
    assert s.plan_options(gusty, terminal_sample(0.0, 0.9 * s.terminal_correction_span_ft)) == s.optimizer_options
    assert settings(interface_reserve_per_wind_scatter=0.0).plan_options(gusty, nominal_sample()) == s.optimizer_options
    energy = settings(interface_mode="energy")
    assert energy.plan_options(gusty, nominal_sample()) == energy.optimizer_options
    assert s.interface_reserve_fps(replace(gusty, wind_scatter_fps=1e3)) == MAX_INTERFACE_RESERVE_FPS
    assert s.interface_reserve_fps(replace(gusty, wind_scatter_fps=math.nan)) == 0.0


class RecordingWorker:
    """A worker that keeps the requests it is given and never reports an outcome."""

    busy = False

    def __init__(self, requests: list) -> None:
        self._requests = requests

    def warm_up(self, request):
        return None

    def start(self, request, wall_now_s):
        self._requests.append(request)
        return True

    def check(self, check):
        return None

    def poll(self, wall_now_s):
        return []

    def shutdown(self, timeout_s=1.0):
        pass


def test_a_solve_is_requested_with_the_reserve_of_what_the_guidance_has_learnt(monkeypatch):
    requests = []
    core = GuidanceCore(settings(), worker=RecordingWorker(requests))
    monkeypatch.setattr(core._estimator, "estimate", lambda: replace(PRIOR_ESTIMATE, wind_scatter_fps=5.0))
    core.on_state(nominal_sample(), wall_now_s=0.0)
    (request,) = requests
    assert (request.options == settings().plan_options(request.estimate, nominal_sample())
            != settings().optimizer_options)


# -- states and laws ---------------------------------------------------------------------------

def test_nominal_state_is_valid():
    assert state_problem(nominal_sample()) is None


@pytest.mark.parametrize("changes, says", [
    ({"velocity_fps": math.nan}, "not finite: velocity"),
    ({"flight_path_angle_rad": math.inf, "range_ft": -math.inf}, "not finite: flight-path angle, downrange"),
    ({"time_s": math.nan}, "not finite: time since start"),
    ({"altitude_ft": -50.0}, "altitude -50 ft outside"),
    ({"velocity_fps": 5000.0}, "velocity 5000 ft/s outside"),
    ({"flight_path_angle_rad": -1.2}, "flight-path angle -68.7549 deg outside"),
])
def test_invalid_states_are_named(changes, says):
    assert says in state_problem(nominal_sample(**changes))


def test_without_plan_the_command_is_max_ld_at_the_state_mach():
    core = GuidanceCore(settings(), FakeSolver())
    sample = nominal_sample()
    command = core.command_for(sample, 123, use_plan=True)
    mach = flight_condition(np.array([CASE.velocity_fps]), np.array([CASE.altitude_ft]))[0]
    assert command.alpha_deg == pytest.approx(float(alpha_star_deg(mach)[0]))
    assert (command.source, command.plan_id, command.state_stamp_ns) == (CommandSource.MAX_LD, 0, 123)


def test_cdpqeg_fallback_flies_the_qeg_feedback_law_with_the_set_pole():
    core = GuidanceCore(settings(fallback_law="cdpqeg", lambda_cl_per_s=-0.02), FakeSolver())
    sample = nominal_sample(flight_path_angle_rad=-0.2)
    command = core.command_for(sample, 0, use_plan=True)
    expected = qeg_alpha_command_deg(QegMode.CDPQEG, sample.velocity_fps, -0.2, sample.altitude_ft, -0.02)
    assert command.source is CommandSource.CDPQEG
    assert command.alpha_deg == pytest.approx(float(expected))


@pytest.mark.parametrize("law", list(FallbackLaw))
def test_fallback_commands_are_finite_and_limited_over_the_whole_state_envelope(law):
    law_file = str(SHIPPED_LAW) if law is FallbackLaw.TRAINED else ""
    core = GuidanceCore(settings(fallback_law=law.value, trained_law_file=law_file), FakeSolver())
    for velocity in np.linspace(*VELOCITY_RANGE_FPS, 7):
        for altitude in np.linspace(*ALTITUDE_RANGE_FT, 7):
            for gamma_deg in np.linspace(*FLIGHT_PATH_ANGLE_RANGE_DEG, 5):
                sample = nominal_sample(velocity_fps=velocity, altitude_ft=altitude,
                                        flight_path_angle_rad=gamma_deg * DEG_TO_RAD)
                alpha = core.command_for(sample, 0, use_plan=True).alpha_deg
                assert math.isfinite(alpha) and ALPHA_MIN_DEG <= alpha <= ALPHA_MAX_DEG


# -- plans -------------------------------------------------------------------------------------

def test_first_valid_state_starts_a_solve_and_its_plan_then_commands():
    solver = FakeSolver(deviation_deg=0.0)
    core = GuidanceCore(settings(), solver)
    first = core.on_state(nominal_sample(0.0), wall_now_s=0.0)
    assert first.command.source is CommandSource.MAX_LD
    update = run_until(core, new_plan, wall_s=0.1)
    assert update.new_plan.plan_id == 1
    assert solver.calls[0]["energy_ft"] == pytest.approx(CASE.initial_energy_ft)
    assert solver.calls[0]["warm_start"] is None
    command = core.on_state(nominal_sample(0.1), wall_now_s=0.2).command
    assert (command.source, command.plan_id) == (CommandSource.OPTIMAL_PLAN, 1)
    status = core.status()
    assert (status.active_source, status.active_plan_id, status.counters.plans_accepted) == (
        CommandSource.OPTIMAL_PLAN, 1, 1)
    assert status.last_event.startswith("plan 1 accepted")


def test_plan_command_is_alpha_star_plus_the_interpolated_deviation():
    # The thesis's problem, flown open loop (no tracking feedback).
    core = GuidanceCore(settings(interface_mode="energy", tracking_frequency_rad_s=0.0))  # the real optimizer
    start = nominal_sample(0.0)
    core.on_state(start, 0.0)
    plan = run_until(core, new_plan, wall_s=0.1, timeout_s=60).new_plan
    reference = optimize_range(start.energy_ft, start.predictor_state, default_settings().final_energy_ft)
    assert plan.result.converged
    assert plan.result.range_ft == pytest.approx(reference.range_ft, rel=1e-9)
    # Just after the start the energy lies between the top two nodes.
    later = nominal_sample(1.0, velocity_fps=1499.0, altitude_ft=69880.0)
    nodes, deviations = plan.result.node_energies_ft, plan.result.deviations_deg
    deviation = np.interp(later.energy_ft, nodes, deviations)
    command = core.on_state(later, 0.2).command
    assert command.source is CommandSource.OPTIMAL_PLAN
    assert command.alpha_deg == pytest.approx(float(alpha_star_deg(np.array([later.mach]))[0]) + deviation)
    # The plan's own prediction starts at its state.
    assert plan.predicted_at(start.energy_ft) == pytest.approx((start.velocity_fps, start.flight_path_angle_rad))


def test_replans_every_period_of_sim_time_warm_started_from_the_last_plan():
    solver = FakeSolver()
    # Wide envelopes and no tracking (which would saturate): these made-up states need not follow the
    # plans' predictions.
    core = GuidanceCore(settings(replan_period_s=60.0, plan_envelope_velocity_mps=300.0,
                                 plan_envelope_flight_path_angle_rad=1.0, tracking_frequency_rad_s=0.0), solver)
    velocity = CASE.velocity_fps
    for step, t_s in enumerate(np.arange(0.0, 150.0, 10.0)):
        # Slowly lose energy so that every state lies inside the previous plan's span.
        sample = nominal_sample(t_s, velocity_fps=velocity - 2.0 * step, altitude_ft=CASE.altitude_ft - 300.0 * step)
        core.on_state(sample, wall_now_s=t_s)
        if len(solver.calls) > core.status().counters.plans_accepted:
            run_until(core, new_plan, wall_s=t_s)
    assert [call["state"][3] for call in solver.calls] == [0.0, 60.0, 120.0]
    first_plan_nodes = solver.calls[1]["warm_start"][0]
    assert first_plan_nodes[-1] == pytest.approx(CASE.initial_energy_ft)
    assert core.status().counters.plans_accepted == 3


class ReleasedSolver(FakeSolver):
    """A FakeSolver that answers only once ``release`` is set."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.release = threading.Event()

    def __call__(self, *args, **kwargs):
        self.release.wait(10.0)
        return super().__call__(*args, **kwargs)


def test_a_plan_arriving_late_is_anchored_where_the_vehicle_is_then():
    solver = ReleasedSolver()
    core = GuidanceCore(settings(), solver)
    core.on_state(nominal_sample(0.0), 0.0)
    moved = nominal_sample(5.0, velocity_fps=1490.0, altitude_ft=69500.0, flight_path_angle_rad=-0.15,
                           range_ft=7400.0)
    core.on_state(moved, 0.5)
    solver.release.set()
    plan = run_until(core, new_plan, wall_s=0.6).new_plan
    assert plan.state.stamp_s == 0.0 and plan.anchor == moved
    assert plan.predicted_at(moved.energy_ft) == pytest.approx((1490.0, -0.15))
    nodes, deviations = plan.result.node_energies_ft, plan.result.deviations_deg
    flown = predict_profile(moved.energy_ft, CASE.final_energy_ft, moved.predictor_state, nodes, deviations)
    assert plan.prediction.range_ft == pytest.approx(flown.final()["range_ft"], rel=1e-6)
    assert plan.max_ld_range_ft == pytest.approx(flown.final()["range_ft"], rel=1e-6)  # the fake plan is max L/D


def test_a_plan_that_arrives_when_the_vehicle_is_above_its_span_is_rejected():
    solver = ReleasedSolver()
    core = GuidanceCore(settings(), solver)
    core.on_state(nominal_sample(0.0), 0.0)
    core.on_state(nominal_sample(5.0, altitude_ft=CASE.altitude_ft + guidance.PLAN_TOP_MARGIN_FT + 50.0), 0.5)
    solver.release.set()
    update = run_until(core, event_containing("rejected"), wall_s=0.6)
    assert "outside the plan's span" in update.events[-1].text
    assert core.status().counters.plans_rejected == 1


def test_plan_worse_than_max_ld_is_rejected():
    core = GuidanceCore(settings(interface_mode="energy"), FakeSolver(deviation_deg=4.0))
    core.on_state(nominal_sample(), 0.0)
    update = run_until(core, event_containing("rejected"), wall_s=0.1)
    assert "from t = 0.00 s the plan predicts" in update.events[-1].text
    assert "less than max L/D" in update.events[-1].text
    assert core.status().counters.plans_rejected == 1 and core.plan is None


def test_in_state_mode_a_plan_need_not_beat_max_ld_which_misses_the_interface_state():
    core = GuidanceCore(settings(interface_mode="state"), FakeSolver(deviation_deg=4.0))
    core.on_state(nominal_sample(), 0.0)
    update = run_until(core, new_plan, wall_s=0.1)
    assert update.new_plan.prediction.range_ft < update.new_plan.max_ld_range_ft


@pytest.mark.parametrize("status, counter", [
    (OptimizationStatus.FAILED, "solve_failures"),
    (OptimizationStatus.TIME_LIMIT, "solve_timeouts"),
    (OptimizationStatus.ITERATION_LIMIT, None),
])
def test_unconverged_solves_are_rejected_and_counted(status, counter):
    core = GuidanceCore(settings(), FakeSolver(status=status))
    core.on_state(nominal_sample(), 0.0)
    update = run_until(core, event_containing("rejected"), wall_s=0.1)
    assert f"solve ended {status.name}" in update.events[-1].text
    counters = core.status().counters
    assert counters.plans_rejected == 1 and counters.plans_accepted == 0
    if counter:
        assert getattr(counters, counter) == 1
    assert core.on_state(nominal_sample(1.0), 0.2).command.source is CommandSource.MAX_LD


class StoppedOnceSolver(FakeSolver):
    """A FakeSolver whose first solve stops at the iteration limit; every result carries a bank profile (its
    finals those of the wings-level flight of the in-plane state, which is all these tests need)."""

    def __init__(self):
        super().__init__()
        self.results = []

    def __call__(self, energy_ft, state, final_energy_ft, options, warm_start, cancel, model=NOMINAL_MODEL):
        in_plane = state[[0, 1, 3, 5]] if state.size == 6 else state   # (V, gamma, R, t) of (V, gamma, psi, R, y, t)
        result = super().__call__(energy_ft, in_plane, final_energy_ft, options, warm_start, cancel, model)
        status = OptimizationStatus.ITERATION_LIMIT if len(self.calls) == 1 else OptimizationStatus.CONVERGED
        self.results.append(replace(result, status=status, banks_deg=np.full(result.node_energies_ft.size, 5.0)))
        return self.results[-1]


@pytest.mark.parametrize("runway", [False, True], ids=["maximum-range", "runway"])
def test_to_a_runway_a_solve_the_iteration_limit_stopped_is_solved_on_at_once_from_where_it_stopped(runway):
    """Maximum range waits replan_period_s after a rejected solve, as after any; to a runway the next state
    starts a solve warm-started from the stopped one's profiles (not the fallback's wings level for a period)."""
    solver = StoppedOnceSolver()
    target = {"target_downrange_m": 60000.0, "target_crossrange_m": 0.0} if runway else {}
    core = GuidanceCore(settings(replan_period_s=60.0, **target), solver)
    core.on_state(nominal_sample(0.0), 0.0)
    run_until(core, event_containing("rejected"), wall_s=0.1)
    core.on_state(nominal_sample(0.1), 0.2)
    if not runway:
        assert len(solver.calls) == 1
        return
    run_until(core, new_plan, wall_s=0.3)
    assert len(solver.calls) == 2
    stopped = solver.results[0]
    assert all(np.array_equal(warm, value) for warm, value in zip(
        solver.calls[1]["warm_start"], (stopped.node_energies_ft, stopped.deviations_deg, stopped.banks_deg)))
    assert core.status().counters.plans_rejected == 1 and core.status().counters.plans_accepted == 1


def accepted_core(solver=None, **changes) -> GuidanceCore:
    """A core flying plan 1 (max L/D by default) made from the nominal state at t = 0."""
    core = GuidanceCore(settings(**changes), solver or FakeSolver())
    core.on_state(nominal_sample(0.0), 0.0)
    run_until(core, new_plan, wall_s=0.0)
    return core


def test_state_off_the_plan_drops_it_and_replans_at_once():
    core = accepted_core(plan_envelope_flight_path_angle_rad=0.02)
    off = nominal_sample(1.0, flight_path_angle_rad=CASE.flight_path_angle_rad - 0.03)
    update = core.on_state(off, 0.1)
    assert update.command.source is CommandSource.MAX_LD
    assert "plan 1 dropped: flight-path angle 0.0300 rad off plan 1 (limit 0.02 rad)" in update.events[0].text
    assert core.plan is None
    # ...and a new solve from that state has started.
    replanned = run_until(core, new_plan, wall_s=0.2).new_plan
    assert replanned.plan_id == 2 and replanned.state == off


def test_velocity_error_beyond_the_envelope_drops_the_plan():
    core = accepted_core(plan_envelope_velocity_mps=5.0)
    # Same energy height, 20 ft/s (6.1 m/s) slower than the plan.
    slower = nominal_sample(1.0, velocity_fps=CASE.velocity_fps - 20.0,
                            altitude_ft=CASE.altitude_ft - 1.0 + (CASE.velocity_fps**2 - 1480.0**2) / (2 * 32.174))
    update = core.on_state(slower, 0.1)
    assert "velocity 6.1 m/s off plan 1 (limit 5 m/s)" in update.events[0].text


def test_energy_above_the_plan_span_drops_it():
    core = accepted_core()
    update = core.on_state(nominal_sample(1.0, altitude_ft=CASE.altitude_ft + guidance.PLAN_TOP_MARGIN_FT + 50.0), 0.1)
    assert "above plan 1's span" in update.events[0].text


def test_energy_a_little_above_the_top_node_still_flies_the_plan():
    """In a wind shear the energy height can rise while a solve runs: the plan holds its first node there."""
    core = accepted_core()
    update = core.on_state(nominal_sample(1.0, altitude_ft=CASE.altitude_ft + guidance.PLAN_TOP_MARGIN_FT - 50.0), 0.1)
    assert update.events == () and update.command.source is CommandSource.OPTIMAL_PLAN


def terminal_sample(t_s: float, energy_to_go_ft: float, velocity_fps: float = 539.0, **changes) -> VehicleSample:
    final = default_settings().final_energy_ft
    return nominal_sample(t_s, velocity_fps=velocity_fps, flight_path_angle_rad=-0.3,
                          altitude_ft=final + energy_to_go_ft - velocity_fps**2 / (2 * 32.174), **changes)


@pytest.mark.parametrize("mode", ["state", "energy"])
def test_in_the_terminal_span_a_plan_far_off_its_envelope_flies_on_to_the_interface(mode):
    """No solve starts within MIN_PLANNING_SPAN_FT of the interface, and max L/D does not aim at its state;
    in state mode the terminal correction flies the plan from wherever it is over its longer span."""
    span = max(guidance.MIN_PLANNING_SPAN_FT, settings(interface_mode=mode).terminal_correction_span_ft)
    assert span == pytest.approx(DEFAULT_TERMINAL_SPAN_FT if mode == "state" else guidance.MIN_PLANNING_SPAN_FT)
    core = accepted_core(plan_max_age_s=3600.0, replan_period_s=3600.0, interface_mode=mode)
    update = core.on_state(terminal_sample(700.0, 0.8 * span), 0.1)   # far from the plan's V and gamma there
    assert update.command.source is CommandSource.OPTIMAL_PLAN and core.plan is not None
    assert not any("dropped" in event.text for event in update.events)
    core = accepted_core(plan_max_age_s=3600.0, replan_period_s=3600.0, interface_mode=mode)
    update = core.on_state(terminal_sample(700.0, 1.2 * span), 0.1)   # the same miss above the span: dropped
    assert update.command.source is CommandSource.MAX_LD and "dropped" in update.events[0].text


def test_in_the_terminal_span_no_solve_starts_while_a_plan_flies_and_one_does_without():
    """The plan flies the correction on with the interface reserve it was solved with; with no plan a
    solve starts there all the same (above MIN_PLANNING_SPAN_FT), and aims at the interface state."""
    solver = FakeSolver()
    core = accepted_core(solver, plan_max_age_s=3600.0, replan_period_s=3600.0)
    inside = terminal_sample(700.0, 0.8 * DEFAULT_TERMINAL_SPAN_FT)   # the energy to go has halved: due
    assert core.on_state(inside, 0.1).command.source is CommandSource.OPTIMAL_PLAN
    time.sleep(0.2)   # a solve started would have called the solver in its thread by now
    assert len(solver.calls) == 1
    requests = []
    bare = GuidanceCore(settings(), worker=RecordingWorker(requests))
    bare.on_state(inside, 0.1)
    (request,) = requests
    assert request.options == settings().optimizer_options


@pytest.mark.parametrize("runway", [False, True], ids=["maximum-range", "runway"])
def test_to_a_runway_the_terminal_span_is_solved_every_few_seconds_down_to_a_few_hundred_feet(runway):
    """Maximum range: no solve starts within MIN_PLANNING_SPAN_FT, none sooner than replan_period_s. To a
    runway, within the terminal span: one every RUNWAY_TERMINAL_REPLAN_PERIOD_S down to
    RUNWAY_MIN_PLANNING_SPAN_FT (above the span the period is replan_period_s)."""
    target = {"target_downrange_m": 60000.0, "target_crossrange_m": 0.0} if runway else {}
    chosen = settings(replan_period_s=60.0, **target)
    span = chosen.terminal_span_ft
    assert chosen.replan_schedule(1.1 * span) == (60.0, guidance.MIN_PLANNING_SPAN_FT)
    expected = ((guidance.RUNWAY_TERMINAL_REPLAN_PERIOD_S, guidance.RUNWAY_MIN_PLANNING_SPAN_FT) if runway
                else (60.0, guidance.MIN_PLANNING_SPAN_FT))
    assert chosen.replan_schedule(0.5 * span) == expected
    requests = []
    core = GuidanceCore(chosen, worker=RecordingWorker(requests))
    low = 0.5 * (guidance.RUNWAY_MIN_PLANNING_SPAN_FT + guidance.MIN_PLANNING_SPAN_FT)   # between the two
    for k, energy_to_go_ft in enumerate((0.9 * span, 0.85 * span, 0.8 * span, low)):
        core.on_state(terminal_sample(700.0 + 1.5 * k, energy_to_go_ft), 0.1 + 1.5 * k)
    # Requests at 0 s and 3 s (2 s after it) and at 4.5 s (the energy to go halved) below MIN_PLANNING_SPAN_FT:
    # to a runway only.
    assert [request.state.stamp_s for request in requests] == ([700.0, 703.0, 704.5] if runway else [700.0])


def test_in_state_mode_the_terminal_span_flies_the_profile_with_the_offset_toward_the_interface_velocity():
    """The command is the plan's profile plus the terminal correction's offset, carried from command to
    command, predicted with the estimate; its offset and prediction are in the status (NaN above the span)."""
    core = accepted_core(plan_max_age_s=3600.0, replan_period_s=3600.0, plan_envelope_velocity_mps=300.0,
                         plan_envelope_flight_path_angle_rad=1.0)
    above = core.on_state(terminal_sample(700.0, 1.1 * DEFAULT_TERMINAL_SPAN_FT), 0.1)
    assert math.isnan(core.status().terminal_offset_deg)
    assert above.command.source is CommandSource.OPTIMAL_PLAN
    run_until(core, new_plan, wall_s=0.1)   # the energy to go has halved since the first solve: a new plan
    plan = core.plan
    offset = 0.0
    for k, energy_to_go_ft in enumerate((1500.0, 1490.0, 1480.0)):
        sample = terminal_sample(701.0 + 0.1 * k, energy_to_go_ft, velocity_fps=520.0)
        expected = terminal_correction(sample.energy_ft, sample.predictor_state, core.settings.final_energy_ft,
                                       INTERFACE_VELOCITY_FPS, plan.result.node_energies_ft,
                                       plan.result.deviations_deg, offset, core.estimate().model)
        update = core.on_state(sample, 0.2 + 0.1 * k)
        offset = expected.offset_deg
        assert update.command.source is CommandSource.OPTIMAL_PLAN and update.events == ()
        assert update.command.alpha_deg == pytest.approx(limit_alpha_deg(plan.alpha_deg(sample) + offset), abs=1e-9)
        status = core.status()
        assert status.terminal_offset_deg == pytest.approx(offset, abs=1e-9) and offset != 0.0
        assert status.terminal_predicted_velocity_fps == pytest.approx(expected.predicted_final_velocity_fps)


class WingsLevelSolver(FakeSolver):
    """A FakeSolver whose plans have a bank profile (wings level), as a runway solve's, from the in-plane state."""

    def __call__(self, energy_ft, state, final_energy_ft, options, warm_start, cancel, model=NOMINAL_MODEL):
        in_plane = state[[0, 1, 3, 5]] if state.size == 6 else state   # (V, gamma, R, t) of (V, gamma, psi, R, y, t)
        result = super().__call__(energy_ft, in_plane, final_energy_ft, options, warm_start, cancel, model)
        return replace(result, banks_deg=np.zeros(result.node_energies_ft.size))


@pytest.mark.parametrize("target_downrange_ft", [54000.0, 70000.0])
def test_to_a_runway_the_terminal_span_weighs_the_point_along_the_runway_with_the_velocity(target_downrange_ft):
    """To a runway the offset is runway_terminal_correction's (the point ahead on the runway and the interface
    velocity, from the banked state), not the velocity's alone, where the plan ends within
    RUNWAY_CORRECTION_MAX_PLAN_MISS_FT of the point (here ~4,000 ft short of it); a plan ~20,000 ft short has
    the velocity's step alone."""
    core = accepted_core(WingsLevelSolver(), plan_max_age_s=3600.0, replan_period_s=3600.0,
                         plan_envelope_velocity_mps=300.0, plan_envelope_flight_path_angle_rad=1.0,
                         target_downrange_m=target_downrange_ft * FT_TO_M, target_crossrange_m=0.0)
    core.on_state(terminal_sample(701.0, 1500.0, velocity_fps=520.0, range_ft=50000.0), 0.1)
    run_until(core, new_plan, wall_s=0.1)   # a terminal span's solve, from this state, flown from its offset
    plan, offset = core.plan, core.status().terminal_offset_deg
    sample = terminal_sample(701.1, 1490.0, velocity_fps=520.0, range_ft=50050.0)
    model, final_energy_ft = core.estimate().model, core.settings.final_energy_ft
    expected = runway_terminal_correction(sample.energy_ft, sample.banked_state, final_energy_ft,
                                          INTERFACE_VELOCITY_FPS, core.settings.runway_target,
                                          plan.result.node_energies_ft, plan.result.deviations_deg,
                                          plan.result.banks_deg, offset, model)
    velocity_only = terminal_correction(sample.energy_ft, sample.predictor_state, final_energy_ft,
                                        INTERFACE_VELOCITY_FPS, plan.result.node_energies_ft,
                                        plan.result.deviations_deg, offset, model)
    in_reach = core.status().target_plan_miss_ft <= RUNWAY_CORRECTION_MAX_PLAN_MISS_FT
    assert in_reach == (target_downrange_ft < 60000.0)
    flown = expected if in_reach else velocity_only
    update = core.on_state(sample, 0.2)
    assert core.plan is plan and update.command.source is CommandSource.OPTIMAL_PLAN
    assert update.command.alpha_deg == pytest.approx(limit_alpha_deg(plan.alpha_deg(sample) + flown.offset_deg),
                                                     abs=1e-9)
    assert core.status().terminal_offset_deg == pytest.approx(flown.offset_deg, abs=1e-9)
    assert abs(expected.offset_deg - velocity_only.offset_deg) > 0.05   # the two steps differ


def test_energy_mode_and_a_zero_span_track_the_plan_to_the_interface_without_the_correction():
    for changes in ({"interface_mode": "energy"}, {"terminal_span_m": 0.0}):
        core = accepted_core(plan_max_age_s=3600.0, replan_period_s=3600.0, plan_envelope_velocity_mps=300.0,
                             plan_envelope_flight_path_angle_rad=1.0, **changes)
        sample = terminal_sample(700.0, 500.0, velocity_fps=520.0)
        update = core.on_state(sample, 0.1)
        tracked = core.plan.tracked(sample, core.settings.tracking_frequency_rad_s)
        assert update.command.alpha_deg == limit_alpha_deg(tracked.alpha_deg)
        assert math.isnan(core.status().terminal_offset_deg)


def test_a_solve_is_due_when_the_energy_to_go_has_halved_since_the_last():
    solver = FakeSolver()
    core = GuidanceCore(settings(replan_period_s=3600.0, plan_envelope_velocity_mps=300.0,
                                 plan_envelope_flight_path_angle_rad=1.0, plan_max_age_s=3600.0), solver)
    core.on_state(terminal_sample(0.0, 8000.0), 0.0)
    run_until(core, new_plan, wall_s=0.0)
    fraction = guidance.ENERGY_TO_GO_REPLAN_FRACTION
    core.on_state(terminal_sample(10.0, 8000.0 * fraction + 100.0), 0.1)
    assert len(solver.calls) == 1
    core.on_state(terminal_sample(11.0, 8000.0 * fraction - 100.0), 0.2)
    run_until(core, new_plan, wall_s=0.3)
    assert len(solver.calls) == 2


def test_the_last_state_below_the_interface_energy_is_still_flown_on_the_plan():
    core = accepted_core(plan_max_age_s=3600.0, plan_envelope_velocity_mps=300.0)
    final = default_settings().final_energy_ft
    below = nominal_sample(800.0, velocity_fps=539.0, altitude_ft=final - 1.0 - 539.0**2 / (2 * 32.174),
                           flight_path_angle_rad=-0.1)
    update = core.on_state(below, 0.1)
    assert update.events == ()
    assert update.command.source is CommandSource.OPTIMAL_PLAN


def test_plan_older_than_its_limit_is_dropped():
    core = accepted_core(plan_max_age_s=30.0, replan_period_s=600.0)
    sample = nominal_sample(31.0, velocity_fps=CASE.velocity_fps - 1.0)
    update = core.on_state(sample, 0.1)
    assert "plan 1 is 31.0 s old (limit 30 s)" in update.events[0].text


def test_sim_time_going_backwards_starts_a_new_solve():
    solver = FakeSolver()
    core = accepted_core(solver)
    core.on_state(nominal_sample(-5.0), 0.1)
    run_until(core, new_plan, wall_s=0.2)
    assert [call["state"][3] for call in solver.calls] == [0.0, -5.0]


# -- invalid and stale states -------------------------------------------------------------------

def test_invalid_state_is_counted_and_answered_from_the_last_valid_state_with_the_fallback():
    core = accepted_core()
    valid = nominal_sample(1.0, velocity_fps=CASE.velocity_fps - 1.0)
    core.on_state(valid, 0.1)
    update = core.on_state(nominal_sample(2.0, velocity_fps=math.nan), 0.2)
    expected = core.command_for(valid, 0, use_plan=False).alpha_deg
    assert update.command.source is CommandSource.MAX_LD
    assert update.command.alpha_deg == expected
    assert update.command.state_stamp_ns == 2 * NS  # answers the invalid state, so lockstep goes on
    assert core.status().counters.invalid_states == 1
    assert "invalid state at t = 2.00 s ignored (not finite: velocity)" in core.status().last_event
    # The plan survives one bad sample.
    assert core.on_state(nominal_sample(3.0, velocity_fps=CASE.velocity_fps - 2.0), 0.3).command.source \
        is CommandSource.OPTIMAL_PLAN


def test_a_run_of_invalid_states_is_one_event_but_every_state_is_counted():
    core = accepted_core()
    events = [core.on_state(nominal_sample(1.0 + i, altitude_ft=math.nan), 0.1).events for i in range(5)]
    assert [len(e) for e in events] == [1, 0, 0, 0, 0]
    core.on_state(nominal_sample(7.0, velocity_fps=CASE.velocity_fps - 5.0), 0.2)
    assert len(core.on_state(nominal_sample(8.0, altitude_ft=math.nan), 0.3).events) == 1
    assert core.status().counters.invalid_states == 6


def test_a_result_collected_after_the_next_solve_started_leaves_its_watchdog_armed():
    finished = threading.Event()

    def job(request, cancel):
        if request.request_id == 1:
            finished.set()
            return "first"
        cancel.wait(10.0)
        return "second"

    worker = SolveWorker(job)
    first = SolveRequest(1, nominal_sample(), CASE.final_energy_ft, OptimizerOptions(time_limit_s=1.0), None,
                         SolverFault.NONE)
    assert worker.start(first, 0.0)
    finished.wait(5.0)
    while worker.busy:
        time.sleep(0.001)
    assert worker.start(replace(first, request_id=2), 10.0)  # before the first result was polled
    assert [o.kind for o in worker.poll(10.1)] == [OutcomeKind.FINISHED]
    (timeout,) = worker.poll(12.1)
    assert timeout.kind is OutcomeKind.TIMED_OUT and timeout.request.request_id == 2
    worker.shutdown(5.0)


def test_before_any_valid_state_there_is_no_command():
    core = GuidanceCore(settings(), FakeSolver())
    assert core.on_timer(0.0).command is None
    assert core.on_state(nominal_sample(velocity_fps=math.inf), 0.0).command is None
    assert core.status().counters.invalid_states == 1


def test_stale_state_flies_the_fallback_from_the_last_valid_state_until_a_fresh_one():
    core = accepted_core(state_timeout_s=0.5)
    last = nominal_sample(1.0, velocity_fps=CASE.velocity_fps - 1.0)
    core.on_state(last, wall_now_s=10.0)
    assert core.on_timer(10.4).command.source is CommandSource.OPTIMAL_PLAN
    update = core.on_timer(10.6)
    assert update.command.source is CommandSource.MAX_LD
    assert update.command.state_stamp_ns == last.stamp_ns
    assert update.events[0].text.startswith("state stale: no valid state for 0.60 s")
    core.on_timer(11.0)
    status = core.status()
    assert status.state_stale and status.counters.stale_states == 1  # one episode, counted once
    fresh = core.on_state(nominal_sample(1.1, velocity_fps=CASE.velocity_fps - 1.1), 11.1)
    assert fresh.command.source is CommandSource.OPTIMAL_PLAN
    assert "state fresh again" in fresh.events[0].text
    assert not core.status().state_stale


def test_invalid_states_alone_make_the_input_stale():
    core = accepted_core(state_timeout_s=0.5)
    core.on_state(nominal_sample(1.0), 0.0)
    core.on_state(nominal_sample(1.1, altitude_ft=-10.0), 0.4)
    assert core.on_timer(0.6).command.source is CommandSource.MAX_LD
    assert core.status().state_stale


# -- the worker: exceptions, overruns, cancellation -----------------------------------------------

def test_solver_exception_is_counted_and_the_fallback_keeps_flying():
    def raising(*_, **__):
        raise ZeroDivisionError("boom")

    core = GuidanceCore(settings(), raising)
    core.on_state(nominal_sample(), 0.0)
    run_until(core, event_containing("raised"), wall_s=0.1)
    status = core.status()
    assert status.counters.solve_exceptions == 1
    assert status.last_event == "solve from t = 0.00 s raised ZeroDivisionError: boom"
    assert core.on_state(nominal_sample(1.0), 0.2).command.source is CommandSource.MAX_LD


def test_solver_past_its_limit_is_cancelled_and_its_late_result_discarded():
    release = threading.Event()
    seen_cancel = []

    def deaf(energy_ft, state, final_energy_ft, options, warm_start, cancel, model=NOMINAL_MODEL):
        release.wait(10.0)
        seen_cancel.append(cancel.is_set())
        return profile_result(energy_ft, state, final_energy_ft, options)

    core = GuidanceCore(settings(solve_time_limit_s=2.0, replan_period_s=5.0, state_timeout_s=60.0), deaf)
    core.on_state(nominal_sample(0.0), 0.0)
    assert core.on_timer(2.9).events == ()  # within limit + grace
    update = core.on_timer(3.1)
    assert "still running after 3.10 s (limit 2 s): cancelled" in update.events[0].text
    assert core.status().counters.solve_timeouts == 1
    # Due again, but the thread has not ended: no second thread.
    waiting = core.on_state(nominal_sample(6.0, velocity_fps=1499.0), 3.2)
    assert "previous solve has not ended yet" in waiting.events[0].text
    release.set()
    late = run_until(core, event_containing("late result"), wall_s=3.3)
    assert late.new_plan is None and core.plan is None and seen_cancel == [True]
    assert core.status().counters.plans_accepted == 0
    # Free again: the next state starts a solve whose plan is accepted.
    core.on_state(nominal_sample(6.1, velocity_fps=1498.0), 3.4)
    assert run_until(core, new_plan, wall_s=3.5).new_plan.plan_id == 1


def test_worker_runs_one_solve_at_a_time_and_shutdown_cancels_it():
    started = threading.Event()

    def waits_for_cancel(request, cancel):
        started.set()
        cancel.wait(10.0)
        raise RuntimeError("cancelled")

    worker = SolveWorker(waits_for_cancel)
    request = SolveRequest(1, nominal_sample(), CASE.final_energy_ft, OptimizerOptions(), None, SolverFault.NONE)
    assert worker.start(request, 0.0)
    started.wait(5.0)
    assert not worker.start(request, 0.1)
    worker.shutdown(timeout_s=5.0)
    assert not worker.busy
    (outcome,) = worker.poll(0.2)
    assert outcome.kind is OutcomeKind.RAISED and outcome.error == "RuntimeError: cancelled"


def test_injected_raise_fault_raises_before_solving():
    request = SolveRequest(1, nominal_sample(), CASE.final_energy_ft, OptimizerOptions(), None, SolverFault.RAISE)
    solver = FakeSolver()
    with pytest.raises(InjectedSolverFault, match="solver_fault=raise"):
        run_solver(request, threading.Event(), solver)
    assert solver.calls == []


def test_injected_hang_fault_overruns_the_limit_ignoring_cancel():
    options = OptimizerOptions(time_limit_s=0.1)
    request = SolveRequest(1, nominal_sample(), CASE.final_energy_ft, options, None, SolverFault.HANG)
    cancel = threading.Event()
    cancel.set()
    solver = FakeSolver()
    started = time.monotonic()
    run_solver(request, cancel, solver)
    assert time.monotonic() - started >= guidance.HANG_FAULT_LIMITS * 0.1
    assert len(solver.calls) == 1 and solver.calls[0]["cancel"].is_set()


def test_core_with_raise_fault_counts_exceptions():
    core = GuidanceCore(settings(solver_fault="raise"), FakeSolver())
    core.on_state(nominal_sample(), 0.0)
    run_until(core, event_containing("InjectedSolverFault"), wall_s=0.1)
    assert core.status().counters.solve_exceptions == 1


def test_no_solve_is_started_with_too_little_energy_left():
    solver = FakeSolver()
    core = GuidanceCore(settings(), solver)
    final = default_settings().final_energy_ft
    # 500 ft of energy above the interface, at 539 ft/s.
    sample = nominal_sample(velocity_fps=539.0, altitude_ft=final + 500.0 - 539.0**2 / (2 * 32.174),
                            flight_path_angle_rad=-0.1)
    assert core.on_state(sample, 0.0).command.source is CommandSource.MAX_LD
    time.sleep(0.05)
    core.on_timer(0.1)
    assert solver.calls == []


def test_warm_up_runs_the_solver_once_on_a_state_above_the_interface():
    solver = FakeSolver()
    core = GuidanceCore(settings(interface_altitude_m=0.0, interface_velocity_mps=40.0), solver)
    core.warm_up()
    (call,) = solver.calls
    velocity_fps, gamma_rad = call["state"][:2]
    altitude_ft = call["energy_ft"] - velocity_fps**2 / (2 * 32.174)
    assert state_problem(VehicleSample(0, velocity_fps, gamma_rad, altitude_ft, 0.0, 0.0)) is None
    assert call["energy_ft"] == pytest.approx(core.settings.final_energy_ft + guidance.WARM_UP_SPAN_FT)
    assert core.status().counters == guidance.GuidanceCounters()


# Its plan check flies max L/D with the batched law predictor, predict._integrate: 33 s to compile
# on a quiet machine. CI once ran this test before `make build` compiled that kernel and timed it
# out at 120 s; the build compiles it now, and this limit is for a cold cache.
@pytest.mark.timeout(300)
def test_solves_and_their_plans_predict_with_what_the_state_stream_taught():
    """Only states reach the core; the second solve and its plan fly the learnt lift and drag factors."""
    from taem_sim.dispersions import Dispersions
    from taem_sim.stamps import stamp_ns
    from taem_sim.truth import TruthVehicle

    solver = FakeSolver()
    # Wide envelope, open loop: no drift or saturation replans, so the solves are at 0 and 20 s. The loop's
    # wall clock is sim time, 20 s in well under a second: a solve limit of 600 s keeps a first solve slow on a
    # loaded machine from being taken for a late one.
    core = GuidanceCore(settings(replan_period_s=20.0, state_timeout_s=60.0, tracking_frequency_rad_s=0.0,
                                 plan_envelope_velocity_mps=300.0, plan_envelope_flight_path_angle_rad=1.0,
                                 solve_time_limit_s=600.0), solver)
    vehicle = TruthVehicle(CASE, Dispersions(lift_scale=0.9, drag_scale=1.1))
    plans = []
    while vehicle.state.time_s < 20.05:
        s = vehicle.state
        if not plans and s.time_s >= 19.95:
            # The first solve's thread must have ended for the second to start at 20 s: 20 s of this loop
            # take well under a wall second, which a loaded machine's first solve and check can outlast.
            plans.append(run_until(core, new_plan, wall_s=s.time_s).new_plan)
        sample = VehicleSample(stamp_ns(s.time_s), s.velocity_fps, s.flight_path_angle_rad, s.altitude_ft, s.range_ft,
                               s.time_s, s.dynamic_pressure_psf, s.alpha_deg)
        update = core.on_state(sample, s.time_s)
        plans += [update.new_plan] if update.new_plan else []
        vehicle.command(update.command.alpha_deg)
        for _ in range(2):   # the simulator's 10 Hz states at its 0.05 s step
            vehicle.step()
    plans.append(run_until(core, new_plan, wall_s=30.0).new_plan)
    first, second = (call["model"] for call in solver.calls)
    assert first == NOMINAL_MODEL   # at the first state nothing is learnt yet
    assert second.lift_scale == pytest.approx(0.9, abs=0.01) and second.drag_scale == pytest.approx(1.1, abs=0.01)
    plan = plans[-1]
    assert plan.model == second
    nodes, deviations = plan.result.node_energies_ft, plan.result.deviations_deg
    anchor = plan.anchor
    flown = predict_profile(anchor.energy_ft, CASE.final_energy_ft, anchor.predictor_state, nodes, deviations,
                            model=second).final()
    assert plan.prediction.range_ft == pytest.approx(flown["range_ft"], rel=1e-9)
    assert plan.max_ld_range_ft == pytest.approx(flown["range_ft"], rel=1e-9)  # the fake plan is max L/D
