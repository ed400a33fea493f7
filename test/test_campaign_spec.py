"""Dispersion files (taem_guidance.campaign.spec): parsing, refusal of bad files, reproducible draws."""

import math

import numpy as np
import pytest
import yaml

from conftest import REPO
from taem_guidance.campaign.spec import QUANTITY_KEYS, Atmospheres, DispersionSpec, Fixed, Normal, Uniform
from taem_sim.air_profile import Atmosphere, thesis_profile
from taem_sim.case import FlightCase
from taem_sim.dispersions import Dispersions

EXAMPLE = REPO / "config" / "dispersions.yaml"
REAL_AIR = REPO / "config" / "dispersions_real_air.yaml"
# Flight 0 of config/dispersions.yaml, seed 2027, as drawn before the air's quantities were added.
PINNED_WIND_SEED, PINNED_LIFT_SCALE = 1048996363, 1.0419037537581795
AIR_KEYS = {"density_perturbation_sigma", "temperature_perturbation_sigma_k", "perturbation_correlation_ft",
            "jet_peak_tailwind_fps", "jet_altitude_ft", "jet_thickness_ft"}
# Added with the bank angle; the documented set keeps them at 0, so that its campaigns stay what they were.
CROSSWIND_KEYS = {"crosswind_fps", "crosswind_shear_per_s"}


def test_example_files_parse_with_every_quantity_documented():
    spec = DispersionSpec.load(EXAMPLE)
    assert spec.case == FlightCase()
    assert set(spec.dispersed_keys()) == set(QUANTITY_KEYS) - {"wind_noise_correlation_ft"} - AIR_KEYS - CROSSWIND_KEYS
    assert spec.distributions["lift_scale"] == Normal(1.0, 0.10, 3.0)
    assert spec.distributions["tailwind_fps"] == Normal(0.0, 60.0, 3.0)
    assert spec.distributions["alpha_rate_limit_deg_s"] == Uniform(5.0, 10.0)
    assert spec.atmospheres == Atmospheres()
    real_air = DispersionSpec.load(REAL_AIR)
    assert set(real_air.dispersed_keys()) == set(spec.dispersed_keys()) - {"density_scale"} | AIR_KEYS
    assert len(real_air.atmospheres.choices) == 48
    assert real_air.atmospheres.choices[0] == Atmosphere("msis", latitude_deg=34.9, longitude_deg=-117.9,
                                                          time_utc="2026-01-15T12:00")
    assert all(key in EXAMPLE.read_text() + REAL_AIR.read_text() for key in QUANTITY_KEYS)


def test_a_campaign_draws_its_atmosphere_per_flight_and_keeps_the_older_draws(tmp_path):
    """Flight i's atmosphere depends on (seed, i) alone; adding the air's quantities left the wind
    seed and every older quantity's draw as it was (the README's campaigns stay reproducible)."""
    real_air = DispersionSpec.load(REAL_AIR)
    draws = [real_air.draw(2027, i) for i in range(60)]
    assert len({draw.dispersions.atmosphere for draw in draws}) > 25
    assert draws[3] == real_air.draw(2027, 3)
    # Pinned before the air's quantities existed (seed 2027, flight 0 of config/dispersions.yaml).
    old = DispersionSpec.load(EXAMPLE).draw(2027, 0)
    assert old.dispersions.seed == PINNED_WIND_SEED
    assert old.values["lift_scale"] == pytest.approx(PINNED_LIFT_SCALE, rel=1e-15)
    profile = tmp_path / "p.csv"
    thesis_profile().write_csv(profile)
    (tmp_path / "d.yaml").write_text("atmosphere: {files: [p.csv]}\n")
    assert DispersionSpec.load(tmp_path / "d.yaml").draw(0, 0).dispersions.atmosphere == Atmosphere(
        "file", file=str(profile.resolve()))


