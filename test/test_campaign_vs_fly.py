"""The in-process closed loop of campaigns agrees with `taem fly` (the ROS nodes over the middleware, lockstep).

Same case, same dispersions, same guidance settings, and the same timing: `taem fly` in lockstep flies
each plan 0.5 s of sim time after its state, as campaigns do (guidance_node's plan_latency_s; before it,
a solve's plan flew after the solve's wall time times the lockstep's speed-up, seconds of sim time
varying with the machine's load, and what follows replays either). The in-process flight is given
what the recording shows of each plan: its result's latency (its anchor, the state it was checked
against, minus its state) and its check's (the first state whose first answer it commands, minus
its anchor). It then flies the same plans from the same states: through the first plan (to the
first replan's state) the two trajectories agree within TRACK_AGREEMENT_M (2.6 cm over four
dispersed runs; 0.3-9 m when the plans' check was not replayed).

After that a replan decision (a threshold on the state) may be met one state apart, from those
centimetres (the case and dispersions reach the nodes as SI parameters); the ranges then part by
up to 0.13 % (six dispersed runs; 0.18 % in four more, replayed from the first answer of any
kind), and `taem fly` itself ranges over 0.32 % from run to run
(109,714-110,070 ft over six runs of the dispersed flight). The ranges are held to
RANGE_AGREEMENT; a campaign flight in the interface-state mode, re-planning close to the
interface, to CAMPAIGN_AGREEMENT, and what makes it *that* flight is pinned exactly: its truth (the
max-L/D range under its dispersions) and its guidance settings (the node count of every recorded
plan). What the recording does not show is not replayed: the timing of solves whose plan was
rejected, nor a replan that waited for a solve still running (the guidance logs "the previous solve
has not ended yet": on a loaded machine a solve's wall time, times the lockstep's speed-up, can reach
past the next replan's state; the in-process loop then starts that solve earlier). Such a flight is
flown again, up to REPLAYABLE_ATTEMPTS times (CI runs saw both: 75 m apart through the first plan after
a wait; 1.4 % apart in range after a late solve failed over the middleware and not in process). If
none of the attempts is replayable, the ranges are not compared (the machine could not fly the
lockstep contract's timing), and with a wait, not the first plan's track either.
"""

import json
import math
import subprocess
from pathlib import Path
from dataclasses import replace

import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from taem_guidance.campaign.flight import LoopSettings, fly_closed_loop
from taem_guidance.campaign.runner import CampaignSettings, fly_flight, write_campaign_files
from taem_guidance.campaign.spec import DispersionSpec
from taem_sim.case import FlightCase
from taem_sim.constants import FT_TO_M
from taem_sim.dispersions import Dispersions
from taem_sim.ros.conversions import stamp_of
from taem_sim.stamps import seconds, stamp_ns

pytestmark = [pytest.mark.ros, pytest.mark.slow]

TRACK_AGREEMENT_M = 0.1
RANGE_AGREEMENT = 0.005
CAMPAIGN_AGREEMENT = 0.01
LATENCY_MARGIN_S = 1e-6  # a latency a hair short of its stamps' difference: due at that state despite rounding
FLY_TIMEOUT_S = 300
REPLAYABLE_ATTEMPTS = 3
BUSY_WORKER = "the previous solve has not ended yet"   # guidance_node's log lines of what is not replayed
REJECTED_PLAN = "rejected: "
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


def _replayable_taem_fly(ros_env, out, options: list[str]) -> tuple[dict, set[str]]:
    """``_taem_fly`` until a flight with nothing the in-process loop cannot replay (the module docstring):
    the flight and what of that its guidance logged (empty: replayable)."""
    for attempt in range(REPLAYABLE_ATTEMPTS):
        flown = _taem_fly(ros_env, out / f"attempt{attempt}", options)
        log = (Path(flown["logs"]) / "guidance_node.log").read_text()
        unreplayable = {marker for marker in (BUSY_WORKER, REJECTED_PLAN) if marker in log}
        if not unreplayable:
            break
    return flown, unreplayable


