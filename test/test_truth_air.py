"""The truth's air (issue 24): tabulated atmospheres, profile files and NRLMSIS flown, GRAM-style perturbations.

Independent values: the thesis atmosphere itself (a profile of it must fly the thesis's flight),
numpy's own interpolation of a profile file's rows, and pymsis called directly.
"""

import math

import numpy as np
import pymsis
import pytest

from taem_sim.air_perturbations import Perturbations
from taem_sim.air_profile import Atmosphere, ProfileError, read_profile, thesis_profile
from taem_sim.air_table import THESIS_AIR, truth_air
from taem_sim.atmosphere import piecewise_thermal, tabulated, temperature_k
from taem_sim.case import FlightCase
from taem_sim.constants import FT_TO_M, M_TO_FT, SLUG_PER_FT3_TO_KG_PER_M3
from taem_sim.dispersions import Dispersions
from taem_sim.sim_settings import PARAMETER_DEFAULTS, settings_from
from taem_sim.truth import TruthVehicle, air_data, fly

CAPE_JULY = Atmosphere("msis", latitude_deg=28.5, longitude_deg=-80.6, time_utc="2026-07-15T12:00")


@pytest.fixture(scope="module")
def thesis_range_ft() -> float:
    return fly(TruthVehicle(FlightCase())).range_ft


def test_the_default_air_is_the_thesis_atmosphere_to_the_bit():
    assert Dispersions().air_table() is THESIS_AIR
    for altitude_ft in (0.0, 12_345.6, 36_089.0, 65_000.0, 99_000.0):
        density, sound_speed, tailwind, gradient = tabulated(altitude_ft, THESIS_AIR.kernel_args)
        thesis = piecewise_thermal(altitude_ft)
        assert (density, sound_speed, tailwind, gradient) == (thesis[0], thesis[1], 0.0, 0.0)


def test_a_profile_file_of_the_thesis_atmosphere_flies_the_thesis_flight(tmp_path, thesis_range_ft):
    path = tmp_path / "thesis.csv"
    thesis_profile(np.arange(0.0, 30_500.0, 250.0)).write_csv(path)
    flown = fly(TruthVehicle(FlightCase(), Dispersions(atmosphere=Atmosphere("file", file=str(path)))))
    # Log-linear between rows 250 m apart against the layers' exact law: a fraction of a foot in 509,000.
    assert flown.range_ft == pytest.approx(thesis_range_ft, abs=2.0)
    assert flown.range_ft != thesis_range_ft  # it did fly the table, not the thesis's code path


def test_the_table_interpolates_a_file_as_its_format_says(tmp_path):
    path = tmp_path / "coarse.csv"
    path.write_text("altitude_m,density_kg_m3,temperature_k,tailwind_m_s\n"
                    "0,1.2,290,0\n5000,0.7,260,10\n15000,0.2,215,40\n25000,0.04,225,-5\n")
    table = truth_air(read_profile(path))
    rows_m = np.array([0.0, 5000.0, 15000.0, 25000.0])
    density_kg_m3, kelvin, wind = np.array([1.2, 0.7, 0.2, 0.04]), np.array([290.0, 260.0, 215.0, 225.0]), \
        np.array([0.0, 10.0, 40.0, -5.0])
    thesis_density = piecewise_thermal(0.0)[0] / 1.225   # atmos.m's own kg/m^3 -> slug/ft^3 factor
    for h_m in (0.0, 2500.0, 9000.0, 14999.0, 20000.0, 25000.0):
        density, sound_speed, tailwind, gradient = tabulated(h_m * M_TO_FT, table.kernel_args)
        expected_density = math.exp(np.interp(h_m, rows_m, np.log(density_kg_m3))) * thesis_density
        assert density == pytest.approx(expected_density, rel=1e-12)
        assert temperature_k(sound_speed) == pytest.approx(np.interp(h_m, rows_m, kelvin), rel=1e-12)
        assert tailwind == pytest.approx(np.interp(h_m, rows_m, wind) * M_TO_FT, abs=1e-9)
    # The wind's gradient is the segment's slope, (ft/s)/ft = (m/s)/m.
    assert tabulated(9000.0 * M_TO_FT, table.kernel_args)[3] == pytest.approx(30.0 / 10_000.0, rel=1e-12)
    # Beyond the rows the thesis atmosphere continues with the end rows' ratio: no step.
    top_ft = 25_000.0 * M_TO_FT
    inside, beyond = tabulated(top_ft - 1e-6, table.kernel_args), tabulated(top_ft + 1e-6, table.kernel_args)
    assert beyond[0] == pytest.approx(inside[0], rel=1e-8) and beyond[1] == pytest.approx(inside[1], rel=1e-8)
    higher = tabulated(top_ft + 10_000.0, table.kernel_args)
    assert higher[0] / piecewise_thermal(top_ft + 10_000.0)[0] == pytest.approx(
        inside[0] / piecewise_thermal(top_ft)[0], rel=1e-8)


