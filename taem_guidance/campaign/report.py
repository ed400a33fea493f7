"""Statistics and figures of a campaign's results table: ``summary.json``, ``summary.md``, PNGs.

Success is ``runner.SUCCESS_CRITERIA``; its rate gets a Clopper-Pearson 95 % interval (exact
binomial: with no failure in N flights its upper end for the failure rate is about 3/N) and the
one-sided lower bounds at 90 and 95 % that a certification claim rests on
(``campaign.statistics``), as does the interface box (a flight that succeeded within 500 ft and
30 ft/s of the interface state; over all flights, a failed one is not in the box).
Range and gain percentiles are over the flights that succeeded (a ground contact's range is not
a range to the interface); the gain is over max L/D flown on the same dispersed truth.
The share of the perfect-knowledge gain (``campaign.reference``: the optimum on the truth itself,
flown open loop, PERFECT KNOWLEDGE the guidance never has) is over the flights that succeeded and
have the reference.
"""

import json
import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # files only, never a display
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pyarrow as pa  # noqa: E402
from scipy.stats import spearmanr  # noqa: E402

from taem_guidance.campaign.runner import SUCCESS_CRITERIA, TIME_ON_COLUMNS  # noqa: E402
from taem_guidance.campaign.spec import QUANTITIES, DispersionSpec  # noqa: E402
from taem_guidance.guidance.settings import TARGET_REACHED_MISS_FT  # noqa: E402
from taem_guidance.campaign.statistics import (  # noqa: E402
    CLAIM_CONFIDENCE, THREE_SIGMA_RATE, clopper_pearson, flights_needed, lower_bound,
)

PERCENTILES = (1, 5, 50, 95, 99)
FIGURE_DPI = 100
FIGURE_NAMES = ("range_histogram.png", "gain_histogram.png", "gain_vs_dispersions.png", "interface_states.png",
                "time_on_laws.png", "gain_vs_perfect.png")
# The hand-over window at the A&L interface energy (issue 12's target: 99 % of flights within it).
INTERFACE_ALTITUDE_WINDOW_FT = 500.0
INTERFACE_VELOCITY_WINDOW_FPS = 30.0
# Shares of the perfect-knowledge gain drawn as lines on its figure (issue 12's targets).
SHARE_LINES = (1.0, 0.75, 0.5)
# What moves a runway campaign's miss: the drawn quantities with the strongest rank correlation with it
# (Spearman's: a monotone dependence, whatever its shape), and the strongest one's flights in quartiles.
MISS_DRIVERS = 3
# The runway guidance's claim on the targets it says it reaches: the miss within this at this quantile,
# judged as the share of flights over it (its one-sided Clopper-Pearson bound at CLAIM_CONFIDENCE).
MISS_CLAIM_FT = 1000.0
MISS_CLAIM_QUANTILE = 0.99
MISS_DRIVER_MIN_FLIGHTS = 8
BOX_CRITERIA = (f"success, |h - h_interface| <= {INTERFACE_ALTITUDE_WINDOW_FT:g} ft and |V - V_interface| <= "
                f"{INTERFACE_VELOCITY_WINDOW_FPS:g} ft/s at the interface energy; over all flights")


def _percentiles(values: np.ndarray, which=PERCENTILES) -> dict[str, float | None]:
    values = values[np.isfinite(values)]
    if values.size == 0:
        return {f"p{p}": None for p in which}
    return {f"p{p}": float(np.percentile(values, p)) for p in which}


def column_values(table: pa.Table, name: str, mask: np.ndarray | None = None) -> np.ndarray:
    """A results column as floats (null as NaN), of the rows of ``mask`` if given."""
    values = np.array([math.nan if v is None else v for v in table[name].to_pylist()], dtype=float)
    return values if mask is None else values[mask]


def success_mask(table: pa.Table) -> np.ndarray:
    """Per flight, whether it succeeded (``runner.SUCCESS_CRITERIA``)."""
    return np.array([bool(v) for v in table["success"].to_pylist()], dtype=bool)


