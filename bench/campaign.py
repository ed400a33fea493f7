"""Monte Carlo campaign throughput: flights per minute per core, and the wall time of a campaign.

Flights of the documented dispersion set (config/dispersions.yaml, full TAEM glides), measured
three ways in one run:

1. baseline: the first K flights flown one after another in this process (``fly_flight``, no
   Dask), after a warm-up: what one core does at best;
2. the same K flights on a one-worker ``LocalCluster`` (``taem campaign run --workers 1``):
   flights per minute per core with Dask, as a ratio to the baseline (Dask's overhead);
3. an N-flight campaign (200 by default) on a LocalCluster of one worker per core: its wall time,
   flights per minute per core, and its parallel efficiency (flights per minute per core over
   the baseline's).

Printed as a markdown table. ``--flights`` and ``--baseline-flights`` shorten it.
"""

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # before numpy/scipy load OpenBLAS

import argparse  # noqa: E402
import json  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

from _common import publish  # noqa: E402
from taem_guidance.campaign.runner import CampaignSettings, fly_flight, warm_up  # noqa: E402
from taem_guidance.campaign.spec import DispersionSpec  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
SPEC = REPO / "config" / "dispersions.yaml"
TAEM = Path(sys.executable).parent / "taem"
SEED = 2026


def _campaign(flights: int, workers: int, out: Path) -> dict:
    """``taem campaign run`` of ``flights`` on ``workers`` LocalCluster processes: its --json summary."""
    result = subprocess.run([str(TAEM), "campaign", "run", "--flights", str(flights), "--dispersions", str(SPEC),
                             "--out", str(out), "--seed", str(SEED), "--workers", str(workers), "--json"],
                            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True, check=True)
    return json.loads(result.stdout)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--flights", type=int, default=200, help="flights of the campaign on every core")
    parser.add_argument("--baseline-flights", type=int, default=6, help="flights of the one-core measurements")
    parser.add_argument("--out", type=Path, help="also write the table here")
    args = parser.parse_args()
    cores = os.cpu_count() or 1
    spec = DispersionSpec.load(SPEC)
    settings = CampaignSettings(flights=args.baseline_flights, seed=SEED)

    warm_up()
    started = time.perf_counter()
    rows = [fly_flight(spec, settings, flight) for flight in range(args.baseline_flights)]
    baseline_s = time.perf_counter() - started
    baseline_rate = 60.0 * len(rows) / baseline_s

    with tempfile.TemporaryDirectory(prefix="bench-campaign-") as folder:
        one = _campaign(args.baseline_flights, 1, Path(folder) / "one")
        every = _campaign(args.flights, cores, Path(folder) / "every")
    one_rate = 60.0 * one["flights"] / one["wall_time_s"]
    every_rate = 60.0 * every["flights"] / every["wall_time_s"] / cores
    table = "\n".join([
        f"Campaign throughput, documented dispersion set ({SPEC.relative_to(REPO)}), seed {SEED}, {cores} cores "
        "(`bench/campaign.py`)",
        "",
        "| run | flights | workers | wall time | flights/min/core | vs in-process baseline |",
        "|---|---|---|---|---|---|",
        f"| in process, one after another (baseline) | {len(rows)} | - | {baseline_s:.0f} s | {baseline_rate:.2f} | 1.00 |",
        f"| `taem campaign run --workers 1` | {one['flights']} | 1 | {one['wall_time_s']:.0f} s | {one_rate:.2f} | "
        f"{one_rate / baseline_rate:.2f} |",
        f"| `taem campaign run` ({args.flights} flights) | {every['flights']} | {cores} | "
        f"{every['wall_time_s']:.0f} s | {every_rate:.2f} | {every_rate / baseline_rate:.2f} |",
        "",
        f"{args.flights}-flight campaign: success {every['succeeded']}/{every['flights']}, gain over max-L/D p50 "
        f"{every['gain_pct']['p50']:+.2f} %, wall time {every['wall_time_s']:.0f} s "
        f"({every['wall_time_s'] / args.flights * 1000 / 60:.1f} min per 1,000 flights).",
        "",
    ])
    publish(table, args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
