"""``taem fly``: fly a whole closed-loop TAEM glide with the real nodes, record it, report it.

Starts ``recorder_node``, ``guidance_node`` and ``sim_node`` as separate processes (what a launch
file would do), as managed nodes that wait unconfigured: it configures all three (parameters
checked, numerical code warmed), then activates the recorder, the guidance and, once they have
matched, the simulator, showing each transition; shows progress, and at the interface stops
everything cleanly and writes the report of the recording. Ctrl-C stops all
nodes the same way and keeps a readable recording.
"""

import argparse
import json
import math
import sys
import time
from datetime import datetime
from pathlib import Path

from taem_guidance import guidance
from taem_guidance.cli import UsageError, guidance_args
from taem_guidance.cli.case_args import add_case_arguments
from taem_guidance.cli.launcher import (
    NodeOption, NodeProcess, add_node_options, node_parameters, ros_environment, stop_all,
)
from taem_guidance.cli.live_args import add_live_options, live_endpoint
from taem_guidance.recording import settings as recorder_settings
from taem_guidance.recording.live import live_url
from taem_sim import sim_settings
from taem_sim.air_profile import DEFAULT_AP, DEFAULT_F107, DEFAULT_F107A, FILE, MSIS
from taem_sim.air_table import THESIS_SOURCE
from taem_sim.case import FlightCase
from taem_sim.constants import DEG_TO_RAD, M_TO_FT, RAD_TO_DEG
from taem_sim.dispersions import Dispersions
from taem_sim.ros import qos
from taem_sim.sim_settings import CORE_UNITS

STARTUP_TIMEOUT_S = 180.0  # a first start compiles the flight model (numba), about a minute
PROGRESS_PERIOD_S = 1.0
# The simulator starts the flight once guidance, recorder and this monitor have matched its
# state publisher, so that none of them misses the first state.
START_SUBSCRIBERS = 3
# Two processes can take one participant-announcement period (3 s in Fast DDS) to match after
# both show in the graph: recorder and guidance get this long before the flight can start.
DISCOVERY_SETTLE_S = 3.5
BAG_FOLDER = "flight"  # the recording: <out>/flight/ (flight_0.mcap, metadata.yaml)
RECORDED_TOPICS = (qos.CLOCK_TOPIC, qos.STATE_TOPIC, qos.COMMAND_TOPIC, qos.PLAN_TOPIC, qos.STATUS_TOPIC,
                   qos.SUMMARY_TOPIC, qos.DIAGNOSTICS_TOPIC, qos.FOOTPRINT_TOPIC)


def _sim(flag: str, parameter: str, sign: float = 1.0) -> NodeOption:
    """An option in the flight model's unit of a sim_node parameter (ft, deg: ``sim_settings.CORE_UNITS``)."""
    return NodeOption(flag, parameter, CORE_UNITS.get(parameter), sign)


# Every option of `taem fly` that becomes a node parameter, checked against that node's table.
_INTERFACE_OPTIONS = (_sim("--vf-fps", "interface_velocity_mps"), _sim("--hf-ft", "interface_altitude_m"))
_CASE_OPTIONS = (_sim("--v0-fps", "initial_velocity_mps"), _sim("--h0-ft", "initial_altitude_m"),
                 _sim("--gamma0-deg", "initial_flight_path_angle_rad"), *_INTERFACE_OPTIONS)
