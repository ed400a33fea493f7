"""Helpers shared by the benchmark scripts (a private module: bench/run_all.py does not run it)."""

import argparse
from pathlib import Path


def publish(table: str, out: Path | None) -> None:
    """Print ``table`` and, if ``out`` is given, also write it there (creating its directory)."""
    print(table, end="")
    if out is not None:
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(table)


def parse_repeats(description: str, default: int, help_text: str) -> int:
    """A benchmark's one option, ``--repeats N`` (N >= 1, else a usage error with exit status 2)."""
    parser = argparse.ArgumentParser(description=description)
    parser.add_argument("--repeats", type=int, default=default, help=help_text)
    args = parser.parse_args()
    if args.repeats < 1:
        parser.error(f"--repeats must be >= 1, got {args.repeats}")
    return args.repeats
