"""``taem atmosphere``: an atmosphere profile against the thesis atmosphere, printed, plotted, or written.

The profile is a profile file (``--file``, the CSV format of ``taem_sim.air_profile``) or NRLMSIS
2.1 at a site and a UTC time (``--msis LAT LON TIME``, with ``--f107``, ``--f107a`` and ``--ap``
given or at their stated defaults: nothing is downloaded). Printed at each ``--altitudes-ft``:
density, its ratio to the thesis atmosphere, temperature and its difference from the thesis's,
and the profile's tailwind. ``--out`` writes the profile as a profile file (so an NRLMSIS profile
can be flown, edited or handed to the guidance), ``--figure`` plots the ratio and the difference
against altitude, ``--json`` prints the table as JSON.
"""

import argparse
import datetime
import json
from pathlib import Path

import numpy as np

from taem_guidance.cli import UsageError
from taem_sim.air_profile import (
    DEFAULT_AP, DEFAULT_F107, DEFAULT_F107A, AirProfile, ProfileError, msis_profile, read_profile,
)
from taem_sim.constants import FT_TO_M

DEFAULT_ALTITUDES_FT = (10_000.0, 20_000.0, 30_000.0, 40_000.0, 50_000.0, 60_000.0, 70_000.0)
FIGURE_SIZE_IN = (10.0, 6.0)


def add_parser(subparsers) -> None:
    parser = subparsers.add_parser("atmosphere", help="show a profile file or NRLMSIS against the thesis atmosphere",
                                   description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    source = parser.add_mutually_exclusive_group(required=True)
    source.add_argument("--file", type=Path, help="profile file (CSV: altitude_m,density_kg_m3,temperature_k"
                        "[,tailwind_m_s])")
    source.add_argument("--msis", nargs=3, metavar=("LAT", "LON", "TIME"),
                        help="NRLMSIS 2.1 at latitude and longitude (deg) and a UTC time (2026-07-15T12:00)")
    parser.add_argument("--f107", type=float, default=DEFAULT_F107, help=f"with --msis: the previous day's F10.7 "
                        f"(default {DEFAULT_F107:g})")
    parser.add_argument("--f107a", type=float, default=DEFAULT_F107A, help="with --msis: F10.7's 81-day mean "
                        f"(default {DEFAULT_F107A:g})")
    parser.add_argument("--ap", type=float, default=DEFAULT_AP, help=f"with --msis: daily Ap (default {DEFAULT_AP:g})")
    parser.add_argument("--altitudes-ft", type=float, nargs="+", default=list(DEFAULT_ALTITUDES_FT),
                        metavar="FT", help="where to print it (default 10,000 to 70,000 ft every 10,000 ft)")
    parser.add_argument("--out", type=Path, help="write the profile as a profile file (CSV)")
    parser.add_argument("--figure", type=Path, help="plot it against the thesis atmosphere (PNG)")
    parser.add_argument("--json", action="store_true", help="print the table as JSON")
    parser.set_defaults(func=run)


def _msis(args: argparse.Namespace) -> AirProfile:
    latitude, longitude, time_text = args.msis
    try:
        latitude_deg, longitude_deg = float(latitude), float(longitude)
    except ValueError:
        raise UsageError(f"--msis LAT LON TIME: latitude and longitude must be numbers (deg), got {latitude!r} "
                         f"{longitude!r}") from None
    try:
        time_utc = datetime.datetime.fromisoformat(time_text)
    except ValueError:
        raise UsageError(f"--msis LAT LON TIME: {time_text!r} is not an ISO date and time (e.g. 2026-07-15T12:00), "
                         "UTC") from None
    return msis_profile(latitude_deg, longitude_deg, time_utc, f107=args.f107, f107a=args.f107a, ap=args.ap)


def profile_table(profile: AirProfile, altitudes_ft) -> list[dict]:
    """One row per altitude: the profile's values and their comparison with the thesis atmosphere."""
    h_m = np.asarray(altitudes_ft, dtype=float) * FT_TO_M
    density, temperature, wind = profile.at(h_m)
    ratio, difference = profile.against_thesis(h_m)
    return [{"altitude_ft": float(ft), "altitude_m": float(m), "density_kg_m3": float(d), "density_ratio": float(r),
             "temperature_k": float(t), "temperature_difference_k": float(dt), "tailwind_m_s": float(w)}
            for ft, m, d, r, t, dt, w in zip(altitudes_ft, h_m, density, ratio, temperature, difference, wind)]


def _figure(profile: AirProfile, path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    h_m = profile.altitude_m
    ratio, difference = profile.against_thesis(h_m)
    figure, (left, right) = plt.subplots(1, 2, figsize=FIGURE_SIZE_IN, sharey=True)
    left.plot(ratio, h_m / FT_TO_M)
    left.axvline(1.0, color="gray", linewidth=0.8)
    left.set_xlabel("density / thesis atmosphere")
    left.set_ylabel("altitude (ft)")
    right.plot(difference, h_m / FT_TO_M)
    right.axvline(0.0, color="gray", linewidth=0.8)
    right.set_xlabel("temperature - thesis atmosphere (K)")
    for axis in (left, right):
        axis.grid(True, alpha=0.3)
    figure.suptitle(profile.source, fontsize=9)
    figure.tight_layout()
    figure.savefig(path, dpi=100)
    plt.close(figure)


def run(args: argparse.Namespace) -> int:
    for option, path in (("--out", args.out), ("--figure", args.figure)):
        if path is not None and not path.parent.is_dir():
            raise UsageError(f"{option} {path}: the folder {path.parent} does not exist")
    try:
        profile = read_profile(args.file) if args.file is not None else _msis(args)
        table = profile_table(profile, args.altitudes_ft)
    except ProfileError as error:
        raise UsageError(str(error)) from None
    if args.out is not None:
        profile.write_csv(args.out)
    if args.figure is not None:
        _figure(profile, args.figure)
    if args.json:
        print(json.dumps({"source": profile.source, "rows": table}))
        return 0
    print(profile.source)
    print(f"{'altitude ft':>12} {'density kg/m3':>14} {'/ thesis':>9} {'temperature K':>14} {'- thesis K':>11} "
          f"{'tailwind m/s':>13}")
    for row in table:
        print(f"{row['altitude_ft']:12,.0f} {row['density_kg_m3']:14.5g} {row['density_ratio']:9.3f} "
              f"{row['temperature_k']:14.1f} {row['temperature_difference_k']:+11.1f} {row['tailwind_m_s']:13.1f}")
    for path in (args.out, args.figure):
        if path is not None:
            print(path)
    return 0
