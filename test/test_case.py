"""taem_sim.case.FlightCase: the thesis's cases, and what it refuses with which message."""

import math

import pytest

from taem_sim.case import FlightCase


def test_default_case_is_table_3_1():
    """V0 1500 ft/s, h0 70,000 ft, gamma0 -7.56 deg; e0 104,966.1 ft, ef 14,514.8 ft (printed to 0.1 ft)."""
    case = FlightCase()
    assert (case.velocity_fps, case.altitude_ft, case.flight_path_angle_deg) == (1500.0, 70000.0, -7.56)
    assert case.initial_energy_ft == pytest.approx(104966.1, abs=0.05)
    assert case.final_energy_ft == pytest.approx(14514.8, abs=0.05)
    assert case.flight_path_angle_rad == pytest.approx(-7.56 * math.pi / 180.0, rel=1e-15)


@pytest.mark.parametrize("velocity_fps, altitude_ft", [(1600.0, 65182.4), (1400.0, 74506.7)])
def test_with_energy_gives_the_table_4_3_cases(velocity_fps, altitude_ft):
    """Cases 2 and 3: same e0 and gamma0 at another velocity; altitudes printed to 0.1 ft."""
    nominal = FlightCase()
    case = nominal.with_energy(velocity_fps)
    assert case.velocity_fps == velocity_fps
    assert case.altitude_ft == pytest.approx(altitude_ft, abs=0.05)
    assert case.initial_energy_ft == pytest.approx(nominal.initial_energy_ft, rel=1e-14)
    assert case.flight_path_angle_deg == nominal.flight_path_angle_deg
    assert case.final_energy_ft == nominal.final_energy_ft


def test_with_energy_validates_the_new_case():
    """At 3000 ft/s the kinetic energy alone exceeds e0: the altitude would be negative."""
    with pytest.raises(ValueError, match=r"initial altitude = -34898\.4 ft is outside the allowed range \[0, 150000\] ft"):
        FlightCase().with_energy(3000.0)


@pytest.mark.parametrize("field, value, message", [
    ("velocity_fps", float("nan"), r"initial velocity must be a finite number, got nan"),
    ("velocity_fps", float("inf"), r"initial velocity must be a finite number, got inf"),
    ("velocity_fps", 1e6, r"initial velocity = 1e\+06 ft/s is outside the allowed range \[100, 3000\] ft/s"),
    ("velocity_fps", -1500.0, r"initial velocity = -1500 ft/s is outside the allowed range"),
    ("altitude_ft", -1.0, r"initial altitude = -1 ft is outside the allowed range \[0, 150000\] ft"),
    ("flight_path_angle_deg", 90.0, r"initial flight-path angle = 90 deg is outside the allowed range \[-60, 60\] deg"),
    ("final_velocity_fps", float("-inf"), r"final velocity must be a finite number, got -inf"),
    ("final_altitude_ft", 2e5, r"final altitude = 200000 ft is outside the allowed range \[0, 150000\] ft"),
])
def test_flight_case_refuses_values_outside_the_envelope_by_name(field, value, message):
    with pytest.raises(ValueError, match=message):
        FlightCase(**{field: value})


def test_flight_case_refuses_a_final_energy_above_the_initial_energy():
    with pytest.raises(ValueError, match=r"A&L-interface energy height \(124514\.8 ft\) must be below the initial "
                                         r"energy height \(104966\.1 ft\): an unpowered glider only loses energy"):
        FlightCase(final_altitude_ft=120000.0)
