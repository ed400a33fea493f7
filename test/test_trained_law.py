"""Trained feedback laws (taem_guidance.laws.trained_law, law_training): the kernel, files, training, the CLI."""

import json
import math
from pathlib import Path

import numpy as np
import pytest

from taem_guidance import guidance
from taem_guidance.cli.main import main
from taem_guidance.guidance import CommandSource, GuidanceCore, GuidanceSettings, SettingsError, VehicleSample
from taem_guidance.laws import trained_law
from taem_guidance.laws.law_training import feature_normalization, initial_theta, train_law
from taem_guidance.laws.offline import fly, fly_law
from taem_guidance.laws.trained_law import (
    FEATURE_COUNT, LawForm, TrainedLaw, load_law, parameter_count, polynomial_exponents, saturate_alpha_deg, save_law,
)
from taem_sim.aero import alpha_star_deg
from taem_sim.case import FlightCase
from taem_sim.constants import ALPHA_MAX_DEG, ALPHA_MIN_DEG
from taem_sim.dynamics import flight_condition

NOMINAL = FlightCase()
CENTERS = (60000.0, 900.0, -0.15, 250.0)
SCALES = (25000.0, 300.0, 0.1, 100.0)


def random_law(form: LawForm, size: int, seed: int = 3, sigma: float = 0.3) -> TrainedLaw:
    theta = np.random.default_rng(seed).normal(0.0, sigma, parameter_count(form, size))
    return TrainedLaw(form, size, CENTERS, SCALES, tuple(theta))


def test_polynomial_terms_and_network_parameters_are_counted():
    assert polynomial_exponents(0).tolist() == [[0, 0, 0, 0]]
    assert polynomial_exponents(2).shape == (15, FEATURE_COUNT)  # C(4 + 2, 2)
    assert polynomial_exponents(3).sum(axis=1).max() == 3
    assert parameter_count(LawForm.NEURAL, 5) == 5 * 4 + 5 + 5 + 1


def test_kernel_is_the_stated_formula():
    velocity, gamma, altitude = 1200.0, -0.12, 50000.0
    mach, qbar, _, _ = flight_condition(np.array([velocity]), np.array([altitude]))
    energy = altitude + velocity**2 / (2.0 * 32.174)
    x = (np.array([energy, velocity, gamma, qbar[0]]) - CENTERS) / SCALES
    star = float(alpha_star_deg(mach)[0])
    poly = random_law(LawForm.POLYNOMIAL, 2)
    expected = sum(c * np.prod(x**e) for c, e in zip(poly.theta, polynomial_exponents(2)))
    assert poly.alpha_deg(velocity, gamma, altitude) == pytest.approx(star + expected, abs=1e-9)
    net = random_law(LawForm.NEURAL, 3)
    t = np.array(net.theta)
    w1, b1, w2, b2 = t[:12].reshape(3, 4), t[12:15], t[15:18], t[18]
    assert net.alpha_deg(velocity, gamma, altitude) == pytest.approx(star + w2 @ np.tanh(w1 @ x + b1) + b2, abs=1e-9)


def test_zero_parameters_fly_max_ld_and_the_saturation_keeps_the_limits():
    law = TrainedLaw(LawForm.POLYNOMIAL, 1, CENTERS, SCALES, (0.0,) * 5)
    trained, max_ld = fly_law(law, NOMINAL), fly(NOMINAL, "max-ld")
    assert trained.range_ft[-1, 0] == pytest.approx(max_ld.range_ft[-1, 0], abs=1e-3)
    raw = np.array([-40.0, -6.0, 5.0, 10.0, 21.0, 60.0])
    saturated = saturate_alpha_deg(raw)
    assert np.all((saturated >= ALPHA_MIN_DEG) & (saturated <= ALPHA_MAX_DEG))
    assert saturated[2:4] == pytest.approx(raw[2:4], abs=1e-8)  # more than 10 deg inside the limits
    assert np.all(np.diff(saturated) > 0.0)
    wild = TrainedLaw(LawForm.POLYNOMIAL, 0, CENTERS, SCALES, (500.0,))
    assert ALPHA_MIN_DEG <= wild.alpha_deg(1000.0, -0.1, 40000.0) <= ALPHA_MAX_DEG


