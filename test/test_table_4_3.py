"""Thesis Table 4.3 and Figs. 4.26-4.31: 17-node optima from three initial conditions of the same
energy height converge on the bottom of the CDPQEG drag valley.

The cases (Table 4.3, RangeOpt.m): 1 the nominal (1500 ft/s at 70,000 ft), 2 1600 ft/s at
65,182.4 ft and 3 1400 ft/s at 74,506.7 ft, all at e0 = 104,966.1 ft and gamma0 = -7.56 deg,
each optimized from max L/D (zero initials) as in Sec. 4.5.

How "converge toward the valley bottom" is checked. Everything is compared at equal energy
height, on the CDPQEG bottom's energy contours (20, evenly spaced from e0 to e_f; at each the
bottom is the least-drag point, ``taem_guidance.laws.valley``), with the optimal trajectories
interpolated linearly in energy. On a contour of constant energy the velocity fixes the altitude
(h = e - V^2/2g), so the distance between two points at the same energy in the V-h plane is set by
their velocity difference alone: dh = -V dV / g, about 25 ft of altitude per ft/s at 800 ft/s.
"The second half" is the lower half of the energy span, e < (e0 + e_f)/2 = 59,740 ft.

* The three optima approach each other: the spread (max - min) of their velocities at equal
  energy, 200 ft/s at e0 by construction, never grows by more than 1 ft/s above its smallest
  value at higher energies, and is under 2 ft/s over the whole second half. Measured: 200, 190,
  170, 123, 45, 35, 2.2, 2.0, 2.0 ft/s down to 66,900 ft, at most 0.6 ft/s (14 ft of altitude)
  in the second half.
* Each approaches the bottom: its velocity differs from the bottom's by at most 15 ft/s (and its
  altitude by at most 400 ft) over the second half, under a quarter of its distance at e0.
  Measured: at e0 160, 260, 60 ft/s (7,000, 11,900, 2,500 ft) for cases 1, 2, 3; over the second
  half at most 7.3 ft/s and 178 ft for every case. What is left is about the resolution of the
  bottom itself, which lies on a 10 ft/s x 1,000 ft grid interpolated bilinearly (RangeOpt.m's).
* Fig. 4.30: over the second half the optimal flight-path angles lie closer to the CDPQEG
  bottom's than to the CVQEG bottom's: mean |gamma - gamma_bottom| measured 0.68 deg against
  1.04 deg for every case.

Ranges. The thesis gives a number only for case 1, 524,775.5 ft (Sec. 3.2: 317.9 ft short of the
65-node 525,093.4 ft; 816.9 s of flight); for cases 2 and 3 Fig. 4.31 shows only "little
difference between the ranges". Measured 524,776.7 ft / 816.8 s, and 517,466.7 and 529,064.4 ft:
each within 3 % of case 1 (2.2 % at most measured), and each beats max L/D flown from its own
initial condition (499,008.5 and 514,604.7 ft).
"""

import numpy as np
import pytest

from taem_guidance.laws.offline import fly
from taem_guidance.laws.qeg import QegMode
from taem_guidance.laws.valley import ValleyBottom, default_energies_ft, drag_valley, valley_bottom
from taem_guidance.prediction.optimize import OptimizationResult, OptimizerOptions, optimize_case
from taem_guidance.prediction.predict import Trajectory, predict_profile
from taem_sim.case import FlightCase
from taem_sim.constants import RAD_TO_DEG

NOMINAL = FlightCase()
# Table 4.3, cases 1-3.
CASES = (NOMINAL, NOMINAL.with_energy(1600.0), NOMINAL.with_energy(1400.0))
NODE_COUNT = 17
CONTOUR_COUNT = 20
# Thesis Sec. 3.2: the 17-node zero-initials optimum undershoots 525,093.4 ft by 317.9 ft, in 816.9 s.
THESIS_CASE_1_RANGE_FT = 525_093.4 - 317.9
THESIS_CASE_1_TIME_S = 816.9

INITIAL_VELOCITY_SPREAD_FPS = 200.0
SPREAD_GROWTH_TOLERANCE_FPS = 1.0
SECOND_HALF_MAX_SPREAD_FPS = 2.0
SECOND_HALF_MAX_VELOCITY_ERROR_FPS = 15.0
SECOND_HALF_MAX_ALTITUDE_ERROR_FT = 400.0
MAX_RANGE_DIFFERENCE_FROM_CASE_1 = 0.03


@pytest.fixture(scope="module")
def optima() -> list[tuple[OptimizationResult, Trajectory]]:
    """Each case's 17-node optimum and the trajectory it flies."""
    flown = []
    for case in CASES:
        result = optimize_case(case, OptimizerOptions(node_count=NODE_COUNT))
        state = np.array([case.velocity_fps, case.flight_path_angle_rad, 0.0, 0.0])
        flown.append((result, predict_profile(case.initial_energy_ft, case.final_energy_ft, state,
                                              result.node_energies_ft, result.deviations_deg)))
    return flown


