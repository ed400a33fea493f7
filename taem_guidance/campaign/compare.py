"""Two campaigns on the same draws, flight by flight: what a change to the guidance did.

Two campaigns fly the same draws when their dispersion specs and seeds are the same (flight i's
dispersions come from (seed, i) alone): then flight i of one and flight i of the other met the same
truth, and their differences are paired. ``compare_campaigns`` gives, over the flights both have:

* the paired differences B - A of the gain over max L/D, of the interface errors (|dV|, |dh|
  at the interface energy), of the hand-over's |dgamma/dt| and, to a runway, of the miss of the
  target, with percentiles and bootstrap intervals of their median and mean;
* how many flights are equal in every result column (``identical_flights``: a change that should
  move none, a refactor or a speed-up, shows that it moved none);
* the flights that joined and left the interface box (success, |dh| <= 500 ft and |dV| <= 30
  ft/s), and McNemar's exact test on them; the same for success;
* what differs between the two campaigns' settings, and the code each was flown with (the commits
  ``campaign.json`` records: the change being judged).

A is the "before", B the "after". No ROS; the command is ``taem campaign compare A B``.
"""

import json
import math
from pathlib import Path

import numpy as np
import pyarrow as pa

from taem_guidance.campaign.report import (
    BOX_CRITERIA, INTERFACE_ALTITUDE_WINDOW_FT, INTERFACE_VELOCITY_WINDOW_FPS, column_values, in_box, save_figure,
    success_mask,
)
from taem_guidance.campaign.runner import (
    UNREPEATABLE_COLUMNS, campaign_code, describe_code, load_campaign, read_results,
)
from taem_guidance.campaign.statistics import CONFIDENCE, bootstrap_interval, mcnemar_exact
from taem_guidance.guidance import PARAMETER_DEFAULTS

COMPARISON_JSON = "comparison.json"
COMPARISON_MD = "comparison.md"
COMPARISON_FIGURE = "comparison.png"
DIFFERENCE_PERCENTILES = (5, 50, 95)


class DifferentDraws(ValueError):
    """The two campaigns did not fly the same draws: their flights cannot be paired."""


def _difference(values: np.ndarray) -> dict:
    finite = values[np.isfinite(values)]
    result = {"flights": int(finite.size)}
    result.update({f"p{p}": float(np.percentile(finite, p)) if finite.size else None for p in DIFFERENCE_PERCENTILES})
    result["mean"] = float(finite.mean()) if finite.size else None
    result["p50_ci95"] = bootstrap_interval(finite, np.median)
    result["mean_ci95"] = bootstrap_interval(finite, np.mean)
    return result


def _changes(before: np.ndarray, after: np.ndarray, flights: np.ndarray) -> tuple[list[int], list[int]]:
    return [int(f) for f in flights[after & ~before]], [int(f) for f in flights[before & ~after]]


def _settings_changes(a: dict, b: dict) -> dict:
    """What differs between two campaigns' settings, guidance parameters one by one."""
    changes = {}
    for key in sorted(set(a) | set(b)):
        if key in ("flights", "guidance_parameters"):
            continue
        if a.get(key) != b.get(key):
            changes[key] = [a.get(key), b.get(key)]
    pa_, pb = a.get("guidance_parameters", {}), b.get("guidance_parameters", {})

    def value(parameters: dict, key: str):
        return parameters[key] if key in parameters else f"{PARAMETER_DEFAULTS[key]} (default)"

    for key in sorted(set(pa_) | set(pb)):
        if value(pa_, key) != value(pb, key):
            changes[f"guidance_parameters.{key}"] = [value(pa_, key), value(pb, key)]
    return changes


def paired_tables(a_dir: Path, b_dir: Path) -> tuple[pa.Table, pa.Table, dict]:
    """The rows of the flights both campaigns have, in flight order, and what their settings differ in.
    DifferentDraws (one line) when the dispersion specs or the seeds differ."""
    spec_a, settings_a = load_campaign(a_dir)
    spec_b, settings_b = load_campaign(b_dir)
    if settings_a.seed != settings_b.seed:
        raise DifferentDraws(f"{a_dir} and {b_dir} flew different draws: seed {settings_a.seed} against "
                             f"{settings_b.seed} (compare needs the same dispersion file and seed)")
    if spec_a.to_mapping() != spec_b.to_mapping():
        differing = sorted(key for key in set(spec_a.to_mapping()) | set(spec_b.to_mapping())
                           if spec_a.to_mapping().get(key) != spec_b.to_mapping().get(key))
        raise DifferentDraws(f"{a_dir} and {b_dir} flew different draws: their dispersion files differ in "
                             f"{', '.join(differing)} (compare needs the same dispersion file and seed)")
    table_a, table_b = read_results(a_dir), read_results(b_dir)
    common = sorted(set(table_a["flight"].to_pylist()) & set(table_b["flight"].to_pylist()))
    if not common:
        raise DifferentDraws(f"{a_dir} and {b_dir} have no flight in common")

    def rows(table: pa.Table) -> pa.Table:
        table = table.filter(pa.compute.is_in(table["flight"], value_set=pa.array(common)))
        return table.sort_by("flight")

    return rows(table_a), rows(table_b), _settings_changes(settings_a.to_mapping(), settings_b.to_mapping())


