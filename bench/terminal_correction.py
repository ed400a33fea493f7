"""The interface hand-over by campaigns: the terminal correction's span, and the flight-path-angle window.

    .venv/bin/python bench/terminal_correction.py [--flights 100] [--seed 7] [--out DIR] [--md FILE]

Flies the same flights of config/dispersions.yaml (flight i drawn from (seed, i), guidance
defaults otherwise, no perfect-knowledge reference) on a 2-worker LocalCluster for each variant
of VARIANTS: the previous defaults (-15 +- 5 deg, no terminal correction), the correction alone,
windows of -10 +- 5, -8 +- 3 (today's) and -5 +- 3 deg with it, and today's window without it
and with half its span. One markdown row per variant (``_campaign_table.campaign_row``).

Why a window matters at all: at the interface energy the altitude miss is the unforeseen energy
error dE over dE/dh = (D/W) / |sin gamma| of the path, so the steeper the last seconds, the more
a wind change there moves the hand-over (a shallow path crosses the interface energy near the
altitude it has).
"""

import argparse
import math
import os
import tempfile
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from _campaign_table import CAMPAIGN_ROW_HEADER, campaign_row  # noqa: E402
from _common import publish  # noqa: E402
from taem_guidance.campaign.runner import CampaignSettings, run_campaign  # noqa: E402
from taem_guidance.campaign.spec import DispersionSpec  # noqa: E402
from taem_guidance.estimation.terminal import DEFAULT_TERMINAL_SPAN_FT  # noqa: E402
from taem_guidance.guidance import STATE_FLIGHT_PATH_ANGLE_DEG, STATE_FLIGHT_PATH_ANGLE_WINDOW_DEG  # noqa: E402
from taem_sim.constants import FT_TO_M  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
PREVIOUS_WINDOW_DEG = (-15.0, 5.0)
TODAY_WINDOW_DEG = (STATE_FLIGHT_PATH_ANGLE_DEG, STATE_FLIGHT_PATH_ANGLE_WINDOW_DEG)
# (window (deg), terminal span (ft)): the previous defaults, the correction alone, the windows with it,
# today's defaults without it and with half its span.
VARIANTS = ((PREVIOUS_WINDOW_DEG, 0.0), (PREVIOUS_WINDOW_DEG, DEFAULT_TERMINAL_SPAN_FT),
            ((-10.0, 5.0), DEFAULT_TERMINAL_SPAN_FT), (TODAY_WINDOW_DEG, 0.0),
            (TODAY_WINDOW_DEG, DEFAULT_TERMINAL_SPAN_FT / 2.0), (TODAY_WINDOW_DEG, DEFAULT_TERMINAL_SPAN_FT),
            ((-5.0, 3.0), DEFAULT_TERMINAL_SPAN_FT))


def parameters(window_deg: tuple[float, float], span_ft: float) -> dict:
    return {"interface_flight_path_angle_rad": math.radians(window_deg[0]),
            "interface_flight_path_angle_tolerance_rad": math.radians(window_deg[1]),
            "terminal_span_m": span_ft * FT_TO_M}


def label(window_deg: tuple[float, float], span_ft: float) -> str:
    today = window_deg == TODAY_WINDOW_DEG and span_ft == DEFAULT_TERMINAL_SPAN_FT
    previous = window_deg == PREVIOUS_WINDOW_DEG and span_ft == 0.0
    return (f"gamma {window_deg[0]:g} +- {window_deg[1]:g} deg, "
            + (f"terminal correction over {span_ft:,.0f} ft" if span_ft else "no terminal correction")
            + (" (today's defaults)" if today else " (the previous defaults)" if previous else ""))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--flights", type=int, default=100)
    parser.add_argument("--seed", type=int, default=7)
    parser.add_argument("--out", type=Path, default=None, help="folder for the campaigns (default: a temporary one)")
    parser.add_argument("--md", type=Path, default=None, help="also write the table to this markdown file")
    args = parser.parse_args()
    if args.flights < 1:
        parser.error(f"--flights must be >= 1, got {args.flights}")
    spec = DispersionSpec.load(REPO / "config" / "dispersions.yaml")
    base = args.out or Path(tempfile.mkdtemp(prefix="taem-terminal-"))
    lines = [CAMPAIGN_ROW_HEADER.format(flights=args.flights, seed=args.seed)]
    for index, (window_deg, span_ft) in enumerate(VARIANTS):
        out = base / f"variant_{index}"
        run_campaign(spec, CampaignSettings(flights=args.flights, seed=args.seed,
                                            guidance_parameters=parameters(window_deg, span_ft), reference_sample=0),
                     out, workers=2)
        lines.append(campaign_row(label(window_deg, span_ft), out))
    publish("\n".join(lines) + "\n", args.md)


if __name__ == "__main__":
    main()
