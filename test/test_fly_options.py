"""`taem fly` checks every option that becomes a node parameter against that node's own table, before
any process starts: one line naming the option and what it allows, exit status 2. In process, no ROS."""

import math

import pytest

from taem_guidance import guidance
from taem_guidance.cli.fly import GUIDANCE_OPTIONS, SIM_OPTIONS, interface_mode, node_processes
from taem_guidance.cli.launcher import NodeOption
from taem_guidance.cli.main import build_parser, main
from taem_sim import sim_settings
from taem_sim.constants import FT_TO_M
from taem_sim.parameters import DEGREES

from conftest import REPO


@pytest.mark.parametrize("options, says", [
    (["--nodes", "100"], "--nodes 100 is not allowed: it must be in [2, 65] (guidance_node parameter node_count)"),
    (["--replan-period-s", "0.5"], "--replan-period-s 0.5 is not allowed: it must be in [1, 3600] s "
                                   "(guidance_node parameter replan_period_s)"),
    (["--headwind-fps", "600"], "--headwind-fps 600 is not allowed: it must be in [-492.1259843, 492.1259843] ft/s "
                                "(sim_node parameter tailwind_mps)"),
    (["--lift-scale", "-1"], "--lift-scale -1 is not allowed: it must be > 0 and <= 10 (sim_node parameter lift_scale)"),
    (["--real-time-factor", "inf"], "--real-time-factor inf is not allowed: it must be > 0 and <= 1000000"),
    (["--interface-gamma-deg", "45"], "--interface-gamma-deg 45 is not allowed: it must be NaN (the mode's) or in "
                                      "[-85.94366927, 28.64788976] deg"),
    (["--seed", "-3"], "--seed -3 is not allowed: it must be in [0, 2147483647] (sim_node parameter random_seed)"),
    (["--v0-fps", "5000"], "--v0-fps 5000 is not allowed: it must be in [100, 3000] ft/s"),
    (["--hf-ft", "110000"], "initial_* / interface_* parameters: the A&L-interface energy height"),
    (["--fallback", "trained", "--trained-law", "no_such_law.json"], "no_such_law.json': cannot read it"),
])
def test_a_bad_option_is_one_line_and_exit_2_before_anything_starts(options, says, tmp_path, capsys):
    out = tmp_path / "flight"
    assert main(["fly", "--out", str(out), *options]) == 2
    err = capsys.readouterr().err
    assert err.startswith("taem fly: error: ") and says in err and err.count("\n") == 1, err
    assert not out.exists()


def test_the_parameters_are_the_options_in_si_and_the_nodes_defaults_otherwise(tmp_path):
    args = build_parser().parse_args(["fly", "--headwind-fps", "50", "--h0-ft", "60000", "--nodes", "9",
                                      "--interface-gamma-deg", "-7", "--alpha-rate-limit-dps", "10"])
    (recorder, guidance_node, sim), settings = node_processes(args, tmp_path)
    assert sim.parameters["tailwind_mps"] == -50.0 * FT_TO_M and sim.parameters["initial_altitude_m"] == 60000 * FT_TO_M
    assert sim.parameters["lockstep"] is True and "real_time_factor" not in sim.parameters
    assert "lift_scale" not in sim.parameters  # not given: the node's own default
    assert guidance_node.parameters["node_count"] == 9 and "replan_period_s" not in guidance_node.parameters
    assert guidance_node.parameters["interface_flight_path_angle_rad"] == pytest.approx(math.radians(-7.0))
    assert guidance_node.parameters["interface_altitude_m"] == sim.parameters["interface_altitude_m"]
    assert recorder.parameters["topics"][0] == "/clock" and recorder.parameters["output_path"].endswith("/flight")
    assert settings.case.altitude_ft == pytest.approx(60000.0) and settings.dispersions.tailwind_fps == pytest.approx(-50.0)
    assert settings.dispersions.alpha_rate_limit_deg_s == pytest.approx(10.0)
    assert "trained_law_file" not in guidance_node.parameters
    assert "--ros-args" in sim.command() and "tailwind_mps:=-15.24" in sim.command()
    assert "topics:=[/clock, /taem/state, /taem/alpha_command, /taem/plan, /taem/guidance_status, " \
           "/taem/flight_summary, /diagnostics, /taem/footprint]" in recorder.command()
    assert all(node.parameters["autostart"] is False for node in (recorder, guidance_node, sim))  # fly drives them