# (option, help) of the options of fly alone; their defaults are the nodes'.
_TRUTH_OPTIONS = (
    (_sim("--headwind-fps", "tailwind_mps", sign=-1.0), "headwind at h = 0 (negative: tailwind)"),
    (_sim("--crosswind-fps", "crosswind_mps"), "wind across the initial track at h = 0 (positive: to its left)"),
    (_sim("--lift-scale", "lift_scale"), "factor on C_L"),
    (_sim("--drag-scale", "drag_scale"), "factor on C_D"),
    (_sim("--density-scale", "density_scale"), "factor on the air density"),
    (_sim("--alpha-lag-s", "alpha_time_constant_s"), "first-order lag of the flown alpha"),
    (_sim("--alpha-rate-limit-dps", "alpha_rate_limit_rad_s"), "alpha rate limit"),
    (_sim("--wind-noise-fps", "wind_noise_sigma_mps"), "random wind-profile error (1 sigma)"),
    (_sim("--seed", "random_seed"), "seed of the random wind-profile error and the atmosphere's perturbations"),
    (_sim("--atmosphere-file", "atmosphere_file"), "the truth's atmosphere: a profile file (CSV altitude_m,"
     "density_kg_m3,temperature_k[,tailwind_m_s]; default: the thesis atmosphere)"),
    (_sim("--density-perturbation", "density_perturbation_sigma"), "1-sigma relative density perturbation, "
     "correlated in altitude"),
    (_sim("--temperature-perturbation-k", "temperature_perturbation_sigma_k"), "1-sigma temperature perturbation"),
    (_sim("--jet-fps", "jet_peak_tailwind_mps"), "a jet stream's peak tailwind (negative: headwind)"),
    (_sim("--jet-altitude-ft", "jet_altitude_m"), "the jet stream's altitude"),
    (_sim("--jet-thickness-ft", "jet_thickness_m"), "the jet stream's full width at half its peak"),
)
_REAL_TIME = _sim("--real-time-factor", "real_time_factor")
SIM_OPTIONS = (*_CASE_OPTIONS, *(option for option, _ in _TRUTH_OPTIONS), _REAL_TIME)
GUIDANCE_OPTIONS = (*_INTERFACE_OPTIONS, *(option for option, _ in guidance_args.GUIDANCE_OPTIONS))


def add_parser(subparsers) -> None:
    parser = subparsers.add_parser("fly", help="fly a closed-loop glide with the ROS 2 nodes, record and report it",
                                   description=__doc__)
    add_case_arguments(parser)
    truth = parser.add_argument_group("truth dispersions and atmosphere (default: none, the thesis atmosphere)")
    add_node_options(truth, sim_settings.PARAMETERS, _TRUTH_OPTIONS)
    truth.add_argument("--atmosphere-msis", nargs=3, metavar=("LAT", "LON", "TIME"),
                       help="the truth's atmosphere: NRLMSIS 2.1 at latitude and longitude (deg) and a UTC time "
                            f"(2026-07-15T12:00), F10.7 {DEFAULT_F107:g}, mean {DEFAULT_F107A:g}, Ap {DEFAULT_AP:g}")
    guidance_args.add_guidance_options(parser.add_argument_group("guidance"))
    parser.add_argument("--real-time-factor", type=float,
                        help="pace sim time at this many sim seconds per wall second; default: lockstep, each state "
                             "answered by guidance before the next (reproducible, as fast as guidance answers: the "
                             "nominal glide takes about a minute)")
    parser.add_argument("--from-campaign", type=Path, metavar="DIR",
                        help="fly flight --flight of the campaign in DIR (taem campaign run --out DIR): its case, "
                             "dispersions and guidance settings replace the options above")
    parser.add_argument("--flight", type=int, help="with --from-campaign: the flight's index")
    parser.add_argument("--out", type=Path, help="folder for the recording and report (default flights/<time>)")
    parser.add_argument("--json", action="store_true", help="print the summary as one JSON object (progress on stderr)")
    add_live_options(parser, "the flight (every recorded topic)")
    parser.set_defaults(func=run)


def _out_dir(requested: Path | None) -> Path:
    """The flight's folder: new or empty (made only once every option has been checked)."""
    out = requested or Path("flights") / datetime.now().strftime("%Y%m%d-%H%M%S")
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise UsageError(f"--out {out} exists and is not an empty folder; each flight gets a new one")
    return out.resolve()


def _atmosphere_parameters(args: argparse.Namespace) -> dict:
    """sim_node's atmosphere choice of --atmosphere-file or --atmosphere-msis (none: the thesis atmosphere)."""
    if args.atmosphere_file is not None and args.atmosphere_msis is not None:
        raise UsageError("--atmosphere-file and --atmosphere-msis both name the truth's atmosphere; give one")
    if args.atmosphere_file is not None:
        return {"atmosphere": FILE}
    if args.atmosphere_msis is None:
        return {}
    try:
        latitude_deg, longitude_deg = (float(text) for text in args.atmosphere_msis[:2])
    except ValueError:
        raise UsageError(f"--atmosphere-msis LAT LON TIME: latitude and longitude must be numbers (deg), got "
                         f"{' '.join(args.atmosphere_msis[:2])}") from None
    return {"atmosphere": MSIS, "msis_latitude_deg": latitude_deg, "msis_longitude_deg": longitude_deg,
            "msis_time_utc": args.atmosphere_msis[2]}


