"""Receding-horizon guidance: every decision of the guidance node, without ROS.

The node (``guidance_node.py``) only translates messages; this module decides:

* which states to trust (``state_problem``): finite, inside the model's flight envelope;
* when to plan: from the first valid state, then every ``replan_period_s`` of sim time, once
  the energy to go has halved since the last solve (ENERGY_TO_GO_REPLAN_FRACTION: fresh plans
  toward the interface), and at once when the active plan is dropped; a solve runs in a worker (``SolveWorker``'s thread, or the
  process of ``solve_process.SolveProcess`` in the node: one at a time, a cancel, a wall-clock
  watchdog, late results discarded), warm-started from the last good plan, so the command path
  never waits for the optimizer;
* which plans to fly (``make_plan``, ``plan_problem``): converged, finite, predicting from the
  state where the vehicle is when the result arrives at least the max-L/D range from there, not
  older than ``plan_max_age_s``, and only while the vehicle stays inside the plan's envelope
  (energy within its node span, velocity and flight-path angle within limits of that prediction
  at the current energy); the check (``check_plan``, a few ms of prediction) runs in the solve
  process when there is one, and its plan flies from the call that collects it;
* which law commands (``GuidanceCore.command_for``): the plan, its profile alpha*(Mach) + dalpha(e)
  (``predict.profile_law``) with the tracking feedback of ``tracking`` on the velocity and
  flight-path-angle errors from the plan's prediction at the same energy, or else the fallback law
  (max L/D, the CDPQEG feedback law of ``laws``, or a trained feedback law of ``trained_law``),
  always finite and limited to [-6, 21] deg; from the last valid state when the newest one is
  invalid or the state input has gone stale (no valid state for ``state_timeout_s`` of wall time);
* how a plan survives drift: beyond REPLAN_ENVELOPE_FRACTION of its envelope a new solve starts at
  once while the plan keeps flying, tracked; it is dropped only outside the envelope itself or when
  its tracking correction has stayed saturated for MAX_SATURATED_S (it cannot recover), and never
  within MIN_PLANNING_SPAN_FT of the interface or the terminal correction's span (``in_terminal_span``),
  where no solve starts while a plan flies;
* how the interface state is met in its last seconds (state mode, within ``terminal_span_m``): the
  plan's profile with the offset of ``terminal``, moved at every command toward the interface
  velocity predicted from the state with the current estimate, instead of the tracking feedback;
* what the vehicle is: ``estimate.ModelEstimator`` learns lift, drag and density factors and the
  wind from every valid state (published with the status); each solve, and the plan made of it
  (acceptance, max-L/D comparison, tracking reference), predicts with the estimate's model as it
  was when the solve was requested (``SolveRequest.model``);
* what the interface is (``interface_mode``): its energy only (the thesis's problem) or its state,
  altitude and velocity met at its energy (a terminal altitude constraint of every plan), in a
  flight-path-angle window (STATE_FLIGHT_PATH_ANGLE_DEG +- STATE_FLIGHT_PATH_ANGLE_WINDOW_DEG
  unless the parameters give another).

Wall time (staleness, solve limits) is passed in by the caller as ``time.monotonic()`` seconds;
sim time comes from the states' stamps. Units: ft, ft/s, rad, deg for alpha (as the flight
model); the ROS parameters are SI and are converted in ``GuidanceSettings.from_parameters``.
"""

import math
import os
import queue
import threading
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace
from enum import Enum, IntEnum
from typing import Protocol

import numpy as np

from taem_guidance.estimate import ModelEstimate, ModelEstimator, StateMeasurement
from taem_guidance.laws import DEFAULT_LAMBDA_CL_PER_S, QegMode, max_ld_alpha_point_deg, qeg_alpha_command_point
from taem_guidance.optimize import (
    OptimizationResult, OptimizationStatus, OptimizerOptions, TerminalConstraints, optimize_range,
)
from taem_guidance.predict import (
    NOMINAL_MODEL, PredictionModel, interpolated_state, predict_profile, profile_alpha_point,
)
from taem_guidance.terminal import DEFAULT_TERMINAL_SPAN_FT, TerminalCorrection, terminal_correction
from taem_guidance.tracking import (
    DEFAULT_TRACKING_FREQUENCY_RAD_S, tracking_correction_deg, tracking_gains,
)
from taem_guidance.trained_law import TrainedLaw, load_law, shipped_law_path
from taem_sim.aero import limit_alpha_deg
from taem_sim.case import ALTITUDE_RANGE_FT, FLIGHT_PATH_ANGLE_RANGE_DEG, VELOCITY_RANGE_FPS
from taem_sim.constants import (
    DEG_TO_RAD, FT_TO_M, GRAVITY_FPS2, INTERFACE_ALTITUDE_FT, INTERFACE_VELOCITY_FPS, M_TO_FT, RAD_TO_DEG,
)
from taem_sim.dynamics import energy_height_ft, flight_condition_point
from taem_sim.parameters import ParameterSpec, parameter_problems
from taem_sim.stamps import seconds

