"""PERFECT KNOWLEDGE: the upper references of a dispersed flight, never reachable by the guidance.

What the range would be if the guidance knew the truth. Two references, both separate
computations from the truth's ``Dispersions``, which the guidance never sees (its only knowledge
of the vehicle is the state stream):

* the **oracle guidance** (``oracle_guidance``): the same receding-horizon guidance, flown closed
  loop on the same truth, with the truth's factors, winds and atmosphere handed to its predictor
  and no estimation (``PerfectKnowledgeEstimator``). Its range is what this guidance could do if
  it knew everything; the campaign's ``regret_pct`` (the oracle's range minus the guidance's, in %
  of the oracle's) and ``gain_share_of_oracle`` measure the cost of not knowing;
* the **open-loop optimum** (``perfect_knowledge``): the node deviations optimized on the
  dispersed vehicle itself and flown open loop on the truth simulator (``gain_share_of_perfect``).
  Its coarse last node interval handicaps it, so it is no upper bound (issue 24).

Only the campaign's runner and offline studies import this module; ``test/test_reference.py``
checks that no guidance module does.

How the truth enters both references' prediction (``truth_model``): ``predict.PredictionModel``
takes the lift, drag and density factors exactly, the truth's atmosphere's density and speed of
sound (``model_air.from_air_table``), and a linear along-track wind W(h) = W0 + shear h, the
least-squares line of the truth's whole wind (surface value, shear, the wind-profile error, the
profile's wind and a jet stream) over the altitudes of the glide. What it cannot represent, so
the references do not know it either:

* the alpha lag and rate limit (the prediction flies alpha at once; the open-loop flight on the
  truth does lag, so the reference pays for them as a real open-loop flight would);
* the wind's departure from its line: the wind-profile error (piecewise linear, a correlation
  length of a few thousand feet) and a jet stream's layer. The energy-height predictor cannot fly
  a jet's shear: descending through a tailwind jet's lower flank (0.03 (ft/s)/ft) the vehicle's
  air-relative energy stops falling, and energy no longer serves as the independent variable
  (an oracle handed the jet exactly did worse than max L/D on 4 of 20 flights, -1.2 % at worst).

To a runway (the guidance's ``runway_target``) the open-loop reference is the plan alone: the runway
solve on the truth from the dispersed initial state, whose miss (``PerfectKnowledge.target_miss_ft``)
says whether the point is **reachable with perfect knowledge** (within ``TARGET_REACHED_MISS_FT``,
the guidance's own out-of-reach threshold): the label the guidance's out-of-reach flag is judged
against. It is not flown (a bank profile flown open loop through the wind's departure from its
line says nothing about the point); the oracle guidance flies to it closed loop.

The reference solves once, from the dispersed initial state, with the terminal conditions of
the guidance's interface mode (``GuidanceSettings.optimizer_options``: the interface energy, and
in ``state`` mode its altitude; a flight-path angle when one is set) and the guidance's node
count, but REFERENCE_MAX_ITERATIONS and no wall-clock limit. Units: ft, ft/s, deg for alpha, s.
"""

import math
import time
from dataclasses import dataclass, replace

import numpy as np

from taem_guidance.campaign.flight import FlightResult, LoopSettings, fly_closed_loop, max_ld_range_ft
from taem_guidance.estimation.estimate import ModelEstimate, StateMeasurement
from taem_guidance.guidance import GuidanceSettings, default_settings
from taem_guidance.guidance.settings import TARGET_REACHED_MISS_FT
from taem_guidance.prediction import model_air
from taem_guidance.prediction.optimize import OptimizationResult, optimize_case
from taem_guidance.prediction.predict import NOMINAL_MODEL, PredictionModel, profile_alpha_point
from taem_sim.case import FlightCase
from taem_sim.dispersions import Dispersions
from taem_sim.truth import DEFAULT_STEP_S, EndReason, TruthState, TruthVehicle, fly

