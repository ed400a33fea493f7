"""The guidance node's parameters and settings: the one table of defaults, bounds and units
(``PARAMETERS``), the tuning constants of the guidance decisions, and the validated
``GuidanceSettings`` the core flies by (flight-model units: ft, ft/s, rad, deg for alpha)."""

import math
import os
from collections.abc import Mapping
from dataclasses import dataclass, replace
from enum import Enum, IntEnum
from pathlib import Path
from typing import TYPE_CHECKING

from taem_guidance.estimation.estimate import ModelEstimate
from taem_guidance.guidance.bank import BankLaw, Target
from taem_guidance.estimation.terminal import DEFAULT_TERMINAL_SPAN_FT
from taem_guidance.estimation.tracking import (
    DEFAULT_TRACKING_FREQUENCY_RAD_S,
)
from taem_guidance.laws.qeg import DEFAULT_LAMBDA_CL_PER_S, QegMode
from taem_guidance.laws.trained_law import TrainedLaw, load_law, shipped_law_path
from taem_guidance.prediction import model_air
from taem_guidance.prediction.model_air import ModelAir
from taem_guidance.prediction.optimize import (
    OptimizerOptions, TerminalConstraints,
)
from taem_sim.case import ALTITUDE_RANGE_FT, VELOCITY_RANGE_FPS
from taem_sim.constants import (
    DEG_TO_RAD, FT_TO_M, GRAVITY_FPS2, INTERFACE_ALTITUDE_FT, INTERFACE_VELOCITY_FPS, M_TO_FT, RAD_TO_DEG,
)
from taem_sim.air_profile import read_profile
from taem_sim.dynamics import energy_height_ft
from taem_sim.parameters import ParameterSpec, parameter_problems

# A learnt density factor relaxes to the model atmosphere over no less than this depth below the vehicle.
DENSITY_MEMORY_MIN_FT = 1000.0

if TYPE_CHECKING:  # sample.py imports this module
    from taem_guidance.guidance.sample import VehicleSample

# A plan needs some energy left to shape: below this span above the interface the optimizer has
# too little trajectory to work with (two predictor steps), and the fallback finishes the glide.
MIN_PLANNING_SPAN_FT = 1000.0
# To a runway the terminal span (``terminal_span_ft``) is solved every RUNWAY_TERMINAL_REPLAN_PERIOD_S
# (sim time), down to RUNWAY_MIN_PLANNING_SPAN_FT above the interface energy (~3 s out): the point
# moves with the wind of the last seconds, and only a plan solved from nearer sees where it went
# (100 runway flights, seed 2027: reachable misses p95 1,027 -> 650 ft; docs/footprint.md).
RUNWAY_TERMINAL_REPLAN_PERIOD_S = 2.0
RUNWAY_MIN_PLANNING_SPAN_FT = 300.0
# To a runway the wind's departure from its fitted line at the vehicle is carried on this deep below it
# (parameter wind_departure_depth_m): the correlation length of the documented wind-profile error
# (config/dispersions.yaml), a property of the design atmosphere like a GRAM profile's, not of a flight.
RUNWAY_WIND_DEPARTURE_DEPTH_FT = 2000.0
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
# Sim time from a solve's state to its plan where a solve runs while sim time stands still (campaigns'
# flights, guidance_node's plan_latency_s in lockstep): a 17-node solve takes 13 ms on this project's quiet
# machine and tens of ms under load (bench/optimizer_speed.py); the margin is for a slower flight computer.
DEFAULT_PLAN_LATENCY_S = 0.5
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
# (bench/results/terminal_correction.md, docs/robust-guidance.md), for 0.2 % of median range gain.
STATE_FLIGHT_PATH_ANGLE_DEG = -8.0
STATE_FLIGHT_PATH_ANGLE_WINDOW_DEG = 3.0
# A plan to a runway hands over on a steady glide: its flight-path angle's rate over the last energy step
# within this (the approach guidance captures a glide slope, not a pull-up; the issue asks +-0.2 deg/s
# of the flown hand-over, so the plan keeps half of that for the tracking).
HANDOVER_MAX_FLIGHT_PATH_ANGLE_RATE_DEG_S = 0.1
# A runway plan that ends farther than this from its point says the point is out of reach (the
# interface box's 500 ft).
TARGET_REACHED_MISS_FT = 500.0
# The interface reserve (state mode): each plan aims at the interface energy faster, and so lower,
# than the interface state by this many times the wind's scatter about its estimated line (the
# wind-profile error the line cannot follow, ``ModelEstimate.wind_scatter_fps``). A tailwind
# rising over the last few hundred feet of descent takes airspeed, and so energy, at once: the
# interface energy comes early, high and slow, and a dive cannot give the speed back in the seconds
# left, while a surplus is within the terminal correction's authority (it flares it away). 3
# scatters (20-50 ft/s in the gustiest air, ~0 in calm air), with no solve in the terminal span,
# met the interface state in 7 of the 10 dispersed flights of 500 that missed it without them, for
# 0.06 % of median range gain (docs/robust-guidance.md).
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
    TRAINED = "trained"  # the law of parameter trained_law_file (taem_guidance.laws.trained_law)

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

    PROCESS = "process"   # taem_guidance.guidance.solve_process.SolveProcess: the solve never delays a command
    THREAD = "thread"     # SolveWorker: the solve shares the GIL with the command callbacks