def test_a_batch_of_parameter_rows_is_a_batch_of_laws():
    law = random_law(LawForm.NEURAL, 2, sigma=0.1)
    rows = np.vstack([law.theta_array, law.theta_array * 0.5, np.zeros(law.theta_array.size)])
    batch = fly_law(law, NOMINAL, rows)
    for k, row in enumerate(rows):
        alone = fly_law(law.with_theta(row), NOMINAL)
        assert batch.range_ft[-1, k] == alone.range_ft[-1, 0]


@pytest.mark.parametrize("form, size", [(LawForm.POLYNOMIAL, 3), (LawForm.NEURAL, 4)])
def test_saved_and_reloaded_law_commands_bit_identically(tmp_path, form, size):
    law = random_law(form, size)
    path = tmp_path / "law.json"
    save_law(law.with_theta(law.theta_array, {"note": "test"}), path)
    again = load_law(path)
    assert again == law and again.training == {"note": "test"}
    states = np.random.default_rng(0).uniform([400.0, -0.4, 10000.0], [1600.0, 0.05, 75000.0], (50, 3))
    assert [again.alpha_deg(*s) for s in states] == [law.alpha_deg(*s) for s in states]
    assert fly_law(again, NOMINAL).range_ft[-1, 0] == fly_law(law, NOMINAL).range_ft[-1, 0]


def _corrupt(tmp_path, edit) -> str:
    data = random_law(LawForm.POLYNOMIAL, 1).to_json()
    edit(data)
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(data))
    return str(path)


@pytest.mark.parametrize("edit, says", [
    (lambda d: d.pop("format"), "not a trained-law file"),
    (lambda d: d.update(form="spline"), "form 'spline' is not one of polynomial, neural"),
    (lambda d: d["parameters"].pop(), "has 5 parameters, got 4"),
    (lambda d: d["parameters"].__setitem__(0, "x"), "must be numbers"),
    (lambda d: d["features"][3].update(scale=0.0), "scales finite and > 0"),
    (lambda d: d["features"].reverse(), "features must be energy_height_ft"),
    (lambda d: d.update(size=9), "must be a whole number in [0, 4]"),
    (lambda d: d.update(alpha_limits_deg=[-5, 20]), "alpha limits"),
])
def test_bad_law_files_are_refused_with_one_line(tmp_path, edit, says):
    path = _corrupt(tmp_path, edit)
    with pytest.raises(ValueError) as error:
        load_law(path)
    assert says in str(error.value) and path in str(error.value) and "\n" not in str(error.value)


def test_missing_and_unparsable_files_are_refused(tmp_path):
    with pytest.raises(ValueError, match="cannot read it"):
        load_law(tmp_path / "none.json")
    (tmp_path / "half.json").write_text('{"format": "taem-trained-law", "para')
    with pytest.raises(ValueError, match="is not valid JSON"):
        load_law(tmp_path / "half.json")


def test_training_improves_the_law_on_a_small_set():
    cases = [NOMINAL, FlightCase(1450.0, 69000.0, -7.0)]
    result = train_law(LawForm.POLYNOMIAL, 1, cases, seed=0, max_iterations=15)
    assert result.initial_mean_gain_percent == pytest.approx(0.0, abs=1e-6)  # theta = 0 is max L/D
    assert result.mean_gain_percent > 1.0
    assert np.all(result.gains_percent > 0.5)
    max_ld = fly(NOMINAL, "max-ld").range_ft[-1, 0]
    assert fly_law(result.law, NOMINAL).range_ft[-1, 0] > 1.005 * max_ld
    record = result.law.training
    assert record["training_cases"] == 2 and record["mean_gain_percent"] == pytest.approx(result.mean_gain_percent)


def test_a_network_starts_at_max_ld_with_seeded_hidden_weights():
    first, again = initial_theta(LawForm.NEURAL, 3, 7), initial_theta(LawForm.NEURAL, 3, 7)
    assert np.array_equal(first, again) and np.any(first[:15] != 0.0) and np.all(first[15:] == 0.0)
    centers, scales = feature_normalization([fly(NOMINAL, "max-ld")])
    law = TrainedLaw(LawForm.NEURAL, 3, centers, scales, tuple(first))
    assert fly_law(law, NOMINAL).range_ft[-1, 0] == pytest.approx(fly(NOMINAL, "max-ld").range_ft[-1, 0], abs=1e-3)