# A plan needs some energy left to shape: below this span above the interface the optimizer has
# too little trajectory to work with (two predictor steps), and the fallback finishes the glide.
MIN_PLANNING_SPAN_FT = 1000.0
# The watchdog gives the optimizer this long beyond its own time limit (it checks the limit only
# between trajectory batches) before it cancels the solve and discards whatever comes later.
WATCHDOG_GRACE_S = 1.0
# The injected "hang" fault sleeps this many solve time limits, ignoring the cancel event.
HANG_FAULT_LIMITS = 3.0
# The made-up state of ``GuidanceCore.warm_up``: subsonic, WARM_UP_SPAN_FT above the interface
# energy (valid for any interface), and a time limit that a cold numba compile fits in.
WARM_UP_VELOCITY_FPS = 500.0
WARM_UP_FLIGHT_PATH_ANGLE_RAD = -0.1
WARM_UP_SPAN_FT = 10000.0
WARM_UP_TIME_LIMIT_S = 600.0
# A plan must predict at least the max-L/D range from the same state (on the same energy grid),
# less this round-off margin.
RANGE_MARGIN_FT = 1.0
# Beyond this fraction of its envelope a plan is drifting: a new solve starts at once, the plan
# keeps flying (tracked) until it arrives.
REPLAN_ENVELOPE_FRACTION = 0.5
# A plan whose tracking correction stays at its limit this long (sim time) cannot recover: dropped.
MAX_SATURATED_S = 10.0
# A plan flies from energies up to this far above its top node (the profile holds its first node's
# value there): in a wind shear the energy height can rise while a solve runs (18 ft in a 0.5 s
# latency in a campaign flight), and the plan of a state just below would be thrown away.
PLAN_TOP_MARGIN_FT = 200.0
# Toward the interface a solve is also due once the energy to go has fallen to this fraction of
# what it was at the last solve: a plan's errors (the alpha lag, unlearnt wind) grow over the
# terminal push-over, and a fresh plan from nearer the interface meets its state more closely.
ENERGY_TO_GO_REPLAN_FRACTION = 0.5
# The state mode hands over in a flight-path-angle window unless told otherwise. At the interface
# energy the altitude miss is the unforeseen energy error over dE/dh = (D/W) / |sin gamma|: the
# steeper the last seconds, the more the local wind's departure from the estimate (its shear takes
# energy) moves the hand-over. With gamma free the range-optimal plans dive in at -31 deg (the
# median of 500 dispersed flights); windows of -15 +- 5, -10 +- 5 and -8 +- 3 deg with the terminal
# correction meet the interface state in 92, 97.7 and 99.3 % of dispersed flights
# (bench/results/terminal_correction.md, README "Robust guidance"), for 0.2 % of median range gain.
STATE_FLIGHT_PATH_ANGLE_DEG = -8.0
STATE_FLIGHT_PATH_ANGLE_WINDOW_DEG = 3.0
# The interface reserve (state mode): each plan aims at the interface energy faster, and so lower,
# than the interface state by this many times the wind's scatter about its estimated line (the
# wind-profile error the line cannot follow, ``ModelEstimate.wind_scatter_fps``). A tailwind
# rising over the last few hundred feet of descent takes airspeed, and so energy, at once: the
# interface energy comes early, high and slow, and a dive cannot give the speed back in the seconds
# left, while a surplus is within the terminal correction's authority (it flares it away). 3
# scatters (20-50 ft/s in the gustiest air, ~0 in calm air), with no solve in the terminal span,
# met the interface state in 7 of the 10 dispersed flights of 500 that missed it without them, for
# 0.06 % of median range gain (README "Robust guidance").
DEFAULT_INTERFACE_RESERVE_PER_WIND_SCATTER = 3.0
# Whatever the scatter, a plan aims at most this much faster than the interface (a young or
# disturbed wind fit must not send a plan far below it).
MAX_INTERFACE_RESERVE_FPS = 60.0
_CDPQEG = int(QegMode.CDPQEG)


class CommandSource(IntEnum):
    """Which law produced a command; the values are AlphaCommand.SOURCE_*."""

    OPTIMAL_PLAN = 0
    MAX_LD = 1
    CDPQEG = 2
    CVQEG = 3
    TRAINED = 4


class FallbackLaw(Enum):
    """The law flown when no usable plan exists (parameter ``fallback_law``)."""

    MAX_LD = "max_ld"
    CDPQEG = "cdpqeg"
    TRAINED = "trained"  # the law of parameter trained_law_file (taem_guidance.trained_law)

    @property
    def source(self) -> CommandSource:
        return CommandSource[self.name]


class InterfaceMode(Enum):
    """What every plan must meet at the A&L interface (parameter ``interface_mode``)."""

    ENERGY = "energy"   # its energy height only: the thesis's problem (the results table)
    STATE = "state"     # its altitude and velocity at its energy (a terminal altitude constraint)


class SolverFault(Enum):
    """Fault injection for tests (parameter ``solver_fault``); NONE in flight."""

    NONE = "none"
    RAISE = "raise"   # the solver raises InjectedSolverFault
    HANG = "hang"     # the solver ignores cancel and runs HANG_FAULT_LIMITS time limits before solving


class SolveWorkerKind(Enum):
    """Where guidance_node runs its solves (parameter ``solve_worker``)."""

    PROCESS = "process"   # taem_guidance.solve_process.SolveProcess: the solve never delays a command
    THREAD = "thread"     # SolveWorker: the solve shares the GIL with the command callbacks


class InjectedSolverFault(RuntimeError):
    """Raised by the solver when ``solver_fault`` is ``raise``."""


class SettingsError(ValueError):
    """A parameter value that is not allowed; the message names the parameter and what is allowed."""


# -- parameters -------------------------------------------------------------------------------