def _campaign_parameters(args: argparse.Namespace) -> tuple[dict, dict]:
    """sim_node and guidance_node parameters of flight --flight of the campaign --from-campaign."""
    from taem_guidance.campaign.runner import campaign_flight

    if args.flight is None:
        raise UsageError("--from-campaign needs --flight I (the flight's index)")
    try:
        _, settings, draw = campaign_flight(args.from_campaign, args.flight)
    except ValueError as error:
        raise UsageError(f"--from-campaign {error}") from None

    sim = sim_settings.parameters_of(draw.case, draw.dispersions)
    interface = {name: value for name, value in sim.items() if name.startswith("interface_")}
    # A runway campaign draws each flight's target (its dispersion file's target section).
    target = {} if draw.target is None else guidance.target_parameters(draw.target)
    return sim, {**settings.guidance_parameters, **interface, **target}


def node_processes(args: argparse.Namespace, out: Path) -> tuple[list[NodeProcess], sim_settings.SimSettings]:
    """The three nodes with their parameters, every one checked against its node's table (UsageError
    names a bad option), and the simulator's settings (the flight case and truth it will fly)."""
    sim = {**node_parameters(args, "sim_node", sim_settings.PARAMETERS, SIM_OPTIONS),
           "lockstep": args.real_time_factor is None, "start_subscribers": START_SUBSCRIBERS, "exit_on_finish": True}
    sim |= _atmosphere_parameters(args)
    guidance_parameters = node_parameters(args, "guidance_node", guidance.PARAMETERS, GUIDANCE_OPTIONS)
    if sim["lockstep"]:
        # No command has a wall-clock deadline in lockstep: each solve runs in the guidance node while the
        # simulator waits, and its plan flies a fixed sim time after its state, as a campaign's. Solved off
        # the command path the plans flew whenever the machine let the solves end: tens of seconds late.
        guidance_parameters.setdefault("plan_latency_s", guidance.DEFAULT_PLAN_LATENCY_S)
        sim["lockstep_timeout_s"] = sim_settings.MAX_LOCKSTEP_TIMEOUT_S   # a solve's answer may take that long
    if args.from_campaign is not None:
        campaign_sim, campaign_guidance = _campaign_parameters(args)
        sim.update(campaign_sim)
        guidance_parameters.update(campaign_guidance)
    elif args.flight is not None:
        raise UsageError("--flight is the index of a flight of --from-campaign DIR")
    recorder = {"output_path": str(out / BAG_FOLDER), "topics": RECORDED_TOPICS}
    if args.live:
        address, port = live_endpoint(args)
        recorder |= {"live": True, "live_address": address, "live_port": port}
    try:
        settings = sim_settings.settings_from({**sim_settings.PARAMETER_DEFAULTS, **sim})
        guidance.GuidanceSettings.from_parameters({**guidance.PARAMETER_DEFAULTS, **guidance_parameters})
        recorder_settings.settings_from({**recorder_settings.PARAMETER_DEFAULTS, **recorder})
    except ValueError as error:
        raise UsageError(str(error)) from None
    logs = out / "logs"
    # Every node waits unconfigured (autostart false): _fly drives their transitions.
    managed = {"autostart": False}
    return [NodeProcess("recorder_node", {**managed, "use_sim_time": True, **recorder}, logs / "recorder_node.log"),
            NodeProcess("guidance_node", {**managed, "use_sim_time": True, **guidance_parameters},
                        logs / "guidance_node.log"),
            NodeProcess("sim_node", {**managed, **sim}, logs / "sim_node.log")], settings


def _source_names() -> dict[int, str]:
    from taem_msgs.msg import AlphaCommand

    return {AlphaCommand.SOURCE_OPTIMAL_PLAN: "optimal plan", AlphaCommand.SOURCE_MAX_LD: "max-L/D",
            AlphaCommand.SOURCE_CDPQEG: "CDPQEG", AlphaCommand.SOURCE_CVQEG: "CVQEG",
            AlphaCommand.SOURCE_TRAINED: "trained law"}


def _progress_line(monitor) -> str:
    state, status = monitor.progress.state, monitor.progress.status
    if state is None:
        return "waiting for the first state"
    law = _source_names().get(status.active_source, "?") if status else "?"
    return (f"t {state.time_s:6.1f} s  h {state.altitude_ft:8,.0f} ft  "
            f"V {state.velocity_fps:6,.0f} ft/s  range {state.range_ft:9,.0f} ft  "
            f"law {law:<12} plans {monitor.progress.plans}")


