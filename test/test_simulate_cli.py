"""`taem simulate`: the max-L/D nominal against the thesis, in process and through the command line,
and the one-line refusals of bad input."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from taem_guidance.laws.offline import fly
from taem_sim.case import FlightCase
from taem_sim.constants import RAD_TO_DEG
from taem_sim.dynamics import energy_height_ft

REPO = Path(__file__).resolve().parents[1]

# Thesis Sec. 3.2/4.4 (Table 3.1 case): 508,991.2 ft in 782.9 s, ending near 400 ft/s at ~12,000 ft.
THESIS_RANGE_FT = 508991.2
THESIS_TIME_S = 782.9
# ode45 (MaxStep 1,000 ft) against our RK4: an independent port gave 508,992.6 ft with ode45 and
# 508,995.9 ft at tight tolerances; ours is 508,995.0 ft (+0.0008 %). 0.05 % is the thesis's
# integration noise with a wide margin, and far below any modelling error (1 % in lift moves the
# range by ~1 %). The time is printed to 0.1 s; measured 782.89 s.
RANGE_REL_TOLERANCE = 5e-4
TIME_TOLERANCE_S = 0.5
# "Near 400 ft/s, ~12,000 ft" (read from the thesis's plots): measured 397.1 ft/s, 12,064 ft.
FINAL_VELOCITY_FPS, FINAL_VELOCITY_TOLERANCE_FPS = 400.0, 5.0
FINAL_ALTITUDE_FT, FINAL_ALTITUDE_TOLERANCE_FT = 12000.0, 150.0


def _taem(*args: str) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(filter(None, [str(REPO), os.environ.get("PYTHONPATH")])))
    return subprocess.run([sys.executable, "-m", "taem_guidance.cli.main", *args], capture_output=True, text=True,
                          cwd=REPO, env=env, timeout=120)


@pytest.fixture(scope="module")
def nominal():
    """The in-process trajectory; computing it first also fills numba's cache for the subprocesses."""
    return fly(FlightCase(), "max-ld")


def test_max_ld_nominal_range_matches_thesis(nominal):
    final = nominal.final()
    assert final["range_ft"] == pytest.approx(THESIS_RANGE_FT, rel=RANGE_REL_TOLERANCE)
    assert final["time_s"] == pytest.approx(THESIS_TIME_S, abs=TIME_TOLERANCE_S)
    assert final["velocity_fps"] == pytest.approx(FINAL_VELOCITY_FPS, abs=FINAL_VELOCITY_TOLERANCE_FPS)
    assert final["altitude_ft"] == pytest.approx(FINAL_ALTITUDE_FT, abs=FINAL_ALTITUDE_TOLERANCE_FT)
    assert energy_height_ft(final["velocity_fps"], final["altitude_ft"]) == pytest.approx(
        FlightCase().final_energy_ft, abs=1e-6)


def test_simulate_json_reports_the_max_ld_nominal(nominal):
    result = _taem("simulate", "--json")
    assert result.returncode == 0, result.stderr
    report = json.loads(result.stdout)
    final = nominal.final()
    assert report["range_ft"] == pytest.approx(THESIS_RANGE_FT, rel=RANGE_REL_TOLERANCE)
    assert report["time_s"] == pytest.approx(THESIS_TIME_S, abs=TIME_TOLERANCE_S)
    assert report["final"]["velocity_fps"] == pytest.approx(FINAL_VELOCITY_FPS, abs=FINAL_VELOCITY_TOLERANCE_FPS)
    assert report["final"]["altitude_ft"] == pytest.approx(FINAL_ALTITUDE_FT, abs=FINAL_ALTITUDE_TOLERANCE_FT)
    # The command prints the same trajectory as the library computes (JSON keeps every digit).
    assert report["range_ft"] == final["range_ft"]
    assert report["time_s"] == final["time_s"]
    assert report["final"]["flight_path_angle_deg"] == pytest.approx(final["flight_path_angle_rad"] * RAD_TO_DEG,
                                                                     rel=1e-15)


