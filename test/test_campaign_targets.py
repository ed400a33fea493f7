"""Runway targets drawn per flight (campaign/targets.py, the dispersion file's target section) and the
campaign rows that judge the runway guidance."""

import itertools
import math
import os
import subprocess
import time

import numpy as np
import pytest

from conftest import REPO, VENV_PYTHON
from taem_guidance.campaign.runner import CampaignSettings, fly_flight
from taem_guidance.campaign.spec import DispersionSpec, Uniform
from taem_guidance.campaign.targets import nominal_footprint

RUNWAY_FILE = REPO / "config" / "dispersions_runway.yaml"


def test_targets_are_drawn_inside_the_nominal_footprint_band_per_flight():
    spec = DispersionSpec.load(RUNWAY_FILE)
    assert spec.targets.footprint_band == 0.8 and spec.targets.heading_offset == Uniform(-30.0, 30.0)
    reach = nominal_footprint(spec.case)
    targets = [spec.draw(2027, flight).target for flight in range(60)]
    for target in targets:
        assert reach.reaches(target.downrange_ft, target.crossrange_ft, 0.8)
        bearing = math.atan2(target.crossrange_ft, target.downrange_ft)
        assert abs(math.degrees(math.remainder(target.heading_rad - bearing, 2.0 * math.pi))) <= 30.0
    # Spread over the footprint (it reaches behind the start), and from (seed, flight) alone.
    downrange = np.array([t.downrange_ft for t in targets])
    assert downrange.min() < 0.0 < downrange.max()
    assert spec.draw(2027, 7).target == targets[7] and spec.draw(2028, 7).target != targets[7]
    # The other quantities' draws are those of the same file without a target section.
    without = DispersionSpec.from_mapping({key: value for key, value in spec.to_mapping().items() if key != "target"})
    assert without.draw(2027, 7).values == spec.draw(2027, 7).values and without.draw(2027, 7).target is None
    assert DispersionSpec.from_mapping(spec.to_mapping()) == spec


def test_the_draws_do_not_depend_on_the_machine_s_speed(monkeypatch):
    """A cold numba compile inside the nominal footprint's solve (a rerun draws before any kernel is loaded)
    must not stop it: here every reading of the clock is 5 s after the last (about 40 in that solve)."""
    real_clock, readings = time.perf_counter, itertools.count()
    monkeypatch.setattr(time, "perf_counter", lambda: real_clock() + 5.0 * next(readings))
    spec = DispersionSpec.load(RUNWAY_FILE)
    nominal_footprint.cache_clear()
    try:
        slow = spec.draw(2027, 3).target
    finally:
        nominal_footprint.cache_clear()
    monkeypatch.undo()
    assert slow == spec.draw(2027, 3).target


@pytest.mark.parametrize("section, message", [
    ({"footprint_band": 0.0}, "footprint_band: must be in"),
    ({"footprint_band": 1.5}, "footprint_band: must be in"),
    ({"heading_offset_deg": 10.0}, "target: must be a mapping with footprint_band"),
    ({"footprint_band": 0.5, "runway": 1}, "target: must be a mapping with footprint_band"),
    ({"footprint_band": "wide"}, "target.footprint_band: must be a number"),
])
def test_bad_target_sections_are_refused_with_the_key(section, message):
    with pytest.raises(ValueError, match=message):
        DispersionSpec.from_mapping({"target": section})


@pytest.mark.campaign
def test_a_runway_flight_row_carries_the_miss_the_heading_error_and_the_reach():
    spec = DispersionSpec.load(RUNWAY_FILE)
    row = fly_flight(spec, CampaignSettings(flights=1, seed=2027, reference_sample=0), 3)
    target = spec.draw(2027, 3).target
    assert row["success"] and row["error"] == ""
    assert (row["target_downrange_ft"], row["target_crossrange_ft"]) == (target.downrange_ft, target.crossrange_ft)
    assert row["target_heading_deg"] == pytest.approx(math.degrees(target.heading_rad))
    assert 0.0 <= row["target_miss_ft"] < 1000.0 and abs(row["heading_error_deg"]) < 5.0
    assert math.hypot(row["target_miss_along_ft"], row["target_miss_left_ft"]) == pytest.approx(row["target_miss_ft"])
    assert row["target_reachable"] is True and row["target_plan_miss_ft"] < 500.0
    assert abs(row["final_velocity_error_fps"]) < 30.0 and abs(row["final_altitude_error_ft"]) < 500.0


def test_the_taem_command_draws_the_targets_of_the_campaign_s_workers_whatever_the_blas_threads():
    """The workers run one OpenBLAS thread; the taem command sets it too, before numpy loads, so that
    `taem campaign rerun` draws the campaign's target (with two threads flight 27's moved 1,028 ft)."""
    code = ("import taem_guidance.cli.main; from taem_guidance.campaign.spec import DispersionSpec; "
            f"print(repr(DispersionSpec.load({str(RUNWAY_FILE)!r}).draw(2027, 27).target.downrange_ft))")
    drawn = [subprocess.run([str(VENV_PYTHON), "-c", code], capture_output=True, text=True, timeout=300, check=True,
                            env={**os.environ, "OPENBLAS_NUM_THREADS": threads}).stdout for threads in ("1", "2")]
    assert drawn[0] == drawn[1] and float(drawn[0]) == pytest.approx(-8231.5, abs=1.0)
