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

from taem_guidance.cli import UsageError
from taem_guidance.cli.case_args import add_case_arguments, case_from_args
from taem_guidance.cli.launcher import NodeProcess, ros_environment, stop_all
from taem_sim.ros import qos
from taem_sim.constants import DEG_TO_RAD, FT_TO_M
from taem_sim.dispersions import Dispersions

STARTUP_TIMEOUT_S = 180.0  # a first start compiles the flight model (numba), about a minute
PROGRESS_PERIOD_S = 1.0
# The simulator starts the flight once guidance, recorder and this monitor have matched its
# state publisher, so that none of them misses the first state.
START_SUBSCRIBERS = 3
# Two processes can take one participant-announcement period (3 s in Fast DDS) to match after
# both show in the graph: recorder and guidance get this long before the flight can start.
DISCOVERY_SETTLE_S = 3.5
# The node names of the executables (their lifecycle services are /<name>/...).
NODE_NAMES = {"recorder_node": "recorder", "guidance_node": "guidance_node", "sim_node": "sim_node"}
BAG_FOLDER = "flight"  # the recording: <out>/flight/ (flight_0.mcap, metadata.yaml)
RECORDED_TOPICS = [qos.CLOCK_TOPIC, qos.STATE_TOPIC, qos.COMMAND_TOPIC, qos.PLAN_TOPIC, qos.STATUS_TOPIC,
                   qos.SUMMARY_TOPIC, qos.DIAGNOSTICS_TOPIC]


def add_parser(subparsers) -> None:
    parser = subparsers.add_parser("fly", help="fly a closed-loop glide with the ROS 2 nodes, record and report it",
                                   description=__doc__)
    add_case_arguments(parser)
    truth = parser.add_argument_group("truth dispersions (default: none)")
    truth.add_argument("--headwind-fps", type=float, default=0.0, help="headwind at h = 0, ft/s (negative: tailwind)")
    truth.add_argument("--lift-scale", type=float, default=1.0, help="factor on C_L")
    truth.add_argument("--drag-scale", type=float, default=1.0, help="factor on C_D")
    truth.add_argument("--density-scale", type=float, default=1.0, help="factor on the air density")
    truth.add_argument("--alpha-lag-s", type=float, default=0.0, help="first-order lag of the flown alpha, s")
    truth.add_argument("--alpha-rate-limit-dps", type=float, default=math.inf, help="alpha rate limit, deg/s")
    truth.add_argument("--wind-noise-fps", type=float, default=0.0, help="random wind-profile error (1 sigma), ft/s")
    truth.add_argument("--seed", type=int, default=0, help="seed of the random wind-profile error")
    guidance = parser.add_argument_group("guidance")
    guidance.add_argument("--replan-period-s", type=float, default=60.0, help="sim time between solves, s")
    guidance.add_argument("--nodes", type=int, default=17, help="alpha-deviation nodes per plan")
    guidance.add_argument("--fallback", choices=("max_ld", "cdpqeg"), default="max_ld",
                          help="law flown without a valid plan")
    guidance.add_argument("--interface-gamma-deg", type=float, default=math.nan,
                          help="flight-path angle every plan must reach at the interface energy, deg (default: free, "
                               "as in the thesis; range-optimal plans then dive into the interface)")
    parser.add_argument("--real-time-factor", type=float,
                        help="pace sim time at this many sim seconds per wall second; default: lockstep, each state "
                             "answered by guidance before the next (reproducible, as fast as guidance answers: the "
                             "nominal glide takes about a minute)")
    parser.add_argument("--out", type=Path, help="folder for the recording and report (default flights/<time>)")
    parser.add_argument("--json", action="store_true", help="print the summary as one JSON object (progress on stderr)")
    parser.set_defaults(func=run)


def _dispersions(args: argparse.Namespace) -> Dispersions:
    try:
        return Dispersions(tailwind_fps=-args.headwind_fps, lift_scale=args.lift_scale, drag_scale=args.drag_scale,
                           density_scale=args.density_scale, alpha_time_constant_s=args.alpha_lag_s,
                           alpha_rate_limit_deg_s=args.alpha_rate_limit_dps,
                           wind_noise_sigma_fps=args.wind_noise_fps, seed=args.seed)
    except ValueError as error:
        raise UsageError(str(error)) from None


def _out_dir(requested: Path | None) -> Path:
    out = requested or Path("flights") / datetime.now().strftime("%Y%m%d-%H%M%S")
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise UsageError(f"--out {out} exists and is not an empty folder; each flight gets a new one")
    out.mkdir(parents=True, exist_ok=True)
    return out.resolve()