def in_box(table: pa.Table) -> np.ndarray:
    """Per flight, whether it succeeded within the interface box (INTERFACE_*_WINDOW of its state)."""
    success = success_mask(table)
    with np.errstate(invalid="ignore"):
        return (success & (np.abs(column_values(table, "final_altitude_error_ft")) <= INTERFACE_ALTITUDE_WINDOW_FT)
                & (np.abs(column_values(table, "final_velocity_error_fps")) <= INTERFACE_VELOCITY_WINDOW_FPS))


def claims(successes: int, trials: int) -> dict:
    """The rate, its one-sided lower bounds at 90 and 95 %, and whether the 3-sigma claim (THREE_SIGMA_RATE
    with CLAIM_CONFIDENCE) is shown."""
    lower_claim = lower_bound(successes, trials, CLAIM_CONFIDENCE)
    return {"rate": successes / trials if trials else None, "lower_90": lower_bound(successes, trials, 0.90),
            "lower_95": lower_bound(successes, trials, 0.95), "three_sigma_shown": lower_claim >= THREE_SIGMA_RATE}


def summarize(table: pa.Table, wall_time_s: float | None, requested: int, interrupted: bool) -> dict:
    """The campaign's statistics (the ``--json`` object, less the paths); ``wall_time_s`` None: unknown."""
    success = success_mask(table)
    flights, succeeded = int(table.num_rows), int(success.sum())
    reasons: dict[str, int] = {}
    for reason in table["end_reason"].to_pylist():
        reasons[reason] = reasons.get(reason, 0) + 1
    low, high = clopper_pearson(succeeded, flights)
    box = in_box(table)
    success_claims, box_claims = claims(succeeded, flights), claims(int(box.sum()), flights)
    flight_time = column_values(table, "flight_time_s", success)
    referenced = np.array([status is not None for status in table["perfect_knowledge_status"].to_pylist()],
                          dtype=bool)
    return {
        "flights": flights,
        "flights_requested": requested,
        "interrupted": interrupted,
        "succeeded": succeeded,
        "success_rate": succeeded / flights if flights else None,
        "success_rate_ci95": [low, high],
        "success_lower_90": success_claims["lower_90"],
        "success_lower_95": success_claims["lower_95"],
        "success_criteria": SUCCESS_CRITERIA,
        "box_flights": int(box.sum()),
        "box_rate": box_claims["rate"],
        "box_lower_90": box_claims["lower_90"],
        "box_lower_95": box_claims["lower_95"],
        "box_criteria": BOX_CRITERIA,
        "three_sigma_claim": {
            "statement": f"probability >= {THREE_SIGMA_RATE:.2%} with {CLAIM_CONFIDENCE:.0%} confidence",
            "success_shown": success_claims["three_sigma_shown"], "box_shown": box_claims["three_sigma_shown"],
            "flights_needed": {str(k): flights_needed(THREE_SIGMA_RATE, CLAIM_CONFIDENCE, k) for k in (0, 1, 2, 5)},
        },
        "end_reasons": reasons,
        "gain_pct": _percentiles(column_values(table, "gain_pct", success)),
        "range_ft": _percentiles(column_values(table, "range_ft", success)),
        "max_ld_range_ft": _percentiles(column_values(table, "max_ld_range_ft", success)),
        "time_on_plan_fraction": _percentiles(column_values(table, "time_on_plan_fraction", success), (5, 50)),
        "perfect_knowledge_flights": int(referenced.sum()),
        "perfect_knowledge_gain_pct": _percentiles(column_values(table, "perfect_knowledge_gain_pct",
                                                                 success & referenced)),
        "gain_share_of_perfect": _percentiles(column_values(table, "gain_share_of_perfect", success & referenced),
                                              (5, 50)),
        "oracle_flights": int(np.isfinite(column_values(table, "oracle_range_ft")).sum()),
        # NaN outside the oracle's sample and where the flight or the oracle missed the interface.
        "oracle_gain_pct": _percentiles(column_values(table, "oracle_gain_pct", success)),
        "regret_pct": _percentiles(column_values(table, "regret_pct", success), (50, 95, 99)),
        "gain_share_of_oracle": _percentiles(column_values(table, "gain_share_of_oracle", success), (5, 50)),
        "within_interface_window": _window_share(table, success),
        "final_velocity_error_fps": _percentiles(column_values(table, "final_velocity_error_fps", success)),
        "final_altitude_error_ft": _percentiles(column_values(table, "final_altitude_error_ft", success)),
        "handover_rate_abs_deg_s": _percentiles(np.abs(column_values(table, "final_flight_path_angle_rate_deg_s",
                                                                     success)), (50, 95, 99)),
        "flight_time_s": _percentiles(flight_time),
        "solve_time_median_s": _percentiles(column_values(table, "solve_time_median_s"), (50, 95)),
        "flight_wall_time_s": _percentiles(column_values(table, "wall_time_s"), (50, 95)),
        "wall_time_s": wall_time_s,
        "flights_per_minute": 60.0 * flights / wall_time_s if wall_time_s else None,
        "failed_flights": [int(f) for f, ok in zip(table["flight"].to_pylist(), success) if not ok][:100],
        "runway": _runway_summary(table, success),
    }