@pytest.mark.parametrize("text, message", [
    ("atmosphere: mars\n", "atmosphere: must be thesis, or a mapping with one of msis, files or choices"),
    ("atmosphere: {files: [missing.csv]}\n", r"missing.csv: cannot be read"),
    ("atmosphere: {msis: {sites: [{name: X, latitude_deg: 95, longitude_deg: 0}], months: [1]}}\n",
     r"latitude = 95.0 is outside the allowed range \[-90, 90\]"),
    ("atmosphere: {msis: {sites: [{name: X, latitude_deg: 30, longitude_deg: 0}], months: [13]}}\n",
     "atmosphere.msis.months: must be a non-empty list of months 1-12"),
    ("jet_thickness_ft: 10\n", "jet_thickness_ft: the distribution reaches 10, which the truth model refuses"),
])
def test_bad_atmospheres_are_refused_with_the_key(tmp_path, text, message):
    (tmp_path / "d.yaml").write_text(text)
    with pytest.raises(ValueError, match=message):
        DispersionSpec.load(tmp_path / "d.yaml")


def test_empty_file_is_the_nominal_flight():
    draw = DispersionSpec.from_mapping(None).draw(seed=1, flight=0)
    assert draw.case == FlightCase()
    assert draw.dispersions == Dispersions(seed=draw.dispersions.seed)
    assert draw.values["alpha_rate_limit_deg_s"] == math.inf


def test_draws_depend_on_seed_and_flight_alone():
    spec = DispersionSpec.load(EXAMPLE)
    first = [spec.draw(7, i) for i in range(5)]
    # Another order, another process-independent call sequence: same draws.
    again = [spec.draw(7, i) for i in reversed(range(5))][::-1]
    assert first == again
    assert spec.draw(8, 0).values != first[0].values
    assert first[0].values != first[1].values
    assert first[0].dispersions.seed != first[1].dispersions.seed


def test_changing_one_distribution_leaves_the_other_draws_alone():
    data = yaml.safe_load(EXAMPLE.read_text())
    base = DispersionSpec.from_mapping(data).draw(3, 11)
    data["lift_scale"] = {"distribution": "uniform", "low": 0.9, "high": 1.1}
    changed = DispersionSpec.from_mapping(data).draw(3, 11)
    assert changed.values["lift_scale"] != base.values["lift_scale"]
    assert {k: v for k, v in changed.values.items() if k != "lift_scale"} == \
           {k: v for k, v in base.values.items() if k != "lift_scale"}


def test_normal_three_sigma_and_truncation_statistics():
    rng = np.random.default_rng(0)
    plain = Normal(1.0, 0.3)
    draws = np.array([plain.draw(rng) for _ in range(20000)])
    assert abs(draws.mean() - 1.0) < 0.003 and abs(draws.std() - 0.1) < 0.003
    truncated = Normal(0.0, 3.0, truncate_at_sigma=1.0)
    draws = np.array([truncated.draw(rng) for _ in range(5000)])
    assert draws.min() >= -1.0 and draws.max() <= 1.0 and draws.min() < -0.95 and draws.max() > 0.95
    uniform = Uniform(-2.0, 4.0)
    draws = np.array([uniform.draw(rng) for _ in range(5000)])
    assert draws.min() >= -2.0 and draws.max() <= 4.0 and abs(draws.mean() - 1.0) < 0.1


def test_drawn_values_reach_case_and_dispersions():
    spec = DispersionSpec.from_mapping({
        "case": {"final_altitude_ft": 30000.0},
        "initial_altitude_offset_ft": {"distribution": "fixed", "value": -500.0},
        "initial_velocity_offset_fps": 20.0,
        "lift_scale": {"distribution": "uniform", "low": 0.95, "high": 0.95},
        "tailwind_fps": {"distribution": "normal", "mean": -40.0, "three_sigma": 0.0},
        "alpha_rate_limit_deg_s": {"distribution": "normal", "mean": 8.0, "three_sigma": 3.0,
                                   "truncate_at_sigma": 2.0},
    })
    draw = spec.draw(0, 4)
    assert draw.case == FlightCase(1520.0, 69500.0, -7.56, 539.0, 30000.0)
    assert draw.dispersions.lift_scale == 0.95 and draw.dispersions.tailwind_fps == -40.0
    assert 6.0 <= draw.dispersions.alpha_rate_limit_deg_s <= 10.0
    assert spec.dispersed_keys() == ("alpha_rate_limit_deg_s",)


