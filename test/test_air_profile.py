"""Atmosphere profiles (taem_sim.air_profile) and `taem atmosphere`: NRLMSIS through pymsis, profile
files, the thesis atmosphere as a profile, and every bad file refused with one line."""

import datetime
import json
from types import SimpleNamespace

import numpy as np
import pymsis
import pytest

from taem_guidance.cli.main import main
from taem_sim.air_profile import (
    AirProfile, ProfileError, msis_profile, read_profile, thesis_profile,
)
from taem_sim.atmosphere import piecewise_thermal, thesis_si
from taem_sim.constants import FT_TO_M, M_TO_FT

ALTITUDES_KFT = np.array([10, 20, 30, 40, 50, 60, 70.0])
ALTITUDES_M = ALTITUDES_KFT * 1000.0 * FT_TO_M
# Issue 24's table (NRLMSIS 2.1, F10.7 = 150, Ap = 4, 12:00 UTC): density ratio to the thesis
# atmosphere, to 3 decimals, and the temperature difference, to the kelvin.
SITES = {
    "Cape Canaveral, July": ((28.5, -80.6, datetime.datetime(2026, 7, 15, 12)),
                             [0.955, 0.966, 0.996, 1.069, 1.131, 1.095, 1.051], [14, 16, 14, 2, -12, -10, -4]),
    "Edwards, January": ((34.9, -117.9, datetime.datetime(2026, 1, 15, 12)),
                         [0.977, 0.975, 0.988, 1.014, 1.051, 1.049, 1.026], [3, 6, 5, 2, -6, -9, -8]),
    "Fairbanks, July": ((65.0, -147.0, datetime.datetime(2026, 7, 15, 12)),
                        [0.979, 0.984, 0.983, 0.971, 0.985, 1.009, 1.034], [2, 2, 2, 8, 9, 8, 6]),
}


@pytest.mark.parametrize("site", SITES)
def test_msis_profiles_give_the_published_ratios_to_the_thesis_atmosphere(site):
    (latitude, longitude, time), ratios, differences = SITES[site]
    profile = msis_profile(latitude, longitude, time, altitude_m=ALTITUDES_M)
    ratio, difference = profile.against_thesis(ALTITUDES_M)
    assert np.round(ratio, 3).tolist() == ratios
    assert np.round(difference).astype(int).tolist() == differences


def test_msis_profile_is_pymsis_itself_with_the_indices_given():
    time = datetime.datetime(2026, 7, 15, 12)
    profile = msis_profile(34.9, -117.9, time, altitude_m=ALTITUDES_M, f107=70.0, f107a=80.0, ap=15.0)
    n = ALTITUDES_M.size
    direct = pymsis.calculate(np.full(n, np.datetime64("2026-07-15T12:00")), np.full(n, -117.9), np.full(n, 34.9),
                              ALTITUDES_M / 1000.0, np.full(n, 70.0), np.full(n, 80.0), np.full((n, 7), 15.0))
    assert profile.density_kg_m3 == pytest.approx(direct[:, pymsis.Variable.MASS_DENSITY], rel=1e-12)
    assert profile.temperature_k == pytest.approx(direct[:, pymsis.Variable.TEMPERATURE], rel=1e-12)
    assert "F10.7 70, mean 80, Ap 15" in profile.source


@pytest.mark.parametrize("arguments, says", [
    ((95.0, 0.0, datetime.datetime(2026, 1, 1)), "latitude = 95.0 is outside the allowed range [-90, 90]"),
    ((0.0, 400.0, datetime.datetime(2026, 1, 1)), "longitude = 400.0 is outside"),
    ((0.0, 0.0, datetime.datetime(1900, 1, 1)), "a UTC date and time in the years 1950-2100"),
    ((0.0, 0.0, "2026-01-01"), "a UTC date and time"),
])
def test_an_impossible_site_or_time_is_refused(arguments, says):
    with pytest.raises(ProfileError, match=says.replace("[", r"\[").replace("]", r"\]")):
        msis_profile(*arguments)