def _runway_summary(table: pa.Table, success: np.ndarray) -> dict | None:
    """A runway campaign's (rows with a target): the miss and heading-error percentiles over the flights that
    succeeded, and how the guidance's out-of-reach flag agreed with where the flight ended (a miss over
    TARGET_REACHED_MISS_FT); None without targets."""
    targeted = np.isfinite(column_values(table, "target_downrange_ft"))
    if not targeted.any():
        return None
    flown = targeted & success
    miss = column_values(table, "target_miss_ft", flown)
    flagged = ~np.array([bool(value) for value in table["target_reachable"].to_pylist()], dtype=bool)[flown]
    missed = miss > TARGET_REACHED_MISS_FT
    in_reach = ~flagged   # the guidance's word at the end of the flight
    return {"flights": int(targeted.sum()), "succeeded": int(flown.sum()),
            "target_miss_ft": _percentiles(miss, (50, 95, 99)),
            # Of the targets the guidance said it reaches, and in the runway's axes: past the point (+) or
            # short of it, and off the centreline.
            "target_miss_in_reach_ft": _percentiles(miss[in_reach], (50, 95, 99)),
            "in_reach_claim": _miss_claim(miss[in_reach]),
            "target_miss_along_ft": _percentiles(column_values(table, "target_miss_along_ft", flown), (5, 50, 95)),
            "target_miss_left_abs_ft": _percentiles(np.abs(column_values(table, "target_miss_left_ft", flown)),
                                                    (50, 95)),
            "heading_error_abs_deg": _percentiles(np.abs(column_values(table, "heading_error_deg", flown)),
                                                  (50, 95, 99)),
            "reached_miss_ft": TARGET_REACHED_MISS_FT, "flagged_unreachable": int(flagged.sum()),
            "flagged_and_missed": int((flagged & missed).sum()), "missed_unflagged": int((missed & in_reach).sum()),
            "miss_drivers": _miss_drivers(table, flown, miss, in_reach),
            "perfect_knowledge": _reachability_summary(table, flown, miss, flagged)}


def _miss_claim(miss: np.ndarray) -> dict:
    """Whether "the miss is within MISS_CLAIM_FT at MISS_CLAIM_QUANTILE" is shown with CLAIM_CONFIDENCE by the
    flights ``miss``: the share over MISS_CLAIM_FT has its one-sided upper bound at 1 - MISS_CLAIM_QUANTILE or
    below (distribution-free: a p99 from a few hundred flights is one of their few largest misses)."""
    flights, over = int(miss.size), int((miss > MISS_CLAIM_FT).sum())
    within_lower = lower_bound(flights - over, flights, CLAIM_CONFIDENCE)
    return {"miss_ft": MISS_CLAIM_FT, "quantile": MISS_CLAIM_QUANTILE, "confidence": CLAIM_CONFIDENCE,
            "flights": flights, "over": over, "over_upper": 1.0 - within_lower,
            "shown": within_lower >= MISS_CLAIM_QUANTILE,
            "flights_needed": flights_needed(MISS_CLAIM_QUANTILE, CLAIM_CONFIDENCE, over)}