def _nodes(args: argparse.Namespace, case, dispersions: Dispersions, out: Path) -> list[NodeProcess]:
    interface = {"interface_velocity_mps": case.final_velocity_fps * FT_TO_M,
                 "interface_altitude_m": case.final_altitude_ft * FT_TO_M}
    # Every node waits unconfigured (autostart false): _fly drives their transitions.
    recorder = NodeProcess("recorder_node", {"autostart": False, "use_sim_time": True,
                                             "output_path": str(out / BAG_FOLDER),
                                             "topics": "[" + ", ".join(RECORDED_TOPICS) + "]"},
                           out / "logs" / "recorder_node.log")
    guidance = NodeProcess("guidance_node", {"autostart": False, "use_sim_time": True,
                                             "replan_period_s": args.replan_period_s,
                                             "node_count": args.nodes, "fallback_law": args.fallback,
                                             "interface_flight_path_angle_rad": args.interface_gamma_deg * DEG_TO_RAD,
                                             **interface},
                           out / "logs" / "guidance_node.log")
    sim = NodeProcess("sim_node", {
        "autostart": False, "initial_velocity_mps": case.velocity_fps * FT_TO_M, "initial_altitude_m": case.altitude_ft * FT_TO_M,
        "initial_flight_path_angle_rad": case.flight_path_angle_deg * DEG_TO_RAD, **interface,
        "real_time_factor": args.real_time_factor or 1.0, "lockstep": args.real_time_factor is None,
        "start_subscribers": START_SUBSCRIBERS, "exit_on_finish": True,
        "tailwind_mps": dispersions.tailwind_fps * FT_TO_M, "lift_scale": dispersions.lift_scale,
        "drag_scale": dispersions.drag_scale, "density_scale": dispersions.density_scale,
        "alpha_time_constant_s": dispersions.alpha_time_constant_s,
        "alpha_rate_limit_rad_s": dispersions.alpha_rate_limit_deg_s * DEG_TO_RAD,
        "wind_noise_sigma_mps": dispersions.wind_noise_sigma_fps * FT_TO_M, "random_seed": dispersions.seed,
    }, out / "logs" / "sim_node.log")
    return [recorder, guidance, sim]


def _source_names() -> dict[int, str]:
    from taem_msgs.msg import AlphaCommand

    return {AlphaCommand.SOURCE_OPTIMAL_PLAN: "optimal plan", AlphaCommand.SOURCE_MAX_LD: "max-L/D",
            AlphaCommand.SOURCE_CDPQEG: "CDPQEG", AlphaCommand.SOURCE_CVQEG: "CVQEG"}


