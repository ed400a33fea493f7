"""``--live``, ``--live-address``, ``--live-port``: the live stream options of `taem fly` and `taem play`.

Their defaults and bounds are recorder_node's parameters (``recording.settings.PARAMETERS``:
``live_address``, ``live_port``), checked by the same specs.
"""

import argparse
import socket

from taem_guidance.cli import UsageError
from taem_guidance.recording import settings as recorder_settings
from taem_guidance.recording.live import address_problem

_SPECS = {spec.name: spec for spec in recorder_settings.PARAMETERS}


def add_live_options(parser, what: str) -> None:
    """Add the three options; ``what`` says what ``--live`` streams."""
    address, port = _SPECS["live_address"], _SPECS["live_port"]
    group = parser.add_argument_group("live view (Foxglove WebSocket protocol)")
    group.add_argument("--live", action="store_true", help=f"stream {what} to Foxglove as it plays: open the "
                       "printed ws:// URL in Foxglove (Open connection > Foxglove WebSocket)")
    group.add_argument("--live-address", default=address.default,
                       help=f"{address.description} (default: {address.default})")
    group.add_argument("--live-port", type=int, default=port.default,
                       help=f"{port.description} (default: {port.default})")


def _bindable_port(address: str, port: int) -> int:
    """``port`` (0: a free one) if ``address`` and it can be bound now; UsageError if not."""
    with socket.socket(socket.AF_INET6 if ":" in address else socket.AF_INET) as probe:
        probe.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)  # as the server binds
        try:
            probe.bind((address, port))
        except OSError as error:
            raise UsageError(f"cannot stream live on {address} port {port}: {error.strerror}") from None
        return probe.getsockname()[1]


def live_endpoint(args: argparse.Namespace) -> tuple[str, int]:
    """The (address, port) to stream on, checked against recorder_node's specs (UsageError names
    the bad option) and bound once to see that it is free; port 0 is resolved here to a free
    port, so that the URL can be printed before the stream starts."""
    problem = address_problem(args.live_address) or _SPECS["live_port"].problem(args.live_port)
    if problem:
        raise UsageError(problem.replace("live_address", "--live-address").replace("live_port", "--live-port"))
    return args.live_address, _bindable_port(args.live_address, args.live_port)
