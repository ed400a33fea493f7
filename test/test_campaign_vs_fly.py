"""The in-process closed loop of campaigns agrees with `taem fly` (the ROS nodes over the middleware, lockstep).

Same case, same dispersions, same guidance settings, and the same plan latencies: over the
middleware a plan flies after its solve's wall time times the lockstep's speed-up (seconds of sim
time, varying with the machine's load), so the in-process flight is given the latencies the
recording shows (each plan's publication stamp minus its state's stamp); the ranges then agree
within 0.2 %. The energy span is shortened (A&L interface at 60,000 ft: ~150 s of sim time) to
keep each flight to seconds.

The latencies fix when each plan flies, not the state it is checked against: over the middleware
the check runs in the solve process, against the state at which the solve's result came in, and
its plan flies some states later; in process both happen at the state where the plan flies. A
dispersed flight in the interface-state mode that re-plans close to the interface (the campaign
flight below) is sensitive to that: `taem fly` itself ranges over 0.33 % from run to run
(125,772-126,186 ft over seven runs of flight 4), so that flight is held to CAMPAIGN_AGREEMENT,
and what makes it *that* flight is pinned exactly: its truth (the max-L/D range under its
dispersions) and its guidance settings (the node count of every recorded plan).
"""

import json
import subprocess
from dataclasses import replace

import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from taem_guidance.campaign.flight import LoopSettings, fly_closed_loop
from taem_guidance.campaign.runner import CampaignSettings, fly_flight, write_campaign_files
from taem_guidance.campaign.spec import DispersionSpec
from taem_sim.case import FlightCase
from taem_sim.dispersions import Dispersions

pytestmark = [pytest.mark.ros, pytest.mark.slow]

AGREEMENT = 0.002
CAMPAIGN_AGREEMENT = 0.01
FLY_TIMEOUT_S = 300
SHORT_CASE = FlightCase(final_altitude_ft=60000.0)
DISPERSED = Dispersions(tailwind_fps=-50.0, lift_scale=0.95, drag_scale=1.05, density_scale=0.95,
                        alpha_time_constant_s=0.3, alpha_rate_limit_deg_s=8.0, wind_noise_sigma_fps=10.0, seed=3)
DISPERSED_FLAGS = ["--headwind-fps", "50", "--lift-scale", "0.95", "--drag-scale", "1.05", "--density-scale", "0.95",
                   "--alpha-lag-s", "0.3", "--alpha-rate-limit-dps", "8", "--wind-noise-fps", "10", "--seed", "3"]


def _taem_fly(ros_env, out, options: list[str]) -> dict:
    result = subprocess.run([ros_env.bin("taem"), "fly", "--json", "--out", str(out), *options], env=ros_env,
                            capture_output=True, text=True, timeout=FLY_TIMEOUT_S)
    assert result.returncode == 0, result.stderr[-3000:]
    return json.loads(result.stdout)


def _recorded_plans(summary: dict) -> list:
    """The recorded GuidancePlan messages, read by mcap_ros2 (in plan order)."""
    with open(summary["mcap"], "rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        plans = [plan for _, _, _, plan in reader.iter_decoded_messages(topics=["/taem/plan"])]
    assert plans
    return plans


def _plan_latencies_s(plans: list) -> tuple[float, ...]:
    """Sim time from each plan's state to its publication."""
    return tuple((plan.header.stamp.sec - plan.state_stamp.sec)
                 + (plan.header.stamp.nanosec - plan.state_stamp.nanosec) * 1e-9 for plan in plans)


@pytest.mark.timeout(400)
@pytest.mark.parametrize("dispersions, flags", [(Dispersions(), []), (DISPERSED, DISPERSED_FLAGS)],
                         ids=["nominal", "dispersed"])
def test_in_process_flight_agrees_with_taem_fly(ros_env, tmp_path, dispersions, flags):
    flown = _taem_fly(ros_env, tmp_path / "fly", ["--hf-ft", "60000", *flags])
    latencies = _plan_latencies_s(_recorded_plans(flown))
    in_process = fly_closed_loop(SHORT_CASE, dispersions, LoopSettings(plan_latency_s=latencies))
    assert flown["end_reason"] == in_process.end_reason.name == "INTERFACE_ENERGY"
    assert in_process.range_ft == pytest.approx(flown["range_ft"], rel=AGREEMENT)
    assert in_process.plans_accepted >= 2 and flown["plans"] >= 2


@pytest.mark.timeout(400)
def test_a_campaign_flight_flown_by_taem_fly_from_campaign_agrees(ros_env, tmp_path):
    """`taem fly --from-campaign DIR --flight I` flies flight I's case, dispersions and guidance settings."""
    spec = DispersionSpec.from_mapping({
        "case": {"final_altitude_ft": 60000.0},
        "tailwind_fps": {"distribution": "normal", "three_sigma": 60.0, "truncate_at_sigma": 3.0},
        "tailwind_shear_per_s": {"distribution": "normal", "three_sigma": 0.001, "truncate_at_sigma": 3.0},
        "wind_noise_sigma_fps": {"distribution": "uniform", "low": 5.0, "high": 15.0},
        "wind_noise_correlation_ft": 3000.0,
        "lift_scale": {"distribution": "normal", "three_sigma": 0.10},
        "initial_altitude_offset_ft": {"distribution": "normal", "three_sigma": 300.0},
        "alpha_rate_limit_deg_s": {"distribution": "uniform", "low": 5.0, "high": 10.0},
    })
    settings = CampaignSettings(flights=10, seed=5, guidance_parameters={"node_count": 9})
    campaign = tmp_path / "campaign"
    campaign.mkdir()
    write_campaign_files(campaign, spec, settings)
    flown = _taem_fly(ros_env, tmp_path / "fly", ["--from-campaign", str(campaign), "--flight", "4"])
    plans = _recorded_plans(flown)
    assert {len(plan.energy_nodes) for plan in plans} == {9}  # the campaign's guidance settings
    row = fly_flight(spec, replace(settings, plan_latency_s=_plan_latencies_s(plans)), 4)
    assert row["success"], row["error"]
    assert row["tailwind_shear_per_s"] != 0.0 and row["wind_noise_correlation_ft"] == 3000.0
    assert flown["max_ld_range_ft"] == pytest.approx(row["max_ld_range_ft"], abs=1.0)  # the same truth
    assert row["range_ft"] == pytest.approx(flown["range_ft"], rel=CAMPAIGN_AGREEMENT)


def test_from_campaign_refuses_a_missing_flight_with_one_line(ros_env, tmp_path):
    campaign = tmp_path / "campaign"
    campaign.mkdir()
    write_campaign_files(campaign, DispersionSpec(), CampaignSettings(flights=3))
    for options, named in ((["--flight", "3"], "--flight must be in 0 .. 2"), ([], "needs --flight")):
        result = subprocess.run([ros_env.bin("taem"), "fly", "--out", str(tmp_path / "x"), "--from-campaign",
                                 str(campaign), *options], env=ros_env, capture_output=True, text=True, timeout=180)
        assert result.returncode == 2 and result.stderr.count("\n") == 1 and named in result.stderr, result.stderr