def _miss_drivers(table: pa.Table, flown: np.ndarray, miss: np.ndarray, in_reach: np.ndarray) -> dict | None:
    """The MISS_DRIVERS drawn quantities (``spec.QUANTITIES`` that vary) with the largest Spearman rank
    correlation with the miss, strongest first, and the strongest one's quartiles: their bounds, flights and
    miss p50 / p95, and the same of the targets ``in_reach`` (the guidance's word) with their largest miss:
    where a tail of those comes from; None with fewer than MISS_DRIVER_MIN_FLIGHTS flights or no varying
    quantity."""
    if miss.size < MISS_DRIVER_MIN_FLIGHTS:
        return None
    drivers = []
    for quantity in QUANTITIES:
        values = column_values(table, quantity.key, flown)
        if np.all(np.isfinite(values)) and np.ptp(values) > 0.0:
            drivers.append((float(spearmanr(values, miss).statistic), quantity, values))
    if not drivers:
        return None
    drivers.sort(key=lambda driver: -abs(driver[0]))
    _, strongest, values = drivers[0]
    edges = np.quantile(values, np.linspace(0.0, 1.0, 5))
    bands = []
    for k, (low, high) in enumerate(zip(edges[:-1], edges[1:])):
        inside = (values >= low) & ((values <= high) if k == 3 else (values < high))
        reached = miss[inside & in_reach]
        bands.append({"low": float(low), "high": float(high), "flights": int(inside.sum()),
                      "target_miss_ft": _percentiles(miss[inside], (50, 95)), "in_reach_flights": int(reached.size),
                      "target_miss_in_reach_ft": {**_percentiles(reached, (50, 95)),
                                                  "max": float(reached.max()) if reached.size else None}})
    return {"correlations": [{"quantity": quantity.key, "unit": quantity.unit, "spearman": rho}
                             for rho, quantity, _ in drivers[:MISS_DRIVERS]],
            "strongest": strongest.key, "unit": strongest.unit, "quartiles": bands}


def _reachability_summary(table: pa.Table, flown: np.ndarray, miss: np.ndarray, flagged: np.ndarray
                          ) -> dict | None:
    """PERFECT KNOWLEDGE (the flights with the reference): which targets the truth can reach (the reference's
    label, ``reference.PerfectKnowledge.target_reachable``: null outside its sample), the guidance's out-of-reach
    flag against that, the miss of the reachable targets, and the oracle guidance's miss; None without it."""
    label = table["perfect_knowledge_target_reachable"]
    known = label.is_valid().to_numpy(zero_copy_only=False)[flown]
    if not known.any():
        return None
    reachable = label.fill_null(False).to_numpy(zero_copy_only=False)[flown]
    unreachable = known & ~reachable
    oracle_miss = column_values(table, "oracle_target_miss_ft", flown)
    return {"flights": int(known.sum()), "reachable": int(reachable.sum()), "unreachable": int(unreachable.sum()),
            "flagged_unreachable": int((flagged & unreachable).sum()),
            "flagged_reachable": int((flagged & reachable).sum()),
            "target_miss_reachable_ft": _percentiles(miss[reachable], (50, 95, 99)),
            "oracle_target_miss_ft": _percentiles(oracle_miss, (50, 95, 99)),
            "oracle_target_miss_reachable_ft": _percentiles(oracle_miss[reachable], (50, 95, 99))}


