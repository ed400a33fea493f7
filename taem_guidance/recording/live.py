"""A live stream of a flight's messages on the Foxglove WebSocket protocol, no ROS.

``LiveStream`` is a WebSocket server of Foxglove's own SDK (``foxglove-sdk``) that advertises each
topic with its ``ros2msg`` schema (the text an MCAP channel holds) and sends the CDR bytes as
received, so that Foxglove decodes them natively, exactly as it decodes the recording. The recorder
streams what it records through one (``recorder_node``'s ``live`` parameter, ``taem fly --live``);
``taem play --live`` streams a recording through one.

Back-pressure: the SDK queues at most ``backlog_messages`` data messages per client and drops the
oldest when that queue is full, so a stalled client loses messages, never delays the sender; a
client whose control queue fills is disconnected. Nothing here blocks on a client.

A client that sends what the protocol does not allow gets a status message from the server (one
line, e.g. "Invalid message: ...") and stays connected; the stream counts these and keeps the last,
for the recorder's /diagnostics.
"""

import ipaddress
import logging
import math
import threading
import time
from dataclasses import dataclass

import foxglove
from foxglove import Capability, Channel, Schema

from taem_guidance.recording.definitions import SCHEMA_ENCODING, RecordingError

MESSAGE_ENCODING = "cdr"
DEFAULT_ADDRESS = "127.0.0.1"   # loopback unless the user names another address
DEFAULT_PORT = 8765             # foxglove_bridge's
DEFAULT_BACKLOG_MESSAGES = 1024  # the SDK's own default
SERVER_NAME = "taem"
# The SDK reports what clients send wrong on this logger (at ERROR), and answers the client itself.
CLIENT_LOGGER = "foxglove.websocket.connected_client"


class LiveError(RecordingError):
    """A live stream that cannot start as asked (address, port); the message says why in one line."""


def address_problem(address: str) -> str | None:
    """Why ``address`` cannot be bound by the live stream, or None: it must be an IP address."""
    try:
        ipaddress.ip_address(address)
    except ValueError:
        return f"live_address must be an IPv4 or IPv6 address (e.g. {DEFAULT_ADDRESS}), got {address!r}"
    return None


def live_url(address: str, port: int) -> str:
    """The ws:// URL of a stream on ``address`` and ``port``."""
    return f"ws://[{address}]:{port}" if ":" in address else f"ws://{address}:{port}"


@dataclass(frozen=True)
class LiveHealth:
    """What the stream has done: clients subscribed, messages handed to the server, client errors."""

    url: str
    clients: int                # clients with at least one subscription
    messages_sent: int          # handed to the server (each subscribed client gets its copy, or a drop)
    client_errors: int          # messages from clients that the protocol does not allow
    last_client_error: str


class _ClientErrors(logging.Handler):
    """Counts the SDK's reports of bad client messages (its ERROR records on ``CLIENT_LOGGER``)."""

    def __init__(self):
        super().__init__(level=logging.ERROR)
        self.count = 0
        self.last = ""

    def emit(self, record: logging.LogRecord) -> None:
        message = record.getMessage()
        if "Connection reset" in message or "Error receiving" in message:
            return  # a client that went away is not a client error
        self.count += 1
        self.last = message


class _Subscriptions:
    """The SDK's server listener: which clients are subscribed to what (called on the SDK's threads)."""

    def __init__(self):
        self._lock = threading.Lock()
        self._channels_by_client: dict[int, set[int]] = {}
        self.last_subscribe_s = -math.inf   # time.monotonic() of the last subscription

    def on_subscribe(self, client, channel) -> None:
        with self._lock:
            self._channels_by_client.setdefault(client.id, set()).add(channel.id)
            self.last_subscribe_s = time.monotonic()

    def on_unsubscribe(self, client, channel) -> None:
        with self._lock:
            channels = self._channels_by_client.get(client.id, set())
            channels.discard(channel.id)
            if not channels:
                self._channels_by_client.pop(client.id, None)

    @property
    def clients(self) -> int:
        with self._lock:
            return len(self._channels_by_client)


class LiveStream:
    """A Foxglove WebSocket server streaming ROS 2 messages as CDR with their ros2msg schemas.

    ``port`` 0 takes a free port (``url`` says which). ``LiveError`` if the address or port cannot
    be bound. ``close`` stops the server; clients see the connection close.
    """

    def __init__(self, address: str = DEFAULT_ADDRESS, port: int = DEFAULT_PORT,
                 backlog_messages: int = DEFAULT_BACKLOG_MESSAGES):
        problem = address_problem(address)
        if problem:
            raise LiveError(problem)
        self._errors = _ClientErrors()
        logging.getLogger(CLIENT_LOGGER).addHandler(self._errors)
        self._subscriptions = _Subscriptions()
        self._context = foxglove.Context()
        try:
            # Time: the clients' playhead follows the flight's sim time (broadcast_time), not their clock.
            self._server = foxglove.start_server(
                name=SERVER_NAME, host=address, port=port, capabilities=[Capability.Time],
                server_listener=self._subscriptions, context=self._context, message_backlog_size=backlog_messages)
        except RuntimeError as error:
            logging.getLogger(CLIENT_LOGGER).removeHandler(self._errors)
            reason = str(error).removeprefix("FoxgloveError: ")
            raise LiveError(f"cannot stream live on {address} port {port}: {reason}") from None
        self.url = live_url(address, self._server.port)
        self._channels: dict[str, Channel] = {}
        self.messages_sent = 0

    def add_topic(self, topic: str, type_name: str, definition: str) -> None:
        """Advertise ``topic`` (``pkg/msg/Type``, its full ros2msg definition) to every client."""
        if topic not in self._channels:
            schema = Schema(name=type_name, encoding=SCHEMA_ENCODING, data=definition.encode())
            self._channels[topic] = Channel(topic, schema=schema, message_encoding=MESSAGE_ENCODING,
                                            context=self._context)

    def send(self, topic: str, data: bytes, log_time_ns: int) -> None:
        """Queue ``data`` (CDR) on ``topic`` for every subscribed client, timed ``log_time_ns``."""
        self._channels[topic].log(data, log_time=log_time_ns)
        self.messages_sent += 1

    def set_time(self, time_ns: int) -> None:
        """Tell the clients the flight's current time (their playhead)."""
        self._server.broadcast_time(time_ns)

    def subscribed_for_s(self) -> float:
        """Seconds since the last subscription of any client (inf: none yet): a client subscribes to
        the topics of its panels in one burst, so a second of quiet means it has them all."""
        return time.monotonic() - self._subscriptions.last_subscribe_s

    @property
    def health(self) -> LiveHealth:
        return LiveHealth(self.url, self._subscriptions.clients, self.messages_sent, self._errors.count,
                          self._errors.last)

    def close(self) -> None:
        for channel in self._channels.values():
            channel.close()
        self._server.stop()
        logging.getLogger(CLIENT_LOGGER).removeHandler(self._errors)
