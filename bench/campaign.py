"""Monte Carlo campaign throughput: flights per minute per core against the code issue 21 measured,
and the wall time of a campaign.

Flights of the documented dispersion set (config/dispersions.yaml, full TAEM glides), seed 2026,
measured in one run:

1. in process, flights 1 .. K one after another (``bench/_campaign_timing.py``, after a warm-up
   and a discarded flight), by the tree of ``CAMPAIGN_BASELINE_COMMIT`` (the baseline: the code
   whose 2.8 s a flight issue 21 set out to cut) and by today's, each in its own process, each
   with its own dispersion file (the same draws), twice: without the perfect-knowledge references
   (the closed loop and max L/D: every flight's work) and with them (every flight's, the default);
   flights per minute per core and today's over the baseline's;
2. today's K flights on a one-worker ``LocalCluster`` (``taem campaign run --workers 1``): Dask's
   overhead against today's in-process rate;
3. an N-flight campaign (200 by default) on a LocalCluster of one worker per core with the
   references on the first tenth of the flights (``--reference-sample``, as a certification
   campaign's sample): its wall time, flights per minute per core, and the time that makes per
   10,000 flights.

Printed as a markdown table. ``--flights`` and ``--baseline-flights`` shorten it.
"""

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # before numpy/scipy load OpenBLAS

import argparse  # noqa: E402
import json  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
from pathlib import Path  # noqa: E402

from _baseline import baseline_tree, load_average, run_in  # noqa: E402
from _common import publish  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
SPEC = REPO / "config" / "dispersions.yaml"
TAEM = Path(sys.executable).parent / "taem"
SEED = 2026
CAMPAIGN_BASELINE_COMMIT = "ea3660e"  # bench/results/campaign.md when issue 21 was written


def _campaign(flights: int, workers: int, out: Path, reference_sample: int | None = None) -> dict:
    """``taem campaign run`` of ``flights`` on ``workers`` LocalCluster processes: its --json summary."""
    sample = [] if reference_sample is None else ["--reference-sample", str(reference_sample)]
    result = subprocess.run([str(TAEM), "campaign", "run", "--flights", str(flights), "--dispersions", str(SPEC),
                             "--out", str(out), "--seed", str(SEED), "--workers", str(workers), "--json", *sample],
                            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True, check=True)
    return json.loads(result.stdout)


def _rate(timing: dict) -> float:
    """Flights per minute on the one core of an in-process timing."""
    return 60.0 * timing["flights"] / timing["seconds"]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--flights", type=int, default=200, help="flights of the campaign on every core")
    parser.add_argument("--baseline-flights", type=int, default=6, help="flights of the one-core measurements")
    parser.add_argument("--out", type=Path, help="also write the table here")
    args = parser.parse_args()
    if args.flights < 10 or args.baseline_flights < 1:
        parser.error(f"--flights must be >= 10 and --baseline-flights >= 1, got {args.flights}, "
                     f"{args.baseline_flights}")
    cores = os.cpu_count() or 1
    load_before = load_average()
    baseline = baseline_tree(CAMPAIGN_BASELINE_COMMIT)
    k = str(args.baseline_flights)
    timings = {(tree, reference): run_in(path, "_campaign_timing.py", k, reference)
               for reference in ("none", "all") for tree, path in (("baseline", baseline), ("today", REPO))}
    sample = args.flights // 10
    with tempfile.TemporaryDirectory(prefix="bench-campaign-") as folder:
        one = _campaign(args.baseline_flights, 1, Path(folder) / "one", reference_sample=0)
        every = _campaign(args.flights, cores, Path(folder) / "every", reference_sample=sample)
    one_rate = 60.0 * one["flights"] / one["wall_time_s"]
    every_rate = 60.0 * every["flights"] / every["wall_time_s"] / cores
    lines = [f"Campaign throughput, documented dispersion set ({SPEC.relative_to(REPO)}), seed {SEED}, {cores} cores "
             f"(`bench/campaign.py`); baseline: commit {CAMPAIGN_BASELINE_COMMIT}, same run; {load_before} before, "
             f"{load_average()} after",
             "",
             "| run | flights | workers | wall time | flights/min/core | today / baseline |",
             "|---|---|---|---|---|---|"]
    for reference, label in (("none", "closed loop and max L/D"), ("all", "with the perfect-knowledge references")):
        base, today = timings[("baseline", reference)], timings[("today", reference)]
        lines += [f"| in process, {label}: baseline {CAMPAIGN_BASELINE_COMMIT} | {base['flights']} | - | "
                  f"{base['seconds']:.1f} s | {_rate(base):.1f} | 1.00 |",
                  f"| in process, {label}: today | {today['flights']} | - | {today['seconds']:.1f} s | "
                  f"{_rate(today):.1f} | {_rate(today) / _rate(base):.2f} |"]
    today_rate = _rate(timings[("today", "none")])
    lines += [f"| `taem campaign run --workers 1 --reference-sample 0` | {one['flights']} | 1 | "
              f"{one['wall_time_s']:.1f} s | {one_rate:.1f} | {one_rate / today_rate:.2f} of today in process |",
              f"| `taem campaign run --reference-sample {sample}` | {every['flights']} | {cores} | "
              f"{every['wall_time_s']:.0f} s | {every_rate:.1f} | - |",
              "",
              f"{args.flights}-flight campaign, the references on flights 0 .. {sample - 1}: success "
              f"{every['succeeded']}/{every['flights']}, gain over max L/D p50 {every['gain_pct']['p50']:+.2f} %, "
              f"wall time {every['wall_time_s']:.0f} s ({every['wall_time_s'] / args.flights * 10000 / 60:.0f} min "
              "per 10,000 flights at this rate, the cluster's start-up included).",
              ""]
    publish("\n".join(lines), args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
