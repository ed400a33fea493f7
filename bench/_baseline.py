"""Today's solver, for benchmarks that print ratios against it in the same run (a private module).

The baseline is the tree of ``BASELINE_COMMIT`` (the batched, vectorized predictor and the
finite-difference optimizer, before the scalar kernel and exact gradients), taken from git and
unpacked once under build/; a benchmark runs it in a subprocess with that tree first on
``sys.path``, so both versions live side by side without a copy of the old code in the tree.
"""

import json
import os
import subprocess
import sys
import tarfile
import io
from pathlib import Path

BASELINE_COMMIT = "10ed3d4"
ROOT = Path(__file__).resolve().parent.parent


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


def run_in_baseline(code: str) -> object:
    """Run ``code`` (Python that prints one JSON document last) with the baseline packages; its result."""
    env = dict(os.environ, PYTHONPATH=str(baseline_tree()))
    completed = subprocess.run([sys.executable, "-c", code], env=env, check=True, stdout=subprocess.PIPE, text=True,
                               cwd=str(baseline_tree()))
    return json.loads(completed.stdout.strip().splitlines()[-1])
