"""The plan-tracking law: its gains place the error poles where the docstring says, and it holds a
plan that open loop would leave under a model error."""

import numpy as np
import pytest

from taem_guidance.estimation.tracking import (
    MAX_CORRECTION_DEG, TRACKING_DAMPING, ZERO_GAINS, TrackingGains, error_dynamics, tracking_correction_deg,
    tracking_gains,
)
from taem_sim.aero import alpha_star_deg
from taem_sim.dynamics import energy_height_ft, flight_condition

# From the start of the glide (Mach 1.5 at 70,000 ft) to near the interface (539 ft/s at 10,000 ft).
POINTS = [(1500.0, 70000.0, -0.13), (900.0, 40000.0, -0.08), (539.0, 10000.0, -0.15)]


@pytest.mark.parametrize("velocity_fps, altitude_ft, gamma_rad", POINTS)
@pytest.mark.parametrize("frequency_rad_s", [0.1, 0.2, 0.5])
def test_gains_place_the_error_poles_at_the_frequency_and_damping(velocity_fps, altitude_ft, gamma_rad,
                                                                   frequency_rad_s):
    energy = float(energy_height_ft(velocity_fps, altitude_ft))
    alpha = float(alpha_star_deg(flight_condition(np.array([velocity_fps]), np.array([altitude_ft]))[0])[0])
    a, b = error_dynamics(energy, velocity_fps, gamma_rad, alpha)
    gains = tracking_gains(energy, velocity_fps, gamma_rad, alpha, frequency_rad_s)
    closed = a - np.outer(b, [gains.velocity_deg_per_fps, gains.flight_path_angle_deg_per_rad])
    poles = np.linalg.eigvals(closed)
    expected = frequency_rad_s * (-TRACKING_DAMPING + 1j * np.sqrt(1 - TRACKING_DAMPING ** 2))
    assert sorted(poles, key=lambda p: p.imag) == pytest.approx([expected.conjugate(), expected], rel=1e-6)
    # The open-loop phugoid: lightly damped, near sqrt(2) g / V.
    open_poles = np.linalg.eigvals(a)
    assert abs(open_poles[0]) == pytest.approx(np.sqrt(2.0) * 32.174 / velocity_fps, rel=0.6)


def test_more_lift_is_commanded_when_slow_or_below_the_plan():
    energy = float(energy_height_ft(900.0, 40000.0))
    gains = tracking_gains(energy, 900.0, -0.08, 6.0, 0.2)
    assert gains.flight_path_angle_deg_per_rad > 0.0
    below, _ = tracking_correction_deg(gains, 0.0, -0.01)
    assert below > 0.0


def test_correction_is_limited_and_says_so_and_zero_frequency_is_open_loop():
    gains = TrackingGains(1.0, 100.0)
    assert tracking_correction_deg(gains, -100.0, 0.0) == (MAX_CORRECTION_DEG, True)
    assert tracking_correction_deg(gains, 1.0, 0.0) == (-1.0, False)
    assert tracking_correction_deg(gains, float("nan"), 0.0) == (0.0, True)
    assert tracking_gains(20000.0, 900.0, -0.08, 6.0, 0.0) == ZERO_GAINS
