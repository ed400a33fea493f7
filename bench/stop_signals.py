"""Stop signals at random instants: does every offline ``taem`` command end as a stopped command?

    .venv/bin/python bench/stop_signals.py [--runs 20] [--cold-runs 6] [--seed 7]

Starts ``taem optimize --nodes 65`` and ``taem valley`` again and again and sends SIGINT or
SIGTERM (drawn) at a drawn instant after the command's handlers are in: warm (the repo's numba
cache; the signal then lands in compiled calls, where numba calls back into Python), and cold (an
empty NUMBA_CACHE_DIR each run; the signal lands in numba's compiler and in LLVM's callbacks). A
run ends either stopped (exit 128 + the signal, nothing on stderr), or finished before the signal
came (exit 0, or killed by the signal after the command had restored the default handlers), or
failed (anything else: a traceback, a failed solve, a segfault). ``taem_sim.ros.signals`` holds a
stop where native code has called back into Python; this counts what that buys.
Prints a table of outcomes per case and the stop latency (signal to exit) of the stopped runs.
"""

import argparse
import os
import random
import signal
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np

from taem_sim.ros.signals import catches

REPO = Path(__file__).resolve().parents[1]
TAEM = REPO / ".venv" / "bin" / "taem"
READY_TIMEOUT_S = 120.0
STOP_TIMEOUT_S = 120.0
# The instants drawn after the handlers are in fall within each case's computation. Warm: on fine
# grids (a 65-node solve on a 5-ft predictor grid, ~2 s; the valley on a fine grid, ~6 s), since at
# their defaults both end 0.2-0.7 s after their handlers. Cold: the defaults, whose compile lasts
# ~10 s (valley) and ~60 s (optimize).
OPTIMIZE = ["optimize", "--nodes", "65"]
VALLEY = ["valley", "--out", "{out}"]
CASES = {"optimize, warm": (OPTIMIZE + ["--max-step-ft", "5"], False, 1.5),
         "valley, warm": (VALLEY + ["--v-step-fps", "1", "--h-step-ft", "100"], False, 5.0),
         "optimize, cold cache": (OPTIMIZE, True, 20.0),
         "valley, cold cache": (VALLEY, True, 10.0)}


def one_run(args: list[str], cold: bool, delay_s: float, number: int) -> tuple[str, float, str]:
    """(outcome, latency s, stderr's last line) of one run stopped ``delay_s`` after its handlers."""
    with tempfile.TemporaryDirectory() as scratch:
        env = dict(os.environ, OPENBLAS_NUM_THREADS="1", ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
        if cold:
            env["NUMBA_CACHE_DIR"] = str(Path(scratch) / "numba")
        command = [str(TAEM), *(a.format(out=str(Path(scratch) / "out")) for a in args)]
        with open(Path(scratch) / "err", "w") as err:
            process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=err, env=env)
        deadline = time.monotonic() + READY_TIMEOUT_S
        while not catches(process.pid, signal.SIGTERM) and time.monotonic() < deadline:
            time.sleep(0.01)
        time.sleep(delay_s)
        sent_s = time.monotonic()
        process.send_signal(number)
        returncode = process.wait(STOP_TIMEOUT_S)
        latency_s = time.monotonic() - sent_s
        err_text = (Path(scratch) / "err").read_text()
    if returncode == 128 + number and not err_text:
        outcome = "stopped"
    elif returncode in (0, -number) and not err_text:
        outcome = "finished first"
    else:
        outcome = f"FAILED (exit {returncode})"
    return outcome, latency_s, err_text.strip().splitlines()[-1] if err_text.strip() else ""


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=20, help="runs of each warm case")
    parser.add_argument("--cold-runs", type=int, default=6, help="runs of each cold-cache case")
    parser.add_argument("--seed", type=int, default=7, help="seed of the drawn signals and instants")
    args = parser.parse_args()
    draw = random.Random(args.seed)
    print("| case | runs | stopped (128 + signal, no stderr) | finished before the signal | failed | "
          "stop latency p50 / max |")
    print("|---|---|---|---|---|---|")
    failed_any = False
    for name, (command, cold, span_s) in CASES.items():
        outcomes, latencies, failures = [], [], []
        for _ in range(args.cold_runs if cold else args.runs):
            number = draw.choice([signal.SIGINT, signal.SIGTERM])
            outcome, latency_s, last_err = one_run(command, cold, draw.uniform(0.0, span_s), number)
            outcomes.append(outcome)
            if outcome == "stopped":
                latencies.append(latency_s)
            elif outcome.startswith("FAILED"):
                failures.append(f"{outcome} {number.name}: {last_err}")
        stopped = outcomes.count("stopped")
        finished = outcomes.count("finished first")
        latency = (f"{np.median(latencies):.2f} / {max(latencies):.2f} s" if latencies else "n/a")
        print(f"| {name} | {len(outcomes)} | {stopped} | {finished} | {len(failures)} | {latency} |", flush=True)
        for failure in failures:
            print(f"  {name}: {failure}")
        failed_any = failed_any or bool(failures)
    return 1 if failed_any else 0


if __name__ == "__main__":
    raise SystemExit(main())