def test_bad_space_weather_is_refused():
    with pytest.raises(ProfileError, match=r"F10.7 = 1000.0 is outside the allowed range \[50, 400\]"):
        msis_profile(0.0, 0.0, datetime.datetime(2026, 1, 1), f107=1000.0)
    with pytest.raises(ProfileError, match=r"Ap = -1.0 is outside"):
        msis_profile(0.0, 0.0, datetime.datetime(2026, 1, 1), ap=-1.0)


def test_thesis_si_is_the_flight_models_atmosphere_in_si():
    density, temperature = thesis_si(ALTITUDES_M)
    density_slug, sound_fps, _ = piecewise_thermal(ALTITUDES_M * M_TO_FT)
    assert temperature == pytest.approx(288.15 - 6.5e-3 * np.minimum(ALTITUDES_M, 11e3) +
                                        1e-3 * np.clip(ALTITUDES_M - 20e3, 0.0, None), rel=1e-12)
    assert density[0] == pytest.approx(0.90459, rel=1e-4)  # 10,000 ft
    assert np.all(np.diff(density_slug / density) == pytest.approx(0.0, abs=1e-15))  # one conversion factor


def test_a_profile_file_of_the_thesis_atmosphere_reproduces_it(tmp_path):
    path = tmp_path / "thesis.csv"
    thesis_profile().write_csv(path)
    profile = read_profile(path)
    assert profile.tailwind_m_s is None and profile.source == str(path)
    heights = np.random.default_rng(7).uniform(0.0, 30_000.0, 500)
    density, temperature, wind = profile.at(heights)
    thesis_density, thesis_temperature = thesis_si(heights)
    # Log-linear density is exact in an isothermal layer; across a 250 m row of a lapse-rate layer
    # it is within 3e-5, and 1.3e-4 in the rows next to 11 and 20 km (measured). The layer bases
    # are rows, so linear temperature is exact.
    near_a_base = np.min(np.abs(heights[:, None] - np.array([11e3, 20e3])), axis=1) < 250.0
    assert density[~near_a_base] == pytest.approx(thesis_density[~near_a_base], rel=5e-5)
    assert density[near_a_base] == pytest.approx(thesis_density[near_a_base], rel=2e-4)
    assert temperature == pytest.approx(thesis_temperature, abs=1e-9)
    assert np.all(wind == 0.0)
    ratio, difference = profile.against_thesis(ALTITUDES_M)
    assert ratio == pytest.approx(1.0, abs=5e-5) and difference == pytest.approx(0.0, abs=1e-9)


def test_a_profile_interpolates_density_log_linearly_and_wind_linearly(tmp_path):
    path = tmp_path / "p.csv"
    path.write_text("altitude_m,density_kg_m3,temperature_k,tailwind_m_s\n0,1.0,280,10\n1000,0.25,270,-30\n")
    density, temperature, wind = read_profile(path).at([500.0])
    assert (density[0], temperature[0], wind[0]) == pytest.approx((0.5, 275.0, -10.0))
    with pytest.raises(ProfileError, match="outside its span of 0-1,000 m"):
        read_profile(path).at([1001.0])
    with pytest.raises(ProfileError, match="covers only the span of 0-1,000 m; the flight needs 0-21,336 m"):
        read_profile(path).require_coverage(0.0, 21_336.0)


GOOD = "altitude_m,density_kg_m3,temperature_k\n0,1.2,288\n1000,1.1,281\n2000,1.0,275\n"


