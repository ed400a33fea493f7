"""The terminal correction: its Newton step on a constant alpha offset meets the interface velocity
the predictor expects, in the right direction, and stays inside its limit; to a runway its Gauss-Newton
step weighs the point along the runway with the velocity."""

import math

import numpy as np
import pytest

from taem_guidance.estimation.terminal import (
    BACK_OFF_FRACTION, MAX_OFFSET_DEG, RUNWAY_ALONG_SCALE_FT, RUNWAY_VELOCITY_SCALE_FPS, runway_terminal_correction,
    terminal_correction,
)
from taem_guidance.prediction.banked import Target, predict_banked
from taem_guidance.prediction.predict import NOMINAL_MODEL, PredictionModel, predict_profile
from taem_sim.constants import GRAVITY_FPS2, INTERFACE_ALTITUDE_FT, INTERFACE_VELOCITY_FPS
from taem_sim.dynamics import energy_height_ft

FINAL_ENERGY_FT = float(energy_height_ft(INTERFACE_VELOCITY_FPS, INTERFACE_ALTITUDE_FT))
ENERGY_TO_GO_FT = 1500.0


def start(velocity_fps: float) -> tuple[float, np.ndarray]:
    """A state ENERGY_TO_GO_FT above the interface energy, diving at -12 deg: (energy, predictor state)."""
    energy = FINAL_ENERGY_FT + ENERGY_TO_GO_FT
    assert energy - velocity_fps ** 2 / (2.0 * GRAVITY_FPS2) > 0.0
    return energy, np.array([velocity_fps, math.radians(-12.0), 0.0, 0.0])


NODES_FT = np.linspace(FINAL_ENERGY_FT, FINAL_ENERGY_FT + ENERGY_TO_GO_FT, 4)
DEVIATIONS_DEG = np.array([0.5, 0.0, -0.5, 0.0])


def final_velocity_fps(energy: float, state: np.ndarray, offset_deg: float, model: PredictionModel) -> float:
    flown = predict_profile(energy, FINAL_ENERGY_FT, state, NODES_FT, DEVIATIONS_DEG + offset_deg, model=model)
    return float(flown.final()["velocity_fps"])


@pytest.mark.parametrize("model", [NOMINAL_MODEL, PredictionModel(lift_scale=0.92, drag_scale=1.08, tailwind_fps=30.0)])
@pytest.mark.parametrize("velocity_fps", [520.0, 560.0])
def test_repeated_steps_meet_the_interface_velocity_of_the_prediction(velocity_fps, model):
    energy, state = start(velocity_fps)
    offset = 0.0
    for _ in range(6):   # Newton: quadratic once near (from a state off the profile by ~150 ft/s)
        correction = terminal_correction(energy, state, FINAL_ENERGY_FT, INTERFACE_VELOCITY_FPS, NODES_FT,
                                         DEVIATIONS_DEG, offset, model)
        offset = correction.offset_deg
    assert not correction.saturated and abs(offset) < MAX_OFFSET_DEG
    assert correction.predicted_final_velocity_fps == pytest.approx(INTERFACE_VELOCITY_FPS, abs=0.05)
    assert final_velocity_fps(energy, state, offset, model) == pytest.approx(INTERFACE_VELOCITY_FPS, abs=0.05)
    # The first step reports the prediction it started from: the uncorrected profile's.
    first = terminal_correction(energy, state, FINAL_ENERGY_FT, INTERFACE_VELOCITY_FPS, NODES_FT, DEVIATIONS_DEG,
                                0.0, model)
    assert first.predicted_final_velocity_fps == pytest.approx(final_velocity_fps(energy, state, 0.0, model), abs=1e-9)


def test_a_slow_vehicle_pushes_over_and_a_fast_one_pulls_up():
    """Less alpha, less lift: a steeper dive trades the altitude it has too much of for speed."""
    faster = 10.0 + final_velocity_fps(*start(540.0), 0.0, NOMINAL_MODEL)
    slower = final_velocity_fps(*start(540.0), 0.0, NOMINAL_MODEL) - 10.0
    push = terminal_correction(*start(540.0), FINAL_ENERGY_FT, faster, NODES_FT, DEVIATIONS_DEG, 0.0)
    pull = terminal_correction(*start(540.0), FINAL_ENERGY_FT, slower, NODES_FT, DEVIATIONS_DEG, 0.0)
    assert push.offset_deg < 0.0 < pull.offset_deg


def test_an_unreachable_velocity_is_asked_for_at_the_limit_only():
    energy, state = start(540.0)
    for target, limit in ((INTERFACE_VELOCITY_FPS + 400.0, -MAX_OFFSET_DEG), (100.0, MAX_OFFSET_DEG)):
        correction = terminal_correction(energy, state, FINAL_ENERGY_FT, target, NODES_FT, DEVIATIONS_DEG, 0.0)
        assert correction.saturated and correction.offset_deg == limit


def test_a_prediction_that_is_not_finite_holds_the_offset():
    energy, state = start(540.0)
    state[1] = math.nan
    correction = terminal_correction(energy, state, FINAL_ENERGY_FT, INTERFACE_VELOCITY_FPS, NODES_FT, DEVIATIONS_DEG,
                                     1.5)
    assert correction.offset_deg == 1.5 and not correction.saturated
    assert math.isnan(correction.predicted_final_velocity_fps)


