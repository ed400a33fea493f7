"""The ``taem`` command line: one module per subcommand (see ``main``)."""

import os

# One OpenBLAS thread, as every campaign worker runs (campaign.runner), set before numpy loads: with more the
# linear algebra rounds differently, and a runway campaign's target draws (from each flight's nominal
# footprint) moved by a thousand feet and more (seed 2027, flights 27 and 128): `taem campaign rerun` flew
# another flight than the campaign's.
os.environ["OPENBLAS_NUM_THREADS"] = "1"


class UsageError(Exception):
    """An error in what the user asked for: printed as one line, exit status 2."""