PARAMETERS: tuple[ParameterSpec, ...] = (
    ParameterSpec("replan_period_s", 60.0, "s", "sim time between solves (the first starts at the first valid state)",
                  1.0, 3600.0),
    ParameterSpec("control_rate_hz", 10.0, "Hz", "rate of the steady-clock command timer (commands keep flowing "
                  "when sim time stops); every fresh state is also answered at once", 1.0, 100.0),
    ParameterSpec("node_count", 17, "", "alpha-deviation nodes of each plan, evenly spaced in energy height", 2, 65),
    ParameterSpec("solve_time_limit_s", 10.0, "s", "wall-clock limit of one solve; the watchdog cancels it "
                  f"{WATCHDOG_GRACE_S:g} s later and discards a late result", 0.1, 600.0),
    ParameterSpec("max_iterations", 200, "", "SLSQP iteration limit of one solve", 1, 10000),
    ParameterSpec("fallback_law", FallbackLaw.TRAINED.value, "", "law flown without a usable plan: max_ld (alpha of "
                  "maximum L/D), cdpqeg (constant-dynamic-pressure QEG feedback law) or trained (the feedback law "
                  "of trained_law_file)", choices=tuple(law.value for law in FallbackLaw)),
    ParameterSpec("trained_law_file", "", "", "JSON file of the trained fallback law (taem law train); empty: the "
                  "shipped law, config/trained_law.json as installed in share/taem_guidance/config/",
                  any_text=True),
    ParameterSpec("lambda_cl_per_s", DEFAULT_LAMBDA_CL_PER_S, "1/s", "closed-loop pole of the CDPQEG fallback's "
                  "flight-path-angle feedback (must be negative: stable)", -10.0, -1e-4),
    ParameterSpec("state_timeout_s", 1.0, "s", "wall time without a valid state after which the state is stale "
                  "(then the fallback law flies from the last valid state)", 0.05, 60.0),
    ParameterSpec("interface_velocity_mps", INTERFACE_VELOCITY_FPS * FT_TO_M, "m/s",
                  "velocity of the A&L interface (with its altitude, the final energy height of every plan)",
                  VELOCITY_RANGE_FPS[0] * FT_TO_M, VELOCITY_RANGE_FPS[1] * FT_TO_M, read_only=True),
    ParameterSpec("interface_altitude_m", INTERFACE_ALTITUDE_FT * FT_TO_M, "m", "altitude of the A&L interface",
                  ALTITUDE_RANGE_FT[0] * FT_TO_M, ALTITUDE_RANGE_FT[1] * FT_TO_M, read_only=True),
    ParameterSpec("interface_flight_path_angle_rad", math.nan, "rad", "flight-path angle every plan must reach at "
                  "the interface energy (a terminal constraint of the optimizer); NaN: the mode's, free in energy "
                  "mode (the thesis's problem, whose range-optimal plans push alpha down in their last node interval "
                  f"and so dive into the interface), {STATE_FLIGHT_PATH_ANGLE_DEG:g} deg in state mode", -1.5, 0.5,
                  read_only=True, nan_means="the mode's"),
    ParameterSpec("interface_flight_path_angle_tolerance_rad", math.nan, "rad", "half-width of a window about the "
                  "terminal flight-path angle (inequality constraints); 0: an equality; NaN: the mode's, "
                  f"{STATE_FLIGHT_PATH_ANGLE_WINDOW_DEG:g} deg about state mode's own angle, else 0", 0.0, 0.5,
                  read_only=True, nan_means="the mode's"),
    ParameterSpec("interface_mode", InterfaceMode.STATE.value, "", "what every plan meets at the A&L interface: "
                  "energy (its energy height only, the thesis's problem) or state (its altitude and velocity, met "
                  "at its energy)", choices=tuple(mode.value for mode in InterfaceMode), read_only=True),
    ParameterSpec("tracking_frequency_rad_s", DEFAULT_TRACKING_FREQUENCY_RAD_S, "rad/s", "natural frequency of the "
                  "plan's tracking feedback on the velocity and flight-path-angle errors at the same energy "
                  "(damping 0.7, gains placed at every command); 0: the plan flies open loop, as in the thesis",
                  0.0, 2.0),
    ParameterSpec("terminal_span_m", DEFAULT_TERMINAL_SPAN_FT * FT_TO_M, "m", "energy-height span above the "
                  "interface within which, in state mode, the plan's profile flies with the terminal correction "
                  "(taem_guidance.terminal: a constant alpha offset moved at every command toward the interface "
                  "velocity predicted at its energy) instead of its tracking feedback, and is no longer dropped; "
                  "0: tracked to the interface", 0.0, 10000.0),
    ParameterSpec("interface_reserve_per_wind_scatter", DEFAULT_INTERFACE_RESERVE_PER_WIND_SCATTER, "",
                  "in state mode, how many times the wind's estimated scatter about its fitted line each plan aims "
                  "faster (and so lower) at the interface energy than the interface state, at most "
                  f"{MAX_INTERFACE_RESERVE_FPS * FT_TO_M:.1f} m/s: a reserve against the wind of the last seconds "
                  "that the terminal correction flares away; 0: plans aim at the interface state", 0.0, 10.0),
    ParameterSpec("plan_max_age_s", 180.0, "s", "sim time after the plan's state beyond which a plan is dropped",
                  1.0, 3600.0),
    ParameterSpec("plan_envelope_velocity_mps", 30.0, "m/s", "largest |V - V_plan(e)| (the plan's predicted "
                  "velocity at the current energy) before the plan is dropped; beyond "
                  f"{REPLAN_ENVELOPE_FRACTION:g} of it a new solve starts while the plan keeps flying", 0.1, 300.0),
    ParameterSpec("plan_envelope_flight_path_angle_rad", 0.1, "rad", "largest |gamma - gamma_plan(e)| before the "
                  f"plan is dropped; beyond {REPLAN_ENVELOPE_FRACTION:g} of it a new solve starts", 1e-3, 1.0),
    ParameterSpec("solver_fault", SolverFault.NONE.value, "", "FAULT INJECTION FOR TESTS ONLY: none (flight), raise "
                  "(every solve raises), hang (every solve ignores cancel and overruns its time limit "
                  f"{HANG_FAULT_LIMITS:g}-fold)", choices=tuple(fault.value for fault in SolverFault)),
    ParameterSpec("solve_worker", SolveWorkerKind.PROCESS.value, "", "where solves run: process (a worker process of "
                  "its own, restarted if it dies or hangs, so that a solve never delays a command) or thread (in the "
                  "node's process, sharing the GIL with the command callbacks; the baseline of "
                  "bench/command_latency.py)", choices=tuple(kind.value for kind in SolveWorkerKind), read_only=True),
    ParameterSpec("solve_cpu", -1, "", "CPU the solve process runs on (solve_worker process), a core of its own "
                  "when the other processes are kept off it (e.g. taskset): then a solve takes no CPU from the "
                  "commands; -1: any CPU", -1, 1023, read_only=True),
)
PARAMETER_DEFAULTS: dict[str, object] = {spec.name: spec.default for spec in PARAMETERS}