# The wind line is fitted at this spacing between the interface altitude and the initial one
# (the wind-profile error's own node spacing is 100 ft; its correlation length thousands).
WIND_FIT_SPACING_FT = 100.0
# The glide may climb above its initial altitude at first: the fit reaches this much higher.
WIND_FIT_MARGIN_FT = 5000.0
# The reference's solve, bound by no real time (nor by a wall-clock limit, which a loaded machine would meet
# first), may take this many SLSQP iterations (the guidance's 200 would stop a runway solve from wings level
# to a point far to the side, which needs 500-1,500, and call the point out of reach). Maximum-range solves
# converge in tens either way.
REFERENCE_MAX_ITERATIONS = 1000


@dataclass(frozen=True)
class PerfectKnowledge:
    """The perfect-knowledge reference of one flight."""

    model: PredictionModel          # the truth as the prediction can represent it
    plan: OptimizationResult        # the 17-node (node_count) optimum on that model
    final: TruthState | None        # the open-loop flight's end on the truth; None without a plan
    end_reason: EndReason | None
    range_ft: float                 # NaN unless the open-loop flight reached the interface energy
    max_ld_range_ft: float          # max L/D flown on the same truth
    solve_time_s: float
    flight_time_s: float            # wall time of the open-loop flight on the truth
    target_miss_ft: float = math.nan  # to a runway: the plan's distance from the point (NaN: no converged plan)

    @property
    def target_reachable(self) -> bool | None:
        """To a runway: whether the truth can reach the point (the plan ends within TARGET_REACHED_MISS_FT of
        it); None without a target or a converged plan."""
        return None if math.isnan(self.target_miss_ft) else bool(self.target_miss_ft <= TARGET_REACHED_MISS_FT)

    @property
    def gain_pct(self) -> float:
        """Gain of the perfect-knowledge range over max L/D on the same truth, %."""
        return 100.0 * (self.range_ft / self.max_ld_range_ft - 1.0)

    @property
    def status(self) -> str:
        """The solve's status, and the open-loop flight's end when it did not reach the interface."""
        if self.end_reason is None or self.end_reason is EndReason.INTERFACE_ENERGY:
            return self.plan.status.name
        return f"{self.plan.status.name}, {self.end_reason.name}"


def _wind_line(case: FlightCase, dispersions: Dispersions) -> tuple[float, float, float]:
    """(W0 ft/s, shear 1/s, RMS departure ft/s) of the least-squares line of the truth's whole wind (the
    dispersions' profile and the atmosphere's own: a profile's, a jet stream) over the glide's altitudes."""
    top_ft = max(case.altitude_ft, case.final_altitude_ft) + WIND_FIT_MARGIN_FT
    altitudes_ft = np.arange(case.final_altitude_ft, top_ft + WIND_FIT_SPACING_FT, WIND_FIT_SPACING_FT)
    wind = dispersions.wind_profile()
    tailwind_fps = (np.array([wind.at(float(h))[0] for h in altitudes_ft])
                    + dispersions.air_table(case).at(altitudes_ft)[2])
    shear_per_s, surface_fps = np.polyfit(altitudes_ft, tailwind_fps, 1)
    departure_fps = tailwind_fps - (surface_fps + shear_per_s * altitudes_ft)
    return float(surface_fps), float(shear_per_s), float(np.sqrt(np.mean(departure_fps ** 2)))


def truth_model(case: FlightCase, dispersions: Dispersions) -> PredictionModel:
    """The dispersed truth as a ``PredictionModel`` (see the module docstring for what it leaves out)."""
    surface_fps, shear_per_s, _ = _wind_line(case, dispersions)
    table = dispersions.air_table(case)
    air = None
    if not table.is_thesis:
        air = model_air.from_air_table(table)
        air = replace(air, tailwind_fps=tuple(np.zeros(model_air.GRID_FT.size)))  # the wind is the line's
    return PredictionModel(lift_scale=float(dispersions.lift_scale), drag_scale=float(dispersions.drag_scale),
                           density_scale=float(dispersions.density_scale), tailwind_fps=surface_fps,
                           tailwind_shear_per_s=shear_per_s, air=air)


