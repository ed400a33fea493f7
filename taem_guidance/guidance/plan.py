"""Plans: an accepted solve, its prediction from the state where it flies, its command with the
tracking feedback, and the checks that keep it flying or drop it (envelope, age, terminal span)."""

import math
from dataclasses import dataclass

import numpy as np

from taem_guidance.estimation.tracking import tracked_command_point
from taem_guidance.guidance.bank import limit_bank_deg, track_correction_deg
from taem_guidance.guidance.sample import VehicleSample
from taem_guidance.guidance.settings import (
    in_terminal_correction, GuidanceSettings, MIN_PLANNING_SPAN_FT, PLAN_TOP_MARGIN_FT, RANGE_MARGIN_FT,
    REPLAN_ENVELOPE_FRACTION,
)
from taem_guidance.prediction.banked import predict_banked
from taem_guidance.prediction.optimize import (
    OptimizationResult, OptimizationStatus,
)
from taem_guidance.prediction.predict import (
    NOMINAL_MODEL, PredictionModel, interpolated_state, predict_profile, profile_alpha_point,
)
from taem_sim.constants import FT_TO_M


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
    # A runway plan's (``banks_deg`` given): where it ends across the track and its heading there, and its
    # ground track over the same ascending energies (None for a plan in the vertical plane).
    final_crossrange_ft: float = 0.0
    final_heading_rad: float = 0.0
    track_downrange_ft: np.ndarray | None = None
    track_crossrange_ft: np.ndarray | None = None
    track_heading_rad: np.ndarray | None = None

    @property
    def finite(self) -> bool:
        return bool(np.all(np.isfinite(self.velocity_fps)) and np.all(np.isfinite(self.flight_path_angle_rad))
                    and math.isfinite(self.range_ft) and math.isfinite(self.flight_time_s))


def predict_from(sample: VehicleSample, final_energy_ft: float, node_energies_ft: np.ndarray,
                 deviations_deg: np.ndarray, model: PredictionModel = NOMINAL_MODEL,
                 banks_deg: np.ndarray | None = None) -> Prediction:
    """Fly the profile (``predict.predict_profile``; with ``banks_deg``, a runway plan's bank profile too:
    ``banked.predict_banked``) from ``sample`` to ``final_energy_ft`` with ``model``."""
    if banks_deg is None:
        flown = predict_profile(sample.energy_ft, final_energy_ft, sample.predictor_state, node_energies_ft,
                                deviations_deg, model=model)
    else:
        flown = predict_banked(sample.energy_ft, final_energy_ft, sample.banked_state, node_energies_ft,
                               deviations_deg, banks_deg, model=model)[0]
    final = flown.final()
    ascending = (flown.energy_height_ft[::-1].copy(), flown.velocity_fps[::-1, 0].copy(),
                 flown.flight_path_angle_rad[::-1, 0].copy())
    if banks_deg is None:
        return Prediction(*ascending, final["range_ft"], final["velocity_fps"], final["altitude_ft"],
                          final["flight_path_angle_rad"], final["time_s"])
    return Prediction(*ascending, final["range_ft"], final["velocity_fps"], final["altitude_ft"],
                      final["flight_path_angle_rad"], final["time_s"], final["crossrange_ft"], final["heading_rad"],
                      flown.range_ft[::-1, 0].copy(), flown.crossrange_ft[::-1, 0].copy(),
                      flown.heading_rad[::-1, 0].copy())


def max_ld_range_ft(sample: VehicleSample, final_energy_ft: float, node_energies_ft: np.ndarray,
                    model: PredictionModel = NOMINAL_MODEL) -> float:
    """Range (ft) of max L/D (zero deviations) flown from ``sample`` with ``model``, on the energy grid
    of the profile with ``node_energies_ft`` (so that the two differ by the profile, not by the grid)."""
    return predict_from(sample, final_energy_ft, node_energies_ft, np.zeros(node_energies_ft.size),
                        model).range_ft


def profile_alpha_deg(sample: VehicleSample, node_energies_ft: np.ndarray, deviations_deg: np.ndarray) -> float:
    """alpha*(Mach) + dalpha(e) (deg) of a profile at ``sample`` (``predict.profile_law``)."""
    return profile_alpha_point(sample.energy_ft, sample.mach, deviations_deg, node_energies_ft)


# The ground track a runway plan's bank closes on is searched for the vehicle's nearest point within
# this much energy of the vehicle's (a 500 ft predictor step is a few seconds of flight).
TRACK_SEARCH_SPAN_FT = 3000.0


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

    def bank_deg(self, sample: VehicleSample) -> float:
        """A runway plan's bank at ``sample`` (deg; 0 for any other plan): its profile at the sample's energy
        (held beyond its nodes), closed on its ground track (``bank.track_correction_deg``)."""
        banks = self.result.banks_deg
        if banks is None:
            return 0.0
        p = self.prediction
        planned = float(np.interp(sample.energy_ft, self.result.node_energies_ft, banks))
        nearby = np.abs(p.energy_ft - sample.energy_ft) <= TRACK_SEARCH_SPAN_FT
        if not np.any(nearby):
            return limit_bank_deg(planned)
        # The track's point nearest the vehicle among those of nearby energy (a track may cross itself).
        downrange, crossrange, heading = (a[nearby] for a in (p.track_downrange_ft, p.track_crossrange_ft,
                                                               p.track_heading_rad))
        i = int(np.argmin(np.hypot(downrange - sample.range_ft, crossrange - sample.crossrange_ft)))
        return limit_bank_deg(planned + track_correction_deg(sample, float(downrange[i]), float(crossrange[i]),
                                                             float(heading[i])))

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
        p, result = self.prediction, self.result
        if frequency_rad_s <= 0.0:
            velocity_fps, gamma_rad = self.predicted_at(sample.energy_ft)
            return TrackedCommand(self.alpha_deg(sample), False, sample.velocity_fps - velocity_fps,
                                  sample.flight_path_angle_rad - gamma_rad)
        return TrackedCommand(*tracked_command_point(
            sample.energy_ft, sample.velocity_fps, sample.flight_path_angle_rad, p.energy_ft, p.velocity_fps,
            p.flight_path_angle_rad, result.node_energies_ft, result.deviations_deg, float(frequency_rad_s)))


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
    from there. A plan meeting the interface state need not: max L/D does not meet it; nor need a
    runway plan, which flies to its point, not as far as it can.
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
    prediction = predict_from(anchor, final_energy_ft, nodes, result.deviations_deg, model, result.banks_deg)
    if not prediction.finite:
        raise PlanRejected("the plan's prediction from the current state is not finite")
    max_ld_ft = max_ld_range_ft(anchor, final_energy_ft, nodes, model)
    if beat_max_ld and result.banks_deg is None and prediction.range_ft < max_ld_ft - RANGE_MARGIN_FT:
        raise PlanRejected(f"from t = {anchor.stamp_s:.2f} s the plan predicts {prediction.range_ft * FT_TO_M:.0f} m, "
                           f"less than max L/D ({max_ld_ft * FT_TO_M:.0f} m)")
    return Plan(plan_id, state, result, anchor, prediction, max_ld_ft, model)




def in_terminal_span(sample: VehicleSample, settings: GuidanceSettings) -> bool:
    """Within MIN_PLANNING_SPAN_FT of the interface energy, where no new solve starts (to a runway they go
    on to RUNWAY_MIN_PLANNING_SPAN_FT, ``GuidanceSettings.replan_schedule``), or within the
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
