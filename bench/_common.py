"""Helpers shared by the benchmark scripts (a private module: bench/run_all.py does not run it)."""

from pathlib import Path


def publish(table: str, out: Path | None) -> None:
    """Print ``table`` and, if ``out`` is given, also write it there (creating its directory)."""
    print(table, end="")
    if out is not None:
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(table)