def _window_share(table: pa.Table, success: np.ndarray) -> dict:
    """How many of the flights that succeeded end within the interface window (altitude and velocity)."""
    within = int(in_box(table).sum())
    succeeded = int(success.sum())
    return {"flights": within, "share": within / succeeded if succeeded else None,
            "criteria": f"|h - h_interface| <= {INTERFACE_ALTITUDE_WINDOW_FT:g} ft and |V - V_interface| <= "
                        f"{INTERFACE_VELOCITY_WINDOW_FPS:g} ft/s at the interface energy, of the flights that "
                        "succeeded"}


def fmt(value: float | None, spec: str) -> str:
    """``value`` formatted by ``spec``; n/a for None (a quantity a campaign does not have)."""
    return "n/a" if value is None else format(value, spec)


def summary_markdown(summary: dict, title: str) -> str:
    ci = summary["success_rate_ci95"]
    rows = [
        "| quantity | p1 | p5 | p50 | p95 | p99 |", "|---|---|---|---|---|---|",
        "| gain over max-L/D, same truth (%) | " + " | ".join(fmt(summary["gain_pct"][f"p{p}"], "+.2f")
                                                   for p in PERCENTILES) + " |",
        "| range (ft) | " + " | ".join(fmt(summary["range_ft"][f"p{p}"], ",.0f") for p in PERCENTILES) + " |",
        "| max-L/D range, same truth (ft) | " + " | ".join(fmt(summary["max_ld_range_ft"][f"p{p}"], ",.0f")
                                                        for p in PERCENTILES) + " |",
        "| PERFECT KNOWLEDGE gain over max-L/D, same truth (%) | " + " | ".join(
            fmt(summary["perfect_knowledge_gain_pct"][f"p{p}"], "+.2f") for p in PERCENTILES) + " |",
        "| PERFECT KNOWLEDGE oracle guidance's gain over max-L/D (%) | " + " | ".join(
            fmt(summary["oracle_gain_pct"][f"p{p}"], "+.2f") for p in PERCENTILES) + " |",
        "| final velocity - interface (ft/s) | " + " | ".join(
            fmt(summary["final_velocity_error_fps"][f"p{p}"], "+.1f") for p in PERCENTILES) + " |",
        "| final altitude - interface (ft) | " + " | ".join(
            fmt(summary["final_altitude_error_ft"][f"p{p}"], "+,.0f") for p in PERCENTILES) + " |",
    ]
    rate = summary["success_rate"]
    share = summary["gain_share_of_perfect"]
    regret, oracle_share = summary["regret_pct"], summary["gain_share_of_oracle"]
    window = summary["within_interface_window"]
    claim = summary["three_sigma_claim"]
    handover = summary["handover_rate_abs_deg_s"]
    lines = [
        f"# Campaign {title}", "",
        f"- flights: {summary['flights']} of {summary['flights_requested']} requested"
        + (" (interrupted)" if summary["interrupted"] else ""),
        f"- success: {summary['succeeded']} ({fmt(None if rate is None else 100 * rate, '.2f')} %), 95 % "
        f"Clopper-Pearson interval [{100 * ci[0]:.2f} %, {100 * ci[1]:.2f} %]",
        f"- success criteria: {summary['success_criteria']}",
        f"- interface box ({summary['box_criteria']}): {summary['box_flights']} "
        f"({fmt(None if summary['box_rate'] is None else 100 * summary['box_rate'], '.2f')} %)",
        f"- one-sided lower confidence bounds (Clopper-Pearson): success {100 * summary['success_lower_90']:.2f} % "
        f"at 90 %, {100 * summary['success_lower_95']:.2f} % at 95 %; interface box "
        f"{100 * summary['box_lower_90']:.2f} % at 90 %, {100 * summary['box_lower_95']:.2f} % at 95 %",
        f"- {claim['statement']}: {'shown' if claim['success_shown'] else 'not shown'} for success, "
        f"{'shown' if claim['box_shown'] else 'not shown'} for the interface box (it needs "
        + ", ".join(f"{n:,} flights with {k} failure{'s' if k != '1' else ''}"
                    for k, n in claim["flights_needed"].items())
        + ")",
        "- end reasons: " + ", ".join(f"{k} {v}" for k, v in sorted(summary["end_reasons"].items())),
        f"- time on the optimal plan (fraction of flight time): p5 "
        f"{fmt(summary['time_on_plan_fraction']['p5'], '.3f')}, "
        f"p50 {fmt(summary['time_on_plan_fraction']['p50'], '.3f')}",
        f"- within the interface window ({window['criteria']}): {window['flights']} "
        f"({fmt(None if window['share'] is None else 100 * window['share'], '.1f')} %)",
        f"- share of the perfect-knowledge gain (closed-loop gain / gain of the optimum on the truth itself, flown "
        f"open loop; {summary['perfect_knowledge_flights']} flights with the reference): p5 "
        f"{fmt(share['p5'], '.1%')}, p50 {fmt(share['p50'], '.1%')}",
        f"- regret against the oracle guidance (PERFECT KNOWLEDGE: the same guidance knowing the truth, flown on it; "
        f"oracle range - range, % of the oracle's; {summary['oracle_flights']} flights with the oracle): p50 "
        f"{fmt(regret['p50'], '.3f')} %, p95 {fmt(regret['p95'], '.3f')} %, p99 {fmt(regret['p99'], '.3f')} %; "
        f"share of the oracle's gain kept: p5 {fmt(oracle_share['p5'], '.1%')}, "
        f"p50 {fmt(oracle_share['p50'], '.1%')}",
        f"- hand-over (taem_sim.handover: the flight-path angle's rate over the last second), |dgamma/dt| p50 / "
        f"p95 / p99: {fmt(handover['p50'], '.3f')} / {fmt(handover['p95'], '.3f')} / {fmt(handover['p99'], '.3f')} "
        "deg/s",
        f"- wall time: {fmt(summary['wall_time_s'], '.0f')} s "
        f"({fmt(summary['flights_per_minute'], '.1f')} flights/min)",
        *_runway_lines(summary["runway"]),
        "", "Percentiles over the flights that succeeded:", "", *rows, "",
    ]
    return "\n".join(lines)


