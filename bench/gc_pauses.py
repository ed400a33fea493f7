"""The garbage collector's pauses in a guidance process: why a configured node freezes its objects.

    .venv/bin/python bench/gc_pauses.py [--out bench/results/gc_pauses.md]

In one process with guidance_node's imports (rclpy, the messages, the core) and a warmed
``GuidanceCore``, as a configured node has them: the objects the collector tracks, the time of a
collection of each generation (median of 5) before and after ``gc.freeze`` (what
``taem_sim.ros.lifecycle`` does at configure), and the collections that one campaign flight of
the core (flight 1 of config/dispersions.yaml, in process: 8,000 states answered) sets off.
"""

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # before numpy/scipy load OpenBLAS

import argparse  # noqa: E402
import gc  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import taem_guidance.ros.guidance_node  # noqa: E402,F401 -- the node's imports, as a node has them
from _common import publish  # noqa: E402
from taem_guidance.campaign.flight import fly_closed_loop  # noqa: E402
from taem_guidance.campaign.runner import CampaignSettings, warm_up  # noqa: E402
from taem_guidance.campaign.spec import DispersionSpec  # noqa: E402
from taem_guidance.guidance import GuidanceCore, default_settings  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
REPEATS = 5


def collection_ms(generation: int) -> float:
    """Median wall time (ms) of ``gc.collect(generation)``."""
    times = []
    for _ in range(REPEATS):
        started = time.perf_counter()
        gc.collect(generation)
        times.append(1e3 * (time.perf_counter() - started))
    return statistics.median(times)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, help="also write the table here")
    args = parser.parse_args()
    core = GuidanceCore(default_settings())
    core.warm_up()
    spec = DispersionSpec.load(REPO / "config" / "dispersions.yaml")
    loop = CampaignSettings(flights=2, seed=2026).loop_settings(spec)
    warm_up()
    tracked = len(gc.get_objects())
    before = [collection_ms(generation) for generation in range(3)]
    gc.freeze()
    after = [collection_ms(generation) for generation in range(3)]
    pauses: list[tuple[int, float]] = []
    started: list[float] = []

    def on_collection(phase: str, info: dict) -> None:
        if phase == "start":
            started[:] = [time.perf_counter()]
        else:
            pauses.append((info["generation"], 1e3 * (time.perf_counter() - started[0])))

    draw = spec.draw(2026, 1)
    gc.callbacks.append(on_collection)
    fly_closed_loop(draw.case, draw.dispersions, loop)
    gc.callbacks.remove(on_collection)
    core.shutdown()
    lines = ["Garbage collection in a guidance process (`bench/gc_pauses.py`)", "",
             f"objects tracked after the imports and the warm-up: {tracked:,}", "",
             "| collection of generation | before gc.freeze | after |", "|---|---|---|"]
    lines += [f"| {generation} | {before[generation]:.2f} ms | {after[generation]:.2f} ms |" for generation in range(3)]
    counts = {generation: [ms for g, ms in pauses if g == generation] for generation in range(3)}
    lines += ["", "collections during one campaign flight of the core (frozen): "
              + ", ".join(f"generation {g}: {len(ms)}" + (f" (longest {max(ms):.2f} ms)" if ms else "")
                          for g, ms in counts.items()), ""]
    publish("\n".join(lines), args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