def identical_flights(table_a: pa.Table, table_b: pa.Table) -> list[int]:
    """The paired flights whose rows are equal in every column but the machine's (``UNREPEATABLE_COLUMNS``)
    and those one campaign does not have (null in all its rows: flown before the column existed): a
    change that should not move a flight (a refactor, a speed-up) shows here that it did not."""
    columns = [name for name in table_a.column_names if name not in UNREPEATABLE_COLUMNS
               and table_a[name].null_count < table_a.num_rows and table_b[name].null_count < table_b.num_rows]

    def same(x, y) -> bool:
        return x == y or (isinstance(x, float) and isinstance(y, float) and math.isnan(x) and math.isnan(y))

    rows_a, rows_b = table_a.select(columns).to_pylist(), table_b.select(columns).to_pylist()
    return [row["flight"] for row, other in zip(rows_a, rows_b) if all(same(row[k], other[k]) for k in columns)]


def compare_campaigns(a_dir: Path, b_dir: Path) -> dict:
    """The paired comparison of campaign B against campaign A (see the module's docstring)."""
    table_a, table_b, changes = paired_tables(a_dir, b_dir)
    flights = np.array(table_a["flight"].to_pylist())
    box_a, box_b = in_box(table_a), in_box(table_b)
    success_a, success_b = success_mask(table_a), success_mask(table_b)
    joined_box, left_box = _changes(box_a, box_b, flights)
    joined_success, left_success = _changes(success_a, success_b, flights)
    both = success_a & success_b

    def paired(column: str, transform=lambda values: values) -> np.ndarray:
        """B - A of ``transform(column)`` on the flights both flew to the interface, else NaN."""
        return np.where(both, transform(column_values(table_b, column)) - transform(column_values(table_a, column)),
                        math.nan)

    n = int(flights.size)
    return {
        "a": str(a_dir), "b": str(b_dir),
        "flights": n,
        "settings_changes": changes,
        "code_a": campaign_code(a_dir), "code_b": campaign_code(b_dir),
        "identical_flights": len(identical_flights(table_a, table_b)),
        "box_criteria": BOX_CRITERIA,
        "box_a": int(box_a.sum()), "box_b": int(box_b.sum()),
        "box_rate_a": box_a.sum() / n, "box_rate_b": box_b.sum() / n,
        "joined_box": joined_box, "left_box": left_box,
        "mcnemar_p": mcnemar_exact(len(joined_box), len(left_box)),
        "success_a": int(success_a.sum()), "success_b": int(success_b.sum()),
        "success_change": int(success_b.sum() - success_a.sum()),
        "joined_success": joined_success, "left_success": left_success,
        "success_mcnemar_p": mcnemar_exact(len(joined_success), len(left_success)),
        "confidence": CONFIDENCE,
        "gain_difference_pct": _difference(paired("gain_pct")),
        "abs_velocity_error_difference_fps": _difference(paired("final_velocity_error_fps", np.abs)),
        "abs_altitude_error_difference_ft": _difference(paired("final_altitude_error_ft", np.abs)),
        # None for campaigns flown before the rows had it.
        "abs_handover_rate_difference_deg_s": _difference(paired("final_flight_path_angle_rate_deg_s", np.abs)),
        # Campaigns to a runway (a dispersion file with a target section) only: no flight otherwise.
        "target_miss_difference_ft": _difference(paired("target_miss_ft")),
    }


def _interval(values) -> str:
    return "n/a" if values is None else f"[{values[0]:+.3f}, {values[1]:+.3f}]"


def _flights(numbers: list[int]) -> str:
    return ", ".join(map(str, numbers[:40])) + (f" (+{len(numbers) - 40} more)" if len(numbers) > 40 else "") \
        if numbers else "none"