@dataclass(frozen=True)
class GuidanceSettings:
    """Validated settings of the guidance core, in the flight model's units."""

    replan_period_s: float
    control_rate_hz: float
    node_count: int
    solve_time_limit_s: float
    max_iterations: int
    fallback_law: FallbackLaw
    trained_law: TrainedLaw | None  # loaded from trained_law_file when given
    lambda_cl_per_s: float
    state_timeout_s: float
    final_energy_ft: float
    final_altitude_ft: float
    # The parameters' values: NaN is the interface mode's own (``flight_path_angle_target``), so that
    # settings with another mode (``dataclasses.replace``) get that mode's.
    final_flight_path_angle_rad: float
    final_flight_path_angle_tolerance_rad: float
    interface_mode: InterfaceMode
    tracking_frequency_rad_s: float
    terminal_span_ft: float
    interface_reserve_per_wind_scatter: float
    plan_max_age_s: float
    plan_envelope_velocity_fps: float
    plan_envelope_flight_path_angle_rad: float
    solver_fault: SolverFault
    solve_worker: SolveWorkerKind = SolveWorkerKind.PROCESS
    solve_cpu: int = -1  # -1: any

    @classmethod
    def from_parameters(cls, values: Mapping[str, object]) -> "GuidanceSettings":
        """Settings from ROS parameter values (SI, names of ``PARAMETERS``); SettingsError lists every problem."""
        problems = parameter_problems(PARAMETERS, values)
        if problems:
            raise SettingsError("; ".join(problems))
        velocity_fps = float(values["interface_velocity_mps"]) * M_TO_FT
        altitude_ft = float(values["interface_altitude_m"]) * M_TO_FT
        fallback_law = FallbackLaw(values["fallback_law"])
        # Any CPU of the machine: the node itself may be kept off the solve's CPU (taskset).
        if int(values["solve_cpu"]) >= os.cpu_count():
            raise SettingsError(f"solve_cpu = {values['solve_cpu']} is not a CPU of this machine; choose -1 (any) "
                                f"or 0 .. {os.cpu_count() - 1}")
        trained_law = None
        if values["trained_law_file"] or fallback_law is FallbackLaw.TRAINED:
            try:
                trained_law = load_law(str(values["trained_law_file"]) or shipped_law_path())
            except ValueError as error:
                raise SettingsError(f"trained_law_file: {error}") from None
        return cls(
            replan_period_s=float(values["replan_period_s"]),
            control_rate_hz=float(values["control_rate_hz"]),
            node_count=int(values["node_count"]),
            solve_time_limit_s=float(values["solve_time_limit_s"]),
            max_iterations=int(values["max_iterations"]),
            fallback_law=fallback_law,
            trained_law=trained_law,
            lambda_cl_per_s=float(values["lambda_cl_per_s"]),
            state_timeout_s=float(values["state_timeout_s"]),
            final_energy_ft=float(energy_height_ft(velocity_fps, altitude_ft)),
            final_altitude_ft=altitude_ft,
            final_flight_path_angle_rad=float(values["interface_flight_path_angle_rad"]),
            final_flight_path_angle_tolerance_rad=float(values["interface_flight_path_angle_tolerance_rad"]),
            interface_mode=InterfaceMode(values["interface_mode"]),
            tracking_frequency_rad_s=float(values["tracking_frequency_rad_s"]),
            terminal_span_ft=float(values["terminal_span_m"]) * M_TO_FT,
            interface_reserve_per_wind_scatter=float(values["interface_reserve_per_wind_scatter"]),
            plan_max_age_s=float(values["plan_max_age_s"]),
            plan_envelope_velocity_fps=float(values["plan_envelope_velocity_mps"]) * M_TO_FT,
            plan_envelope_flight_path_angle_rad=float(values["plan_envelope_flight_path_angle_rad"]),
            solver_fault=SolverFault(values["solver_fault"]),
            solve_worker=SolveWorkerKind(values["solve_worker"]),
            solve_cpu=int(values["solve_cpu"]),
        )

    @property
    def final_velocity_fps(self) -> float:
        """The interface velocity (ft/s), from its energy height and altitude."""
        return math.sqrt(2.0 * GRAVITY_FPS2 * (self.final_energy_ft - self.final_altitude_ft))

    @property
    def terminal_correction_span_ft(self) -> float:
        """Span above the interface energy flown with the terminal correction: ``terminal_span_ft`` in
        state mode, none in energy mode (the thesis's problem has no interface state to correct toward)."""
        return self.terminal_span_ft if self.interface_mode is InterfaceMode.STATE else 0.0

    @property
    def flight_path_angle_target(self) -> tuple[float, float]:
        """(terminal flight-path angle, window half-width), rad, NaN resolved to the interface mode's:
        STATE_FLIGHT_PATH_ANGLE_DEG +- STATE_FLIGHT_PATH_ANGLE_WINDOW_DEG in state mode, a free angle
        in energy mode; a given angle alone is an equality."""
        angle_rad, tolerance_rad = self.final_flight_path_angle_rad, self.final_flight_path_angle_tolerance_rad
        default_tolerance_rad = 0.0
        if math.isnan(angle_rad) and self.interface_mode is InterfaceMode.STATE:
            angle_rad = STATE_FLIGHT_PATH_ANGLE_DEG * DEG_TO_RAD
            default_tolerance_rad = STATE_FLIGHT_PATH_ANGLE_WINDOW_DEG * DEG_TO_RAD
        return angle_rad, default_tolerance_rad if math.isnan(tolerance_rad) else tolerance_rad

    @property
    def optimizer_options(self) -> OptimizerOptions:
        terminal = None
        angle_rad, tolerance_rad = self.flight_path_angle_target
        gamma_deg = None if math.isnan(angle_rad) else angle_rad * RAD_TO_DEG
        altitude_ft = self.final_altitude_ft if self.interface_mode is InterfaceMode.STATE else None
        if gamma_deg is not None or altitude_ft is not None:
            terminal = TerminalConstraints(altitude_ft=altitude_ft, flight_path_angle_deg=gamma_deg,
                                           flight_path_angle_tolerance_deg=tolerance_rad * RAD_TO_DEG)
        return OptimizerOptions(node_count=self.node_count, max_iterations=self.max_iterations,
                                time_limit_s=self.solve_time_limit_s, terminal=terminal)

    def interface_reserve_fps(self, estimate: ModelEstimate) -> float:
        """How much faster than the interface velocity a plan solved with ``estimate`` aims (ft/s): the
        interface reserve of the wind's scatter in state mode, none in energy mode."""
        scatter_fps = estimate.wind_scatter_fps
        if self.interface_mode is not InterfaceMode.STATE or not math.isfinite(scatter_fps):
            return 0.0
        return min(self.interface_reserve_per_wind_scatter * max(scatter_fps, 0.0), MAX_INTERFACE_RESERVE_FPS)

    def plan_options(self, estimate: ModelEstimate, sample: "VehicleSample") -> OptimizerOptions:
        """``optimizer_options`` for a plan solved with ``estimate`` from ``sample``: the terminal
        altitude lowered to where the interface energy holds the interface reserve's extra
        speed, but not within the terminal correction's span, where the correction spends the reserve
        and aims at the interface state itself (a plan solved there, when none flies, aims at it too:
        the reserve's lower target is then mostly out of reach, and the solve fails)."""
        options = self.optimizer_options
        reserve_fps = self.interface_reserve_fps(estimate)
        if (reserve_fps == 0.0 or options.terminal is None or options.terminal.altitude_ft is None
                or in_terminal_correction(sample, self)):
            return options
        velocity_fps = self.final_velocity_fps + reserve_fps
        altitude_ft = max(self.final_energy_ft - velocity_fps ** 2 / (2.0 * GRAVITY_FPS2), 0.0)
        return replace(options, terminal=replace(options.terminal, altitude_ft=altitude_ft))


