"""How every process of the stack ends on Ctrl-C and SIGTERM: the one place for it.

Both signals become exceptions in the main thread (``stop_signals_raise``): SIGINT the usual
``KeyboardInterrupt``, SIGTERM ``Terminated``. Whatever runs then unwinds through its
``finally`` blocks, in order: nodes destroyed, recordings closed, child processes stopped.
rclpy is initialised without its own handlers (``init_rclpy``): they shut the context down under
a spinning executor or a publishing callback, which then fails with ``ExternalShutdownException``
or "publisher's context is invalid" and a traceback.

Exit status: a ``taem`` command ended by a signal exits as a shell reports a process killed by
it, 128 + its number (``exit_status``: 130 for SIGINT, 143 for SIGTERM); a node exits 0 (asked
to stop, it stopped cleanly, which is what a launcher expects). No rclpy import at the top: the
offline ``taem`` commands use this module too.
"""

import contextlib
import os
import signal
import sys
import threading
from collections.abc import Iterator


class Terminated(BaseException):
    """SIGTERM, raised in the main thread; like KeyboardInterrupt, ``except Exception`` lets it through."""


# The exceptions a stop signal raises, for ``except STOPPED``.
STOPPED = (KeyboardInterrupt, Terminated)
SHELL_SIGNAL_BASE = 128
# How soon a stop swallowed by a C callback is sent again (``_SwallowedStop``).
STOP_AGAIN_DELAY_S = 0.01


def _raise_terminated(signum, frame) -> None:
    raise Terminated()


class _SwallowedStop:
    """A stop raised in a ctypes callback (llvmlite's, while numba compiles on a cold cache) cannot
    unwind the C code under it: Python reports it as unraisable and carries on, and numba then
    fails on its half-done cache with a RuntimeError (seen in test_signals: `taem valley`). This
    hook remembers the stop and sends the signal again from another thread STOP_AGAIN_DELAY_S later
    (raised in the hook it would be unraisable too); an exception that ends the block before then
    is taken for that stop."""

    def __init__(self, previous) -> None:
        self.previous = previous
        self.stop: type[BaseException] | None = None
        self.again: threading.Timer | None = None

    def hook(self, unraisable) -> None:
        if unraisable.exc_type is None or not issubclass(unraisable.exc_type, STOPPED):
            self.previous(unraisable)
            return
        self.stop = unraisable.exc_type
        number = signal.SIGTERM if issubclass(self.stop, Terminated) else signal.SIGINT
        self.again = threading.Timer(STOP_AGAIN_DELAY_S, os.kill, (os.getpid(), number))
        self.again.daemon = True
        self.again.start()


@contextlib.contextmanager
def stop_signals_raise() -> Iterator[None]:
    """SIGINT raises KeyboardInterrupt and SIGTERM raises Terminated inside the block (main thread
    only; one swallowed in a C callback is raised again, ``_SwallowedStop``); the previous
    handlers come back after it."""
    previous = {signal.SIGINT: signal.signal(signal.SIGINT, signal.default_int_handler),
                signal.SIGTERM: signal.signal(signal.SIGTERM, _raise_terminated)}
    swallowed = _SwallowedStop(sys.unraisablehook)
    sys.unraisablehook = swallowed.hook
    try:
        yield
    except Exception:
        if swallowed.stop is None:
            raise
        raise swallowed.stop() from None
    finally:
        if swallowed.again is not None:
            swallowed.again.cancel()
        sys.unraisablehook = swallowed.previous
        for number, handler in previous.items():
            signal.signal(number, handler)


def exit_status(stop: BaseException) -> int:
    """The exit status of a command ended by ``stop`` (one of ``STOPPED``): 130 or 143."""
    number = signal.SIGTERM if isinstance(stop, Terminated) else signal.SIGINT
    return SHELL_SIGNAL_BASE + number


def init_rclpy(**kwargs) -> None:
    """``rclpy.init(**kwargs)`` without rclpy's signal handlers (see above)."""
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    rclpy.init(signal_handler_options=SignalHandlerOptions.NO, **kwargs)
