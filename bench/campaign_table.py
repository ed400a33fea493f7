"""Tables of campaigns, one row per campaign folder, recomputed from its flights by the same summary as
``taem campaign run`` prints (``taem_guidance.campaign.report.summarize``), with the 95 % Clopper-Pearson
intervals of success and of the interface box, and the issue's targets under the table:

* in real air (issue 24, the default): the regret against the oracle guidance and the share of its
  gain kept (each DIR a campaign with the oracle on every flight, ``--no-open-loop-reference``);
* ``--runway`` (issue 22): the miss of the runway target p50 / p95 / p99, the |heading error| p95,
  how the guidance's out-of-reach flag agreed with the misses and, on the flights with the PERFECT
  KNOWLEDGE reference, with which targets the truth can reach (campaigns of a dispersion file with a
  ``target`` section).

    .venv/bin/python bench/campaign_table.py LABEL=DIR [LABEL=DIR ...] [--runway] [--md FILE]
"""

import argparse
from pathlib import Path

from taem_guidance.campaign.report import clopper_pearson, fmt, summarize
from taem_guidance.campaign.runner import read_results

REAL_AIR_HEADER = ("| campaign | flights | success (95 % CI) | box: 500 ft, 30 ft/s (95 % CI) | regret p50 / p95 / p99 "
                   "| share of the oracle's gain p5 / p50 | gain over max L/D p50 |\n|---|---|---|---|---|---|---|")
REAL_AIR_TARGETS = ("Targets (issue 24): the box in >= 99 % of flights, a regret of at most 0.3 % at p95 and 1 % at "
                    "p99, a median share >= 90 %, p5 >= 60 %.")


RUNWAY_HEADER = ("| campaign | flights | success (95 % CI) | box: 500 ft, 30 ft/s (95 % CI) | miss p50 / p95 / p99 "
                 "| miss in reach p50 / p95 / p99 | past the point p5 / p50 / p95 | \\|heading error\\| p95 "
                 "| hand-over \\|dgamma/dt\\| p50 / p95 | flagged out of reach (and missed > 500 ft) "
                 "| missed > 500 ft unflagged | PERFECT KNOWLEDGE: flagged of the unreachable, of the reachable "
                 "| miss of the reachable p50 / p95 / p99 |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|")
RUNWAY_TARGETS = ("Targets (issue 22): the miss <= 1,000 ft at p99, the box >= 99 %, unreachable targets flagged "
                  "correctly.")


def _common(label: str, summary: dict) -> str:
    """A row's first columns: the campaign, its flights, success and the box with their intervals."""
    flights = summary["flights"]
    success_low, success_high = clopper_pearson(summary["succeeded"], flights)
    box_low, box_high = clopper_pearson(summary["box_flights"], flights)
    return (f"| {label} | {flights} | {summary['succeeded']} [{100 * success_low:.1f}, {100 * success_high:.1f}] % "
            f"| {summary['box_flights']} ({100 * summary['box_rate']:.1f} %) [{100 * box_low:.1f}, "
            f"{100 * box_high:.1f}] % |")


def real_air_row(label: str, summary: dict) -> str:
    regret, share = summary["regret_pct"], summary["gain_share_of_oracle"]
    return (_common(label, summary) + f" {regret['p50']:.3f} / {regret['p95']:.3f} / {regret['p99']:.3f} % "
            f"| {100 * share['p5']:.1f} / {100 * share['p50']:.1f} % | {summary['gain_pct']['p50']:+.2f} % |")


def runway_row(label: str, summary: dict) -> str:
    runway = summary["runway"]
    miss, in_reach, along = runway["target_miss_ft"], runway["target_miss_in_reach_ft"], runway["target_miss_along_ft"]
    rate = summary["handover_rate_abs_deg_s"]
    return (_common(label, summary) + f" {miss['p50']:,.0f} / {miss['p95']:,.0f} / {miss['p99']:,.0f} ft "
            f"| {in_reach['p50']:,.0f} / {in_reach['p95']:,.0f} / {in_reach['p99']:,.0f} ft "
            f"| {fmt(along['p5'], '+,.0f')} / {fmt(along['p50'], '+,.0f')} / {fmt(along['p95'], '+,.0f')} ft "
            f"| {runway['heading_error_abs_deg']['p95']:.2f} deg "
            f"| {fmt(rate['p50'], '.2f')} / {fmt(rate['p95'], '.2f')} deg/s | {runway['flagged_unreachable']} "
            f"({runway['flagged_and_missed']}) | {runway['missed_unflagged']} | {_reachability_cells(runway)} |")


def _reachability_cells(runway: dict) -> str:
    """The flag against the perfect-knowledge reachability, and the miss of the reachable targets (n/a without)."""
    known = runway.get("perfect_knowledge")
    if known is None:
        return "n/a | n/a"
    miss = known["target_miss_reachable_ft"]
    return (f"{known['flagged_unreachable']} of {known['unreachable']}, {known['flagged_reachable']} of "
            f"{known['reachable']} ({known['flights']} flights) | {fmt(miss['p50'], ',.0f')} / "
            f"{fmt(miss['p95'], ',.0f')} / {fmt(miss['p99'], ',.0f')} ft")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("campaigns", nargs="+", metavar="LABEL=DIR")
    parser.add_argument("--runway", action="store_true", help="the runway table (issue 22)")
    parser.add_argument("--md", type=Path, help="also write the table to this file")
    args = parser.parse_args()
    header, row, targets = ((RUNWAY_HEADER, runway_row, RUNWAY_TARGETS) if args.runway
                            else (REAL_AIR_HEADER, real_air_row, REAL_AIR_TARGETS))
    rows = []
    for item in args.campaigns:
        label, _, folder = item.partition("=")
        if not folder:
            parser.error(f"{item!r} is not LABEL=DIR")
        table = read_results(Path(folder))
        rows.append(row(label, summarize(table, None, table.num_rows, False)))
    text = "\n".join([header, *rows, "", targets]) + "\n"
    print(text, end="")
    if args.md:
        args.md.write_text(text)


if __name__ == "__main__":
    main()