def default_settings() -> GuidanceSettings:
    return GuidanceSettings.from_parameters(PARAMETER_DEFAULTS)


# -- states -----------------------------------------------------------------------------------

@dataclass(frozen=True)
class VehicleSample:
    """One received vehicle state in the flight model's units; ``stamp_ns`` is its sim-time stamp."""

    stamp_ns: int
    velocity_fps: float
    flight_path_angle_rad: float
    altitude_ft: float
    range_ft: float
    time_s: float
    # What the estimator needs besides (NaN when unknown: then only the wind is learnt).
    dynamic_pressure_psf: float = math.nan
    alpha_deg: float = math.nan   # flown

    @property
    def measurement(self) -> StateMeasurement:
        return StateMeasurement(self.stamp_s, self.velocity_fps, self.flight_path_angle_rad, self.altitude_ft,
                                self.range_ft, self.dynamic_pressure_psf, self.alpha_deg)

    @property
    def stamp_s(self) -> float:
        return seconds(self.stamp_ns)

    @property
    def energy_ft(self) -> float:
        # energy_height_ft's arithmetic, in Python: a compiled call costs more than it does.
        return self.altitude_ft + self.velocity_fps * self.velocity_fps / (2.0 * GRAVITY_FPS2)

    @property
    def mach(self) -> float:
        return flight_condition_point(self.velocity_fps, self.altitude_ft)[0]

    @property
    def predictor_state(self) -> np.ndarray:
        """(V ft/s, gamma rad, range ft, time s), the state vector of ``predict``/``optimize``."""
        return np.array([self.velocity_fps, self.flight_path_angle_rad, self.range_ft, self.time_s])


def state_problem(sample: VehicleSample) -> str | None:
    """Why a state must not be flown from (not finite, outside the model's envelope), or None."""
    values = {"velocity": sample.velocity_fps, "flight-path angle": sample.flight_path_angle_rad,
              "altitude": sample.altitude_ft, "downrange": sample.range_ft, "time since start": sample.time_s}
    bad = [name for name, value in values.items() if not math.isfinite(value)]
    if bad:
        return f"not finite: {', '.join(bad)}"
    limits = (("velocity", sample.velocity_fps, VELOCITY_RANGE_FPS, "ft/s"),
              ("altitude", sample.altitude_ft, ALTITUDE_RANGE_FT, "ft"),
              ("flight-path angle", sample.flight_path_angle_rad / DEG_TO_RAD, FLIGHT_PATH_ANGLE_RANGE_DEG, "deg"))
    for name, value, (low, high), unit in limits:
        if not low <= value <= high:
            return f"{name} {value:.6g} {unit} outside [{low:g}, {high:g}] {unit}"
    return None


# -- laws -------------------------------------------------------------------------------------

def fallback_alpha_deg(law: FallbackLaw, sample: VehicleSample, lambda_cl_per_s: float,
                       trained_law: TrainedLaw | None = None) -> float:
    """Angle of attack (deg) of the fallback ``law`` at ``sample`` (a valid state); TRAINED flies ``trained_law``."""
    if law is FallbackLaw.TRAINED:
        return trained_law.alpha_deg(sample.velocity_fps, sample.flight_path_angle_rad, sample.altitude_ft)
    if law is FallbackLaw.CDPQEG:
        return qeg_alpha_command_point(_CDPQEG, sample.velocity_fps, sample.flight_path_angle_rad, sample.altitude_ft,
                                       lambda_cl_per_s, True)
    return max_ld_alpha_point_deg(sample.velocity_fps, sample.altitude_ft)