def _runway_lines(runway: dict | None) -> list[str]:
    if runway is None:
        return []
    miss, heading = runway["target_miss_ft"], runway["heading_error_abs_deg"]
    in_reach, along, left = (runway[key] for key in ("target_miss_in_reach_ft", "target_miss_along_ft",
                                                      "target_miss_left_abs_ft"))
    return [f"- runway targets ({runway['flights']} flights, {runway['succeeded']} succeeded): miss p50 / p95 / p99 "
            f"{fmt(miss['p50'], ',.0f')} / {fmt(miss['p95'], ',.0f')} / {fmt(miss['p99'], ',.0f')} ft; |heading "
            f"error| p50 / p95 / p99 {fmt(heading['p50'], '.2f')} / {fmt(heading['p95'], '.2f')} / "
            f"{fmt(heading['p99'], '.2f')} deg; flagged out of reach by the guidance {runway['flagged_unreachable']} "
            f"(of which missed by more than {runway['reached_miss_ft']:g} ft: {runway['flagged_and_missed']}); missed "
            f"by more than {runway['reached_miss_ft']:g} ft unflagged: {runway['missed_unflagged']}; the miss of the "
            f"targets in reach p50 / p95 / p99 {fmt(in_reach['p50'], ',.0f')} / {fmt(in_reach['p95'], ',.0f')} / "
            f"{fmt(in_reach['p99'], ',.0f')} ft; past the point p5 / p50 / p95 {fmt(along['p5'], ',.0f')} / "
            f"{fmt(along['p50'], ',.0f')} / {fmt(along['p95'], ',.0f')} ft, off the centreline p50 / p95 "
            f"{fmt(left['p50'], ',.0f')} / {fmt(left['p95'], ',.0f')} ft", _claim_line(runway["in_reach_claim"]),
            *_driver_lines(runway["miss_drivers"]),
            *_reachability_lines(runway)]


