"""One guidance command per law against the code before the scalar command path, in the same run.

    .venv/bin/python bench/command_time.py [--out bench/results/command_time.md]

``GuidanceCore.command_for`` at one state (the guidance node's per-command path: plan checks, the
law, the limits) for the fallback laws max L/D, CDPQEG, the polynomial and the neural trained law
(config/trained_law_polynomial.json, config/trained_law.json), and for a plan of the nominal start
flown with its tracking; median over 7 runs of the mean of 2000 calls, wall and thread CPU time.
Each tree runs in its own process (bench/_baseline.py; the baseline is COMMAND_BASELINE_COMMIT,
main before this work), the same timing code (bench/_command_timing.py) for both, and the commands
of both at 64 states about the plan's prediction are compared. Target (issue 13): one command of
the trained law <= 20 us.
"""

import argparse
import os
import sys
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from _baseline import ROOT, baseline_tree, load_average, run_in  # noqa: E402
from _common import publish  # noqa: E402

COMMAND_BASELINE_COMMIT = "d0a0aad"
LAWS = (ROOT / "config" / "trained_law_polynomial.json", ROOT / "config" / "trained_law.json")
LABELS = {"max_ld": "max L/D", "cdpqeg": "CDPQEG", "polynomial": "trained polynomial", "neural": "trained neural",
          "plan": "plan, tracked (receding horizon)"}
TARGET_S = 20e-6


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=None, help="also write the table here (markdown)")
    args = parser.parse_args()
    before = load_average()
    laws = [str(path) for path in LAWS]
    baseline = run_in(baseline_tree(COMMAND_BASELINE_COMMIT), "_command_timing.py", *laws)
    today = run_in(ROOT, "_command_timing.py", *laws)
    lines = [f"{before} before, {load_average()} after; baseline {COMMAND_BASELINE_COMMIT}, same run", "",
             "| one command (GuidanceCore.command_for) | today us (wall) | today us (CPU) | baseline us (wall) "
             "| baseline us (CPU) | speed-up (CPU) | largest command difference, 64 states |",
             "|---|---|---|---|---|---|---|"]
    for key, label in LABELS.items():
        t, b = today[key], baseline[key]
        difference = float(np.max(np.abs(np.array(t["commands_deg"]) - np.array(b["commands_deg"]))))
        lines.append(f"| {label} | {1e6 * t['wall_s']:.2f} | {1e6 * t['cpu_s']:.2f} | {1e6 * b['wall_s']:.2f} "
                     f"| {1e6 * b['cpu_s']:.2f} | {b['cpu_s'] / t['cpu_s']:.1f}x | {difference:.1e} deg |")
    lines += ["", f"target: one trained-law command <= {1e6 * TARGET_S:g} us"]
    publish("\n".join(lines) + "\n", args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