class SolvePriority(Enum):
    """The CPU priority of the solve process (parameter ``solve_priority``)."""

    IDLE = "idle"       # SCHED_IDLE: it runs only on a core nothing else wants, so commands win the CPU
    NORMAL = "normal"   # the node's own priority (SCHED_OTHER)


class InjectedSolverFault(RuntimeError):
    """Raised by the solver when ``solver_fault`` is ``raise``."""


class SettingsError(ValueError):
    """A parameter value that is not allowed; the message names the parameter and what is allowed."""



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
    ParameterSpec("atmosphere_file", "", "", "the guidance's model atmosphere: a profile file (a forecast or balloon "
                  "profile, CSV altitude_m,density_kg_m3,temperature_k[,tailwind_m_s]); empty: the thesis atmosphere. "
                  "What the guidance learns in flight corrects it; it never sees the truth's", any_text=True),
    ParameterSpec("density_memory_m", math.inf, "m", "below the vehicle, the depth over which the density factor "
                  "learnt at the vehicle relaxes to the model atmosphere's (inf: the factor is held all the way down)",
                  low=DENSITY_MEMORY_MIN_FT * FT_TO_M, high=math.inf),
    ParameterSpec("wind_departure_depth_m", math.nan, "m", "below the vehicle, the depth over which the wind "
                  "measured at the vehicle keeps its departure from the fitted wind line in the model (a wind-profile "
                  "error correlated over that depth; estimate.ModelEstimate.wind_departure_fps); NaN: the default, "
                  f"{RUNWAY_WIND_DEPARTURE_DEPTH_FT:,.0f} ft to a runway, none for maximum range; 0: the line alone",
                  0.0, 10_000.0, nan_means="the default"),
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
    ParameterSpec("target_downrange_m", math.nan, "m", "a runway's A&L interface point in the TAEM frame, x (along "
                  "the initial heading; NaN: no target, maximum range)", -1e6, 1e6, read_only=True,
                  nan_means="no target"),
    ParameterSpec("target_crossrange_m", 0.0, "m", "the target point's y (to the left of the initial track)",
                  -1e6, 1e6, read_only=True),
    ParameterSpec("target_heading_rad", 0.0, "rad", "the runway heading at the target, from the initial heading, "
                  "positive left", -math.pi, math.pi, read_only=True),
    ParameterSpec("bank_law", "runway", "", "how the guidance banks: runway (with a target, every plan is solved to "
                  "it with a bank profile beside alpha's and the fallback laws fly wings level; without one, wings "
                  "level: maximum range), wings_level (the vertical plane, every law) or heading_to_target (towards "
                  "the target's bearing with the maximum-range alpha, the baseline; without a target, wings level); "
                  "taem_guidance.guidance.bank", choices=tuple(law.value for law in BankLaw), read_only=True),
    ParameterSpec("interface_mode", InterfaceMode.STATE.value, "", "what every plan meets at the A&L interface: "
                  "energy (its energy height only, the thesis's problem) or state (its altitude and velocity, met "
                  "at its energy)", choices=tuple(mode.value for mode in InterfaceMode), read_only=True),
    ParameterSpec("tracking_frequency_rad_s", DEFAULT_TRACKING_FREQUENCY_RAD_S, "rad/s", "natural frequency of the "
                  "plan's tracking feedback on the velocity and flight-path-angle errors at the same energy "
                  "(damping 0.7, gains placed at every command); 0: the plan flies open loop, as in the thesis",
                  0.0, 2.0),
    ParameterSpec("terminal_span_m", DEFAULT_TERMINAL_SPAN_FT * FT_TO_M, "m", "energy-height span above the "
                  "interface within which, in state mode, the plan's profile flies with the terminal correction "
                  "(taem_guidance.estimation.terminal: a constant alpha offset moved at every command toward the "
                  "interface velocity predicted at its energy) instead of its tracking feedback, and is no longer "
                  "dropped; 0: tracked to the interface", 0.0, 10000.0),
    ParameterSpec("interface_reserve_per_wind_scatter", DEFAULT_INTERFACE_RESERVE_PER_WIND_SCATTER, "",
                  "in state mode, how many times the wind's estimated scatter about its fitted line each plan aims "
                  "faster (and so lower) at the interface energy than the interface state, at most "
                  f"{MAX_INTERFACE_RESERVE_FPS * FT_TO_M:.1f} m/s: a reserve against the wind of the last seconds "
                  "that the terminal correction flares away (not to a runway: its plans aim at the point); 0: plans "
                  "aim at the interface state", 0.0, 10.0),
    ParameterSpec("handover_max_flight_path_angle_rate_rad_s", math.nan, "rad/s", "largest flight-path angle rate "
                  "every plan may predict over its last energy step (a terminal constraint of the optimizer): a "
                  "steady hand-over for the approach-and-landing guidance to capture its glide slope from; NaN: "
                  f"the default, {HANDOVER_MAX_FLIGHT_PATH_ANGLE_RATE_DEG_S:g} deg/s to a runway, none for maximum "
                  "range; 0: none", 0.0, 0.1, read_only=True, nan_means="the default"),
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
    ParameterSpec("plan_latency_s", math.nan, "s", "FOR LOCKSTEP SIMULATION: sim time from a solve's state to its "
                  "plan; each solve runs at once in the node while the lockstep simulator waits for the answer (its "
                  "lockstep_timeout_s must outlast a solve), so that the flight is the same on any machine, as a "
                  f"campaign's (taem fly in lockstep: {DEFAULT_PLAN_LATENCY_S:g} s); NaN: the default, solves run in "
                  "solve_worker and their plans fly when they end (real time)", 0.0, 60.0, read_only=True,
                  nan_means="plans fly when their solves end"),
    ParameterSpec("solve_worker", SolveWorkerKind.PROCESS.value, "", "where solves run: process (a worker process of "
                  "its own, restarted if it dies or hangs, so that a solve never delays a command) or thread (in the "
                  "node's process, sharing the GIL with the command callbacks; the baseline of "
                  "bench/command_latency.py)", choices=tuple(kind.value for kind in SolveWorkerKind), read_only=True),
    ParameterSpec("solve_cpu", -1, "", "CPU the solve process runs on (solve_worker process), a core of its own "
                  "when the other processes are kept off it (e.g. taskset): then a solve takes no CPU from the "
                  "commands; -1: any CPU", -1, 1023, read_only=True),
    ParameterSpec("solve_priority", SolvePriority.IDLE.value, "", "CPU priority of the solve process (solve_worker "
                  "process): idle (the kernel's SCHED_IDLE, the lowest: a solve runs on what the command path "
                  "leaves of the CPUs, so it never delays a command) or normal (the node's own priority)",
                  choices=tuple(priority.value for priority in SolvePriority), read_only=True),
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
    # The parameter's value: NaN is the default (``handover_rate_limit_deg_s``).
    handover_max_flight_path_angle_rate_rad_s: float
    plan_max_age_s: float
    plan_envelope_velocity_fps: float
    plan_envelope_flight_path_angle_rad: float
    solver_fault: SolverFault
    solve_worker: SolveWorkerKind = SolveWorkerKind.PROCESS
    solve_cpu: int = -1  # -1: any
    solve_priority: SolvePriority = SolvePriority.IDLE
    plan_latency_s: float = math.nan  # NaN: plans fly when their solves end (parameter plan_latency_s)
    model_air: ModelAir | None = None   # from atmosphere_file: the model atmosphere (None: the thesis's)
    density_memory_ft: float = math.inf
    # The parameter's value: NaN is the default (``wind_departure_depth_ft``).
    wind_departure_depth_parameter_ft: float = math.nan
    target: Target | None = None        # a runway's A&L interface point (None: maximum range)
    bank_law: BankLaw = BankLaw.RUNWAY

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
        target = None
        if math.isfinite(float(values["target_downrange_m"])):
            target = Target(float(values["target_downrange_m"]) * M_TO_FT,
                            float(values["target_crossrange_m"]) * M_TO_FT, float(values["target_heading_rad"]))
        # Without a target every bank law is wings level (a campaign gives each flight its own target).
        bank_law = BankLaw(values["bank_law"])
        model_atmosphere = None
        if values["atmosphere_file"]:
            try:
                model_atmosphere = model_air.from_profile(read_profile(Path(str(values["atmosphere_file"]))))
            except ValueError as error:
                raise SettingsError(f"atmosphere_file: {error}") from None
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
            handover_max_flight_path_angle_rate_rad_s=float(values["handover_max_flight_path_angle_rate_rad_s"]),
            plan_max_age_s=float(values["plan_max_age_s"]),
            plan_envelope_velocity_fps=float(values["plan_envelope_velocity_mps"]) * M_TO_FT,
            plan_envelope_flight_path_angle_rad=float(values["plan_envelope_flight_path_angle_rad"]),
            solver_fault=SolverFault(values["solver_fault"]),
            solve_worker=SolveWorkerKind(values["solve_worker"]),
            solve_cpu=int(values["solve_cpu"]),
            solve_priority=SolvePriority(values["solve_priority"]),
            plan_latency_s=float(values["plan_latency_s"]),
            model_air=model_atmosphere,
            density_memory_ft=float(values["density_memory_m"]) * M_TO_FT,
            wind_departure_depth_parameter_ft=float(values["wind_departure_depth_m"]) * M_TO_FT,
            target=target,
            bank_law=bank_law,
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
        rate_deg_s = self.handover_rate_limit_deg_s
        if rate_deg_s is not None:   # a steady hand-over to the approach
            terminal = replace(terminal or TerminalConstraints(), max_flight_path_angle_rate_deg_s=rate_deg_s)
        options = OptimizerOptions(node_count=self.node_count, max_iterations=self.max_iterations,
                                   time_limit_s=self.solve_time_limit_s, terminal=terminal)
        # To a runway: the bank profile beside alpha's.
        return options if self.runway_target is None else replace(options, target=self.runway_target)

    @property
    def handover_rate_limit_deg_s(self) -> float | None:
        """The plans' limit on the hand-over's flight-path angle rate (deg/s; None: none)."""
        rate_rad_s = self.handover_max_flight_path_angle_rate_rad_s
        if math.isnan(rate_rad_s):
            return HANDOVER_MAX_FLIGHT_PATH_ANGLE_RATE_DEG_S if self.runway_target is not None else None
        return rate_rad_s * RAD_TO_DEG if rate_rad_s > 0.0 else None

    def replan_schedule(self, energy_to_go_ft: float) -> tuple[float, float]:
        """(sim time between solves s, the least energy to go a solve starts from ft) at ``energy_to_go_ft``
        above the interface energy: ``replan_period_s`` and MIN_PLANNING_SPAN_FT, but to a runway within
        the terminal span RUNWAY_TERMINAL_REPLAN_PERIOD_S (if shorter) down to RUNWAY_MIN_PLANNING_SPAN_FT."""
        if self.runway_target is None or not energy_to_go_ft < self.terminal_span_ft:
            return self.replan_period_s, MIN_PLANNING_SPAN_FT
        return min(self.replan_period_s, RUNWAY_TERMINAL_REPLAN_PERIOD_S), RUNWAY_MIN_PLANNING_SPAN_FT

    @property
    def wind_departure_depth_ft(self) -> float:
        """How deep below the vehicle the estimator's model carries the wind's departure (ft; 0: not at all)."""
        depth_ft = self.wind_departure_depth_parameter_ft
        if math.isnan(depth_ft):
            return RUNWAY_WIND_DEPARTURE_DEPTH_FT if self.runway_target is not None else 0.0
        return depth_ft

    @property
    def runway_target(self) -> Target | None:
        """The target every plan flies to (bank law ``runway`` with a target), else None: maximum range."""
        return self.target if self.bank_law is BankLaw.RUNWAY else None

    def interface_reserve_fps(self, estimate: ModelEstimate) -> float:
        """How much faster than the interface velocity a plan solved with ``estimate`` aims (ft/s): the
        interface reserve of the wind's scatter in state mode, none in energy mode nor to a runway (its
        plans aim at the point, and a reserve flared away in the terminal span moves where they end: 40
        dispersed flights, seed 2027, miss p95 1,610 ft with the reserve, 1,114 ft without)."""
        scatter_fps = estimate.wind_scatter_fps
        if (self.interface_mode is not InterfaceMode.STATE or not math.isfinite(scatter_fps)
                or self.runway_target is not None):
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


def target_parameters(target: Target) -> dict[str, float]:
    """guidance_node's parameters (SI) of a runway ``target``: what ``GuidanceSettings.from_parameters`` reads."""
    return {"target_downrange_m": target.downrange_ft * FT_TO_M, "target_crossrange_m": target.crossrange_ft * FT_TO_M,
            "target_heading_rad": target.heading_rad}


def in_terminal_correction(sample: "VehicleSample", settings: GuidanceSettings) -> bool:
    """Within the terminal correction's span of the interface energy (``terminal``; state mode only)."""
    return sample.energy_ft - settings.final_energy_ft < settings.terminal_correction_span_ft