@dataclass(frozen=True)
class _KnownEstimate(ModelEstimate):
    """PERFECT KNOWLEDGE: an estimate whose model is the truth's."""

    known: PredictionModel = NOMINAL_MODEL

    @property
    def model(self) -> PredictionModel:
        return self.known


class PerfectKnowledgeEstimator:
    """PERFECT KNOWLEDGE: the oracle guidance's 'estimator', which knows the truth from the first
    state and learns nothing. ``wind_scatter_fps``, the truth's wind departure from its line (which
    the oracle's predictor cannot fly either), sizes the same interface reserve as the guidance's."""

    def __init__(self, model: PredictionModel, wind_scatter_fps: float = 0.0) -> None:
        self._estimate = _KnownEstimate(model.lift_scale, 0.0, model.drag_scale, 0.0, model.density_scale, 0.0,
                                        model.tailwind_fps, model.tailwind_shear_per_s, 0.0, model.tailwind_fps,
                                        0.0, 0, wind_scatter_fps, known=model)

    def update(self, state: StateMeasurement) -> None:
        pass

    def estimate(self) -> ModelEstimate:
        return self._estimate


def oracle_guidance(case: FlightCase, dispersions: Dispersions, settings: LoopSettings) -> FlightResult:
    """PERFECT KNOWLEDGE: the guidance flown closed loop on the truth, its predictor knowing the truth
    (``truth_model``), with the interface reserve of the truth's wind departure from that line."""
    return fly_closed_loop(case, dispersions, settings, estimator=PerfectKnowledgeEstimator(
        truth_model(case, dispersions), _wind_line(case, dispersions)[2]))


def perfect_knowledge(case: FlightCase, dispersions: Dispersions, guidance: GuidanceSettings | None = None,
                      step_s: float = DEFAULT_STEP_S, max_ld_ft: float | None = None) -> PerfectKnowledge:
    """PERFECT KNOWLEDGE reference of ``case`` flown on ``dispersions``: optimize on the truth, fly open loop.

    ``guidance`` gives the node count, the interface mode and a runway target (the node defaults when None;
    the iteration limit is REFERENCE_MAX_ITERATIONS, and no wall-clock limit); the interface itself is the
    case's, as in ``flight.fly_closed_loop``.
    ``max_ld_ft`` is max L/D's range on the same truth when already known (flown here otherwise).
    """
    guidance = default_settings() if guidance is None else guidance
    guidance = replace(guidance, final_energy_ft=case.final_energy_ft, final_altitude_ft=case.final_altitude_ft)
    model = truth_model(case, dispersions)
    plan = optimize_case(case, replace(guidance.optimizer_options, max_iterations=REFERENCE_MAX_ITERATIONS,
                                       time_limit_s=math.inf), model=model)
    if max_ld_ft is None:
        max_ld_ft = max_ld_range_ft(case, dispersions, step_s)
    target = guidance.runway_target
    if not plan.converged or target is not None:   # nothing to fly, or to a runway the plan alone
        measured = plan.converged and target is not None
        target_miss_ft = target.miss_ft(plan.range_ft, plan.final_crossrange_ft) if measured else math.nan
        return PerfectKnowledge(model, plan, None, None, math.nan, max_ld_ft, plan.solve_time_s, 0.0, target_miss_ft)
    nodes, deviations = plan.node_energies_ft, plan.deviations_deg
    started = time.perf_counter()
    vehicle = TruthVehicle(case, dispersions, step_s)
    # The profile at the truth's own energy and Mach (the guidance's profile_alpha_deg without a sample).
    final = fly(vehicle, lambda state: profile_alpha_point(state.energy_height_ft, state.mach, deviations, nodes))
    # Only a flight to the interface has a range to compare (as the campaign's success).
    range_ft = final.range_ft if vehicle.end_reason is EndReason.INTERFACE_ENERGY else math.nan
    return PerfectKnowledge(model, plan, final, vehicle.end_reason, range_ft, max_ld_ft, plan.solve_time_s,
                            time.perf_counter() - started)