# -- plans ------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Prediction:
    """A profile flown by the onboard predictor from one state down to the interface energy:
    V and gamma over ascending energy height, and the final state."""

    energy_ft: np.ndarray
    velocity_fps: np.ndarray
    flight_path_angle_rad: np.ndarray
    range_ft: float
    final_velocity_fps: float
    final_altitude_ft: float
    final_flight_path_angle_rad: float
    flight_time_s: float

    @property
    def finite(self) -> bool:
        return bool(np.all(np.isfinite(self.velocity_fps)) and np.all(np.isfinite(self.flight_path_angle_rad))
                    and math.isfinite(self.range_ft) and math.isfinite(self.flight_time_s))


def predict_from(sample: VehicleSample, final_energy_ft: float, node_energies_ft: np.ndarray,
                 deviations_deg: np.ndarray, model: PredictionModel = NOMINAL_MODEL) -> Prediction:
    """Fly the profile (``predict.predict_profile``) from ``sample`` to ``final_energy_ft`` with ``model``."""
    flown = predict_profile(sample.energy_ft, final_energy_ft, sample.predictor_state, node_energies_ft,
                            deviations_deg, model=model)
    final = flown.final()
    return Prediction(flown.energy_height_ft[::-1].copy(), flown.velocity_fps[::-1, 0].copy(),
                      flown.flight_path_angle_rad[::-1, 0].copy(), final["range_ft"], final["velocity_fps"],
                      final["altitude_ft"], final["flight_path_angle_rad"], final["time_s"])


def max_ld_range_ft(sample: VehicleSample, final_energy_ft: float, node_energies_ft: np.ndarray,
                    model: PredictionModel = NOMINAL_MODEL) -> float:
    """Range (ft) of max L/D (zero deviations) flown from ``sample`` with ``model``, on the energy grid
    of the profile with ``node_energies_ft`` (so that the two differ by the profile, not by the grid)."""
    return predict_from(sample, final_energy_ft, node_energies_ft, np.zeros(node_energies_ft.size),
                        model).range_ft


def profile_alpha_deg(sample: VehicleSample, node_energies_ft: np.ndarray, deviations_deg: np.ndarray) -> float:
    """alpha*(Mach) + dalpha(e) (deg) of a profile at ``sample`` (``predict.profile_law``)."""
    return profile_alpha_point(sample.energy_ft, sample.mach, deviations_deg, node_energies_ft)


class PlanRejected(ValueError):
    """A finished solve that is not a plan to fly; the message says why."""


@dataclass(frozen=True)
class Plan:
    """An accepted solve: the optimizer's profile, solved from ``state``, with its prediction
    re-anchored at ``anchor``, the last valid state when the solve's result arrived.

    Sim time passes while a solve runs (a lot of it in a faster-than-real-time lockstep), so the
    vehicle is no longer where the solve started; the plan is a profile in energy height and is
    flown from wherever the vehicle is, so its expected trajectory, the reference of the envelope
    check and of the tracking, and its comparison with max L/D are those from the anchor, all
    predicted with ``model``, the one the solve optimized with.
    """

    plan_id: int
    state: VehicleSample
    result: OptimizationResult
    anchor: VehicleSample
    prediction: Prediction
    max_ld_range_ft: float
    model: PredictionModel = NOMINAL_MODEL

    def alpha_deg(self, sample: VehicleSample) -> float:
        """alpha*(Mach) + dalpha(e) of the plan's profile at ``sample`` (open loop)."""
        return profile_alpha_deg(sample, self.result.node_energies_ft, self.result.deviations_deg)

    def predicted_at(self, energy_ft: float) -> tuple[float, float]:
        """The plan's predicted (V ft/s, gamma rad) at ``energy_ft``."""
        p = self.prediction
        return interpolated_state(energy_ft, p.energy_ft, p.velocity_fps, p.flight_path_angle_rad)

    def tracked(self, sample: VehicleSample, frequency_rad_s: float) -> "TrackedCommand":
        """The plan flown closed loop at ``sample`` (``tracking``): the profile's alpha at the predicted
        state of the same energy, corrected by the feedback on the errors from that state."""
        energy = sample.energy_ft
        velocity_fps, gamma_rad = self.predicted_at(energy)
        velocity_error, gamma_error = sample.velocity_fps - velocity_fps, sample.flight_path_angle_rad - gamma_rad
        if frequency_rad_s <= 0.0:
            return TrackedCommand(self.alpha_deg(sample), False, velocity_error, gamma_error)
        # (Built directly: dataclasses.replace costs several times more, at every command.)
        reference = VehicleSample(sample.stamp_ns, velocity_fps, gamma_rad,
                                  energy - velocity_fps ** 2 / (2.0 * GRAVITY_FPS2), sample.range_ft, sample.time_s)
        alpha = self.alpha_deg(reference)
        gains = tracking_gains(energy, velocity_fps, gamma_rad, alpha, frequency_rad_s)
        correction, saturated = tracking_correction_deg(gains, velocity_error, gamma_error)
        return TrackedCommand(alpha + correction, saturated, velocity_error, gamma_error)


@dataclass(frozen=True)
class TrackedCommand:
    """A plan's command at a state: alpha (deg, before the limits), whether the tracking correction is at
    its limit, and the errors it corrects (V - V_plan ft/s, gamma - gamma_plan rad at the same energy)."""

    alpha_deg: float
    saturated: bool
    velocity_error_fps: float
    flight_path_angle_error_rad: float


