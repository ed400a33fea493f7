"""The runway solve's objective and starts: what ``optimize_range`` minimizes with a runway target.

A plan to a runway (``OptimizerOptions.target``, ``banked.Target``: the A&L interface point and the
runway heading in the TAEM frame) flies the alpha and bank profiles of ``banked.predict_banked`` so
as to end at the point, having flown its final approach (the last FINAL_APPROACH_SPAN_FT of energy)
on the runway's centreline and heading. The interface state and the steady hand-over are the
optimizer's constraints; the objective here is a sum of squares:

    J = (miss_x^2 + miss_y^2) / MISS_SCALE_FT^2
        + mean over the final approach's grid points of
              (offset / MISS_SCALE_FT)^2 + (heading error / HEADING_SCALE_DEG)^2
              + (max(|gamma - gamma_window| - GLIDE_BAND_DEG, 0) / GLIDE_SCALE_DEG)^2
        + mean over all grid points of (gamma's excess beyond PATH_GAMMA_BAND_DEG / GLIDE_SCALE_DEG)^2
        + BANK_WEIGHT mean((sigma_i / max bank)^2)
        + RESERVE_WEIGHT mean(share_i (dalpha_i / RESERVE_SCALE_DEG)^2)

(share_i: node i's share of the plan's energy to go, 1 at its first node, 0 at the interface;
gamma_window: the centre of the interface's flight-path-angle window, when it has one: the final
approach a steady glide near the hand-over's angle, the energy too much or too little managed before
it, not in a dive onto the interface; within GLIDE_BAND_DEG of it the glide is free, so that the
final approach can stretch or steepen toward the point; over the whole path, a glide between
PATH_GAMMA_BAND_DEG costs nothing, and zoom climbs and dives beyond it do: the truth, its alpha lagging
and rate limited, does not fly them as planned), so that a point inside the footprint is
met (J -> 0 but for the bank term) and a point outside it
is approached as near as the vehicle can (the nearest point: the guidance says the target is out
of reach). Heading errors are not wrapped: the runway heading is taken on the branch nearest the
vehicle's (``nearest_branch_rad``), so a loop costs 360 deg instead of nothing and successive plans
do not flip between turning once and turning around. Gradients are exact, from the banked
predictor's sensitivities.
"""

import math

import numpy as np

from taem_guidance.prediction.banked import BankedSensitivities, BankedTrajectory, Target
from taem_sim.constants import RAD_TO_DEG

# One degree off the runway heading weighs as 1,000 ft off its point; the bank weight (in units of the
# bank limit) makes the plan the least banked of those that meet the point, at a cost of feet at most.
MISS_SCALE_FT = 1000.0
HEADING_SCALE_DEG = 1.0
# Two degrees beyond the band about the glide of the hand-over, held over the final approach, weigh as
# 1,000 ft off the point. Inside the band the glide costs nothing: weighed from its centre, a plan 50 s
# out gave up 178 ft of the point to hold its glide near -8 deg; without the term it met the point, ending
# at -7.5 (runway campaign flight 2; 500 flights, bench/results/runway/table.md: miss p95 15.9 -> 4.0 kft,
# the box 497 -> 496).
GLIDE_SCALE_DEG = 2.0
GLIDE_BAND_DEG = 1.0
# The flight-path angles (deg) of the whole path that cost nothing; beyond, the excess weighs as the
# glide's, averaged over the path. Without it plans dissipated energy in zoom climbs to +27 deg and
# dives to -37 the vehicle did not follow (runway campaign flight 18, seed 2027: a plan 35 s later
# ended 2,162 ft short of where it said). Campaign figures in docs/footprint.md.
PATH_GAMMA_BAND_DEG = (-30.0, 10.0)
BANK_WEIGHT = 1e-4
# The energy reserve: alpha off the max-L/D schedule dissipates energy, and the plan weighs it by its node's
# share of the energy to go, so that of the plans that meet the point it keeps the energy early and
# dissipates late. The first plans fly the prior vehicle; one that dissipates at once leaves nothing for
# a vehicle worse than the prior (runway campaign flight 92: lift -4 %, drag +4 %, a target the truth's
# plan meets, 17.5 kft short at the first replan after the estimates had settled). Alone, with the
# max-L/D restart, it changed no campaign figure beyond the noise (docs/footprint.md).
RESERVE_WEIGHT = 1e-3
RESERVE_SCALE_DEG = 5.0
# The final approach: about 30 s and 3 nmi before the interface, flown aligned and wings level in
# effect, so that the plan aligns before the hand-over instead of turning into it.
FINAL_APPROACH_SPAN_FT = 2000.0
# The planned bank stays inside this, below the vehicle's BANK_MAX_DEG: the ground-track feedback needs room.
PLAN_MAX_BANK_DEG = 45.0
# A runway solve that ends farther than this from its point tries the S-turn starts (``s_turn_starts``).
REACHED_MISS_FT = 100.0
S_TURN_BANK_DEG = 30.0
S_TURN_REVERSALS = (1, 2, 3)


def nearest_branch_rad(heading_rad: float, reference_rad: float) -> float:
    """``heading_rad`` plus the multiple of 2 pi that brings it nearest ``reference_rad``."""
    return heading_rad + 2.0 * math.pi * round((reference_rad - heading_rad) / (2.0 * math.pi))