@pytest.mark.parametrize("text, says", [
    ("", "is empty"),
    ("altitude_m,density_kg_m3\n0,1.2\n1000,1.1\n", "line 1: the header lacks temperature_k; allowed: altitude_m, "
     "density_kg_m3, temperature_k (required) and tailwind_m_s (optional)"),
    ("altitude_m,density_kg_m3,temperature_k,tailwind_mps\n0,1.2,288,1\n", "line 1: the header has the unknown "
     "column 'tailwind_mps'"),
    (GOOD.replace("1000,1.1,281", "1000,nan,281"), "line 3: density_kg_m3 = nan is not allowed: every value must be "
     "a finite number"),
    (GOOD.replace("1000,1.1,281", "1000,1.1,hot"), "line 3: temperature_k = 'hot' is not a number"),
    (GOOD.replace("1000,1.1,281", "1000,0,281"), "line 3: density_kg_m3 = 0 is not allowed: it must be > 0"),
    (GOOD.replace("1000,1.1,281", "1000,1.1,-5"), "line 3: temperature_k = -5 is not allowed: it must be > 0"),
    (GOOD.replace("2000,1.0,275", "900,1.0,275"), "line 4: altitude_m = 900 does not ascend (the row before has "
     "1000); rows must be in strictly ascending altitude"),
    (GOOD.replace("2000,1.0,275", "2000,1.0"), "line 4: 2 values for the header's 3 columns"),
    ("altitude_m,density_kg_m3,temperature_k\n0,1.2,288\n", "has 1 rows of values; a profile needs at least 2"),
])
def test_bad_profile_files_are_refused_with_the_file_the_line_and_what_is_allowed(tmp_path, text, says):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(ProfileError) as raised:
        read_profile(path)
    message = str(raised.value)
    assert message.startswith(str(path)) and says in message and "\n" not in message


def test_a_missing_file_is_one_line(tmp_path):
    with pytest.raises(ProfileError, match=r"nope.csv: cannot be read \(No such file or directory\)"):
        read_profile(tmp_path / "nope.csv")


def taem(capsys, *arguments) -> SimpleNamespace:
    """`taem atmosphere ARGUMENTS` (in this process): its exit status and what it printed."""
    returncode = main(["atmosphere", *arguments])
    printed = capsys.readouterr()
    return SimpleNamespace(returncode=returncode, stdout=printed.out, stderr=printed.err)


def test_taem_atmosphere_prints_writes_and_plots_an_msis_profile(tmp_path, capsys):
    out, figure = tmp_path / "cape.csv", tmp_path / "cape.png"
    result = taem(capsys, "--msis", "28.5", "-80.6", "2026-07-15T12:00", "--out", str(out), "--figure", str(figure),
                  "--json")
    assert result.returncode == 0, result.stderr
    table = json.loads(result.stdout)
    assert [round(row["density_ratio"], 3) for row in table["rows"]] == SITES["Cape Canaveral, July"][1]
    assert figure.stat().st_size > 10_000
    # The written profile file is the same profile.
    again = json.loads(taem(capsys, "--file", str(out), "--json").stdout)
    assert [row["density_kg_m3"] for row in again["rows"]] == [row["density_kg_m3"] for row in table["rows"]]


@pytest.mark.parametrize("arguments, says", [
    (["--file", "BAD"], "line 3: density_kg_m3 = 0 is not allowed"),
    (["--msis", "95", "0", "2026-01-01T00:00"], "latitude = 95.0 is outside the allowed range [-90, 90]"),
    (["--msis", "north", "0", "2026-01-01T00:00"], "latitude and longitude must be numbers"),
    (["--msis", "0", "0", "yesterday"], "'yesterday' is not an ISO date and time"),
    (["--msis", "0", "0", "2026-01-01T00:00", "--altitudes-ft", "200000"], "outside its span"),
])
def test_taem_atmosphere_refuses_bad_input_with_one_line_and_status_2(tmp_path, capsys, arguments, says):
    bad = tmp_path / "bad.csv"
    bad.write_text(GOOD.replace("1000,1.1,281", "1000,0,281"))
    result = taem(capsys, *[str(bad) if argument == "BAD" else argument for argument in arguments])
    assert result.returncode == 2
    (line,) = result.stderr.splitlines()
    assert line.startswith("taem atmosphere: error: ") and says in line


def test_an_air_profile_is_plain_data():
    profile = AirProfile("x", np.array([0.0, 1.0]), np.array([1.0, 1.0]), np.array([280.0, 280.0]))
    assert profile.at(0.5)[0] == pytest.approx(1.0)
