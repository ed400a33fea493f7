"""The PERFECT KNOWLEDGE reference (taem_guidance.campaign.reference): the optimum on the truth, flown open loop.

It must know the truth (its range beats what the nominal model's optimum keeps on the same
truth), reproduce the thesis's optimum on the nominal truth, and never be reachable by the
guidance (no module the guidance runs imports it).
"""

import math
import subprocess
from dataclasses import replace

import numpy as np
import pytest

from conftest import REPO, VENV_PYTHON
from taem_guidance.campaign.reference import perfect_knowledge, truth_model
from taem_guidance.campaign.runner import CampaignSettings, fly_flight
from taem_guidance.campaign.spec import DispersionSpec
from taem_guidance.guidance import GuidanceSettings, InterfaceMode, default_settings
from taem_guidance.prediction.banked import Target
from taem_guidance.prediction.optimize import optimize_case
from taem_guidance.prediction.predict import profile_alpha_point
from taem_sim.case import FlightCase
from taem_sim.dispersions import Dispersions
from taem_sim.truth import EndReason, TruthVehicle, fly

# Strong dispersions of issue 11/12's hand-flown cases (lags and wind noise the model cannot know).
STRONG = Dispersions(tailwind_fps=-100.0, lift_scale=0.9, drag_scale=1.1, density_scale=0.9,
                     alpha_time_constant_s=0.5, alpha_rate_limit_deg_s=5.0, wind_noise_sigma_fps=20.0, seed=3)


def _settings(mode: InterfaceMode) -> GuidanceSettings:
    return replace(default_settings(), interface_mode=mode)


def test_truth_model_takes_the_factors_and_the_wind_line():
    plain = Dispersions(tailwind_fps=-40.0, tailwind_shear_per_s=-0.0008, lift_scale=0.93, drag_scale=1.07,
                        density_scale=1.05)
    model = truth_model(FlightCase(), plain)
    assert (model.lift_scale, model.drag_scale, model.density_scale) == (0.93, 1.07, 1.05)
    assert model.tailwind_fps == pytest.approx(-40.0, abs=1e-9)
    assert model.tailwind_shear_per_s == pytest.approx(-0.0008, abs=1e-12)
    # A wind-profile error moves the line a little (its mean and trend over the glide), not its size.
    noisy = truth_model(FlightCase(), Dispersions(tailwind_fps=-40.0, wind_noise_sigma_fps=20.0, seed=5))
    assert noisy.tailwind_fps != -40.0 and abs(noisy.tailwind_fps + 40.0) < 20.0
    assert abs(noisy.tailwind_shear_per_s) < 5e-4


@pytest.mark.slow
def test_nominal_truth_gives_the_thesis_optimum():
    reference = perfect_knowledge(FlightCase(), Dispersions(), _settings(InterfaceMode.ENERGY))
    assert reference.status == "CONVERGED" and reference.end_reason is EndReason.INTERFACE_ENERGY
    # The 17-node optimum, +3.10 % over max L/D (thesis Sec. 3.2), flown on the truth simulator.
    assert reference.max_ld_range_ft == pytest.approx(508_997, abs=5)
    assert reference.range_ft == pytest.approx(524_777, rel=1e-3)
    assert reference.gain_pct == pytest.approx(3.10, abs=0.1)


@pytest.mark.slow
def test_knowing_the_truth_beats_the_nominal_models_optimum_on_the_same_truth():
    """In state mode, on strong dispersions: the reference reaches the interface and gains over max L/D
    more than the nominal model's optimum flown open loop on the same truth keeps."""
    settings = _settings(InterfaceMode.STATE)
    reference = perfect_knowledge(FlightCase(), STRONG, settings)
    assert reference.status == "CONVERGED" and reference.end_reason is EndReason.INTERFACE_ENERGY
    assert reference.model.lift_scale == 0.9 and reference.model.tailwind_fps < -80.0
    # The lag and the unmodelled wind cost it a little of the interface altitude, no more.
    assert abs(reference.final.altitude_ft - FlightCase().final_altitude_ft) < 500.0
    nominal_plan = optimize_case(FlightCase(), settings.optimizer_options)
    vehicle = TruthVehicle(FlightCase(), STRONG)
    nominal = fly(vehicle, lambda state: profile_alpha_point(
        state.energy_height_ft, state.mach, nominal_plan.deviations_deg, nominal_plan.node_energies_ft))
    assert reference.gain_pct > 1.5
    assert reference.range_ft > nominal.range_ft + 1000.0
    assert np.isfinite(reference.solve_time_s) and reference.flight_time_s > 0