def comparison_markdown(summary: dict) -> str:
    n = summary["flights"]
    lines = [f"# Campaign comparison: B = `{summary['b']}` against A = `{summary['a']}`", "",
             f"- paired flights (same draws): {n}",
             "- what differs (A -> B): " + (", ".join(f"{k} {v[0]} -> {v[1]}"
                                                      for k, v in summary["settings_changes"].items()) or "nothing"),
             f"- code (A -> B): {describe_code(summary['code_a'])} -> {describe_code(summary['code_b'])}",
             f"- flights equal in every result column (the machine's timings aside): {summary['identical_flights']} "
             f"of {n}",
             f"- interface box ({summary['box_criteria']}): A {summary['box_a']}/{n}, B {summary['box_b']}/{n}; "
             f"joined {len(summary['joined_box'])}, left {len(summary['left_box'])}; McNemar exact p = "
             f"{summary['mcnemar_p']:.4g}",
             f"  - joined: {_flights(summary['joined_box'])}",
             f"  - left: {_flights(summary['left_box'])}",
             f"- success: A {summary['success_a']}/{n}, B {summary['success_b']}/{n} (change "
             f"{summary['success_change']:+d}); joined {_flights(summary['joined_success'])}, left "
             f"{_flights(summary['left_success'])}; McNemar exact p = {summary['success_mcnemar_p']:.4g}", "",
             f"Paired differences B - A over the flights both flew to the interface, with "
             f"{summary['confidence']:.0%} bootstrap intervals:", "",
             "| difference | flights | p5 | p50 | p95 | p50 interval | mean | mean interval |",
             "|---|---|---|---|---|---|---|---|"]
    for key, label in (("gain_difference_pct", "gain over max L/D (percentage points)"),
                       ("abs_velocity_error_difference_fps", "abs interface velocity error (ft/s)"),
                       ("abs_altitude_error_difference_ft", "abs interface altitude error (ft)"),
                       ("abs_handover_rate_difference_deg_s", "abs hand-over flight-path angle rate (deg/s)"),
                       ("target_miss_difference_ft", "runway target miss (ft)")):
        d = summary[key]
        if key == "target_miss_difference_ft" and not d["flights"]:
            continue

        def fmt(value):
            return "n/a" if value is None else f"{value:+.3f}"
        lines.append(f"| {label} | {d['flights']} | {fmt(d['p5'])} | {fmt(d['p50'])} | {fmt(d['p95'])} | "
                     f"{_interval(d['p50_ci95'])} | {fmt(d['mean'])} | {_interval(d['mean_ci95'])} |")
    return "\n".join(lines) + "\n"


def comparison_figure(a_dir: Path, b_dir: Path, path: Path) -> Path:
    """The paired gain differences and the interface states of both, the flights that changed box marked."""
    import matplotlib.pyplot as plt

    table_a, table_b, _ = paired_tables(a_dir, b_dir)
    box_a, box_b = in_box(table_a), in_box(table_b)
    gain = column_values(table_b, "gain_pct") - column_values(table_a, "gain_pct")
    fig, (left, right) = plt.subplots(1, 2, figsize=(13, 5))
    finite = gain[np.isfinite(gain)]
    left.hist(finite, bins=max(10, min(60, int(np.sqrt(finite.size)) * 2)) if finite.size else 10, color="tab:blue")
    if finite.size:
        left.axvline(float(np.median(finite)), color="k", linestyle="--", label=f"median {np.median(finite):+.3f}")
        left.legend()
    left.set(xlabel="gain B - gain A, same truth (percentage points)", ylabel="flights",
             title=f"paired gain differences, {finite.size} flights")
    left.grid(alpha=0.3)
    for table, marker, label in ((table_a, "o", "A"), (table_b, "^", "B")):
        right.scatter(column_values(table, "final_velocity_error_fps"), column_values(table, "final_altitude_error_ft"),
                      s=8, marker=marker, alpha=0.5, label=label)
    changed = box_a != box_b
    for index in np.flatnonzero(changed):
        right.annotate("", xy=(column_values(table_b, "final_velocity_error_fps")[index],
                               column_values(table_b, "final_altitude_error_ft")[index]),
                       xytext=(column_values(table_a, "final_velocity_error_fps")[index],
                               column_values(table_a, "final_altitude_error_ft")[index]),
                       arrowprops={"arrowstyle": "->", "color": "tab:green" if box_b[index] else "tab:red"})
    right.add_patch(plt.Rectangle((-INTERFACE_VELOCITY_WINDOW_FPS, -INTERFACE_ALTITUDE_WINDOW_FT),
                                  2 * INTERFACE_VELOCITY_WINDOW_FPS, 2 * INTERFACE_ALTITUDE_WINDOW_FT, fill=False,
                                  edgecolor="k", linestyle="--", label="interface box"))
    right.set(xlabel="final velocity - interface (ft/s)", ylabel="final altitude - interface (ft)",
              title=f"interface states; arrows: {int(changed.sum())} flights that changed box (green joined)")
    right.legend()
    right.grid(alpha=0.3)
    save_figure(fig, path)
    return path


def write_comparison(a_dir: Path, b_dir: Path, out: Path) -> tuple[dict, list[Path]]:
    """``comparison.json``, ``comparison.md`` and ``comparison.png`` in ``out``; the summary and their paths."""
    summary = compare_campaigns(a_dir, b_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = [out / COMPARISON_JSON, out / COMPARISON_MD, comparison_figure(a_dir, b_dir, out / COMPARISON_FIGURE)]
    paths[0].write_text(json.dumps(summary, indent=2) + "\n")
    paths[1].write_text(comparison_markdown(summary))
    return summary, paths