def _fail(nodes: list[NodeProcess], message: str) -> None:
    stop_all(nodes)
    details = "\n".join(f"--- {node.executable} (exit {node.returncode}), last lines of {node.log_path}:\n"
                        f"{node.log_tail()}" for node in nodes)
    raise RuntimeError(f"{message}\n{details}")


def _spin_until(executor, nodes: list[NodeProcess], done, deadline_s: float, waiting_for: str,
                raise_on_deadline: bool = True) -> None:
    """Spin until ``done()``; fail when a node exits or (unless told not to) the deadline passes."""
    while not done():
        executor.spin_once(timeout_sec=0.05)
        if not all(node.running for node in nodes):
            _fail(nodes, f"{next(n.executable for n in nodes if not n.running)} exited while waiting for "
                         f"{waiting_for}")
        if time.monotonic() > deadline_s:
            if raise_on_deadline:
                _fail(nodes, f"no {waiting_for} after {STARTUP_TIMEOUT_S:.0f} s")
            return


def _fly(nodes: list[NodeProcess], monitor, executor, progress_stream) -> None:
    """Start the nodes, drive their lifecycle and spin until the flight summary, showing progress.

    All three are configured first; then the recorder and the guidance are activated, and the
    simulator once guidance reports and one discovery announcement period has passed, so that
    recorder and guidance have matched each other (the graph cannot tell); the simulator then
    starts the flight when all three have matched its state.
    """
    from taem_guidance.ros.lifecycle_client import LifecycleClient

    recorder, guidance, sim = nodes
    environment = ros_environment()
    print("starting recorder_node, guidance_node, sim_node (logs in "
          f"{recorder.log_path.parent})", file=progress_stream)
    deadline = time.monotonic() + STARTUP_TIMEOUT_S

    def spin(predicate, timeout_s: float) -> bool:
        _spin_until(executor, nodes, predicate, min(deadline, time.monotonic() + timeout_s), "a lifecycle answer",
                    raise_on_deadline=False)
        return bool(predicate())

    for node in nodes:
        node.start(environment)
    def progress(node: NodeProcess):
        return lambda text: print(f"               {'/' + node.executable:<15} {text}", file=progress_stream, flush=True)

    clients = {node.executable: LifecycleClient(monitor, node.executable, spin, progress(node)) for node in nodes}
    _spin_until(executor, nodes, lambda: all(c.services_ready() for c in clients.values()), deadline,
                "the nodes' lifecycle services")

    def transition(node: NodeProcess, label: str) -> None:
        try:
            result = clients[node.executable].change_state(label, timeout_s=max(deadline - time.monotonic(), 1.0))
        except TimeoutError as error:
            _fail(nodes, f"{error} (a first start compiles the numerical code)")
        if not result.success:
            _fail(nodes, f"{node.executable}: {label} failed" + (f": {result.reason}" if result.reason else ""))
        print(f"lifecycle      {result.node:<15} {label:<10} -> {result.state} ({result.elapsed_s:.2f} s)",
              file=progress_stream, flush=True)

    for node in nodes:
        transition(node, "configure")
    if url := flight_live_url(nodes):
        print(f"live           {url}  (Foxglove: open connection > Foxglove WebSocket; layout "
              f"config/foxglove_layout.json)", file=progress_stream, flush=True)
    transition(recorder, "activate")
    transition(guidance, "activate")
    _spin_until(executor, nodes, lambda: monitor.progress.status is not None, deadline, "guidance status")
    settled = time.monotonic() + DISCOVERY_SETTLE_S
    _spin_until(executor, nodes, lambda: time.monotonic() > settled, deadline, "discovery")
    transition(sim, "activate")
    _spin_until(executor, nodes, lambda: monitor.progress.state is not None, deadline, "first state")
    next_progress = 0.0
    interactive = progress_stream.isatty()
    while monitor.progress.summary is None:
        executor.spin_once(timeout_sec=0.1)
        if not all(node.running for node in nodes):
            _fail(nodes, f"{next(n.executable for n in nodes if not n.running)} exited before the end of the flight")
        if time.monotonic() >= next_progress:
            line = _progress_line(monitor)
            print(f"\r{line}" if interactive else line, end="" if interactive else "\n", file=progress_stream,
                  flush=True)
            next_progress = time.monotonic() + (PROGRESS_PERIOD_S if interactive else 10 * PROGRESS_PERIOD_S)
    if interactive:
        print(file=progress_stream)
    sim.wait(5.0)  # the simulator exits by itself after the summary
    stop_all(nodes)