def test_to_a_runway_the_reference_says_whether_the_truth_reaches_the_point():
    """The runway solve on the truth from TAEM start, not flown: a point inside the footprint is reachable on
    a vehicle with 10 % less lift in a 60 ft/s headwind, the nominal far edge straight ahead is not."""
    truth = Dispersions(tailwind_fps=-60.0, lift_scale=0.9)
    inside, far_edge = Target(350000.0, 80000.0, math.radians(20.0)), Target(520000.0, 0.0, 0.0)
    reached, missed = (perfect_knowledge(FlightCase(), truth, replace(_settings(InterfaceMode.STATE), target=target))
                       for target in (inside, far_edge))
    assert reached.target_reachable is True
    assert missed.target_reachable is False and missed.target_miss_ft > 20000.0
    assert reached.final is None and math.isnan(reached.range_ft) and reached.status == "CONVERGED"
    assert perfect_knowledge(FlightCase(), truth, _settings(InterfaceMode.STATE)).target_reachable is None


def test_the_reference_s_solve_is_not_stopped_by_the_guidance_s_iteration_limit():
    """Runway campaign flight 27 (seed 2027): a point 432,000 ft to the right, behind the start. The truth
    reaches it (its plan 167 ft off); stopped at the guidance's 200 iterations the solve ended 6,570 ft
    off and called it out of reach."""
    draw = DispersionSpec.load(REPO / "config" / "dispersions_runway.yaml").draw(2027, 27)
    settings = replace(default_settings(), target=draw.target, final_energy_ft=draw.case.final_energy_ft,
                       final_altitude_ft=draw.case.final_altitude_ft)
    assert perfect_knowledge(draw.case, draw.dispersions, settings).target_reachable is True


@pytest.mark.parametrize("module", ["taem_guidance.ros.guidance_node", "taem_guidance.guidance.solve_process",
                                    "taem_guidance.campaign.flight"])
def test_no_module_the_guidance_runs_can_reach_the_reference(module):
    """guidance_node, its solve process and the campaign's in-process guidance loop never import it."""
    code = (f"import sys, {module}; loaded = sorted(m for m in sys.modules if m.endswith('campaign.reference')); "
            "print(loaded); sys.exit(1 if loaded else 0)")
    result = subprocess.run([str(VENV_PYTHON), "-c", code], capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stdout + result.stderr[-2000:]


@pytest.mark.slow
def test_a_reference_sample_computes_it_for_the_first_flights_only():
    from test_campaign import SHORT_SPEC

    spec = DispersionSpec.from_mapping(SHORT_SPEC)
    settings = CampaignSettings(flights=2, seed=11, guidance_parameters={"node_count": 5}, reference_sample=1)
    with_reference, without = (fly_flight(spec, settings, flight) for flight in (0, 1))
    assert with_reference["success"] and without["success"]
    assert with_reference["perfect_knowledge_status"] == "CONVERGED"
    assert with_reference["perfect_knowledge_range_ft"] > 100_000
    assert all(without[name] is None for name in ("perfect_knowledge_range_ft", "perfect_knowledge_gain_pct",
                                                  "gain_share_of_perfect", "perfect_knowledge_status"))
    with pytest.raises(ValueError, match="reference_sample must be an integer >= 0"):
        CampaignSettings(flights=2, reference_sample=-1)
