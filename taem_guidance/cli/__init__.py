"""The ``taem`` command line: one module per subcommand (see ``main``)."""


class UsageError(Exception):
    """An error in what the user asked for: printed as one line, exit status 2."""