def _claim_line(claim: dict) -> str:
    verdict = ("shown" if claim["shown"]
               else f"not shown (with {claim['over']} over, it needs {claim['flights_needed']:,} flights)")
    return (f"- the miss of the targets in reach <= {claim['miss_ft']:,.0f} ft at p{claim['quantile'] * 100:g} with "
            f"{claim['confidence']:.0%} confidence: {claim['over']} of {claim['flights']} over it, their share at "
            f"most {claim['over_upper']:.2%} with that confidence: {verdict}")


def _driver_lines(drivers: dict | None) -> list[str]:
    if drivers is None:
        return []
    unit = f" {drivers['unit']}" if drivers["unit"] else ""
    def band_text(band: dict) -> str:
        reached = " / ".join(fmt(band["target_miss_in_reach_ft"][key], ",.0f") for key in ("p50", "p95", "max"))
        return (f"{band['low']:.3g} .. {band['high']:.3g}{unit}: {band['flights']} flights, "
                f"{fmt(band['target_miss_ft']['p50'], ',.0f')} / {fmt(band['target_miss_ft']['p95'], ',.0f')} "
                f"(in reach {band['in_reach_flights']}, {reached})")

    quartiles = "; ".join(band_text(band) for band in drivers["quartiles"])
    return ["- what moves the miss (Spearman's rank correlation with it, of the drawn quantities): " +
            ", ".join(f"{c['quantity']} {c['spearman']:+.2f}" for c in drivers["correlations"]) +
            f"; by quartile of {drivers['strongest']}, the miss p50 / p95 (ft), and of the targets in reach "
            f"p50 / p95 / max: {quartiles}"]


def _reachability_lines(runway: dict) -> list[str]:
    known = runway["perfect_knowledge"]
    if known is None:
        return []
    miss, oracle = known["target_miss_reachable_ft"], known["oracle_target_miss_reachable_ft"]
    return [f"- PERFECT KNOWLEDGE, {known['flights']} flights: the truth reaches {known['reachable']} of their "
            f"targets (its plan from TAEM start within {runway['reached_miss_ft']:g} ft); flagged out of reach by the "
            f"guidance: {known['flagged_unreachable']} of the {known['unreachable']} unreachable and "
            f"{known['flagged_reachable']} of the {known['reachable']} reachable; the miss of the reachable targets "
            f"p50 / p95 / p99 {fmt(miss['p50'], ',.0f')} / {fmt(miss['p95'], ',.0f')} / {fmt(miss['p99'], ',.0f')} "
            f"ft (the oracle guidance's {fmt(oracle['p50'], ',.0f')} / {fmt(oracle['p95'], ',.0f')} / "
            f"{fmt(oracle['p99'], ',.0f')} ft)"]


def save_figure(fig, path: Path) -> None:
    fig.tight_layout()
    fig.savefig(path, dpi=FIGURE_DPI)
    plt.close(fig)


def _histogram(values: np.ndarray, label: str, title: str, path: Path) -> None:
    fig, ax = plt.subplots(figsize=(8, 5))
    values = values[np.isfinite(values)]
    ax.hist(values, bins=max(10, min(60, int(np.sqrt(values.size)) * 2)) if values.size else 10, color="tab:blue")
    ax.set(xlabel=label, ylabel="flights", title=title)
    ax.grid(alpha=0.3)
    save_figure(fig, path)


