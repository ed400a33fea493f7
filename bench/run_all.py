"""Run every benchmark script in bench/ (each ``bench/*.py`` but this one and the private helper
modules ``_*.py``), one process each.

Each script's output goes to the terminal and, with ``--results DIR``, also to DIR/<script>.txt.
Scripts run with this interpreter and the environment of this process (they set
OPENBLAS_NUM_THREADS=1 themselves unless it is set). Exit status 1 if any script failed.
"""

import argparse
import subprocess
import sys
import time
from pathlib import Path

BENCH_DIR = Path(__file__).resolve().parent


def scripts() -> list[Path]:
    """The benchmark scripts, in name order."""
    return sorted(path for path in BENCH_DIR.glob("*.py")
                  if path.name != Path(__file__).name and not path.name.startswith("_"))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--results", type=Path, default=None, metavar="DIR",
                        help="also write each script's output to DIR/<script>.txt")
    args = parser.parse_args()
    if args.results is not None:
        args.results.mkdir(parents=True, exist_ok=True)
    failures = []
    for script in scripts():
        print(f"== {script.name}", flush=True)
        started_s = time.perf_counter()
        completed = subprocess.run([sys.executable, str(script)], stdout=subprocess.PIPE, text=True)
        print(completed.stdout, end="", flush=True)
        if args.results is not None:
            (args.results / f"{script.stem}.txt").write_text(completed.stdout)
        print(f"== {script.name}: exit {completed.returncode} after {time.perf_counter() - started_s:.1f} s\n",
              flush=True)
        if completed.returncode != 0:
            failures.append(script.name)
    if failures:
        print(f"failed: {', '.join(failures)}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
