"""How every process of the stack ends on Ctrl-C and SIGTERM: the one place for it.

Both signals become exceptions in the main thread (``stop_signals_raise``): SIGINT the usual
``KeyboardInterrupt``, SIGTERM ``Terminated``. Whatever runs then unwinds through its
``finally`` blocks, in order: nodes destroyed, recordings closed, child processes stopped.
A stop that comes where native code has called back into Python (llvmlite, numba, rosidl's
message modules) is raised once that code has returned (``_Deferred``).
rclpy is initialised without its own handlers (``init_rclpy``): they shut the context down under
a spinning executor or a publishing callback, which then fails with ``ExternalShutdownException``
or "publisher's context is invalid" and a traceback.

Exit status: a ``taem`` command ended by a signal exits as a shell reports a process killed by
it, 128 + its number (``exit_status``: 130 for SIGINT, 143 for SIGTERM); a node exits 0 (asked
to stop, it stopped cleanly, which is what a launcher expects). No rclpy import at the top: the
offline ``taem`` commands use this module too.
"""

import contextlib
import importlib.util
import os
import re
import signal
import sys
from collections.abc import Iterator
from pathlib import Path
from types import FrameType


class Terminated(BaseException):
    """SIGTERM, raised in the main thread; like KeyboardInterrupt, ``except Exception`` lets it through."""


# The exception each stop signal raises; ``except STOPPED`` catches them all.
STOP_EXCEPTIONS = {signal.SIGINT: KeyboardInterrupt, signal.SIGTERM: Terminated}
STOPPED = tuple(STOP_EXCEPTIONS.values())
SHELL_SIGNAL_BASE = 128
# Where native code calls back into Python and cannot be unwound through (``_Deferred``): all of
# llvmlite; numba outside a compile (a compile, run from Python, unwinds like any Python code);
# rosidl's generated message modules (<package>/msg/_<type>.py, srv, action), whose constructors
# and setters rclpy's C converts a taken message with.
LLVMLITE, NUMBA = "llvmlite", "numba"
NUMBA_COMPILE_ENTRIES = ("_compile_for_args", "compile")
ROSIDL_MODULE = re.compile(r"[\\/](msg|srv|action)[\\/]_(?!_)\w+\.py$")


def _package_dirs(name: str) -> tuple[str, ...]:
    """The source directories of the installed package ``name``, found without importing it (each
    as found and as resolved: a frame's file name may be either); none if it is not installed."""
    spec = importlib.util.find_spec(name)
    found = (spec.submodule_search_locations or []) if spec is not None else []
    return tuple(sorted({os.path.join(d, "") for d in found}
                        | {os.path.join(Path(d).resolve(), "") for d in found}))


class _Deferred:
    """Stop signals held where native code has called back into Python, raised once it has returned.

    A stop raised in such a callback cannot unwind the C under it, as met in test_signals' `taem
    optimize` and `taem valley`:
    * LLVM's object-cache callbacks into llvmlite while numba compiles: Python reports the stop as
      unraisable and LLVM goes on without it (the stop is lost, numba fails on its half-done
      cache, or the process dies of a segfault);
    * numba's unpickling of constants inside a compiled call: the call then fails with
      "SystemError: ... returned a result with an exception set", which a solve takes for a
      failed one;
    * (test_fly) a rosidl message's constructor, which rclpy's C calls to convert a taken message:
      the conversion returns nothing and rclpy fails with "RuntimeError: Unable to convert call
      argument '0' to Python object".
    So a signal that finds llvmlite's code, numba's outside a compile, or a message module's on
    the main thread's stack is held, and raised at the first line of safe code the main thread
    runs (traced from the handler on: sending the signal again would only meet the next unsafe
    frame, since inside a compiled call the first Python run is numba's unpickler, and a solve
    would be deaf to the end). numba's compiler itself is Python
    run from Python, and a stop unwinds it: a first run is not deaf for its whole compile."""

    def __init__(self) -> None:
        self.llvmlite_dirs, self.numba_dirs = _package_dirs(LLVMLITE), _package_dirs(NUMBA)
        self.pending: int | None = None
        self.previous_trace = None

    def unsafe(self, frame: FrameType | None) -> bool:
        """Whether a stop raised in ``frame`` could meet native code that cannot unwind it."""
        in_numba = compiling = False
        while frame is not None:
            file_name = frame.f_code.co_filename
            if file_name.startswith(self.llvmlite_dirs) or ROSIDL_MODULE.search(file_name):
                return True
            if file_name.startswith(self.numba_dirs):
                in_numba = True
                compiling = compiling or frame.f_code.co_name in NUMBA_COMPILE_ENTRIES
            frame = frame.f_back
        return in_numba and not compiling

    def handle(self, number: int, frame: FrameType | None) -> None:
        if not self.unsafe(frame):
            raise STOP_EXCEPTIONS[number]()
        if self.pending is None:
            # Trace the main thread (the handler runs there) until it runs a line of safe code:
            # new frames through settrace, the frames already on the stack through f_trace.
            self.previous_trace = sys.gettrace()
            sys.settrace(self._trace)
            while frame is not None:
                frame.f_trace = self._trace
                frame = frame.f_back
        self.pending = number

    def _trace(self, frame: FrameType, event: str, arg):
        if self.pending is None:
            return None
        if event == "line" and not self.unsafe(frame):
            self.raise_pending(frame)
        return self._trace

    def raise_pending(self, frame: FrameType | None) -> None:
        """Stop tracing, and raise the held stop (if any) in ``frame``."""
        if self.pending is None:
            return
        number, self.pending = self.pending, None
        sys.settrace(self.previous_trace)
        while frame is not None:
            frame.f_trace = None
            frame = frame.f_back
        raise STOP_EXCEPTIONS[number]()


@contextlib.contextmanager
def stop_signals_raise() -> Iterator[None]:
    """SIGINT raises KeyboardInterrupt and SIGTERM raises Terminated inside the block (main thread
    only; held where native code has called back into Python, ``_Deferred``); the previous
    handlers come back after it."""
    deferred = _Deferred()
    previous = {number: signal.signal(number, deferred.handle) for number in STOP_EXCEPTIONS}
    try:
        yield
        deferred.raise_pending(sys._getframe())  # the block ended before a line of safe code ran
    finally:
        for number, handler in previous.items():
            signal.signal(number, handler)


def catches(pid: int, number: int) -> bool:
    """Whether process ``pid`` has a handler of its own for signal ``number`` (Linux /proc SigCgt):
    for a ``taem`` command, that its handlers are in and a stop now ends it as stopped."""
    try:
        status = Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return False
    mask = next(int(line.split()[1], 16) for line in status.splitlines() if line.startswith("SigCgt:"))
    return bool(mask >> (number - 1) & 1)


def exit_status(stop: BaseException) -> int:
    """The exit status of a command ended by ``stop`` (one of ``STOPPED``): 130 or 143."""
    number = next(n for n, kind in STOP_EXCEPTIONS.items() if isinstance(stop, kind))
    return SHELL_SIGNAL_BASE + number


def init_rclpy(**kwargs) -> None:
    """``rclpy.init(**kwargs)`` without rclpy's signal handlers (see above)."""
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    rclpy.init(signal_handler_options=SignalHandlerOptions.NO, **kwargs)