def _progress_line(monitor) -> str:
    state, status = monitor.progress.state, monitor.progress.status
    if state is None:
        return "waiting for the first state"
    law = _source_names().get(status.active_source, "?") if status else "?"
    return (f"t {state.time_since_start:6.1f} s  h {state.altitude / FT_TO_M:8,.0f} ft  "
            f"V {state.velocity / FT_TO_M:6,.0f} ft/s  range {state.downrange / FT_TO_M:9,.0f} ft  "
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
    clients = {node.executable: LifecycleClient(monitor, NODE_NAMES[node.executable], spin) for node in nodes}
    _spin_until(executor, nodes, lambda: all(c.services_ready() for c in clients.values()), deadline,
                "the nodes' lifecycle services")

    def transition(node: NodeProcess, label: str) -> None:
        result = clients[node.executable].change_state(label, timeout_s=max(deadline - time.monotonic(), 1.0))
        if not result.success:
            _fail(nodes, f"{node.executable}: {label} failed" + (f": {result.reason}" if result.reason else ""))
        print(f"lifecycle      {result.node:<15} {label:<10} -> {result.state} ({result.elapsed_s:.2f} s)",
              file=progress_stream, flush=True)

    for node in nodes:
        transition(node, "configure")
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


def run(args: argparse.Namespace) -> int:
    case = case_from_args(args)
    dispersions = _dispersions(args)
    if args.real_time_factor is not None and not (math.isfinite(args.real_time_factor) and args.real_time_factor > 0):
        raise UsageError(f"--real-time-factor must be a finite number > 0, got {args.real_time_factor:g}")
    if not (math.isfinite(args.replan_period_s) and args.replan_period_s > 0):
        raise UsageError(f"--replan-period-s must be a finite number > 0 s, got {args.replan_period_s:g}")
    if args.nodes < 1:
        raise UsageError(f"--nodes must be at least 1, got {args.nodes}")
    out = _out_dir(args.out)
    nodes = _nodes(args, case, dispersions, out)
    progress_stream = sys.stderr if args.json else sys.stdout

    # Imported here: rclpy and the report's plotting are only needed once the arguments are good.
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.signals import SignalHandlerOptions

    from taem_guidance.ros.flight_monitor import FlightMonitor

    started = time.monotonic()
    context = rclpy.Context()
    # Ctrl-C must reach this process as KeyboardInterrupt, to stop the nodes in order: rclpy's own
    # handler would shut the context down under a spinning executor instead.
    rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    try:
        monitor = FlightMonitor(context)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(monitor)
        _fly(nodes, monitor, executor, progress_stream)
    except KeyboardInterrupt:
        stop_all(nodes)
        print(f"\ninterrupted: all nodes stopped; the recording so far is {out / BAG_FOLDER}", file=sys.stderr)
        return 130
    except RuntimeError as error:
        print(f"taem fly: error: {error}", file=sys.stderr)
        return 1
    finally:
        if context.ok():
            rclpy.shutdown(context=context)
    summary = flight_report(out, case, dispersions, time.monotonic() - started)
    if args.json:
        print(json.dumps(summary))
    else:
        print(summary_text(summary))
    return 0


def flight_report(out: Path, case, dispersions: Dispersions, wall_time_s: float) -> dict:
    """The report of the recording, and the summary printed by ``taem fly``.

    The gain is measured against a max-L/D-only flight of the same truth vehicle (same
    dispersions, the simulator's default step), flown offline by ``taem_sim.truth``.
    """
    from taem_guidance.recording.mcap_io import recording_file
    from taem_guidance.recording.report import report_from_recording
    from taem_sim.truth import TruthVehicle, fly

    bag = out / BAG_FOLDER
    paths, report = report_from_recording(bag, out / "report", title=out.name)
    max_ld_range_ft = fly(TruthVehicle(case, dispersions)).range_ft
    range_ft = report["range"]["ft"]
    return {
        "range_ft": range_ft,
        "range_m": report["range"]["m"],
        "time_s": report["flight_time_s"],
        "replans": report["plans"]["replans"],
        "plans": report["plans"]["count"],
        "max_ld_range_ft": max_ld_range_ft,
        "gain_over_max_ld_pct": 100.0 * (range_ft / max_ld_range_ft - 1.0),
        "time_on_law_s": report["time_on_law_s"],
        "end_reason": report["end_reason"],
        "final": report["final"],
        "target": report["target"],
        "command_timeouts": report["command_timeouts"],
        "solve_time_s": report["solve_time_s"],
        "wall_time_s": wall_time_s,
        "bag": str(bag),
        "mcap": str(recording_file(bag)),
        "report_dir": str(out / "report"),
        "figures": [str(path) for path in paths if path.suffix == ".png"],
        "logs": str(out / "logs"),
    }


def summary_text(summary: dict) -> str:
    final, target = summary["final"], summary["target"] or {}
    laws = ", ".join(f"{name} {seconds:.0f} s" for name, seconds in summary["time_on_law_s"].items())
    lines = [
        f"range          {summary['range_ft']:12,.0f} ft ({summary['range_m'] / 1000:.1f} km)",
        f"vs max-L/D     {summary['gain_over_max_ld_pct']:+11.2f} %  (max-L/D only, same truth: "
        f"{summary['max_ld_range_ft']:,.0f} ft)",
        f"flight time    {summary['time_s']:12.1f} s   (wall {summary['wall_time_s']:.0f} s)",
        f"plans          {summary['plans']:12d}     ({summary['replans']} replans)",
        f"time on laws   {laws}",
        f"end            {summary['end_reason']}",
        f"final state    V {final['velocity_fps']:.1f} ft/s, h {final['altitude_ft']:,.0f} ft, "
        f"gamma {final['flight_path_angle_deg']:.2f} deg, e {final['energy_height_ft']:,.1f} ft",
    ]
    if target:
        lines.append(f"A&L interface  V {target['velocity_fps']:.1f} ft/s, h {target['altitude_ft']:,.0f} ft, "
                     f"e {target['energy_height_ft']:,.1f} ft")
    lines += [f"recording      {summary['bag']}  (rosbag2 bag folder)", f"report         {summary['report_dir']}"]
    lines += [f"  {figure}" for figure in summary["figures"]]
    return "\n".join(lines)