def test_simulate_flies_a_law_file_and_refuses_a_bad_one(tmp_path, capsys):
    path = tmp_path / "law.json"
    save_law(random_law(LawForm.POLYNOMIAL, 1, sigma=0.2), path)
    assert main(["simulate", "--controller", "trained", "--law", str(path), "--json"]) == 0
    flown = json.loads(capsys.readouterr().out)
    assert flown["controller"] == "trained" and math.isfinite(flown["range_ft"])
    (tmp_path / "bad.json").write_text("{}")
    assert main(["simulate", "--controller", "trained", "--law", str(tmp_path / "bad.json")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "not a trained-law file" in err[0]
    assert main(["simulate", "--controller", "trained"]) == 2
    assert "needs --law FILE" in capsys.readouterr().err
    assert main(["simulate", "--controller", "max-ld", "--law", str(path)]) == 2


def test_law_train_refuses_bad_options(tmp_path, capsys):
    out = str(tmp_path / "law.json")
    common = ["law", "train", "--dispersions", "config/dispersions.yaml", "--out", out]
    assert main([*common, "--form", "polynomial", "--neurons", "3", "--cases", "2"]) == 2
    assert "--neurons does not apply to --form polynomial" in capsys.readouterr().err
    assert main([*common, "--form", "neural", "--neurons", "0", "--cases", "2"]) == 2
    assert main([*common, "--form", "neural", "--cases", "0"]) == 2
    assert main(["law", "train", "--form", "neural", "--cases", "2", "--out", out,
                 "--dispersions", str(tmp_path / "none.yaml")]) == 2
    assert "cannot be read" in capsys.readouterr().err


# -- the guidance node's fallback --------------------------------------------------------------

def guidance_settings(**changes):
    values = dict(guidance.PARAMETER_DEFAULTS)
    values.update(changes)
    return GuidanceSettings.from_parameters(values)


def test_the_trained_fallback_flies_the_law_of_its_file(tmp_path):
    path = tmp_path / "law.json"
    law = random_law(LawForm.NEURAL, 3, sigma=0.2)
    save_law(law, path)
    core = GuidanceCore(guidance_settings(fallback_law="trained", trained_law_file=str(path)))
    sample = VehicleSample(0, 1300.0, -0.1, 60000.0, 0.0, 0.0)
    command = core.command_for(sample, 7, use_plan=True)
    assert command.source is CommandSource.TRAINED and command.plan_id == 0
    assert command.alpha_deg == law.alpha_deg(1300.0, -0.1, 60000.0)


def test_without_a_file_the_trained_fallback_flies_the_shipped_law(monkeypatch, tmp_path):
    shipped = load_law(Path(__file__).resolve().parent.parent / "config" / "trained_law.json")
    assert guidance_settings(fallback_law="trained").trained_law == shipped
    assert guidance_settings(fallback_law="max_ld").trained_law is None
    # An install without it: one line naming where it was looked for.
    monkeypatch.setattr(trained_law, "__file__", str(tmp_path / "lib" / "python3" / "site-packages" / "m" / "laws" / "x.py"))
    monkeypatch.setattr(trained_law.sys, "prefix", str(tmp_path))
    monkeypatch.setenv("AMENT_PREFIX_PATH", str(tmp_path / "ament"))
    with pytest.raises(SettingsError, match=r"trained_law_file: the shipped trained law trained_law.json is not "
                                            r"installed \(looked in .*ament/share/taem_guidance/config"):
        guidance_settings(fallback_law="trained")


def test_the_trained_fallback_needs_a_good_file(tmp_path):
    with pytest.raises(SettingsError, match="trained_law_file: trained-law file .* cannot read it"):
        guidance_settings(fallback_law="trained", trained_law_file=str(tmp_path / "none.json"))
    (tmp_path / "bad.json").write_text("[1, 2]")
    with pytest.raises(SettingsError, match="not a trained-law file"):
        guidance_settings(fallback_law="max_ld", trained_law_file=str(tmp_path / "bad.json"))
