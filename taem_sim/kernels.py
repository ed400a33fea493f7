"""numba's compiles made visible: which kernels a process compiles, rather than loads from its cache.

numba compiles a kernel at its first call, or loads it from ``__pycache__`` when a cached build
of the same source exists. ``make build`` compiles every kernel once (``tools/compile_kernels.py``),
so a node normally starts in a second or two; after a source change without ``make build`` the
first call compiles again, and a cold guidance node spends about a minute there. ``CompileReport``
says so as it happens: one line when a kernel starts compiling, one with the total at the end.
No ROS here: the nodes pass their logger's ``info``.
"""

import time
from collections.abc import Callable
from types import TracebackType

from numba.core import event

COMPILE_EVENT = "numba:compile"
# Every line of a report starts so: ``taem fly`` shows the lines a node logs with it while it waits
# for the node's configure (``taem_guidance.ros.lifecycle_client``).
REPORT_PREFIX = "numba: "


class CompileReport(event.Listener):
    """A context manager that reports, through ``say``, every kernel compiled inside it.

    Only the kernels called from the code inside are reported (numba compiles their callees
    within the same event); a kernel loaded from the cache raises no event and costs no line.
    """

    def __init__(self, say: Callable[[str], None]) -> None:
        self._say = say
        self._depth = 0
        self._started_s = 0.0
        self.kernels: list[str] = []  # the outermost kernels compiled, in order

    def on_start(self, ev: event.Event) -> None:
        if self._depth == 0:
            function = ev.data["dispatcher"].py_func
            name = f"{function.__module__}.{function.__qualname__}"
            if not self.kernels:
                self._say(f"{REPORT_PREFIX}compiling the kernels that have no cached build (about a minute for "
                          "all of them; `make build` compiles them once per source change)")
            self._say(f"{REPORT_PREFIX}compiling {name}")
            self.kernels.append(name)
        self._depth += 1

    def on_end(self, ev: event.Event) -> None:
        self._depth -= 1

    def __enter__(self) -> "CompileReport":
        self._started_s = time.perf_counter()
        event.register(COMPILE_EVENT, self)
        return self

    def __exit__(self, kind: type[BaseException] | None, error: BaseException | None,
                 traceback: TracebackType | None) -> None:
        event.unregister(COMPILE_EVENT, self)
        if self.kernels and kind is None:
            self._say(f"{REPORT_PREFIX}compiled {len(self.kernels)} kernels in "
                      f"{time.perf_counter() - self._started_s:.1f} s (cached for the next start)")
