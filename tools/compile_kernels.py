#!/usr/bin/env python3
"""Compile every numba kernel of a flight once, so that the first node, flight or campaign starts warm.

``make build`` runs this after installing the package (its step "compiling the numba kernels"):
numba caches each compiled kernel in ``__pycache__`` beside its source, and the Makefile drops
those caches whenever a source changes (numba checks only the file a kernel is defined in, not
the kernels it inlines from others). What runs here is what the nodes run at configure and a
campaign flight runs at its start: the guidance core's warm-up (the command path, every fallback
law, the estimator, a solve and its plan check), a step of the simulator's core, and a step of a
dispersed truth vehicle (its wind profile), and an offline flight of a QEG law (the batched
predictor of a law other than a profile, which `taem simulate`, the tests and the thesis tables
fly; a first call elsewhere compiles it for tens of seconds), and a footprint (the array forms of the
3-DOF rates that its batched glides call). Each kernel compiled is printed with the total time.
"""

import sys
import time

from taem_guidance.campaign.runner import warm_up as warm_up_campaign_flight
from taem_guidance.guidance.footprint_worker import warm_up_footprint
from taem_guidance.laws import offline
from taem_sim.case import FlightCase
from taem_sim.dispersions import Dispersions
from taem_sim.kernels import CompileReport
from taem_sim.sim_core import SimCore
from taem_sim.sim_settings import PARAMETER_DEFAULTS, settings_from
from taem_sim.truth import TruthVehicle


def main() -> int:
    started = time.perf_counter()
    with CompileReport(print) as report:
        warm_up_campaign_flight()  # GuidanceCore.warm_up (in this process) and a nominal truth step
        SimCore(settings_from(PARAMETER_DEFAULTS)).step(time.monotonic())
        TruthVehicle(FlightCase(), Dispersions(tailwind_fps=10.0, wind_noise_sigma_fps=5.0, seed=1)).step()
        offline.fly(FlightCase(), "cdpqeg")  # every QEG law: the law is a run-time integer of one kernel
        warm_up_footprint()  # the footprint's banked glides (guidance_node's footprint process, taem footprint)
    print(f"{len(report.kernels)} kernels compiled, the rest loaded from numba's cache, in "
          f"{time.perf_counter() - started:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