def make_plan(plan_id: int, state: VehicleSample, result: OptimizationResult, anchor: VehicleSample,
              final_energy_ft: float, beat_max_ld: bool = True, model: PredictionModel = NOMINAL_MODEL) -> Plan:
    """The plan of a solve from ``state``, anchored at ``anchor`` and predicted with ``model`` (the
    solve's); PlanRejected says why there is none.

    A plan must have converged, be finite, still span the anchor's energy, and (``beat_max_ld``,
    the energy mode's test) predict from the anchor at least the range that max L/D would reach
    from there. A plan meeting the interface state need not: max L/D does not meet it.
    """
    if result.status != OptimizationStatus.CONVERGED:
        raise PlanRejected(f"solve ended {result.status.name}: {result.message}")
    if not (np.all(np.isfinite(result.deviations_deg)) and np.all(np.isfinite(result.node_energies_ft))):
        raise PlanRejected("converged plan has non-finite node values")
    nodes = result.node_energies_ft
    if not final_energy_ft < anchor.energy_ft <= nodes[-1] + PLAN_TOP_MARGIN_FT:
        raise PlanRejected(f"the vehicle's energy height {anchor.energy_ft * FT_TO_M:.1f} m is outside the plan's "
                           f"span ({final_energy_ft * FT_TO_M:.1f}, {nodes[-1] * FT_TO_M:.1f}] m (+ "
                           f"{PLAN_TOP_MARGIN_FT * FT_TO_M:.0f} m)")
    prediction = predict_from(anchor, final_energy_ft, nodes, result.deviations_deg, model)
    if not prediction.finite:
        raise PlanRejected("the plan's prediction from the current state is not finite")
    max_ld_ft = max_ld_range_ft(anchor, final_energy_ft, nodes, model)
    if beat_max_ld and prediction.range_ft < max_ld_ft - RANGE_MARGIN_FT:
        raise PlanRejected(f"from t = {anchor.stamp_s:.2f} s the plan predicts {prediction.range_ft * FT_TO_M:.0f} m, "
                           f"less than max L/D ({max_ld_ft * FT_TO_M:.0f} m)")
    return Plan(plan_id, state, result, anchor, prediction, max_ld_ft, model)


def in_terminal_correction(sample: VehicleSample, settings: GuidanceSettings) -> bool:
    """Within the terminal correction's span of the interface energy (``terminal``; state mode only)."""
    return sample.energy_ft - settings.final_energy_ft < settings.terminal_correction_span_ft


def in_terminal_span(sample: VehicleSample, settings: GuidanceSettings) -> bool:
    """Within MIN_PLANNING_SPAN_FT of the interface energy, where no new solve starts, or within the
    terminal correction's span, where the plan's profile is flown toward the interface state from
    wherever the vehicle is: the plan flies on to the interface however far it has drifted (the
    fallback laws do not aim at the interface state; a command that is not finite still falls
    back). A plan accepted here still replaces it."""
    return (sample.energy_ft - settings.final_energy_ft < MIN_PLANNING_SPAN_FT
            or in_terminal_correction(sample, settings))


def plan_problem(plan: Plan, sample: VehicleSample, settings: GuidanceSettings) -> str | None:
    """Why ``plan`` must not command at ``sample``: too old, or the state is outside its envelope
    (neither in the terminal span: ``in_terminal_span``)."""
    top_ft = plan.result.node_energies_ft[-1]
    energy = sample.energy_ft
    if energy > top_ft + PLAN_TOP_MARGIN_FT:
        return (f"energy height {energy * FT_TO_M:.1f} m above plan {plan.plan_id}'s span "
                f"(top node {top_ft * FT_TO_M:.1f} m)")
    if in_terminal_span(sample, settings):
        return None
    age_s = sample.stamp_s - plan.state.stamp_s
    if age_s > settings.plan_max_age_s:
        return f"plan {plan.plan_id} is {age_s:.1f} s old (limit {settings.plan_max_age_s:g} s)"
    velocity_fps, gamma_rad = plan.predicted_at(energy)
    velocity_error = abs(sample.velocity_fps - velocity_fps)
    if velocity_error > settings.plan_envelope_velocity_fps:
        return (f"velocity {velocity_error * FT_TO_M:.1f} m/s off plan {plan.plan_id} "
                f"(limit {settings.plan_envelope_velocity_fps * FT_TO_M:.3g} m/s)")
    gamma_error = abs(sample.flight_path_angle_rad - gamma_rad)
    if gamma_error > settings.plan_envelope_flight_path_angle_rad:
        return (f"flight-path angle {gamma_error:.4f} rad off plan {plan.plan_id} "
                f"(limit {settings.plan_envelope_flight_path_angle_rad:.3g} rad)")
    return None


def plan_drift(plan: Plan, sample: VehicleSample, settings: GuidanceSettings) -> str | None:
    """How ``sample`` is drifting off ``plan`` (beyond REPLAN_ENVELOPE_FRACTION of its envelope), or None."""
    velocity_fps, gamma_rad = plan.predicted_at(sample.energy_ft)
    velocity_error = abs(sample.velocity_fps - velocity_fps)
    if velocity_error > REPLAN_ENVELOPE_FRACTION * settings.plan_envelope_velocity_fps:
        return f"velocity {velocity_error * FT_TO_M:.1f} m/s off"
    gamma_error = abs(sample.flight_path_angle_rad - gamma_rad)
    if gamma_error > REPLAN_ENVELOPE_FRACTION * settings.plan_envelope_flight_path_angle_rad:
        return f"flight-path angle {gamma_error:.4f} rad off"
    return None


# -- the solve worker -------------------------------------------------------------------------

Solver = Callable[..., OptimizationResult]