def _recorded(summary: dict, topic: str) -> list:
    """The messages recorded on ``topic``, read by mcap_ros2 (in log order)."""
    with open(summary["mcap"], "rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        messages = [message for _, _, _, message in reader.iter_decoded_messages(topics=[topic])]
    assert messages, topic
    return messages


def _latencies_s(summary: dict) -> dict:
    """``LoopSettings`` latencies replaying the recorded plans' timing (s of sim time, one per plan):
    from each plan's state to its anchor, and from its anchor to the first state whose first answer
    it commands (a state's later answers, from the guidance's timer, come after sim_node has stepped
    on in lockstep: they fly nothing)."""
    first_answers = {}  # state stamp (ns) -> plan id of its first answer
    for command in _recorded(summary, "/taem/alpha_command"):
        first_answers.setdefault(stamp_of(command.state_stamp), command.plan_id)
    result, check = [], []
    for plan in _recorded(summary, "/taem/plan"):
        anchor_s = seconds(stamp_of(plan.anchor_stamp))
        # A plan replaced before it commanded anything: its check replayed as at once.
        flown_s = seconds(min((stamp for stamp, plan_id in first_answers.items() if plan_id == plan.plan_id),
                              default=stamp_of(plan.anchor_stamp)))
        result.append(max(anchor_s - seconds(stamp_of(plan.state_stamp)) - LATENCY_MARGIN_S, 0.0))
        check.append(max(flown_s - anchor_s - LATENCY_MARGIN_S, 0.0))
    return {"plan_latency_s": tuple(result), "check_latency_s": tuple(check)}


def _first_plan_track_error_m(summary: dict, states_ft: dict) -> float:
    """The largest altitude difference (m) between the recorded states and ``states_ft`` (altitude in ft
    by stamp in ns) up to the recording's second plan's state (the first replan), or to its end."""
    plans = _recorded(summary, "/taem/plan")
    until_ns = stamp_of(plans[1].state_stamp) if len(plans) > 1 else math.inf
    return max(abs(state.altitude - states_ft[stamp_of(state.header.stamp)] * FT_TO_M)
               for state in _recorded(summary, "/taem/state") if stamp_of(state.header.stamp) <= until_ns)


@pytest.mark.timeout(400)
@pytest.mark.parametrize("dispersions, flags", [(Dispersions(), []), (DISPERSED, DISPERSED_FLAGS)],
                         ids=["nominal", "dispersed"])
def test_in_process_flight_agrees_with_taem_fly(ros_env, tmp_path, dispersions, flags):
    flown, unreplayable = _replayable_taem_fly(ros_env, tmp_path / "fly", ["--hf-ft", "60000", *flags])
    altitudes_ft = {}  # by stamp (ns), as sim_node stamps its states

    def keep(state):
        altitudes_ft[stamp_ns(state.time_s)] = state.altitude_ft

    in_process = fly_closed_loop(SHORT_CASE, dispersions, LoopSettings(**_latencies_s(flown)), on_state=keep)
    seen = (f"taem fly: {flown['end_reason']}, {flown['plans']} plans, {flown['range_ft']:.1f} ft, not replayable: "
            f"{sorted(unreplayable)}; in process: {in_process.end_reason.name}, {in_process.plans_accepted} plans, "
            f"{in_process.plans_rejected} rejected, {in_process.range_ft:.1f} ft")
    assert flown["end_reason"] == in_process.end_reason.name == "INTERFACE_ENERGY", seen
    if BUSY_WORKER not in unreplayable:
        assert _first_plan_track_error_m(flown, altitudes_ft) < TRACK_AGREEMENT_M, seen
    if not unreplayable and in_process.plans_rejected == 0:
        assert in_process.range_ft == pytest.approx(flown["range_ft"], rel=RANGE_AGREEMENT), seen
    assert in_process.plans_accepted >= 2 and flown["plans"] >= 2, seen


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
    flown, unreplayable = _replayable_taem_fly(ros_env, tmp_path / "fly",
                                               ["--from-campaign", str(campaign), "--flight", "4"])
    plans = _recorded(flown, "/taem/plan")
    assert {len(plan.energy_nodes) for plan in plans} == {9}  # the campaign's guidance settings
    row = fly_flight(spec, replace(settings, **_latencies_s(flown)), 4)
    assert row["success"], row["error"]
    assert row["tailwind_shear_per_s"] != 0.0 and row["wind_noise_correlation_ft"] == 3000.0
    assert flown["max_ld_range_ft"] == pytest.approx(row["max_ld_range_ft"], abs=1.0)  # the same truth
    if not unreplayable:
        assert row["range_ft"] == pytest.approx(flown["range_ft"], rel=CAMPAIGN_AGREEMENT)


def test_from_campaign_refuses_a_missing_flight_with_one_line(ros_env, tmp_path):
    campaign = tmp_path / "campaign"
    campaign.mkdir()
    write_campaign_files(campaign, DispersionSpec(), CampaignSettings(flights=3))
    for options, named in ((["--flight", "3"], "--flight must be in 0 .. 2"), ([], "needs --flight")):
        result = subprocess.run([ros_env.bin("taem"), "fly", "--out", str(tmp_path / "x"), "--from-campaign",
                                 str(campaign), *options], env=ros_env, capture_output=True, text=True, timeout=180)
        assert result.returncode == 2 and result.stderr.count("\n") == 1 and named in result.stderr, result.stderr
