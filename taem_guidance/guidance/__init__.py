"""Receding-horizon guidance: every decision of the guidance node, without ROS.

The node (``ros/guidance_node.py``) only translates messages; this package decides:

* which states to trust (``state_problem``): finite, inside the model's flight envelope;
* when to plan: from the first valid state, then every ``replan_period_s`` of sim time, once
  the energy to go has halved since the last solve (ENERGY_TO_GO_REPLAN_FRACTION: fresh plans
  toward the interface), and at once when the active plan is dropped (to a runway, the terminal
  span every RUNWAY_TERMINAL_REPLAN_PERIOD_S: ``GuidanceSettings.replan_schedule``); a solve runs
  in a worker (``SolveWorker``'s thread, or the process of ``solve_process.SolveProcess`` in the
  node: one at a time, a cancel, a wall-clock watchdog, late results discarded), warm-started from
  the last good plan, so the command path never waits for the optimizer;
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

# The package is the guidance core's API; its modules hold one concept each.
from taem_guidance.guidance.core import (  # noqa: F401
    Command, Event, GuidanceCore, GuidanceCounters, StatusSnapshot, Update,
)
from taem_guidance.guidance.plan import (  # noqa: F401
    Plan, PlanRejected, Prediction, TrackedCommand, in_terminal_span, make_plan, max_ld_range_ft,
    plan_drift, plan_problem, predict_from, profile_alpha_deg,
)
from taem_guidance.guidance.sample import (  # noqa: F401
    VehicleSample, fallback_alpha_deg, state_problem,
)
from taem_guidance.guidance.settings import (  # noqa: F401
    CommandSource, DEFAULT_INTERFACE_RESERVE_PER_WIND_SCATTER, DEFAULT_PLAN_LATENCY_S, ENERGY_TO_GO_REPLAN_FRACTION,
    FallbackLaw, GuidanceSettings, HANDOVER_MAX_FLIGHT_PATH_ANGLE_RATE_DEG_S, HANG_FAULT_LIMITS, InjectedSolverFault,
    InterfaceMode,
    MAX_INTERFACE_RESERVE_FPS, MAX_SATURATED_S, MIN_PLANNING_SPAN_FT, PARAMETERS, PARAMETER_DEFAULTS,
    PLAN_TOP_MARGIN_FT, RANGE_MARGIN_FT, REPLAN_ENVELOPE_FRACTION, RUNWAY_MIN_PLANNING_SPAN_FT,
    RUNWAY_TERMINAL_REPLAN_PERIOD_S, RUNWAY_WIND_DEPARTURE_DEPTH_FT, STATE_FLIGHT_PATH_ANGLE_DEG,
    STATE_FLIGHT_PATH_ANGLE_WINDOW_DEG, SettingsError, in_terminal_correction, SolvePriority, SolveWorkerKind,
    SolverFault, WARM_UP_FLIGHT_PATH_ANGLE_RAD, WARM_UP_SPAN_FT, WARM_UP_TIME_LIMIT_S,
    WARM_UP_VELOCITY_FPS, WATCHDOG_GRACE_S, default_settings, target_parameters,
)
from taem_guidance.guidance.solving import (  # noqa: F401
    Finished, OutcomeKind, PlanCheck, SolveLedger, SolveOutcome, SolveRequest, SolveWorker, Solver,
    Worker, check_plan, run_solver,
)