@dataclass(frozen=True)
class SolveRequest:
    """What one solve needs; ``warm_start`` is the last good plan (the optimizer resamples it)."""

    request_id: int
    state: VehicleSample
    final_energy_ft: float
    options: OptimizerOptions
    warm_start: tuple[np.ndarray, np.ndarray] | None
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
    return solver(state.energy_ft, state.predictor_state, request.final_energy_ft, request.options,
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
    (``taem_guidance.solve_process.SolveProcess`` runs the solve in a process of its own instead).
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
    ``taem_guidance.solve_process.SolveProcess`` (a process of its own, what guidance_node uses)."""

    @property
    def busy(self) -> bool: ...

    def warm_up(self, request: SolveRequest) -> OptimizationResult: ...

    def start(self, request: SolveRequest, wall_now_s: float) -> bool: ...

    def check(self, check: PlanCheck) -> SolveOutcome | None:
        """The CHECKED outcome at once, or None: a later ``poll`` reports it (the worker is busy until then)."""

    def poll(self, wall_now_s: float) -> list[SolveOutcome]: ...

    def shutdown(self, timeout_s: float = 1.0) -> None: ...


# -- the guidance core ------------------------------------------------------------------------

@dataclass(frozen=True)
class Command:
    """An angle-of-attack command answering the state stamped ``state_stamp_ns``."""

    alpha_deg: float
    source: CommandSource
    plan_id: int
    state_stamp_ns: int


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
                 worker: Worker | None = None) -> None:
        """``solver`` runs in a ``SolveWorker`` thread, unless a ``worker`` (which has its own) is given."""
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
        self._busy_reported = False
        self._last_solve_time_s = 0.0
        self._active_source = settings.fallback_law.source
        self._last_event = "guidance started, no plan yet"
        self._estimator = ModelEstimator()
        self._tracking: TrackedCommand | None = None
        self._saturated_since_s: float | None = None
        self._drift_replanned = False
        self._checking = False  # a finished solve's plan check is in the worker
        self._terminal: TerminalCorrection | None = None
        self._terminal_plan_id = 0
        self._terminal_offset_deg = 0.0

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
        return self._update(pending, self.command_for(sample, sample.stamp_ns, use_plan=True))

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
        plan = self._plan
        self._tracking = None
        self._terminal = None
        if use_plan and plan is not None and plan_problem(plan, sample, self._settings) is None:
            if in_terminal_correction(sample, self._settings):
                tracked = self._terminal_command(plan, sample)
            else:
                tracked = plan.tracked(sample, self._settings.tracking_frequency_rad_s)
            if math.isfinite(tracked.alpha_deg):
                self._tracking = tracked
                return Command(limit_alpha_deg(tracked.alpha_deg), CommandSource.OPTIMAL_PLAN, plan.plan_id,
                               state_stamp_ns)
        law = self._settings.fallback_law
        alpha = fallback_alpha_deg(law, sample, self._settings.lambda_cl_per_s, self._settings.trained_law)
        if not math.isfinite(alpha):
            law = FallbackLaw.MAX_LD
            alpha = fallback_alpha_deg(law, sample, self._settings.lambda_cl_per_s)
        return Command(limit_alpha_deg(alpha), law.source, 0, state_stamp_ns)

    def _terminal_command(self, plan: Plan, sample: VehicleSample) -> TrackedCommand:
        """The plan's profile at ``sample`` with the terminal correction (``terminal``), its offset carried
        from the last command of the same plan (a new plan aims at the interface itself: from zero),
        predicted with what the guidance has learnt by now."""
        settings = self._settings
        offset_deg = self._terminal_offset_deg if self._terminal_plan_id == plan.plan_id else 0.0
        correction = terminal_correction(sample.energy_ft, sample.predictor_state, settings.final_energy_ft,
                                         settings.final_velocity_fps, plan.result.node_energies_ft,
                                         plan.result.deviations_deg, offset_deg, self._estimator.estimate().model)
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
                              self._settings.interface_reserve_fps(estimate))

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
        result = self._worker.warm_up(SolveRequest(0, sample, settings.final_energy_ft, options, None,
                                                   SolverFault.NONE))
        predict_from(sample, settings.final_energy_ft, result.node_energies_ft, result.deviations_deg)
        profile_alpha_deg(sample, result.node_energies_ft, result.deviations_deg)
        tracking_gains(sample.energy_ft, velocity_fps, sample.flight_path_angle_rad, 0.0,
                       DEFAULT_TRACKING_FREQUENCY_RAD_S)
        terminal_correction(sample.energy_ft, sample.predictor_state, settings.final_energy_ft,
                            settings.final_velocity_fps, result.node_energies_ft, result.deviations_deg, 0.0)
        ModelEstimator().update(replace(sample, dynamic_pressure_psf=1.0, alpha_deg=0.0).measurement)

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
        # A clock that went backwards (a restarted simulator) also makes a solve due.
        due = (self._replan_now or last is None or sample.stamp_s < last
               or sample.stamp_s - last >= self._settings.replan_period_s
               or energy_to_go_ft <= ENERGY_TO_GO_REPLAN_FRACTION * self._last_request_energy_to_go_ft)
        # In the terminal correction's span a plan flies on with the correction, spending the interface
        # reserve it was solved with: a solve starts there only when no plan flies.
        correcting = self._plan is not None and in_terminal_correction(sample, self._settings)
        if not due or self._checking or energy_to_go_ft < MIN_PLANNING_SPAN_FT or correcting:
            return
        settings = self._settings
        good = self._last_good_plan
        estimate = self._estimator.estimate()
        request = SolveRequest(self._next_request_id, sample, settings.final_energy_ft,
                               settings.plan_options(estimate, sample),
                               (good.result.node_energies_ft, good.result.deviations_deg) if good else None,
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
            return
        self._next_plan_id += 1
        self._counters.plans_accepted += 1
        self._plan = plan
        self._last_good_plan = plan
        self._drift_replanned = False
        self._saturated_since_s = None
        pending.new_plan = plan
        self._emit(pending, f"plan {plan.plan_id} accepted: solved from t = {t0:.2f} s, flown from "
                            f"t = {plan.anchor.stamp_s:.2f} s, predicted range "
                            f"{plan.prediction.range_ft * FT_TO_M:.0f} m (max L/D {plan.max_ld_range_ft * FT_TO_M:.0f} "
                            f"m), {result.iterations} iterations in {outcome.elapsed_s:.2f} s")