def runway_objective(trajectory: BankedTrajectory, sensitivities: BankedSensitivities, x: np.ndarray,
                     reserve_shares: np.ndarray, max_bank_deg: float, target: Target, target_heading_rad: float,
                     final_approach: np.ndarray, glide_deg: float | None = None) -> tuple[float, np.ndarray]:
    """J (module docstring) of one banked flight and its gradient with respect to the 2N node values ``x``
    (the alpha deviations, then the banks, deg); ``reserve_shares`` are the nodes' shares of the energy to
    go, ``target_heading_rad`` is the runway heading on its branch, ``final_approach`` the final approach's
    grid indices, ``glide_deg`` the final approach's flight-path angle (None: not weighed)."""
    miss_x = (trajectory.range_ft[-1, 0] - target.downrange_ft) / MISS_SCALE_FT
    miss_y = (trajectory.crossrange_ft[-1, 0] - target.crossrange_ft) / MISS_SCALE_FT
    gradient = 2.0 * (miss_x * sensitivities.range_ft[-1] + miss_y * sensitivities.crossrange_ft[-1]) / MISS_SCALE_FT
    final = final_approach
    sin_h, cos_h = math.sin(target.heading_rad), math.cos(target.heading_rad)
    # Left of the centreline, ft / MISS_SCALE_FT, and the heading error in HEADING_SCALE_DEG.
    offset = target.along_and_left_ft(trajectory.range_ft[final, 0], trajectory.crossrange_ft[final, 0])[1] \
        / MISS_SCALE_FT
    heading = (trajectory.heading_rad[final, 0] - target_heading_rad) * RAD_TO_DEG / HEADING_SCALE_DEG
    weight = 1.0 / final.size
    gradient += 2.0 * weight * (offset @ (-sensitivities.range_ft[final] * sin_h
                                          + sensitivities.crossrange_ft[final] * cos_h) / MISS_SCALE_FT
                                + heading @ sensitivities.heading_rad[final] * RAD_TO_DEG / HEADING_SCALE_DEG)
    glide = 0.0
    if glide_deg is not None:
        off_deg = trajectory.flight_path_angle_rad[final, 0] * RAD_TO_DEG - glide_deg
        # The excess beyond the band, signed: its derivative is gamma's outside the band, zero inside.
        off_glide = np.sign(off_deg) * np.maximum(np.abs(off_deg) - GLIDE_BAND_DEG, 0.0) / GLIDE_SCALE_DEG
        gradient += 2.0 * weight * off_glide @ sensitivities.flight_path_angle_rad[final] * RAD_TO_DEG / GLIDE_SCALE_DEG
        glide = weight * float(off_glide @ off_glide)
    # The path's excess beyond its band, signed like the glide's: gamma's derivative outside, zero inside.
    path_deg = trajectory.flight_path_angle_rad[:, 0] * RAD_TO_DEG
    low_deg, high_deg = PATH_GAMMA_BAND_DEG
    excess = (np.maximum(path_deg - high_deg, 0.0) - np.maximum(low_deg - path_deg, 0.0)) / GLIDE_SCALE_DEG
    path_weight = 1.0 / path_deg.size
    gradient += 2.0 * path_weight * excess @ sensitivities.flight_path_angle_rad * RAD_TO_DEG / GLIDE_SCALE_DEG
    count = reserve_shares.size
    banks = x[count:] / max_bank_deg
    gradient[count:] += 2.0 * BANK_WEIGHT * banks / (max_bank_deg * count)
    deviations = x[:count] / RESERVE_SCALE_DEG
    gradient[:count] += 2.0 * RESERVE_WEIGHT * reserve_shares * deviations / (RESERVE_SCALE_DEG * count)
    objective = (miss_x ** 2 + miss_y ** 2 + weight * float(offset @ offset + heading @ heading) + glide
                 + path_weight * float(excess @ excess) + BANK_WEIGHT * float(np.mean(banks ** 2))
                 + RESERVE_WEIGHT * float(np.mean(reserve_shares * deviations ** 2)))
    return float(objective), gradient


def final_miss_ft(downrange_ft: float, crossrange_ft: float, heading_rad: float, target: Target,
                  initial_heading_rad: float) -> float:
    """How far a plan ends from the point, one degree off the runway heading (on the branch nearest the
    initial heading) counting as MISS_SCALE_FT / HEADING_SCALE_DEG: the final point's share of J, in ft."""
    heading_deg = (heading_rad - nearest_branch_rad(target.heading_rad, initial_heading_rad)) * RAD_TO_DEG
    return math.hypot(target.miss_ft(downrange_ft, crossrange_ft), heading_deg / HEADING_SCALE_DEG * MISS_SCALE_FT)


def s_turn_starts(x0: np.ndarray, max_bank_deg: float) -> list[np.ndarray]:
    """x0's alpha profile (its first half) with bank profiles of S_TURN_REVERSALS half-waves of
    +- S_TURN_BANK_DEG, both signs: the starts that leave the wings-level saddle of a near target ahead."""
    count = x0.size // 2
    phase = np.linspace(0.0, 1.0, count)
    starts = []
    for reversals in S_TURN_REVERSALS:
        for sign in (1.0, -1.0):
            banks = np.clip(sign * S_TURN_BANK_DEG * np.sin(math.pi * reversals * phase), -max_bank_deg,
                            max_bank_deg)
            starts.append(np.concatenate((x0[:count], banks)))
    return starts
