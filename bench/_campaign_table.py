"""A markdown row per campaign, for the benchmarks that compare guidance variants by campaigns
(a private module: bench/run_all.py does not run it)."""

from pathlib import Path

import numpy as np

from taem_guidance.campaign.report import clopper_pearson
from taem_guidance.campaign.runner import read_results

# The header of ``campaign_row``'s table (format it with flights and seed).
CAMPAIGN_ROW_HEADER = ("| {flights} flights, config/dispersions.yaml, seed {seed} | reached interface (95 % CI) "
                       "| gain p5 / p50 / p95 | time on plan p50 | within 500 ft and 30 ft/s of the interface "
                       "| abs dh p50 / max | abs dV p50 / max |\n|---|---|---|---|---|---|---|")


def campaign_row(label: str, out: Path) -> str:
    """One row of the campaign in ``out``: success with its Clopper-Pearson interval, gain percentiles
    over max L/D on the same truth, time on a plan, and the interface errors."""
    table = read_results(out).to_pydict()
    gain, n = np.array(table["gain_pct"]), len(table["flight"])
    succeeded = int(sum(table["success"]))
    low, high = clopper_pearson(succeeded, n)
    dh, dv = np.abs(table["final_altitude_error_ft"]), np.abs(table["final_velocity_error_fps"])
    p5, p50, p95 = np.percentile(gain, [5, 50, 95])
    return (f"| {label} | {succeeded}/{n} [{100 * low:.1f}, {100 * high:.1f}] % "
            f"| {p5:+.2f} / {p50:+.2f} / {p95:+.2f} % "
            f"| {100 * np.median(table['time_on_plan_fraction']):.1f} % | {int(np.sum((dh <= 500) & (dv <= 30)))}/{n} "
            f"| {np.median(dh):,.0f} / {dh.max():,.0f} ft | {np.median(dv):.1f} / {dv.max():.1f} ft/s |")