def write_figures(table: pa.Table, spec: DispersionSpec, out: Path, title: str) -> list[Path]:
    """The campaign's PNG figures in ``out``; their paths."""
    out.mkdir(parents=True, exist_ok=True)
    paths = [out / name for name in FIGURE_NAMES]
    success = success_mask(table)
    gain = column_values(table, "gain_pct")
    _histogram(column_values(table, "range_ft", success), "range to the A&L interface (ft)",
               f"{title}: range of the {int(success.sum())} flights that succeeded", paths[0])
    _histogram(gain[success], "gain over max L/D on the same truth (%)", f"{title}: gain over max L/D", paths[1])

    keys = spec.dispersed_keys() or ("lift_scale",)
    columns = min(3, len(keys))
    rows = math.ceil(len(keys) / columns)
    fig, axes = plt.subplots(rows, columns, figsize=(4.5 * columns, 3.4 * rows), squeeze=False)
    for ax, key in zip(axes.flat, keys):
        x = column_values(table, key)
        ax.scatter(x[success], gain[success], s=6, color="tab:blue", label="succeeded")
        if (~success).any():
            ax.scatter(x[~success], np.where(np.isfinite(gain[~success]), gain[~success], 0.0), s=12,
                       color="tab:red", marker="x", label="failed")
        ax.set(xlabel=key, ylabel="gain (%)")
        ax.grid(alpha=0.3)
    for ax in list(axes.flat)[len(keys):]:
        ax.set_visible(False)
    axes.flat[0].legend(fontsize=8)
    fig.suptitle(f"{title}: gain over max L/D against each dispersed quantity")
    save_figure(fig, paths[2])

    fig, ax = plt.subplots(figsize=(8, 6))
    velocity, altitude = column_values(table, "final_velocity_fps"), column_values(table, "final_altitude_ft")
    gamma = column_values(table, "final_flight_path_angle_deg")
    points = ax.scatter(velocity, altitude, c=gamma, s=10, cmap="viridis")
    fig.colorbar(points, ax=ax, label="final flight-path angle (deg)")
    ax.plot([spec.case.final_velocity_fps], [spec.case.final_altitude_ft], "r*", markersize=14,
            label="A&L interface")
    ax.set(xlabel="final velocity (ft/s)", ylabel="final altitude (ft)", title=f"{title}: state at the end")
    ax.legend()
    ax.grid(alpha=0.3)
    save_figure(fig, paths[3])

    fig, ax = plt.subplots(figsize=(8, 5))
    flight_time = column_values(table, "flight_time_s")
    for column in TIME_ON_COLUMNS:
        fraction = column_values(table, column) / flight_time
        if np.nansum(fraction) > 0:
            ax.hist(fraction[np.isfinite(fraction)], bins=20, range=(0, 1), alpha=0.6,
                    label=column.removeprefix("time_on_").removesuffix("_s"))
    ax.set(xlabel="fraction of flight time on the law", ylabel="flights", title=f"{title}: time on each law")
    if ax.get_legend_handles_labels()[0]:  # no flight, no law
        ax.legend()
    ax.grid(alpha=0.3)
    save_figure(fig, paths[4])

    fig, ax = plt.subplots(figsize=(7, 6))
    perfect = column_values(table, "perfect_knowledge_gain_pct")
    shown = success & np.isfinite(perfect)
    ax.scatter(perfect[shown], gain[shown], s=8, color="tab:blue", label=f"{int(shown.sum())} flights")
    top = float(np.nanmax(perfect[shown])) if shown.any() else 1.0
    for share in SHARE_LINES:
        ax.plot([0.0, top], [0.0, share * top], "--", linewidth=1, label=f"{share:.0%} of perfect knowledge")
    ax.set(xlabel="PERFECT KNOWLEDGE gain over max L/D (optimum on the truth, open loop) (%)",
           ylabel="closed-loop gain over max L/D (%)", title=f"{title}: closed loop against perfect knowledge")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    save_figure(fig, paths[5])
    return paths


def write_report(table: pa.Table, spec: DispersionSpec, out: Path, wall_time_s: float | None, requested: int,
                 interrupted: bool) -> tuple[dict, list[Path]]:
    """``summary.json``, ``summary.md`` and the figures (``out/figures``) of a campaign."""
    summary = summarize(table, wall_time_s, requested, interrupted)
    figures = write_figures(table, spec, out / "figures", out.name)
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    (out / "summary.md").write_text(summary_markdown(summary, out.name))
    return summary, figures