def test_simulate_prints_a_table_without_json(nominal):
    result = _taem("simulate")
    assert result.returncode == 0, result.stderr
    rows = {line[:18].strip(): line[18:].split() for line in result.stdout.splitlines()}
    assert rows["controller"] == ["max-ld"]
    assert rows["range"] == [f"{nominal.final()['range_ft']:.1f}", "ft"]
    assert rows["flight time"] == [f"{nominal.final()['time_s']:.1f}", "s"]
    assert rows["final velocity"] == [f"{nominal.final()['velocity_fps']:.1f}", "ft/s"]
    assert rows["final altitude"] == [f"{nominal.final()['altitude_ft']:.1f}", "ft"]


@pytest.mark.parametrize("args, message", [
    (["--h0-ft=-5"], "initial altitude = -5 ft is outside the allowed range [0, 150000] ft"),
    (["--hf-ft", "120000"], "the A&L-interface energy height (124514.8 ft) must be below the initial energy height"),
    (["--v0-fps", "nan"], "initial velocity must be a finite number, got nan"),
    (["--gamma0-deg", "inf"], "initial flight-path angle must be a finite number, got inf"),
    (["--v0-fps", "1e6"], "initial velocity = 1e+06 ft/s is outside the allowed range [100, 3000] ft/s"),
    # Inside the envelope but no flight: the max-L/D glide reaches the ground before e_f = 155 ft ...
    (["--vf-fps", "100", "--hf-ft", "0"], "the vehicle reaches the ground (altitude -48 ft at energy height"),
    # ... and 100 ft/s at 150,000 ft (0.02 psf) is a fall that energy steps cannot integrate.
    (["--v0-fps", "100", "--h0-ft", "150000"], "the energy-height integration breaks down below energy height "
                                               "150155.4 ft, where the dynamic pressure is 0.0166 psf"),
])
def test_simulate_refuses_bad_input_with_one_line_and_status_2(nominal, args, message):
    result = _taem("simulate", *args)
    assert result.returncode == 2
    assert result.stdout == ""
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith("taem simulate: error: ")
    assert message in lines[0]


def test_simulate_rejects_a_malformed_number_without_traceback():
    """argparse's own refusal: usage and one error line, status 2."""
    result = _taem("simulate", "--v0-fps", "fast")
    assert result.returncode == 2
    assert "Traceback" not in result.stderr
    assert result.stderr.strip().splitlines()[-1] == ("taem simulate: error: argument --v0-fps: invalid float value: 'fast' "
                                                      "(see taem simulate --help)")


def test_simulate_flies_a_profile_files_air(nominal, tmp_path):
    """A profile of the thesis atmosphere flies the thesis's glide (within feet: log-linear rows
    250 m apart); NRLMSIS air another, the one the library computes with that model air."""
    from taem_guidance.prediction import model_air
    from taem_guidance.prediction.predict import PredictionModel
    from taem_sim.air_profile import msis_profile, parse_time_utc, read_profile, thesis_profile

    thesis_file, cape_file = tmp_path / "thesis.csv", tmp_path / "cape.csv"
    thesis_profile().write_csv(thesis_file)
    msis_profile(28.5, -80.6, parse_time_utc("2026-07-15T12:00")).write_csv(cape_file)
    thesis = _taem("simulate", "--json", "--atmosphere-file", str(thesis_file))
    assert thesis.returncode == 0, thesis.stderr
    report = json.loads(thesis.stdout)
    assert report["atmosphere"] == str(thesis_file)
    assert report["range_ft"] == pytest.approx(nominal.final()["range_ft"], abs=5.0)
    cape = json.loads(_taem("simulate", "--json", "--atmosphere-file", str(cape_file)).stdout)
    expected = fly(FlightCase(), "max-ld", model=PredictionModel(air=model_air.from_profile(read_profile(cape_file))))
    assert cape["range_ft"] == expected.final()["range_ft"]
    assert abs(cape["range_ft"] - nominal.final()["range_ft"]) > 1000.0
    bad = tmp_path / "bad.csv"
    bad.write_text("altitude_m,density_kg_m3,temperature_k\n0,1.2,288\n0,1.1,280\n")
    refused = _taem("simulate", "--atmosphere-file", str(bad))
    assert (refused.returncode, refused.stderr) == (2, f"taem simulate: error: {bad} line 3: altitude_m = 0 does not "
                                                       "ascend (the row before has 0); rows must be in strictly "
                                                       "ascending altitude\n")
