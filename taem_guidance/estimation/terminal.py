"""Terminal correction: the last seconds before the A&L interface flown as a predictor-corrector.

In ``state`` mode the vehicle must meet the interface's altitude and velocity at its energy. In
the last ~2,000 ft of energy height (~15 s) a plan's tracking feedback (``tracking``, poles at
~0.2 rad/s, ~30 s to settle) is too slow for what moves the state there: the local wind's departure
from the estimated wind line. Its shear takes energy out of the air-relative state as the vehicle
descends (dV/dt gains -dW/dh dh/dt), so the interface energy is crossed early, high and slow (a
tailwind rising 20 ft/s over the last 1,000 ft of descent costs ~340 ft of energy height).

Within ``terminal_span_m`` (guidance parameter) the guidance therefore predicts, at every command, where the plan's
profile shifted by a constant alpha offset c meets the interface energy, and moves c by one
Newton step toward the interface velocity (at the interface energy the altitude then follows,
dh = -(V/g) dV):

    c_{k+1} = c_k + (V_interface - V_f(c_k)) / (dV_f/dc),

V_f and dV_f/dc from one call of ``predict.predict_sensitivities`` with the estimate's current
model (the sum of the node sensitivities is the derivative of a constant offset: the profile's
interpolation weights sum to one). Repeated at every command (10-20 Hz) the step is a feedback
on the predicted miss: it asks for little while much time is left, more as time runs out; it
flares a fast, low vehicle level and pushes a slow, high one over. The offset is limited to
+-MAX_OFFSET_DEG, so the last instants, where dV_f/dc goes to zero, cannot command an alpha
limit, and past the extremum of V_f(c) that a hard push-over meets it backs off.

To a runway (``runway_terminal_correction``) the plans aim at the point as well, solved every 2 s down
to ~3 s out, and the local wind moves where the interface energy comes between them and after the
last: a tailwind 5 ft/s stronger takes ~80 ft of energy height at 540 ft/s, about a second of the
glide, 500 ft along the runway. The step there weighs two residuals at the interface energy, the
velocity's in RUNWAY_VELOCITY_SCALE_FPS and the distance past the point along the runway in
RUNWAY_ALONG_SCALE_FT, and moves c by one Gauss-Newton step on both (one control, two misses: their
weighted least squares), predicted with the banked predictor flying the plan's bank profile (its
closure on the ground track is not predicted). Less alpha is less drag: the energy lasts longer and
the glide ends farther, and faster. A plan that ends more than RUNWAY_CORRECTION_MAX_PLAN_MISS_FT from the
point (flying to the nearest it can reach) has the velocity's step alone: no offset of the last
seconds brings the point nearer.

Units: ft, ft/s, rad for gamma, deg for alpha.
"""

import math
from dataclasses import dataclass

import numpy as np

from taem_guidance.estimation.tracking import MAX_CORRECTION_DEG
from taem_guidance.prediction.banked import Target, predict_banked
from taem_guidance.prediction.predict import NOMINAL_MODEL, PredictionModel, predict_sensitivities

# Energy-height span above the interface flown with the correction (parameter terminal_span_m):
# ~15 s of flight near the interface, about one correlation length of descent of the documented
# wind-profile error (2,000 ft); campaign figures of 1,000 and 2,000 ft in
# bench/results/terminal_correction.md.
DEFAULT_TERMINAL_SPAN_FT = 2000.0
# The tracking correction's limit: neither law may command the profile further away.
MAX_OFFSET_DEG = MAX_CORRECTION_DEG
# More alpha means more lift and drag, so a slower interface: dV_f/dc < 0. A slope above
# -MIN_SLOPE_FPS_PER_DEG is past the extremum of V_f(c) that a hard push-over meets (the dive then
# ends slower again, campaign flights at -40 deg): the offset backs off to this fraction of itself.
MIN_SLOPE_FPS_PER_DEG = 1e-3
BACK_OFF_FRACTION = 0.5
# To a runway: a 10 ft/s miss of the interface velocity weighs as 1,000 ft along the runway (the interface
# box is 30 ft/s). 500 runway flights of seed 2027 against the velocity's step alone: the miss of the targets
# in reach p95 824 -> 654 ft, the box 499 -> 497 (20 ft/s: no better on 32 of them; docs/footprint.md).
RUNWAY_VELOCITY_SCALE_FPS = 10.0
RUNWAY_ALONG_SCALE_FT = 1000.0
# A plan that ends farther than this from its point (the point out of reach) has the velocity's step alone:
# over the terminal span the offset's limit moves the glide's end a few thousand feet at most, and
# 77fdf8d's campaign chased points 5-100 kft off for nothing (their misses within 1 %) at 6-69 ft/s
# of interface velocity (one flight left the box), where plans 1-3 kft off were brought nearer. With
# it, on the same 500 draws, those flights' velocity error 6.2 -> 0.7 ft/s at the median, the box
# 497 -> 498, every other flight the same (docs/footprint.md).
RUNWAY_CORRECTION_MAX_PLAN_MISS_FT = 5000.0
# Below this squared norm of the scaled misses' derivative the offset moves neither: it is held.
MIN_GRADIENT_NORM = 1e-12


