"""Issue 24's table of campaigns in real air: success, the interface box, the regret against the
oracle guidance and the share of its gain kept, one row per campaign folder, from its flights.

    .venv/bin/python bench/real_air_table.py LABEL=DIR [LABEL=DIR ...] [--md FILE]

Each DIR is a campaign of ``taem campaign run`` with the oracle guidance on every flight
(``--no-open-loop-reference``); the rows are recomputed from its ``flights.parquet`` by the same
summary as ``taem campaign run`` prints (``taem_guidance.campaign.report.summarize``), with the
95 % Clopper-Pearson intervals of success and of the box. The targets of issue 24 are printed
under the table.
"""

import argparse
from pathlib import Path

from taem_guidance.campaign.report import clopper_pearson, summarize
from taem_guidance.campaign.runner import read_results

HEADER = ("| campaign | flights | success (95 % CI) | box: 500 ft, 30 ft/s (95 % CI) | regret p50 / p95 / p99 "
          "| share of the oracle's gain p5 / p50 | gain over max L/D p50 |\n|---|---|---|---|---|---|---|")
TARGETS = ("Targets (issue 24): the box in >= 99 % of flights, a regret of at most 0.3 % at p95 and 1 % at p99, "
           "a median share >= 90 %, p5 >= 60 %.")


def row(label: str, folder: Path) -> str:
    table = read_results(folder)
    summary = summarize(table, None, table.num_rows, False)
    flights = summary["flights"]
    success_low, success_high = clopper_pearson(summary["succeeded"], flights)
    box_low, box_high = clopper_pearson(summary["box_flights"], flights)
    regret, share = summary["regret_pct"], summary["gain_share_of_oracle"]
    return (f"| {label} | {flights} | {summary['succeeded']} [{100 * success_low:.1f}, {100 * success_high:.1f}] % "
            f"| {summary['box_flights']} ({100 * summary['box_rate']:.1f} %) [{100 * box_low:.1f}, "
            f"{100 * box_high:.1f}] % | {regret['p50']:.3f} / {regret['p95']:.3f} / {regret['p99']:.3f} % "
            f"| {100 * share['p5']:.1f} / {100 * share['p50']:.1f} % | {summary['gain_pct']['p50']:+.2f} % |")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("campaigns", nargs="+", metavar="LABEL=DIR")
    parser.add_argument("--md", type=Path, help="also write the table to this file")
    args = parser.parse_args()
    rows = []
    for item in args.campaigns:
        label, _, folder = item.partition("=")
        if not folder:
            parser.error(f"{item!r} is not LABEL=DIR")
        rows.append(row(label, Path(folder)))
    text = "\n".join([HEADER, *rows, "", TARGETS]) + "\n"
    print(text, end="")
    if args.md:
        args.md.write_text(text)


if __name__ == "__main__":
    main()