def flight_live_url(nodes: list[NodeProcess]) -> str | None:
    """The ws:// URL the recorder streams the flight on, None without --live."""
    recorder = nodes[0].parameters
    return live_url(recorder["live_address"], recorder["live_port"]) if recorder.get("live") else None


def interface_mode(nodes: list[NodeProcess]) -> str:
    """The interface mode the guidance flies: its parameter as given (option or campaign), else the node's default."""
    guidance_node = next(node for node in nodes if node.executable == "guidance_node")
    return guidance_node.parameters.get("interface_mode", guidance.PARAMETER_DEFAULTS["interface_mode"])


def run(args: argparse.Namespace) -> int:
    out = _out_dir(args.out)
    nodes, settings = node_processes(args, out)
    out.mkdir(parents=True, exist_ok=True)
    progress_stream = sys.stderr if args.json else sys.stdout

    # Imported here: rclpy and the report's plotting are only needed once the arguments are good.
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    from taem_guidance.ros.flight_monitor import FlightMonitor
    from taem_sim.ros.signals import STOPPED, init_rclpy

    started = time.monotonic()
    context = rclpy.Context()
    # Ctrl-C and SIGTERM reach this process as exceptions (taem_sim.ros.signals), to stop the
    # nodes in order; the exit status is the signal's (cli.main).
    init_rclpy(context=context)
    try:
        monitor = FlightMonitor(context)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(monitor)
        _fly(nodes, monitor, executor, progress_stream)
    except STOPPED:
        stop_all(nodes)
        print(f"\ninterrupted: all nodes stopped; the recording so far is {out / BAG_FOLDER}", file=sys.stderr)
        raise
    except RuntimeError as error:
        print(f"taem fly: error: {error}", file=sys.stderr)
        return 1
    finally:
        if context.ok():
            rclpy.shutdown(context=context)
    summary = flight_report(out, settings.case, settings.dispersions, time.monotonic() - started,
                            interface_mode(nodes))
    # The guidance's model atmosphere: its parameter as the node was given it (the truth's is "atmosphere").
    model_file = next(node.parameters.get("atmosphere_file", "") for node in nodes if node.executable == "guidance_node")
    summary["guidance_atmosphere"] = model_file or THESIS_SOURCE
    summary["live_url"] = flight_live_url(nodes)
    summary.update(target_summary(nodes, settings.case, summary))
    if args.json:
        print(json.dumps(summary))
    else:
        print(summary_text(summary))
    return 0


def flight_report(out: Path, case: FlightCase, dispersions: Dispersions, wall_time_s: float,
                  interface_mode: str) -> dict:
    """The report of the recording, and the summary printed by ``taem fly``.

    The gain is measured against a max-L/D-only flight of the same truth vehicle (same
    dispersions, the simulator's default step), flown offline by ``taem_sim.truth``.
    """
    from taem_guidance.recording.mcap_io import recording_file
    from taem_guidance.recording.report import report_from_recording
    from taem_sim.truth import TruthVehicle, fly

    bag = out / BAG_FOLDER
    paths, report = report_from_recording(bag, out / "report", title=out.name)
    truth = TruthVehicle(case, dispersions)
    max_ld_range_ft = fly(truth).range_ft
    range_ft = report["range"]["ft"]
    return {
        "atmosphere": truth.air.source,
        "range_ft": range_ft,
        "range_m": report["range"]["m"],
        "time_s": report["flight_time_s"],
        "replans": report["plans"]["replans"],
        "plans": report["plans"]["count"],
        "plan_latency_s": report["plan_latency_s"],
        "max_ld_range_ft": max_ld_range_ft,
        "gain_over_max_ld_pct": 100.0 * (range_ft / max_ld_range_ft - 1.0),
        "time_on_law_s": report["time_on_law_s"],
        "end_reason": report["end_reason"],
        "final": report["final"],
        "target": report["target"],
        "interface_mode": interface_mode,
        # At the interface energy: final minus A&L interface (ft, ft/s, and SI); None without a summary.
        "interface_error": report["final_minus_target"],
        "final_estimate": report["final_estimate"],
        "command_timeouts": report["command_timeouts"],
        "solve_time_s": report["solve_time_s"],
        "wall_time_s": wall_time_s,
        "bag": str(bag),
        "mcap": str(recording_file(bag)),
        "report_dir": str(out / "report"),
        "figures": [str(path) for path in paths if path.suffix == ".png"],
        "logs": str(out / "logs"),
    }


