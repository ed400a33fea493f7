"""``taem valley``: the drag valley of a quasi-equilibrium glide and its bottom (thesis Figs. 4.1, 4.5).

Writes, in the output directory, ``valley_<mode>_grid.csv`` (the QEG states at every grid point,
NaN where the QEG conditions have no solution), ``valley_<mode>_bottom.csv`` (the least-drag point
on each energy contour) and ``valley_<mode>.png`` (drag contours in the V-h plane, the energy
contours searched and the bottom of the valley), and prints their paths.
"""

import argparse
import json
import math
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.colors import LogNorm
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from taem_guidance.cli import UsageError
from taem_guidance.laws.qeg import QegMode
from taem_guidance.laws.valley import (
    DEFAULT_ALTITUDE_STEP_FT, DEFAULT_CONTOUR_COUNT, DEFAULT_MIN_ALTITUDE_FT, DEFAULT_MIN_VELOCITY_FPS,
    DEFAULT_VELOCITY_STEP_FPS, ValleyBottom, ValleyGrid, default_altitudes_ft, default_velocities_fps, drag_valley,
    valley_bottom,
)
from taem_sim.case import FlightCase
from taem_sim.constants import RAD_TO_DEG

_DEFAULT_CASE = FlightCase()
# The grid is solved in memory at once; beyond this many points it is a typo, not a study.
MAX_GRID_POINTS = 2_000_000
FIGURE_SIZE_IN = (9.0, 6.5)
FIGURE_DPI = 100
_DRAG_LEVELS = 30


def add_parser(subparsers) -> None:
    parser = subparsers.add_parser("valley", help="drag valley of a quasi-equilibrium glide and its bottom",
                                   description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--mode", choices=[m.name.lower() for m in QegMode], default="cdpqeg",
                        help="QEG conditions: constant velocity or constant dynamic pressure (default cdpqeg)")
    parser.add_argument("--out", type=Path, required=True, metavar="DIR", help="output directory (created if missing)")
    grid = parser.add_argument_group("grid (default: RangeOpt.m's for the nominal case)")
    grid.add_argument("--v-min-fps", type=float, default=DEFAULT_MIN_VELOCITY_FPS, help="lowest velocity, ft/s")
    grid.add_argument("--v-max-fps", type=float, default=float(default_velocities_fps()[-1]),
                      help="highest velocity, ft/s (default V0 + 150)")
    grid.add_argument("--v-step-fps", type=float, default=DEFAULT_VELOCITY_STEP_FPS, help="velocity step, ft/s")
    grid.add_argument("--h-min-ft", type=float, default=DEFAULT_MIN_ALTITUDE_FT, help="lowest altitude, ft")
    grid.add_argument("--h-max-ft", type=float, default=float(default_altitudes_ft()[-1]),
                      help="highest altitude, ft (default h0 + 10,000)")
    grid.add_argument("--h-step-ft", type=float, default=DEFAULT_ALTITUDE_STEP_FT, help="altitude step, ft")
    contours = parser.add_argument_group("energy contours searched for the bottom")
    contours.add_argument("--contours", type=int, default=DEFAULT_CONTOUR_COUNT, help="how many (default 10)")
    contours.add_argument("--e-min-ft", type=float, default=_DEFAULT_CASE.final_energy_ft,
                          help="lowest energy height, ft (default: the A&L interface's)")
    contours.add_argument("--e-max-ft", type=float, default=_DEFAULT_CASE.initial_energy_ft,
                          help="highest energy height, ft (default: the nominal initial one)")
    parser.add_argument("--json", action="store_true", help="print the paths as one JSON object")
    parser.set_defaults(func=run)


def _axis(name: str, low: float, high: float, step: float, unit: str) -> np.ndarray:
    if not all(math.isfinite(x) for x in (low, high, step)):
        raise UsageError(f"the {name} grid needs finite bounds and step, got {low:g}:{step:g}:{high:g} {unit}")
    if not step > 0.0:
        raise UsageError(f"the {name} step must be positive, got {step:g} {unit}")
    if not high > low:
        raise UsageError(f"the highest {name} ({high:g} {unit}) must be above the lowest ({low:g} {unit})")
    count = int(math.floor((high - low) / step + 1e-9)) + 1
    if count < 2:
        raise UsageError(f"the {name} grid {low:g}:{step:g}:{high:g} {unit} has one point; it needs at least 2")
    return low + step * np.arange(count)


def grid_from_args(args: argparse.Namespace) -> tuple[np.ndarray, np.ndarray]:
    """Velocity (ft/s) and altitude (ft) axes of the flags, checked."""
    velocities = _axis("velocity", args.v_min_fps, args.v_max_fps, args.v_step_fps, "ft/s")
    altitudes = _axis("altitude", args.h_min_ft, args.h_max_ft, args.h_step_ft, "ft")
    if velocities[0] <= 0.0:
        raise UsageError(f"the lowest velocity must be positive, got {velocities[0]:g} ft/s")
    if velocities.size * altitudes.size > MAX_GRID_POINTS:
        raise UsageError(f"the grid has {velocities.size} x {altitudes.size} points; at most {MAX_GRID_POINTS:,} "
                         f"are allowed: use larger steps or a smaller range")
    return velocities, altitudes


