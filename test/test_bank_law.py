"""taem_guidance.guidance.bank: the bank command, wings level or towards a target, and its settings."""

import math
from dataclasses import replace

import pytest

from taem_guidance.campaign.flight import LoopSettings, fly_closed_loop
from taem_guidance.guidance import PARAMETER_DEFAULTS, GuidanceSettings, VehicleSample
from taem_guidance.guidance.bank import TO_TARGET_MAX_BANK_DEG, BankLaw, Target, bank_deg, wrapped_rad
from taem_sim.case import FlightCase

SAMPLE = VehicleSample(0, 1000.0, -0.1, 50000.0, 100000.0, 100.0)


def test_wings_level_never_banks():
    assert bank_deg(BankLaw.WINGS_LEVEL, Target(200000.0, 50000.0, 0.0), SAMPLE) == 0.0
    assert bank_deg(BankLaw.HEADING_TO_TARGET, None, SAMPLE) == 0.0


def test_heading_to_target_banks_towards_the_bearing_and_saturates():
    ahead = Target(200000.0, 0.0, 0.0)
    assert bank_deg(BankLaw.HEADING_TO_TARGET, ahead, SAMPLE) == 0.0
    # A target a little to the left: bank left (negative), 1.5 deg per deg of heading error.
    left = Target(200000.0, 10000.0, 0.0)
    bearing_deg = math.degrees(math.atan2(10000.0, 100000.0))
    assert bank_deg(BankLaw.HEADING_TO_TARGET, left, SAMPLE) == pytest.approx(-1.5 * bearing_deg)
    # Far to the right, and behind: the full bank to the right, the shorter way round.
    assert bank_deg(BankLaw.HEADING_TO_TARGET, Target(100000.0, -300000.0, 0.0), SAMPLE) == TO_TARGET_MAX_BANK_DEG
    # Flying back towards the left (heading 170 deg) with the target ahead on x: turning right is the shorter
    # way round; at -170 deg, turning left.
    target_ahead = Target(300000.0, 0.0, 0.0)
    assert bank_deg(BankLaw.HEADING_TO_TARGET, target_ahead, replace(SAMPLE, heading_rad=math.radians(170.0))) == \
        TO_TARGET_MAX_BANK_DEG
    assert bank_deg(BankLaw.HEADING_TO_TARGET, target_ahead, replace(SAMPLE, heading_rad=math.radians(-170.0))) == \
        -TO_TARGET_MAX_BANK_DEG


def test_angles_wrap_to_the_half_open_circle():
    assert wrapped_rad(3.0 * math.pi) == math.pi and wrapped_rad(-math.pi) == math.pi
    assert wrapped_rad(math.radians(190.0)) == pytest.approx(math.radians(-170.0))


def test_the_settings_take_a_target_in_si_and_fly_wings_level_without_one():
    settings = GuidanceSettings.from_parameters({**PARAMETER_DEFAULTS, "target_downrange_m": 30480.0,
                                                 "target_crossrange_m": -3048.0, "target_heading_rad": 0.1,
                                                 "bank_law": "heading_to_target"})
    assert settings.target == Target(pytest.approx(100000.0), pytest.approx(-10000.0), 0.1)
    assert settings.bank_law is BankLaw.HEADING_TO_TARGET
    assert GuidanceSettings.from_parameters(PARAMETER_DEFAULTS).target is None
    # Without a target (a campaign's flights get theirs from the dispersion file) the law is wings level.
    alone = GuidanceSettings.from_parameters({**PARAMETER_DEFAULTS, "bank_law": "heading_to_target"})
    assert alone.target is None and bank_deg(alone.bank_law, alone.target, SAMPLE) == 0.0


@pytest.mark.slow
def test_a_closed_loop_flight_banks_towards_its_target():
    case = FlightCase(final_altitude_ft=60000.0)
    base = GuidanceSettings.from_parameters({**PARAMETER_DEFAULTS, "interface_mode": "energy"})
    target = Target(140000.0, 20000.0, 0.0)
    level = fly_closed_loop(case, settings=LoopSettings(guidance=base))
    steered = fly_closed_loop(case, settings=LoopSettings(guidance=replace(
        base, target=target, bank_law=BankLaw.HEADING_TO_TARGET)))
    assert level.final.crossrange_ft == 0.0
    assert steered.final.crossrange_ft > 15000.0 and steered.final.heading_rad > 0.0
    assert target.miss_ft(steered.final.range_ft, steered.final.crossrange_ft) < \
        target.miss_ft(level.final.range_ft, level.final.crossrange_ft)


def test_a_point_is_placed_in_the_runway_s_axes():
    # A runway heading 90 deg (towards +crossrange, the TAEM frame's left): 100 ft further left is past the
    # point, 50 ft less downrange is left of the centreline (facing +y, -x is on the left).
    along_ft, left_ft = Target(1000.0, 2000.0, math.pi / 2.0).along_and_left_ft(950.0, 2100.0)
    assert (along_ft, left_ft) == (pytest.approx(100.0), pytest.approx(50.0))
    assert Target(0.0, 0.0, 0.0).along_and_left_ft(-30.0, 40.0) == (-30.0, 40.0)