def test_past_the_extremum_of_a_hard_push_over_the_offset_backs_off():
    """Diving at -35 deg with the profile 1 deg low, V_f(c) peaks near c = -4 deg: at -5 deg more alpha
    would be faster (a slope > 0), and Newton would push on to the limit; the offset backs off."""
    energy, velocity_fps = FINAL_ENERGY_FT + 400.0, 480.0
    state = np.array([velocity_fps, math.radians(-35.0), 0.0, 0.0])
    nodes, deviations = np.linspace(FINAL_ENERGY_FT, energy, 4), np.full(4, -1.0)
    at_limit = terminal_correction(energy, state, FINAL_ENERGY_FT, 600.0, nodes, deviations, -MAX_OFFSET_DEG)
    assert at_limit.offset_deg == BACK_OFF_FRACTION * -MAX_OFFSET_DEG and not at_limit.saturated
    # On the near side of the peak the same unreachable target is asked for at the limit.
    near = terminal_correction(energy, state, FINAL_ENERGY_FT, 600.0, nodes, deviations, -2.0)
    assert near.offset_deg == -MAX_OFFSET_DEG and near.saturated


# -- to a runway: the velocity's miss and the point's along the runway, weighed together -----------------

BANKS_DEG = np.zeros(4)


def runway_end(energy: float, state: np.ndarray, offset_deg: float, model: PredictionModel = NOMINAL_MODEL
               ) -> tuple[float, float, float]:
    """(V_f ft/s, x_f ft, y_f ft) of the profile with ``offset_deg``, wings level, from the banked ``state``."""
    flown, _ = predict_banked(energy, FINAL_ENERGY_FT, state, RUNWAY_NODES_FT, DEVIATIONS_DEG + offset_deg,
                              BANKS_DEG, model=model)
    return float(flown.velocity_fps[-1, 0]), float(flown.range_ft[-1, 0]), float(flown.crossrange_ft[-1, 0])


RUNWAY_ENERGY_TO_GO_FT = 800.0   # ~10 s out, on the final approach's glide
RUNWAY_NODES_FT = np.linspace(FINAL_ENERGY_FT, FINAL_ENERGY_FT + RUNWAY_ENERGY_TO_GO_FT, 4)


def banked_start(velocity_fps: float, heading_rad: float = 0.0) -> tuple[float, np.ndarray]:
    """A state RUNWAY_ENERGY_TO_GO_FT above the interface energy, gliding at -8 deg: (energy, banked state)."""
    return FINAL_ENERGY_FT + RUNWAY_ENERGY_TO_GO_FT, np.array([velocity_fps, math.radians(-8.0), heading_rad, 0.0,
                                                               0.0, 0.0])


def weighted_miss(energy: float, state: np.ndarray, target: Target, velocity_fps: float, offset_deg: float) -> float:
    final_velocity_fps, x_ft, y_ft = runway_end(energy, state, offset_deg)
    past_ft = target.along_and_left_ft(x_ft, y_ft)[0]
    return (((final_velocity_fps - velocity_fps) / RUNWAY_VELOCITY_SCALE_FPS) ** 2
            + (past_ft / RUNWAY_ALONG_SCALE_FT) ** 2)


@pytest.mark.parametrize("heading_deg", [0.0, 135.0])
@pytest.mark.parametrize("beyond_ft", [-400.0, 400.0])
def test_to_a_runway_the_steps_settle_on_the_best_weighed_miss_of_velocity_and_point(heading_deg, beyond_ft):
    """The profile ends at the interface velocity but a point 400 ft beyond (or short of) where it ends, on
    a runway along the flight: the steps stretch (less alpha) or shorten the glide, and settle where the
    weighed misses are least, nearer the point, the velocity given up for it."""
    heading = math.radians(heading_deg)
    energy, state = banked_start(540.0, heading)
    velocity_fps, x_ft, y_ft = runway_end(energy, state, 0.0)
    target = Target(x_ft + beyond_ft * math.cos(heading), y_ft + beyond_ft * math.sin(heading), heading)
    offset = 0.0
    for _ in range(8):
        correction = runway_terminal_correction(energy, state, FINAL_ENERGY_FT, velocity_fps, target, RUNWAY_NODES_FT,
                                                DEVIATIONS_DEG, BANKS_DEG, offset)
        offset = correction.offset_deg
    assert abs(offset) < MAX_OFFSET_DEG and (offset < 0.0) == (beyond_ft > 0.0)
    best = weighted_miss(energy, state, target, velocity_fps, offset)
    assert best < 0.9 * weighted_miss(energy, state, target, velocity_fps, 0.0)
    assert best <= min(weighted_miss(energy, state, target, velocity_fps, offset + step) for step in (-0.05, 0.05))
    final_velocity_fps, x_ft, y_ft = runway_end(energy, state, offset)
    assert correction.predicted_final_velocity_fps == pytest.approx(final_velocity_fps, abs=0.5)
    assert abs(target.along_and_left_ft(x_ft, y_ft)[0]) < 0.8 * abs(beyond_ft)


def test_to_a_runway_a_profile_that_ends_at_the_point_and_speed_is_left_alone():
    energy, state = banked_start(540.0)
    velocity_fps, x_ft, y_ft = runway_end(energy, state, 0.0)
    correction = runway_terminal_correction(energy, state, FINAL_ENERGY_FT, velocity_fps, Target(x_ft, y_ft, 0.0),
                                            RUNWAY_NODES_FT, DEVIATIONS_DEG, BANKS_DEG, 0.0)
    assert correction.offset_deg == pytest.approx(0.0, abs=1e-9) and not correction.saturated


def test_to_a_runway_a_state_that_is_not_finite_holds_the_offset():
    energy, state = banked_start(540.0)
    state[1] = math.nan
    correction = runway_terminal_correction(energy, state, FINAL_ENERGY_FT, INTERFACE_VELOCITY_FPS,
                                            Target(1.0e4, 0.0, 0.0), RUNWAY_NODES_FT, DEVIATIONS_DEG, BANKS_DEG, 1.5)
    assert correction.offset_deg == 1.5 and not correction.saturated
    assert math.isnan(correction.predicted_final_velocity_fps)