def energies_from_args(args: argparse.Namespace) -> np.ndarray:
    """Energy heights (ft, descending) of the contours to search, checked."""
    if args.contours < 1:
        raise UsageError(f"--contours must be at least 1, got {args.contours}")
    if not (math.isfinite(args.e_min_ft) and math.isfinite(args.e_max_ft) and args.e_max_ft >= args.e_min_ft):
        raise UsageError(f"--e-min-ft ({args.e_min_ft:g}) and --e-max-ft ({args.e_max_ft:g}) must be finite with "
                         f"e-min <= e-max")
    return np.linspace(args.e_max_ft, args.e_min_ft, args.contours)


def _write_csv(path: Path, columns: dict[str, np.ndarray]) -> None:
    np.savetxt(path, np.column_stack(list(columns.values())), delimiter=",", header=",".join(columns), comments="",
               fmt="%.10g")


def write_grid_csv(path: Path, grid: ValleyGrid) -> None:
    """One row per grid point: V, h, drag, alpha, gamma (deg), qbar; NaN where unsolved."""
    velocity, altitude = np.meshgrid(grid.velocity_fps, grid.altitude_ft)
    _write_csv(path, {
        "velocity_fps": velocity.ravel(), "altitude_ft": altitude.ravel(), "drag_lbf": grid.drag_lbf.ravel(),
        "alpha_deg": grid.alpha_deg.ravel(), "flight_path_angle_deg": grid.flight_path_angle_rad.ravel() * RAD_TO_DEG,
        "dynamic_pressure_psf": grid.dynamic_pressure_psf.ravel(),
    })


def write_bottom_csv(path: Path, bottom: ValleyBottom) -> None:
    """One row per energy contour: e, V, h, drag, alpha, gamma (deg), qbar, interior (1/0)."""
    _write_csv(path, {
        "energy_height_ft": bottom.energy_height_ft, "velocity_fps": bottom.velocity_fps,
        "altitude_ft": bottom.altitude_ft, "drag_lbf": bottom.drag_lbf, "alpha_deg": bottom.alpha_deg,
        "flight_path_angle_deg": bottom.flight_path_angle_rad * RAD_TO_DEG,
        "dynamic_pressure_psf": bottom.dynamic_pressure_psf, "is_interior": bottom.is_interior.astype(float),
    })


def plot_valley(path: Path, grid: ValleyGrid, bottom: ValleyBottom) -> None:
    """Drag contours in the V-h plane, the energy contours searched and the valley bottom (as Fig. 4.5)."""
    figure = Figure(figsize=FIGURE_SIZE_IN, dpi=FIGURE_DPI, layout="constrained")
    FigureCanvasAgg(figure)
    axes = figure.subplots()
    name = grid.mode.name
    if np.any(np.isfinite(grid.drag_lbf)):
        # Levels spaced in ratio: the valley floor is a few thousand lbf, its walls tens of thousands.
        levels = np.geomspace(np.nanmin(grid.drag_lbf), np.nanmax(grid.drag_lbf), _DRAG_LEVELS)
        filled = axes.contourf(grid.velocity_fps, grid.altitude_ft, grid.drag_lbf, levels=levels, cmap="viridis",
                               norm=LogNorm(levels[0], levels[-1]))
        colorbar = figure.colorbar(filled, ax=axes, label=f"{name} drag (lbf)")
        colorbar.set_ticks(levels[::4], labels=[f"{d:,.0f}" for d in levels[::4]])
    energies = np.unique(bottom.energy_height_ft)
    lines = axes.contour(grid.velocity_fps, grid.altitude_ft, grid.energy_height_ft, levels=energies, colors="k",
                         linewidths=0.8)
    axes.clabel(lines, fmt=lambda e: f"{e:,.0f} ft", fontsize=7)
    axes.plot(bottom.velocity_fps, bottom.altitude_ft, "o-", color="red", linewidth=2, markersize=6)
    axes.legend(handles=[Line2D([], [], color="k", linewidth=0.8, label="Energy contours (e = h + V²/2g)"),
                         Line2D([], [], color="red", marker="o", linewidth=2, label="Bottom of drag valley")],
                loc="upper left")
    axes.set_xlabel("Velocity, V (ft/s)")
    axes.set_ylabel("Altitude, h (ft)")
    axes.set_title(f"{name} drag valley (blank: no QEG solution)")
    axes.set_xlim(grid.velocity_fps[0], grid.velocity_fps[-1])
    axes.set_ylim(grid.altitude_ft[0], grid.altitude_ft[-1])
    axes.grid(True, alpha=0.3)
    figure.savefig(path)


def run(args: argparse.Namespace) -> int:
    velocities, altitudes = grid_from_args(args)
    energies = energies_from_args(args)
    if args.out.exists() and not args.out.is_dir():
        raise UsageError(f"--out {args.out} exists and is not a directory")
    try:
        args.out.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise UsageError(f"cannot create --out {args.out}: {error.strerror}") from None
    mode = QegMode[args.mode.upper()]
    grid = drag_valley(mode, velocities, altitudes)
    bottom = valley_bottom(grid, energies)
    stem = f"valley_{args.mode}"
    paths = {"grid_csv": args.out / f"{stem}_grid.csv", "bottom_csv": args.out / f"{stem}_bottom.csv",
             "plot_png": args.out / f"{stem}.png"}
    write_grid_csv(paths["grid_csv"], grid)
    write_bottom_csv(paths["bottom_csv"], bottom)
    plot_valley(paths["plot_png"], grid, bottom)
    if args.json:
        print(json.dumps({key: str(path) for key, path in paths.items()}))
    else:
        for path in paths.values():
            print(path)
    return 0