def test_the_truth_flies_nrlmsis_density_and_speed_of_sound():
    """The state's Mach and dynamic pressure at 40,000 ft follow pymsis called directly."""
    vehicle = TruthVehicle(FlightCase(), Dispersions(atmosphere=CAPE_JULY))
    altitude_m, velocity_fps = 40_000.0 * FT_TO_M, 900.0
    mach, qbar_psf = air_data(velocity_fps, 40_000.0, vehicle.air.kernel_args, 1.0)
    out = pymsis.calculate(np.datetime64("2026-07-15T12:00"), -80.6, 28.5, altitude_m / 1000.0, 150.0, 150.0,
                           [[4.0] * 7], version=2.1).reshape(-1)
    msis_density_kg_m3 = float(out[pymsis.Variable.MASS_DENSITY])
    msis_temperature_k = float(out[pymsis.Variable.TEMPERATURE])
    # The table is log-linear between NRLMSIS rows 250 m apart: 0.1 % of density, 0.05 K.
    assert 2.0 * qbar_psf / velocity_fps**2 * SLUG_PER_FT3_TO_KG_PER_M3 == pytest.approx(msis_density_kg_m3, rel=2e-3)
    assert temperature_k(velocity_fps / mach) == pytest.approx(msis_temperature_k, abs=0.1)
    assert vehicle.air.source.startswith("NRLMSIS 2.1 at 28.5 deg N -80.6 deg E, 2026-07-15 12:00 UTC")


def test_perturbations_have_their_stated_statistics():
    perturbations = Perturbations(density_sigma=0.03, temperature_sigma_k=4.0, correlation_ft=10_000.0)
    altitudes_ft = np.array([30_000.0, 40_000.0])  # one correlation length apart
    draws = np.array([np.concatenate(perturbations.draw(seed, altitudes_ft)[:2]) for seed in range(2000)])
    density, temperature = draws[:, :2], draws[:, 2:]
    assert density.mean(axis=0) == pytest.approx([0.0, 0.0], abs=0.003)
    assert density.std(axis=0) == pytest.approx([0.03, 0.03], rel=0.06)
    assert temperature.std(axis=0) == pytest.approx([4.0, 4.0], rel=0.06)
    assert np.corrcoef(density.T)[0, 1] == pytest.approx(math.exp(-1.0), abs=0.05)
    assert np.corrcoef(temperature.T)[0, 1] == pytest.approx(math.exp(-1.0), abs=0.05)
    assert abs(np.corrcoef(density[:, 0], temperature[:, 0])[0, 1]) < 0.06   # independent processes
    same = perturbations.draw(7, altitudes_ft)
    assert all(np.array_equal(a, b) for a, b in zip(same, perturbations.draw(7, altitudes_ft)))


def test_a_jet_stream_peaks_at_its_altitude_and_halves_at_its_thickness():
    jet = Perturbations(jet_peak_tailwind_fps=-150.0, jet_altitude_ft=35_000.0, jet_thickness_ft=6_000.0)
    wind = jet.draw(0, np.array([35_000.0, 32_000.0, 38_000.0, 15_000.0]))[2]
    assert wind == pytest.approx([-150.0, -75.0, -75.0, 0.0], abs=1e-6)
    table = truth_air(None, jet)
    assert tabulated(35_000.0, table.kernel_args)[2] == pytest.approx(-150.0, rel=1e-9)


def test_perturbations_leave_the_wind_profile_error_and_the_seed_reproduces_the_flight():
    base = Dispersions(wind_noise_sigma_fps=10.0, seed=3)
    perturbed = Dispersions(wind_noise_sigma_fps=10.0, seed=3, density_perturbation_sigma=0.02,
                            temperature_perturbation_sigma_k=3.0)
    assert np.array_equal(base.wind_profile().noise_fps, perturbed.wind_profile().noise_fps)
    first, again = (fly(TruthVehicle(FlightCase(), perturbed)).range_ft for _ in range(2))
    assert first == again != fly(TruthVehicle(FlightCase(), base)).range_ft


def test_a_profile_short_of_the_flight_is_refused(tmp_path):
    path = tmp_path / "low.csv"
    thesis_profile(np.arange(0.0, 15_001.0, 500.0)).write_csv(path)
    with pytest.raises(ProfileError, match=r"low\.csv: covers only the span of 0-15,000 m; the flight needs "
                                           r"3,048-21,336 m"):
        TruthVehicle(FlightCase(), Dispersions(atmosphere=Atmosphere("file", file=str(path))))


@pytest.mark.parametrize("parameters, message", [
    ({"atmosphere": "file"}, "atmosphere file needs the profile file's name"),
    ({"atmosphere": "file", "atmosphere_file": "/nonexistent.csv"}, r"/nonexistent.csv: cannot be read"),
    ({"atmosphere": "msis", "msis_time_utc": "July"}, r"time 'July' is not an ISO date and time"),
    ({"atmosphere": "msis", "msis_time_utc": "2026-07-15T12:00", "msis_latitude_deg": 95.0},
     r"msis_latitude_deg = 95.0 deg is outside the allowed range \[-90, 90\] deg"),
    ({"jet_thickness_m": 10.0}, r"jet_thickness_m = 10.0 m is outside the allowed range"),
])
def test_sim_settings_refuse_an_impossible_atmosphere(parameters, message):
    with pytest.raises(ValueError, match=message):
        settings_from({**PARAMETER_DEFAULTS, **parameters})


def test_sim_settings_fly_a_profile_file_and_perturbations(tmp_path):
    path = tmp_path / "thesis.csv"
    thesis_profile().write_csv(path)
    settings = settings_from({**PARAMETER_DEFAULTS, "atmosphere": "file", "atmosphere_file": str(path),
                              "density_perturbation_sigma": 0.02, "jet_peak_tailwind_mps": -30.0,
                              "jet_altitude_m": 11_000.0, "random_seed": 5})
    dispersions = settings.dispersions
    assert dispersions.atmosphere == Atmosphere("file", file=str(path))
    assert dispersions.jet_peak_tailwind_fps == pytest.approx(-30.0 * M_TO_FT)
    assert dispersions.jet_altitude_ft == pytest.approx(11_000.0 * M_TO_FT)
    source = dispersions.air_table(settings.case).source
    assert source.startswith(f"{path} with perturbations: density 2 % ") and "seed 5" in source
