"""Campaign flights timed in process, by whichever tree is first on sys.path (a private module).

    python bench/_campaign_timing.py K REFERENCE

Flights 1 .. K of that tree's config/dispersions.yaml, seed ``SEED``, flown by its own
``runner.fly_flight`` one after another after a warm-up and one discarded flight (flight 0: the
rest of numba's cache); REFERENCE ``none`` (closed loop and max L/D) or ``all`` (with the tree's
perfect-knowledge references, its default). Prints one JSON line: the flights, the seconds and
the rows' ranges (ft), for bench/campaign.py to set beside the other tree's.
"""

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # before numpy/scipy load OpenBLAS

import json  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import taem_guidance  # noqa: E402
from taem_guidance.campaign.runner import CampaignSettings, fly_flight, warm_up  # noqa: E402
from taem_guidance.campaign.spec import DispersionSpec  # noqa: E402

SEED = 2026


def main() -> None:
    flights, reference = int(sys.argv[1]), sys.argv[2]
    tree = Path(taem_guidance.__file__).resolve().parents[1]
    spec = DispersionSpec.load(tree / "config" / "dispersions.yaml")
    settings = CampaignSettings(flights=flights + 1, seed=SEED, reference_sample=None if reference == "all" else 0)
    warm_up()
    fly_flight(spec, settings, 0)
    started = time.perf_counter()
    rows = [fly_flight(spec, settings, flight) for flight in range(1, flights + 1)]
    seconds = time.perf_counter() - started
    print(json.dumps({"flights": flights, "seconds": seconds, "range_ft": [row["range_ft"] for row in rows]}))


if __name__ == "__main__":
    main()
