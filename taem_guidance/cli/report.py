"""``taem report``: figures and a summary of a recorded flight (PNG, summary.json, summary.md)."""

import argparse
from pathlib import Path

from taem_guidance.cli import UsageError
from taem_guidance.recording.definitions import RecordingError


def add_parser(subparsers) -> None:
    parser = subparsers.add_parser("report", help="figures and summary of a recorded flight", description=__doc__)
    parser.add_argument("file", type=Path, help="recording of a flight: bag folder or MCAP file")
    parser.add_argument("--out", type=Path, required=True, help="directory to write the report into (created)")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    # Imported here, not at the top: matplotlib and numba take a while, other subcommands need neither.
    from taem_guidance.recording.report import ReportError, report_from_recording

    if args.out.exists() and not args.out.is_dir():
        raise UsageError(f"--out {args.out} exists and is not a directory")
    try:
        paths, _ = report_from_recording(args.file, args.out, title=args.file.stem)
    except (RecordingError, ReportError) as error:
        raise UsageError(str(error)) from None
    for path in paths:
        print(path)
    return 0
