"""The predictor kernel against today's (the baseline commit's) in the same run: one nominal
trajectory (17-node grid, max L/D) and a batch of 18 profiles, medians of wall and CPU time,
and how far the trajectories differ (relative).

    .venv/bin/python bench/predictor_kernel.py [--repeats 10]

Targets (issue 10): one trajectory <= 0.2 ms, a batch of 18 <= 1.5 ms, the same trajectories to
1e-9 relative. Each version runs in its own process (bench/_baseline.py); the machine may be
shared, so the load is printed and the CPU time is shown beside the wall time.
"""

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # before numpy loads OpenBLAS (bench/optimizer_speed.py)

import numpy as np  # noqa: E402

from _baseline import BASELINE_COMMIT, load_average, measure_both  # noqa: E402
from _common import parse_repeats  # noqa: E402

TARGETS_S = {"one": 0.2e-3, "eighteen": 1.5e-3}
LABELS = {"one": "1 trajectory", "eighteen": "batch of 18"}


def main() -> None:
    repeats = parse_repeats(__doc__.split("\n\n")[0], 10, "x20 timed single trajectories, x4 batches")
    before = load_average()
    baseline, today = measure_both("kernel", repeats)
    old, new = np.array(baseline["states"]), np.array(today["states"])
    scale = np.maximum(np.abs(old), np.abs(old).max(axis=(1, 2), keepdims=True) * 1e-12)
    difference = float(np.max(np.abs(new - old) / scale))
    print(f"{before} before, {load_average()} after; {today['steps']} RK4 steps; baseline {BASELINE_COMMIT}")
    print("| prediction | today ms (wall median) | today ms (CPU median) | baseline ms (wall) | baseline ms (CPU) "
          "| speed-up (wall) | speed-up (CPU) | target ms |")
    print("|---|---|---|---|---|---|---|---|")
    for key, label in LABELS.items():
        t, b = today[key], baseline[key]
        print(f"| {label} | {1e3 * t['wall_s']:.3f} | {1e3 * t['cpu_s']:.3f} | {1e3 * b['wall_s']:.3f} "
              f"| {1e3 * b['cpu_s']:.3f} | {b['wall_s'] / t['wall_s']:.1f}x | {b['cpu_s'] / t['cpu_s']:.1f}x "
              f"| {1e3 * TARGETS_S[key]:g} |")
    print(f"largest relative difference of V, gamma, R, t at every point of the 18 trajectories: {difference:.1e} "
          f"(target 1e-9)")


if __name__ == "__main__":
    main()
