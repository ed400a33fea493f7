"""``taem footprint``: where the glide can still reach the A&L interface from a flight case's initial state.

Solves the maximum-range alpha profile (``--nodes`` nodes, as `taem optimize`), then flies it with
two families of banked glides (``taem_guidance.prediction.footprint``): a turn to a new heading then
wings level (the far edge), and the same turn then S-turns (the near edge). Prints, for each of
``--directions`` directions, the far and near interface points in the TAEM frame (x downrange
along the initial heading, y crossrange to its left), and with ``--figure`` draws them.
``--interface-velocity`` solves the profile with the final velocity --vf-fps as a terminal constraint
and counts only glides that arrive within 30 ft/s of it (the guidance's state interface); by
default the interface is the energy height alone, as the thesis's maximum range.
"""

import argparse
import json
import math
from pathlib import Path

from taem_guidance.cli import UsageError
from taem_guidance.cli.case_args import add_case_arguments, case_from_args
from taem_guidance.prediction.footprint import Footprint, FootprintOptions, footprint
from taem_guidance.prediction.optimize import OptimizerOptions, TerminalConstraints, optimize_case

_DEFAULT = FootprintOptions()


def add_parser(subparsers) -> None:
    parser = subparsers.add_parser("footprint", help="the reachable footprint at the A&L interface (banked glides)",
                                   description=__doc__)
    add_case_arguments(parser)
    parser.add_argument("--nodes", type=int, default=OptimizerOptions().node_count,
                        help="control nodes of the maximum-range profile the glides fly")
    parser.add_argument("--directions", type=int, default=_DEFAULT.directions,
                        help="edge points of each edge, equally spaced in direction (>= 4)")
    parser.add_argument("--interface-velocity", action="store_true",
                        help="count only glides that arrive within 30 ft/s of --vf-fps (default: the energy alone)")
    parser.add_argument("--figure", type=Path, metavar="PNG", help="also draw the footprint into this PNG file")
    parser.add_argument("--json", action="store_true", help="print one JSON object instead of a table")
    parser.set_defaults(func=run)


def summary(result: Footprint) -> dict:
    """The JSON of a footprint: its boundary ``points`` (far edge, then near edge back) and both edges."""
    def edge(downrange, crossrange) -> list[dict]:
        return [{"direction_deg": float(d), "downrange_ft": float(x), "crossrange_ft": float(y)}
                for d, x, y in zip(result.directions_deg, downrange, crossrange) if math.isfinite(x)]

    return {"points": result.edge_points(),
            "far": edge(result.far_downrange_ft, result.far_crossrange_ft),
            "near": edge(result.near_downrange_ft, result.near_crossrange_ft),
            "straight_ahead_range_ft": result.straight_ahead_range_ft, "glides": result.glides,
            "compute_time_s": result.compute_time_s, "frame": "TAEM: x along the initial heading, y to its left, ft"}


def draw(result: Footprint, title: str, path: Path) -> None:
    from taem_guidance.recording.figure_style import save_figure  # first: it picks the file-only backend
    import matplotlib.pyplot as plt
    figure, axis = plt.subplots(figsize=(8.0, 8.0), layout="constrained")
    points = result.edge_points()
    ring_x = [p["downrange_ft"] / 1000.0 for p in points + points[:1]]
    ring_y = [p["crossrange_ft"] / 1000.0 for p in points + points[:1]]
    axis.fill(ring_x, ring_y, alpha=0.15, label="reachable (the glide families)")
    axis.plot(result.far_downrange_ft / 1000.0, result.far_crossrange_ft / 1000.0, "o-", markersize=3,
              label="far edge: turn, then wings level")
    axis.plot(result.near_downrange_ft / 1000.0, result.near_crossrange_ft / 1000.0, "s-", markersize=3,
              label="near edge: turn, then S-turns")
    axis.plot([0.0], [0.0], "k^", label="TAEM start (heading along +x)")
    axis.plot([result.straight_ahead_range_ft / 1000.0], [0.0], "k*", markersize=10,
              label="maximum range straight ahead")
    axis.set_aspect("equal", adjustable="datalim")
    axis.set_xlabel("Downrange x (kft)")
    axis.set_ylabel("Crossrange y (kft, left of the initial heading)")
    axis.grid(True, alpha=0.3)
    axis.legend(loc="lower left", fontsize=9)
    save_figure(figure, title, path)


def run(args: argparse.Namespace) -> int:
    case = case_from_args(args)
    try:
        options = FootprintOptions(directions=args.directions)
        terminal = TerminalConstraints(velocity_fps=case.final_velocity_fps) if args.interface_velocity else None
        solve = OptimizerOptions(node_count=args.nodes, terminal=terminal)
    except ValueError as error:
        raise UsageError(str(error)) from None
    if args.figure is not None and (args.figure.suffix.lower() != ".png" or not args.figure.parent.is_dir()):
        raise UsageError(f"--figure {args.figure}: must be a .png file in an existing folder")
    plan = optimize_case(case, solve)
    try:
        result = footprint(case.initial_energy_ft, case.velocity_fps, case.flight_path_angle_rad,
                           case.final_energy_ft, case.final_velocity_fps if args.interface_velocity else None,
                           plan, options)
    except ValueError as error:
        raise UsageError(str(error)) from None
    if not result.edge_points():
        raise UsageError("no glide of the families reaches the interface from this state")
    if args.figure is not None:
        draw(result, f"Footprint at the A&L interface from V={case.velocity_fps:g} ft/s, h={case.altitude_ft:g} ft",
             args.figure)
    values = summary(result)
    values["solve_time_s"] = plan.solve_time_s
    if args.json:
        print(json.dumps(values))
        return 0
    print(f"straight ahead    {result.straight_ahead_range_ft:12.1f} ft  ({args.nodes}-node maximum range)")
    print(f"glides flown      {result.glides:12d}  in {result.compute_time_s:.3f} s (solve {plan.solve_time_s:.3f} s)")
    print(" direction    far downrange  far crossrange   near downrange  near crossrange   (ft)")
    for d, fx, fy, nx, ny in zip(result.directions_deg, result.far_downrange_ft, result.far_crossrange_ft,
                                 result.near_downrange_ft, result.near_crossrange_ft):
        print(f"{d:9.1f} {fx:16.0f} {fy:15.0f} {nx:16.0f} {ny:16.0f}")
    return 0
