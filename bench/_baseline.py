"""Today's solver, for benchmarks that print ratios against it in the same run (a private module).

The baseline is the tree of ``BASELINE_COMMIT`` (the batched, vectorized predictor and the
finite-difference optimizer, before the scalar kernel and exact gradients), taken from git and
unpacked once under build/. ``measure_both`` runs bench/_solver_timing.py in two subprocesses,
one with each tree first on ``sys.path``: the same timing code for both, no copy of the old code
in the tree.
"""

import io
import json
import os
import subprocess
import sys
import tarfile
from pathlib import Path

BASELINE_COMMIT = "10ed3d4"
BENCH_DIR = Path(__file__).resolve().parent
ROOT = BENCH_DIR.parent


def baseline_tree() -> Path:
    """The baseline's taem_sim and taem_guidance packages, unpacked under build/ (once)."""
    target = ROOT / "build" / f"bench-baseline-{BASELINE_COMMIT}"
    if not (target / ".complete").exists():
        archive = subprocess.run(["git", "-C", str(ROOT), "archive", "--format=tar", BASELINE_COMMIT, "taem_sim",
                                  "taem_guidance"], check=True, stdout=subprocess.PIPE).stdout
        target.mkdir(parents=True, exist_ok=True)
        with tarfile.open(fileobj=io.BytesIO(archive)) as tar:
            tar.extractall(target, filter="data")
        (target / ".complete").write_text(BASELINE_COMMIT)
    return target


def _measure(tree: Path, what: str, repeats: int) -> dict:
    env = dict(os.environ, PYTHONPATH=str(tree))
    completed = subprocess.run([sys.executable, str(BENCH_DIR / "_solver_timing.py"), what, str(repeats)], env=env,
                               check=True, stdout=subprocess.PIPE, text=True, cwd=str(tree))
    return json.loads(completed.stdout.strip().splitlines()[-1])


def measure_both(what: str, repeats: int) -> tuple[dict, dict]:
    """(baseline, today) results of ``_solver_timing.measure(what, repeats)``, baseline first."""
    return _measure(baseline_tree(), what, repeats), _measure(ROOT, what, repeats)


def load_average() -> str:
    one, five, _ = os.getloadavg()
    return f"load average {one:.1f} (1 min), {five:.1f} (5 min) on {os.cpu_count()} CPUs"