def test_spec_round_trips_through_its_mapping():
    spec = DispersionSpec.load(EXAMPLE)
    again = DispersionSpec.from_mapping(yaml.safe_load(yaml.safe_dump(spec.to_mapping())))
    assert again == spec
    assert again.draw(5, 3) == spec.draw(5, 3)


@pytest.mark.parametrize("data, named", [
    ({"lift_scael": 1.0}, "lift_scael: unknown key"),
    ({"lift_scale": "big"}, "lift_scale: must be a number"),
    ({"lift_scale": True}, "lift_scale: must be a number"),
    ({"lift_scale": {"distribution": "normal", "three_sigma": -0.1}}, "lift_scale.three_sigma: must be >= 0"),
    ({"lift_scale": {"distribution": "gauss", "three_sigma": 0.1}}, "lift_scale.distribution: must be one of"),
    ({"lift_scale": {"distribution": "normal", "sigma": 0.1}}, "lift_scale.sigma: unknown key"),
    ({"lift_scale": {"distribution": "uniform", "low": 1.1}}, "lift_scale.high: missing"),
    ({"lift_scale": {"distribution": "uniform", "low": 1.1, "high": 0.9}}, "lift_scale: low (1.1) must not be"),
    ({"lift_scale": {"distribution": "uniform", "low": -0.5, "high": 1.0}}, "lift_scale: the distribution reaches -0.5"),
    ({"drag_scale": {"distribution": "normal", "three_sigma": 3.0}}, "drag_scale: the distribution reaches"),
    ({"density_scale": 0.0}, "density_scale: the distribution reaches 0"),
    ({"wind_noise_sigma_fps": -1.0}, "wind_noise_sigma_fps: the distribution reaches -1"),
    ({"wind_noise_correlation_ft": 50.0}, "wind_noise_correlation_ft: the distribution reaches 50"),
    ({"alpha_rate_limit_deg_s": {"distribution": "normal", "three_sigma": 1.0}}, "alpha_rate_limit_deg_s.mean: "
     "required"),
    ({"alpha_time_constant_s": {"distribution": "uniform", "low": -0.1, "high": 0.1}}, "alpha_time_constant_s: "
     "the distribution reaches -0.1"),
    ({"tailwind_fps": float("nan")}, "tailwind_fps: must be a finite number"),
    ({"initial_altitude_offset_ft": {"distribution": "uniform", "low": -80000.0, "high": 0.0}},
     "initial_altitude_offset_ft: the scatter reaches an impossible initial state"),
    ({"case": {"velocity_fps": 50.0}}, "case: initial velocity = 50 ft/s is outside"),
    ({"case": {"speed": 50.0}}, "case.speed: unknown key"),
    ({"case": 3}, "case: must be a mapping"),
    ([1, 2], "the file must be a mapping"),
])
def test_bad_file_is_refused_naming_the_key(data, named):
    with pytest.raises(ValueError) as error:
        DispersionSpec.from_mapping(data)
    message = str(error.value)
    assert message.startswith(named), message
    assert "\n" not in message


def test_load_names_the_file(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("lift_scale: {distribution: normal, three_sigma: -0.1}\n")
    with pytest.raises(ValueError, match=r"bad\.yaml: lift_scale\.three_sigma: must be >= 0"):
        DispersionSpec.load(bad)
    bad.write_text("lift_scale: [unclosed\n")
    with pytest.raises(ValueError, match=r"bad\.yaml: not valid YAML"):
        DispersionSpec.load(bad)
    with pytest.raises(ValueError, match=r"missing\.yaml: cannot be read"):
        DispersionSpec.load(tmp_path / "missing.yaml")


@pytest.mark.parametrize("seed, flight", [(-1, 0), (0, -1), (1.5, 0), (True, 0)])
def test_bad_seed_or_flight_refused(seed, flight):
    with pytest.raises(ValueError, match="must be an integer >= 0"):
        DispersionSpec().draw(seed, flight)


def test_fixed_everywhere_is_the_default_spec():
    assert all(isinstance(d, Fixed) for d in DispersionSpec().distributions.values())
    assert DispersionSpec() == DispersionSpec.from_mapping({})
