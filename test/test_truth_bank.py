"""taem_sim.truth in three degrees of freedom: the bank angle as a second control, heading and
crossrange as states, and a crosswind; wings level in calm crosswind it is the thesis's vertical
plane, to round-off."""

import math

import numpy as np
import pytest

from taem_sim.case import FlightCase
from taem_sim.constants import BANK_MAX_DEG, DEG_TO_RAD, MASS_SLUG
from taem_sim.dispersions import Dispersions
from taem_sim.dynamics import banked_time_rates_in_air, forces_in_air, time_rates_in_air
from taem_sim.truth import TruthVehicle, fly

DISPERSED = Dispersions(tailwind_fps=-50.0, tailwind_shear_per_s=0.001, lift_scale=0.95, drag_scale=1.05,
                        density_scale=0.95, alpha_time_constant_s=0.3, alpha_rate_limit_deg_s=8.0,
                        wind_noise_sigma_fps=10.0, seed=3, jet_peak_tailwind_fps=40.0, density_perturbation_sigma=0.02)
# The same flights before the bank was added (taem_sim.truth at 05b7759): the vertical plane, to the bit
# when the kernels compile in the order of tools/compile_kernels.py; a clean clone's CI compiled them
# otherwise once and the dispersed flight came 1 ulp off (459,300.45704611274 ft), so to 1e-13.
NOMINAL_MAX_LD_RANGE_FT = 508996.65196631645
DISPERSED_MAX_LD_RANGE_FT = 459300.4570461127


def test_wings_level_without_crosswind_is_the_vertical_plane():
    nominal = fly(TruthVehicle(FlightCase()))
    dispersed = fly(TruthVehicle(FlightCase(), DISPERSED))
    assert (nominal.range_ft, dispersed.range_ft) == pytest.approx((NOMINAL_MAX_LD_RANGE_FT, DISPERSED_MAX_LD_RANGE_FT),
                                                                   rel=1e-13, abs=0.0)
    for final in (nominal, dispersed):
        assert final.heading_rad == 0.0 and final.crossrange_ft == 0.0 and final.bank_deg == 0.0


def test_the_vertical_plane_rates_are_the_banked_rates_at_zero_bank_and_heading():
    velocity, gamma, alpha, density, sound_speed = 900.0, -0.1, 8.0, 6e-4, 990.0
    plane = time_rates_in_air(velocity, gamma, alpha, density, sound_speed, 20.0, 0.002, 1.02, 0.97)
    banked = banked_time_rates_in_air(velocity, gamma, 0.0, alpha, 0.0, density, sound_speed, 20.0, 0.0, 0.002, 0.0,
                                      1.02, 0.97)
    assert banked[:4] == plane and banked[5] == 0.0


def test_a_positive_bank_turns_right_at_the_rate_of_the_lift_across_the_velocity():
    velocity, gamma, alpha, density, sound_speed, bank = 900.0, -0.1, 8.0, 6e-4, 990.0, 30.0 * DEG_TO_RAD
    lift, _ = forces_in_air(velocity, alpha, density, sound_speed)
    rates = banked_time_rates_in_air(velocity, gamma, 0.0, alpha, bank, density, sound_speed)
    level = banked_time_rates_in_air(velocity, gamma, 0.0, alpha, 0.0, density, sound_speed)
    assert rates[4] == pytest.approx(-lift * math.sin(bank) / (MASS_SLUG * velocity * math.cos(gamma)), rel=1e-14)
    assert rates[1] == pytest.approx(level[1] - lift * (1.0 - math.cos(bank)) / (MASS_SLUG * velocity), rel=1e-12)
    assert rates[0] == level[0]   # the bank tilts the lift, not the drag


def test_left_and_right_banks_fly_mirror_images():
    right = fly(TruthVehicle(FlightCase(), DISPERSED), bank_deg=20.0)
    left = fly(TruthVehicle(FlightCase(), DISPERSED), bank_deg=-20.0)
    assert right.crossrange_ft < -10000.0 and right.heading_rad < -1.0
    assert (left.crossrange_ft, left.heading_rad) == (-right.crossrange_ft, -right.heading_rad)
    assert (left.range_ft, left.velocity_fps, left.time_s) == (right.range_ft, right.velocity_fps, right.time_s)


def test_a_steady_bank_spends_range_on_the_turn():
    level = fly(TruthVehicle(FlightCase()))
    banked = fly(TruthVehicle(FlightCase()), bank_deg=30.0)
    # The glide turns through more than a half circle: less downrange, and less ground covered
    # as well (the lift left for the glide is cos(30 deg) of it).
    assert banked.heading_rad < -math.pi
    assert banked.range_ft < 0.2 * level.range_ft and banked.time_s < level.time_s


def test_a_crosswind_drifts_the_vehicle_across_the_track_without_turning_it():
    calm = fly(TruthVehicle(FlightCase()))
    drifted = fly(TruthVehicle(FlightCase(), Dispersions(crosswind_fps=30.0)))
    assert drifted.heading_rad == 0.0 and drifted.range_ft == calm.range_ft
    assert drifted.crossrange_ft == pytest.approx(30.0 * drifted.time_s, rel=1e-12)


def test_a_crosswind_shear_is_an_inertial_force_across_the_track():
    # A crosswind to +y that weakens as the vehicle descends: the vehicle keeps the momentum of the
    # stronger wind above, so relative to the air below it moves towards +y and its heading turns left.
    sheared = fly(TruthVehicle(FlightCase(), Dispersions(crosswind_shear_per_s=0.001)))
    assert sheared.heading_rad > 0.05
    reversed_shear = fly(TruthVehicle(FlightCase(), Dispersions(crosswind_shear_per_s=-0.001)))
    assert reversed_shear.heading_rad == pytest.approx(-sheared.heading_rad, rel=1e-9)


def test_bank_commands_are_limited_and_non_finite_ones_refused_with_the_alpha():
    vehicle = TruthVehicle(FlightCase())
    assert vehicle.command(5.0, 90.0) and vehicle.bank_command_deg == BANK_MAX_DEG
    assert vehicle.command(5.0, -90.0) and vehicle.bank_command_deg == -BANK_MAX_DEG
    assert not vehicle.command(7.0, math.nan)
    assert (vehicle.alpha_command_deg, vehicle.bank_command_deg) == (5.0, -BANK_MAX_DEG)
    assert vehicle.step().bank_deg == -BANK_MAX_DEG


def test_the_banked_rates_take_arrays_as_the_vertical_plane_rates_do():
    velocity = np.array([800.0, 900.0])
    rates = banked_time_rates_in_air(velocity, np.array([-0.1, -0.2]), 0.0, 8.0, 0.3, 6e-4, 990.0)
    assert all(np.shape(rate) == (2,) for rate in rates)
    assert np.all(rates[4] < 0.0)
