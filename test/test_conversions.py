"""taem_sim.ros.conversions: messages <-> core values both ways (SI <-> ft, Time <-> stamps), and the
guidance node's sample from a state message. Builds messages in process; starts nothing."""

import math

import pytest
from builtin_interfaces.msg import Time
from taem_msgs.msg import AlphaCommand, FlightSummary

from taem_guidance.guidance import Command, CommandSource, VehicleSample
from taem_sim.case import FlightCase
from taem_sim.constants import FT_TO_M
from taem_sim.ros.conversions import (
    alpha_command_message, command_alpha_deg, flight_summary_message, sim_time_message, stamp_of, time_message,
    vehicle_state, vehicle_state_message,
)
from taem_sim.sim_core import FlightEnd
from taem_sim.stamps import seconds
from taem_sim.truth import EndReason, TruthVehicle

STATE = TruthVehicle(FlightCase()).step()


def test_stamps_both_ways():
    assert (sim_time_message(819.95).sec, sim_time_message(819.95).nanosec) == (819, 950_000_000)
    assert stamp_of(Time(sec=3, nanosec=500_000_000)) == 3_500_000_000
    assert stamp_of(time_message(12_345_678_901)) == 12_345_678_901
    assert seconds(stamp_of(sim_time_message(0.05))) == 0.05


def test_vehicle_state_round_trip_si_and_back():
    message = vehicle_state_message(STATE)
    assert message.velocity == STATE.velocity_fps * FT_TO_M and message.alpha == pytest.approx(math.radians(
        STATE.alpha_deg), rel=1e-15)
    assert stamp_of(message.header.stamp) == round(STATE.time_s * 1e9) and message.header.frame_id == "taem"
    back = vehicle_state(message)
    for name, value in vars(STATE).items():
        assert getattr(back, name) == pytest.approx(value, rel=1e-14), name


def test_the_guidance_sample_of_a_state_message_is_in_feet():
    message = vehicle_state_message(STATE)
    state = vehicle_state(message)
    sample = VehicleSample(stamp_of(message.header.stamp), state.velocity_fps, state.flight_path_angle_rad,
                           state.altitude_ft, state.range_ft, state.time_s)
    assert sample.energy_ft == pytest.approx(STATE.energy_height_ft, rel=1e-12)
    assert sample.stamp_s == pytest.approx(STATE.time_s, abs=1e-9)


def test_command_both_ways():
    stamp = Time(sec=1, nanosec=2)
    message = alpha_command_message(Command(7.5, CommandSource.CDPQEG, 0, 4_100_000_000), stamp)
    assert isinstance(message, AlphaCommand) and message.source == AlphaCommand.SOURCE_CDPQEG
    assert command_alpha_deg(message) == pytest.approx(7.5, rel=1e-15)
    assert stamp_of(message.state_stamp) == 4_100_000_000 and message.header.stamp == stamp


def test_flight_summary_of_a_flight_end():
    case = FlightCase()
    summary = flight_summary_message(FlightEnd(EndReason.TIME_LIMIT, STATE, case, 1, 2, 3, 4))
    assert summary.end_reason == FlightSummary.END_ABORTED
    assert (summary.steps, summary.command_timeouts) == (1, 2)
    assert summary.target_energy_height == case.final_energy_ft * FT_TO_M
    assert summary.range == STATE.range_ft * FT_TO_M and summary.flight_time == STATE.time_s
