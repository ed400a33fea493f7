"""Subcommands of ``taem``; add a module here and to COMMAND_MODULES to add a subcommand."""

import importlib


class UsageError(Exception):
    """An error in what the user asked for: printed as one line, exit status 2."""


_MODULE_NAMES = ("simulate", "optimize", "valley", "fly", "play", "topics", "mcap", "report")

COMMAND_MODULES = [importlib.import_module(f"taem_guidance.commands.{name}") for name in _MODULE_NAMES]