@dataclass(frozen=True)
class TerminalCorrection:
    """The offset to fly on the profile (deg), the interface velocity predicted with the offset the
    step started from (ft/s), and whether the offset is at its limit."""

    offset_deg: float
    predicted_final_velocity_fps: float
    saturated: bool


def terminal_correction(energy_ft: float, state: np.ndarray, final_energy_ft: float, target_velocity_fps: float,
                        node_energies_ft: np.ndarray, deviations_deg: np.ndarray, offset_deg: float,
                        model: PredictionModel = NOMINAL_MODEL) -> TerminalCorrection:
    """One Newton step of the offset on ``deviations_deg`` from ``offset_deg`` toward the final velocity
    ``target_velocity_fps`` at ``final_energy_ft``, predicted from ``state`` (V ft/s, gamma rad,
    range ft, time s) at ``energy_ft`` with ``model``; a prediction that is not finite holds the offset."""
    trajectory, sensitivities = predict_sensitivities(energy_ft, final_energy_ft, state, node_energies_ft,
                                                      deviations_deg + offset_deg, model=model)
    final_velocity_fps = float(trajectory.velocity_fps[-1, 0])
    slope = float(np.sum(sensitivities.velocity_fps[-1]))
    if not (math.isfinite(final_velocity_fps) and math.isfinite(slope)):
        return _held(offset_deg, final_velocity_fps)
    if slope > -MIN_SLOPE_FPS_PER_DEG:
        # Past the extremum of V_f(c) (a push-over so hard that the dive ends slower): Newton would
        # push on, so back off toward the profile instead.
        wanted = BACK_OFF_FRACTION * offset_deg
    else:
        wanted = offset_deg + (target_velocity_fps - final_velocity_fps) / slope
    return _limited(wanted, final_velocity_fps)


def runway_terminal_correction(energy_ft: float, state: np.ndarray, final_energy_ft: float,
                               target_velocity_fps: float, target: Target, node_energies_ft: np.ndarray,
                               deviations_deg: np.ndarray, banks_deg: np.ndarray, offset_deg: float,
                               model: PredictionModel = NOMINAL_MODEL) -> TerminalCorrection:
    """One Gauss-Newton step of the offset on ``deviations_deg`` from ``offset_deg`` toward the final velocity
    ``target_velocity_fps`` and ``target``'s point along its runway at ``final_energy_ft`` (module docstring),
    flying ``banks_deg`` too, predicted from the banked ``state`` (V ft/s, gamma rad, psi rad, x ft, y ft,
    t s) at ``energy_ft`` with ``model``; a state or a prediction that is not finite holds the offset."""
    if not np.all(np.isfinite(state)):   # the banked predictor refuses it
        return _held(offset_deg, math.nan)
    trajectory, sensitivities = predict_banked(energy_ft, final_energy_ft, state, node_energies_ft,
                                               deviations_deg + offset_deg, banks_deg, model=model)
    alpha_nodes = slice(0, node_energies_ft.size)
    final_velocity_fps = float(trajectory.velocity_fps[-1, 0])
    past_ft, _ = target.along_and_left_ft(float(trajectory.range_ft[-1, 0]), float(trajectory.crossrange_ft[-1, 0]))
    # A constant offset's derivative is the sum of the alpha nodes' (the interpolation weights sum to one).
    past_slope = (math.cos(target.heading_rad) * np.sum(sensitivities.range_ft[-1, alpha_nodes])
                  + math.sin(target.heading_rad) * np.sum(sensitivities.crossrange_ft[-1, alpha_nodes]))
    residual = np.array([(final_velocity_fps - target_velocity_fps) / RUNWAY_VELOCITY_SCALE_FPS,
                         past_ft / RUNWAY_ALONG_SCALE_FT])
    gradient = np.array([np.sum(sensitivities.velocity_fps[-1, alpha_nodes]) / RUNWAY_VELOCITY_SCALE_FPS,
                         past_slope / RUNWAY_ALONG_SCALE_FT])
    norm = float(gradient @ gradient)
    if not (np.all(np.isfinite(residual)) and math.isfinite(norm) and norm > MIN_GRADIENT_NORM):
        return _held(offset_deg, final_velocity_fps)
    return _limited(offset_deg - float(gradient @ residual) / norm, final_velocity_fps)


def _held(offset_deg: float, final_velocity_fps: float) -> TerminalCorrection:
    """The offset ``offset_deg`` kept as it is (no step could be taken), saturated if it is at its limit."""
    return TerminalCorrection(offset_deg, final_velocity_fps, abs(offset_deg) >= MAX_OFFSET_DEG)


def _limited(wanted_deg: float, final_velocity_fps: float) -> TerminalCorrection:
    """The offset ``wanted_deg`` within +-MAX_OFFSET_DEG, saturated if it was not."""
    limited = min(max(wanted_deg, -MAX_OFFSET_DEG), MAX_OFFSET_DEG)
    return TerminalCorrection(limited, final_velocity_fps, limited != wanted_deg)