def _bottom(mode: QegMode) -> ValleyBottom:
    return valley_bottom(drag_valley(mode), default_energies_ft(NOMINAL, CONTOUR_COUNT))


@pytest.fixture(scope="module")
def cdpqeg_bottom() -> ValleyBottom:
    bottom = _bottom(QegMode.CDPQEG)
    assert bottom.is_interior.all()
    return bottom


def _at(trajectory: Trajectory, values: np.ndarray, energies_ft: np.ndarray) -> np.ndarray:
    """``values`` (K, 1) of ``trajectory`` at ``energies_ft``, linear in energy (the grid descends)."""
    return np.interp(energies_ft, trajectory.energy_height_ft[::-1], values[::-1, 0])


def _second_half(energies_ft: np.ndarray) -> np.ndarray:
    return energies_ft < 0.5 * (NOMINAL.initial_energy_ft + NOMINAL.final_energy_ft)


def test_table_4_3_cases_share_the_nominal_energy_and_flight_path_angle():
    assert [round(case.altitude_ft, 1) for case in CASES] == [70_000.0, 65_182.4, 74_506.7]
    for case in CASES:
        assert case.initial_energy_ft == pytest.approx(104_966.1, abs=0.05)
        assert case.flight_path_angle_deg == -7.56


def test_every_case_converges_and_beats_its_own_max_ld(optima):
    for case, (result, _) in zip(CASES, optima):
        assert result.converged and result.node_energies_ft.size == NODE_COUNT
        assert result.range_ft > fly(case, "max-ld").final()["range_ft"]


def test_ranges_match_the_thesis_and_differ_little_as_in_fig_4_31(optima):
    case_1 = optima[0][0]
    assert case_1.range_ft == pytest.approx(THESIS_CASE_1_RANGE_FT, rel=1e-4)
    assert case_1.flight_time_s == pytest.approx(THESIS_CASE_1_TIME_S, abs=2.0)
    for result, _ in optima[1:]:
        assert result.range_ft == pytest.approx(case_1.range_ft, rel=MAX_RANGE_DIFFERENCE_FROM_CASE_1)


def test_velocity_spread_between_the_cases_shrinks_as_energy_decreases(optima, cdpqeg_bottom):
    energies = cdpqeg_bottom.energy_height_ft
    velocities = np.array([_at(trajectory, trajectory.velocity_fps, energies) for _, trajectory in optima])
    spread = np.ptp(velocities, axis=0)
    assert spread[0] == pytest.approx(INITIAL_VELOCITY_SPREAD_FPS, abs=1e-6)
    smallest_so_far = np.minimum.accumulate(spread)
    assert np.all(spread[1:] <= smallest_so_far[:-1] + SPREAD_GROWTH_TOLERANCE_FPS)
    assert spread[_second_half(energies)].max() < SECOND_HALF_MAX_SPREAD_FPS


def test_optimal_trajectories_converge_on_the_cdpqeg_valley_bottom(optima, cdpqeg_bottom):
    energies = cdpqeg_bottom.energy_height_ft
    second_half = _second_half(energies)
    for _, trajectory in optima:
        velocity_error = np.abs(_at(trajectory, trajectory.velocity_fps, energies) - cdpqeg_bottom.velocity_fps)
        altitude_error = np.abs(_at(trajectory, trajectory.altitude_ft, energies) - cdpqeg_bottom.altitude_ft)
        assert velocity_error[second_half].max() < SECOND_HALF_MAX_VELOCITY_ERROR_FPS
        assert altitude_error[second_half].max() < SECOND_HALF_MAX_ALTITUDE_ERROR_FT
        assert velocity_error[second_half].max() < 0.25 * velocity_error[0]
        assert altitude_error[second_half].max() < 0.25 * altitude_error[0]


def test_flight_path_angles_favour_the_cdpqeg_bottom_over_cvqeg_as_in_fig_4_30(optima, cdpqeg_bottom):
    energies = cdpqeg_bottom.energy_height_ft
    second_half = _second_half(energies)
    cvqeg_bottom = _bottom(QegMode.CVQEG)
    for _, trajectory in optima:
        gamma = _at(trajectory, trajectory.flight_path_angle_rad, energies)[second_half]
        to_cdpqeg = np.abs(gamma - cdpqeg_bottom.flight_path_angle_rad[second_half]).mean() * RAD_TO_DEG
        to_cvqeg = np.abs(gamma - cvqeg_bottom.flight_path_angle_rad[second_half]).mean() * RAD_TO_DEG
        assert to_cdpqeg < to_cvqeg