def test_every_option_names_a_parameter_of_its_node_and_the_help_gives_its_default():
    specs = {spec.name: spec for spec in sim_settings.PARAMETERS}
    assert all(option.parameter in specs for option in SIM_OPTIONS)
    guidance_specs = {spec.name: spec for spec in guidance.PARAMETERS}
    assert all(option.parameter in guidance_specs for option in GUIDANCE_OPTIONS)
    gamma = NodeOption("--interface-gamma-deg", "interface_flight_path_angle_rad", DEGREES)
    assert gamma.help(guidance_specs[gamma.parameter], "t") == "t (default: nan deg)"
    nodes = NodeOption("--nodes", "node_count")
    assert nodes.help(guidance_specs["node_count"], "n") == "n (default: 17)" and nodes.dest == "nodes"
    help_text = " ".join(build_parser()._subparsers._group_actions[0].choices["fly"].format_help().split())
    assert "(default: 60 s)" in help_text and "(negative: tailwind) (default: 0 ft/s)" in help_text


def test_a_trained_law_file_is_passed_to_the_guidance_as_an_absolute_path(tmp_path, monkeypatch):
    monkeypatch.chdir(REPO)
    args = build_parser().parse_args(["fly", "--fallback", "trained", "--trained-law", "config/trained_law.json"])
    (_, guidance_node, _), _ = node_processes(args, tmp_path)
    assert guidance_node.parameters["trained_law_file"] == str(REPO / "config" / "trained_law.json")


@pytest.mark.parametrize("options, mode", [([], "state"), (["--interface-mode", "energy"], "energy")])
def test_the_summary_names_the_interface_mode_flown_also_when_it_is_the_default(options, mode, tmp_path):
    nodes, _ = node_processes(build_parser().parse_args(["fly", *options]), tmp_path)
    assert interface_mode(nodes) == mode
    assert guidance.PARAMETER_DEFAULTS["interface_mode"] == "state"


@pytest.mark.parametrize("options, latency_s, timeout_s", [([], 0.5, 60.0), (["--real-time-factor", "1"], None, None)])
def test_a_lockstep_flight_flies_its_plans_a_fixed_sim_time_after_their_state(options, latency_s, timeout_s, tmp_path):
    """In lockstep each solve runs in the guidance node while the simulator waits (up to a minute of wall time)
    and its plan flies 0.5 s of sim time after its state, as a campaign's; solved off the command path, plans
    flew whenever the solve process got the CPU (70 s of sim time late). Paced in real time: the nodes' defaults."""
    (_, guidance_node, sim), _ = node_processes(build_parser().parse_args(["fly", *options]), tmp_path)
    assert guidance_node.parameters.get("plan_latency_s") == latency_s
    assert sim.parameters.get("lockstep_timeout_s") == timeout_s
    assert math.isnan(guidance.PARAMETER_DEFAULTS["plan_latency_s"])


def test_a_runway_campaign_flight_flown_by_taem_fly_has_its_drawn_target(tmp_path):
    """--from-campaign of a campaign whose dispersion file draws targets: the guidance is given flight I's
    target (before, it flew that flight's truth to maximum range), the one its settings read back."""
    from taem_guidance.campaign.runner import CampaignSettings, campaign_flight, write_campaign_files
    from taem_guidance.campaign.spec import DispersionSpec

    campaign = tmp_path / "campaign"
    campaign.mkdir()
    write_campaign_files(campaign, DispersionSpec.load(REPO / "config" / "dispersions_runway.yaml"),
                         CampaignSettings(flights=3, seed=2027))
    args = build_parser().parse_args(["fly", "--from-campaign", str(campaign), "--flight", "2"])
    (_, guidance_node, _), _ = node_processes(args, tmp_path / "fly")
    target = campaign_flight(campaign, 2)[2].target
    assert target is not None and guidance_node.parameters["target_downrange_m"] == target.downrange_ft * FT_TO_M
    settings = guidance.GuidanceSettings.from_parameters({**guidance.PARAMETER_DEFAULTS, **guidance_node.parameters})
    assert settings.runway_target.downrange_ft == pytest.approx(target.downrange_ft, rel=1e-12)
    assert settings.runway_target.crossrange_ft == pytest.approx(target.crossrange_ft, rel=1e-12)
    assert settings.runway_target.heading_rad == target.heading_rad
