"""Today's solver, for benchmarks that print ratios against it in the same run (a private module).

The baseline is the tree of ``BASELINE_COMMIT`` (the batched, vectorized predictor and the
finite-difference optimizer, before the scalar kernel and exact gradients), or of another commit,
taken from git and unpacked once under build/. ``measure_both`` runs bench/_solver_timing.py in two
subprocesses, one with each tree first on ``sys.path`` (``run_in`` runs any such script): the
same timing code for both, no copy of the old code in the tree.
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


def baseline_tree(commit: str = BASELINE_COMMIT) -> Path:
    """The taem_sim and taem_guidance packages and the config/ files of ``commit``, unpacked under
    build/ (once)."""
    target = ROOT / "build" / f"bench-baseline-{commit}"
    if not (target / ".complete").exists():
        archive = subprocess.run(["git", "-C", str(ROOT), "archive", "--format=tar", commit, "taem_sim",
                                  "taem_guidance", "config"], check=True, stdout=subprocess.PIPE).stdout
        target.mkdir(parents=True, exist_ok=True)
        with tarfile.open(fileobj=io.BytesIO(archive)) as tar:
            tar.extractall(target, filter="data")
        (target / ".complete").write_text(commit)
    return target


def run_in(tree: Path, script: str, *args: str) -> dict:
    """The JSON of the last line that bench/``script`` prints, run with ``tree`` first on sys.path."""
    env = dict(os.environ, PYTHONPATH=str(tree))
    completed = subprocess.run([sys.executable, str(BENCH_DIR / script), *args], env=env, check=True,
                               stdout=subprocess.PIPE, text=True, cwd=str(tree))
    return json.loads(completed.stdout.strip().splitlines()[-1])


def measure_both(what: str, repeats: int) -> tuple[dict, dict]:
    """(baseline, today) results of ``_solver_timing.measure(what, repeats)``, baseline first."""
    return (run_in(baseline_tree(), "_solver_timing.py", what, str(repeats)),
            run_in(ROOT, "_solver_timing.py", what, str(repeats)))


def load_average() -> str:
    one, five, _ = os.getloadavg()
    return f"load average {one:.1f} (1 min), {five:.1f} (5 min) on {os.cpu_count()} CPUs"