def target_summary(nodes: list[NodeProcess], case: FlightCase, summary: dict) -> dict:
    """With a runway target (guidance's target_* parameters): the miss of the final point (ft), the heading
    error at the interface (deg) and whether the target lies inside the footprint from TAEM start (the
    guidance's nominal model: ``prediction.footprint``); nothing without one."""
    from taem_guidance.guidance.bank import Target, wrapped_rad
    from taem_guidance.prediction.footprint import footprint

    parameters = next(node.parameters for node in nodes if node.executable == "guidance_node")
    downrange_m = parameters.get("target_downrange_m", math.nan)
    if not math.isfinite(downrange_m):
        return {}
    target = Target(downrange_m * M_TO_FT, parameters.get("target_crossrange_m", 0.0) * M_TO_FT,
                    parameters.get("target_heading_rad", 0.0))
    final = summary["final"]
    reach = footprint(case.initial_energy_ft, case.velocity_fps, case.flight_path_angle_rad, case.final_energy_ft)
    return {"runway_target": {"downrange_ft": target.downrange_ft, "crossrange_ft": target.crossrange_ft,
                              "heading_deg": target.heading_rad * RAD_TO_DEG},
            "target_miss_ft": target.miss_ft(summary["range_ft"], final["crossrange_ft"]),
            "heading_error_deg": wrapped_rad(final["heading_deg"] * DEG_TO_RAD - target.heading_rad) * RAD_TO_DEG,
            "target_reachable": reach.reaches(target.downrange_ft, target.crossrange_ft)}


def _latency_text(summary: dict) -> str:
    latency = summary["plan_latency_s"]
    return "" if latency is None else (f"; flown {latency['median']:.1f} s after their state at the median, "
                                       f"{latency['max']:.1f} s at most")


def summary_text(summary: dict) -> str:
    final, target = summary["final"], summary["target"] or {}
    laws = ", ".join(f"{name} {seconds:.0f} s" for name, seconds in summary["time_on_law_s"].items())
    lines = [
        f"range          {summary['range_ft']:12,.0f} ft ({summary['range_m'] / 1000:.1f} km)",
        f"vs max-L/D     {summary['gain_over_max_ld_pct']:+11.2f} %  (max-L/D only, same truth: "
        f"{summary['max_ld_range_ft']:,.0f} ft)",
        f"flight time    {summary['time_s']:12.1f} s   (wall {summary['wall_time_s']:.0f} s)",
        f"plans          {summary['plans']:12d}     ({summary['replans']} replans{_latency_text(summary)})",
        f"time on laws   {laws}",
        f"end            {summary['end_reason']}",
        f"atmosphere     truth: {summary['atmosphere']}; guidance model: {summary['guidance_atmosphere']}",
        f"final state    V {final['velocity_fps']:.1f} ft/s, h {final['altitude_ft']:,.0f} ft, "
        f"gamma {final['flight_path_angle_deg']:.2f} deg, e {final['energy_height_ft']:,.1f} ft",
    ]
    if target:
        lines.append(f"A&L interface  V {target['velocity_fps']:.1f} ft/s, h {target['altitude_ft']:,.0f} ft, "
                     f"e {target['energy_height_ft']:,.1f} ft")
    miss = summary["interface_error"]
    if miss:
        lines.append(f"interface miss V {miss['velocity_fps']:+.1f} ft/s, h {miss['altitude_ft']:+,.0f} ft  "
                     f"(interface mode {summary['interface_mode']})")
    estimate = summary["final_estimate"]
    if estimate:
        lines.append(f"learnt         lift x{estimate['lift_scale']:.3f}, drag x{estimate['drag_scale']:.3f}, "
                     f"density x{estimate['density_scale']:.3f}, wind {estimate['tailwind_fps']:+.1f} ft/s")
    if "target_miss_ft" in summary:
        lines.append(f"runway target  miss {summary['target_miss_ft']:,.0f} ft, heading error "
                     f"{summary['heading_error_deg']:+.1f} deg, "
                     f"{'inside' if summary['target_reachable'] else 'outside'} the footprint from TAEM start")
    lines += [f"recording      {summary['bag']}  (rosbag2 bag folder)", f"report         {summary['report_dir']}"]
    lines += [f"  {figure}" for figure in summary["figures"]]
    return "\n".join(lines)
