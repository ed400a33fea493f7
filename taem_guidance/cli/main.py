"""The ``taem`` command: offline simulation, optimization, analysis, recording tools and the launcher.

Each subcommand lives in its own module of ``taem_guidance.cli`` exposing
``add_parser(subparsers)``, which registers the subcommand and sets ``func(args) -> int``.
Errors the user can fix (bad input, missing files) are raised as ``UsageError`` and printed as
one line on stderr with exit status 2, never as a traceback. Ctrl-C and SIGTERM end any
subcommand as an exception that unwinds it (``taem_sim.ros.signals``), with exit status 130 and
143, and no traceback.
"""

import argparse
import importlib
import sys
from collections.abc import Sequence

from taem_guidance.cli import UsageError
from taem_sim.ros.signals import STOPPED, exit_status, stop_signals_raise

_MODULE_NAMES = ("simulate", "optimize", "footprint", "valley", "bounds", "atmosphere", "fly", "play", "topics", "mcap", "report", "law",
                 "campaign", "lifecycle")

COMMAND_MODULES = [importlib.import_module(f"taem_guidance.cli.{name}") for name in _MODULE_NAMES]


class _OneLineErrorParser(argparse.ArgumentParser):
    """argparse's own errors (an unknown option, a value outside its choices, a missing one) as one
    line, exit status 2, like every UsageError; ``--help`` still shows the usage. Subcommands'
    parsers are of the same class (``add_subparsers`` uses the parent's)."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _OneLineErrorParser(prog="taem", description="X-34 TAEM maximum-range guidance tools.")
    subparsers = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for module in COMMAND_MODULES:
        module.add_parser(subparsers)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as done:  # --help (0) or an argparse error (2), already printed
        return done.code
    try:
        with stop_signals_raise():
            return args.func(args)
    except UsageError as error:
        print(f"taem {args.command}: error: {error}", file=sys.stderr)
        return 2
    except STOPPED as stop:
        return exit_status(stop)


if __name__ == "__main__":
    sys.exit(main())
