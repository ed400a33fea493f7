"""The campaign's controllers: a fallback law flying alone (no solves) against the guidance's decisions."""

from dataclasses import replace
from pathlib import Path

import pytest

from taem_guidance.campaign.flight import CONTROLLERS, LoopSettings, fly_closed_loop, max_ld_range_ft
from taem_guidance.cli.main import main
from taem_guidance.guidance import PARAMETER_DEFAULTS, GuidanceSettings
from taem_sim.case import FlightCase
from taem_sim.dispersions import Dispersions
from taem_sim.truth import EndReason

SHIPPED_LAW = Path(__file__).resolve().parent.parent / "config" / "trained_law.json"
# A dispersed truth the law never sees: a headwind with shear, lift and drag errors, an alpha lag.
TRUTH = Dispersions(tailwind_fps=-40.0, tailwind_shear_per_s=5e-4, lift_scale=0.96, drag_scale=1.04,
                    alpha_time_constant_s=0.2)


def law_settings(controller: str) -> LoopSettings:
    guidance = GuidanceSettings.from_parameters({**PARAMETER_DEFAULTS, "trained_law_file": str(SHIPPED_LAW)})
    return LoopSettings(guidance=guidance, controller=controller)


def test_the_controllers_are_the_guidance_and_each_fallback_law():
    assert CONTROLLERS == ("guidance", "max_ld", "cdpqeg", "trained")


@pytest.mark.parametrize("controller, source", [("max_ld", "MAX_LD"), ("trained", "TRAINED")])
def test_a_law_alone_never_solves_and_flies_every_state(controller, source):
    result = fly_closed_loop(FlightCase(), TRUTH, law_settings(controller))
    assert result.end_reason is EndReason.INTERFACE_ENERGY
    assert (result.plans_accepted, result.solve_times_s, result.command_timeouts) == (0, (), 0)
    assert result.time_on_source_s[source] == pytest.approx(result.final.time_s)
    max_ld_ft = max_ld_range_ft(FlightCase(), TRUTH)
    if controller == "max_ld":  # the guidance's max-L/D commands (10 Hz, held) against the simulator's own
        assert result.range_ft == pytest.approx(max_ld_ft, rel=2e-3)
    else:  # the shipped law gains on a truth it was not trained on
        assert result.range_ft > 1.01 * max_ld_ft


def test_a_law_controller_needs_its_law_and_a_known_name():
    with pytest.raises(ValueError, match="controller trained needs a trained law"):
        LoopSettings(controller="trained", guidance=GuidanceSettings.from_parameters(
            {**PARAMETER_DEFAULTS, "fallback_law": "max_ld"}))
    with pytest.raises(ValueError, match="controller must be one of guidance, max_ld, cdpqeg, trained"):
        replace(law_settings("max_ld"), controller="cvqeg")


def test_campaign_refuses_the_trained_controller_without_a_law_in_one_line(capsys, tmp_path):
    out = tmp_path / "out"
    assert main(["campaign", "run", "--flights", "2", "--dispersions", str(SHIPPED_LAW.parent / "dispersions.yaml"),
                 "--out", str(out), "--controller", "trained", "--fallback", "max_ld"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--controller trained needs a trained law" in err, err
    assert not out.exists()
