"""Where one campaign flight's time goes: the closed loop (its solves apart), max L/D on the same truth,
and the PERFECT KNOWLEDGE references (the oracle guidance; the open-loop optimum's solve and its
flight on the truth).

In process, after a warm-up and one discarded flight, the parts of ``runner.fly_flight`` timed
one by one on flights 1 .. K of the documented dispersion set (config/dispersions.yaml), seed
2026 as in bench/campaign.py. The closed loop is split by timing its two cores' calls from
inside the loop (``SimCore.step_to_next_state`` and ``GuidanceCore.on_state`` wrapped by a timer
for the bench's closed-loop flights only): the truth simulator, the guidance core less its
solves, the solves, and the rest (the loop's own translation of states and commands). Printed as
a markdown table of the mean wall time per flight and each part's share, with the states and
truth steps per flight.
"""

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # before numpy/scipy load OpenBLAS

import argparse  # noqa: E402
import math  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

from _common import publish  # noqa: E402
from taem_guidance.guidance import GuidanceCore  # noqa: E402
from taem_sim.sim_core import SimCore  # noqa: E402
from taem_guidance.campaign.flight import fly_closed_loop, max_ld_range_ft  # noqa: E402
from taem_guidance.campaign.reference import oracle_guidance, perfect_knowledge  # noqa: E402
from taem_guidance.campaign.runner import CampaignSettings, warm_up  # noqa: E402
from taem_guidance.campaign.spec import DispersionSpec  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
SPEC = REPO / "config" / "dispersions.yaml"
SEED = 2026


class Timed:
    """``cls.name`` wrapped by a timer while inside the ``with``: the seconds and calls in it."""

    def __init__(self, cls: type, name: str) -> None:
        self.cls, self.name, self.seconds, self.calls = cls, name, 0.0, 0

    def __enter__(self) -> "Timed":
        original = getattr(self.cls, self.name)

        def timed(*args, **kwargs):
            started = time.perf_counter()
            try:
                return original(*args, **kwargs)
            finally:
                self.seconds += time.perf_counter() - started
                self.calls += 1

        self.original = original
        setattr(self.cls, self.name, timed)
        return self

    def __exit__(self, *exc) -> None:
        setattr(self.cls, self.name, self.original)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--flights", type=int, default=6, help="flights timed (after one discarded)")
    parser.add_argument("--out", type=Path, help="also write the table here")
    args = parser.parse_args()
    if args.flights < 1:
        parser.error(f"--flights must be >= 1, got {args.flights}")
    spec = DispersionSpec.load(SPEC)
    loop = CampaignSettings(flights=args.flights + 1, seed=SEED).loop_settings(spec)
    warm_up()
    parts: dict[str, float] = {}
    counts: dict[str, float] = {}
    for flight in range(args.flights + 1):
        draw = spec.draw(SEED, flight)
        started = time.perf_counter()
        with Timed(SimCore, "step_to_next_state") as sim, Timed(GuidanceCore, "on_state") as guidance:
            result = fly_closed_loop(draw.case, draw.dispersions, loop)
        closed_s = time.perf_counter() - started
        started = time.perf_counter()
        max_ld_ft = max_ld_range_ft(draw.case, draw.dispersions, loop.step_s)
        max_ld_s = time.perf_counter() - started
        started = time.perf_counter()
        oracle_guidance(draw.case, draw.dispersions, loop)
        oracle_s = time.perf_counter() - started
        reference = perfect_knowledge(draw.case, draw.dispersions, loop.guidance, loop.step_s, max_ld_ft)
        if flight == 0:
            continue  # the first flight of a process loads the rest of numba's cache
        solves_s = sum(result.solve_times_s)
        counts["states"] = counts.get("states", 0) + guidance.calls / args.flights
        # The last step is shortened to the interface: a step started every step_s.
        counts["steps"] = counts.get("steps", 0) + math.ceil(result.final.time_s / loop.step_s - 1e-9) / args.flights
        for name, seconds in (("closed loop: truth simulator (SimCore)", sim.seconds),
                              ("closed loop: guidance core (less its solves)", guidance.seconds - solves_s),
                              ("closed loop: solves", solves_s),
                              ("closed loop: the loop itself (states in, commands out)",
                               closed_s - sim.seconds - guidance.seconds),
                              ("max L/D on the same truth (truth simulator, one compiled loop)", max_ld_s),
                              ("PERFECT KNOWLEDGE oracle guidance (closed loop)", oracle_s),
                              ("PERFECT KNOWLEDGE reference: solve", reference.solve_time_s),
                              ("PERFECT KNOWLEDGE reference: open-loop flight on the truth", reference.flight_time_s)):
            parts[name] = parts.get(name, 0.0) + seconds / args.flights
    total_s = sum(parts.values())
    lines = [f"One campaign flight in process, mean of flights 1 .. {args.flights} of {SPEC.relative_to(REPO)}, seed "
             f"{SEED} (`bench/campaign_flight.py`)", "", "| part | wall time per flight | share |", "|---|---|---|"]
    lines += [f"| {name} | {seconds:.3f} s | {100 * seconds / total_s:.0f} % |" for name, seconds in parts.items()]
    lines += [f"| total | {total_s:.3f} s | 100 % |", "",
              f"per flight: {counts['states']:,.0f} states answered, {counts['steps']:,.0f} truth steps", ""]
    publish("\n".join(lines), args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
