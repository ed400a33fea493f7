"""The guidance's diagnosis from its core's status (``taem_sim.diagnostics``), no ROS.

Guidance levels:

* ERROR: the state is stale (no valid state for ``state_timeout_s``): the fallback law flies
  from the last valid state;
* WARN: flying the fallback law after a plan had been flying (the reason is the last event); a runway
  target out of reach (the plans fly to the nearest point);
  invalid states, solve failures, time-outs, exceptions or rejected plans since the last diagnosis;
* OK: flying the optimal plan, or the fallback law while the first plan is on its way.
"""

from dataclasses import fields

from taem_guidance.guidance import CommandSource, StatusSnapshot
from taem_sim.constants import FT_TO_M
from taem_sim.diagnostics import Diagnosis, Level, diagnose, increase

# The laws' names as a reader of the diagnostics says them.
SOURCE_NAMES = {CommandSource.OPTIMAL_PLAN: "optimal plan", CommandSource.MAX_LD: "max-L/D",
                CommandSource.CDPQEG: "CDPQEG", CommandSource.CVQEG: "CVQEG", CommandSource.TRAINED: "trained law"}
# Counters whose growth is a warning, with what the reason calls them.
_TROUBLE_COUNTERS = {"invalid_states": "invalid states ignored", "solve_failures": "solves failed",
                     "solve_timeouts": "solves timed out", "solve_exceptions": "solves raised",
                     "plans_rejected": "plans rejected"}


def guidance_diagnosis(now: StatusSnapshot, before: StatusSnapshot | None,
                       name: str = "guidance_node: guidance") -> Diagnosis:
    """The guidance's diagnosis from its core's status now and at the previous diagnosis."""
    law = SOURCE_NAMES[now.active_source]
    counters = now.counters
    problems: list[tuple[Level, str]] = []
    if now.state_stale:
        problems.append((Level.ERROR, f"state stale: flying {law} from the last valid state"))
    for counter, what in _TROUBLE_COUNTERS.items():
        grown = increase(getattr(counters, counter), before and getattr(before.counters, counter))
        if grown:
            problems.append((Level.WARN, f"{grown} {what}"))
    if now.active_source is not CommandSource.OPTIMAL_PLAN and counters.plans_accepted:
        problems.append((Level.WARN, f"flying the {law} fallback ({now.last_event})"))
    if not now.target_reachable:
        problems.append((Level.WARN, f"target out of reach: flying to the nearest point, "
                                     f"{now.target_plan_miss_ft * FT_TO_M:.0f} m from it"))
    if now.active_source is CommandSource.OPTIMAL_PLAN:
        ok = f"flying plan {now.active_plan_id}"
    else:
        ok = f"flying {law} until the first plan"
    values: dict[str, object] = {
        "active law": law, "active plan": now.active_plan_id, "plan age [s]": now.plan_age_s,
        "last solve time [s]": now.last_solve_time_s, "state stale": now.state_stale,
    }
    if now.target_plan_miss_ft == now.target_plan_miss_ft:  # a runway target's plan
        values["target plan miss [m]"] = now.target_plan_miss_ft * FT_TO_M
    values.update({field.name.replace("_", " "): getattr(counters, field.name) for field in fields(counters)})
    values["last event"] = now.last_event
    return diagnose(name, ok, problems, values)
