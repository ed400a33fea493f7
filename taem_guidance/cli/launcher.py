"""Start, watch and stop the stack's nodes as separate processes: what a ROS 2 launch file would do.

ros2launch is not installable from PyPI, so ``taem fly`` uses this: each node runs its installed
executable with ``--ros-args -p name:=value`` parameters, in a session of its own (so that only
the launcher decides when a node is interrupted), with its output in a log file. Every process
gets ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``.
"""

import math
import os
import shutil
import signal
import subprocess
import sys
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

ParameterValue = bool | int | float | str

# How long a node may take to finish after SIGINT before it is terminated, then killed.
INTERRUPT_GRACE_S = 10.0
TERMINATE_GRACE_S = 3.0


def parameter_argument(name: str, value: ParameterValue) -> str:
    """``name:=value`` with the value written so that ROS's YAML parsing gives back its type."""
    if isinstance(value, bool):
        text = "true" if value else "false"
    elif isinstance(value, float) and math.isnan(value):
        text = ".nan"
    elif isinstance(value, float):
        text = (".inf" if value > 0 else "-.inf") if math.isinf(value) else repr(value)
    else:
        text = str(value)
    return f"{name}:={text}"


def executable_path(name: str) -> str:
    """The node executable beside this interpreter (the venv), else the one on PATH."""
    beside = Path(sys.executable).parent / name
    if beside.exists():
        return str(beside)
    found = shutil.which(name)
    if found is None:
        raise FileNotFoundError(f"executable {name!r} not found beside {sys.executable} or on PATH; run `make build`")
    return found


def ros_environment(base: Mapping[str, str] | None = None) -> dict[str, str]:
    """The environment of every process the launcher starts: discovery limited to this machine,
    and one OpenBLAS thread unless asked otherwise (its spinning threads slow the solver and the
    other nodes on a small machine; see bench/optimizer_speed.py)."""
    environment = dict(os.environ if base is None else base)
    environment["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    environment.setdefault("OPENBLAS_NUM_THREADS", "1")
    return environment


@dataclass
class NodeProcess:
    """One node: its executable, parameters and, once started, its process and log file."""

    executable: str
    parameters: dict[str, ParameterValue]
    log_path: Path
    process: subprocess.Popen | None = field(default=None, init=False)

    def command(self) -> list[str]:
        arguments = [executable_path(self.executable), "--ros-args"]
        for name, value in self.parameters.items():
            arguments += ["-p", parameter_argument(name, value)]
        return arguments

    def start(self, environment: Mapping[str, str]) -> None:
        self.log_path.parent.mkdir(parents=True, exist_ok=True)
        with open(self.log_path, "wb") as log:
            self.process = subprocess.Popen(self.command(), env=dict(environment), stdout=log,
                                            stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                            start_new_session=True)

    @property
    def running(self) -> bool:
        return self.process is not None and self.process.poll() is None

    @property
    def returncode(self) -> int | None:
        return None if self.process is None else self.process.poll()

    def interrupt(self) -> None:
        if self.running:
            self.process.send_signal(signal.SIGINT)

    def wait(self, timeout_s: float) -> bool:
        """Wait for the process to end; True when it did."""
        if self.process is None:
            return True
        try:
            self.process.wait(timeout=timeout_s)
            return True
        except subprocess.TimeoutExpired:
            return False

    def stop(self) -> int | None:
        """SIGINT, then SIGTERM, then SIGKILL, each after its grace period; returns the exit status."""
        if self.process is None:
            return None
        self.interrupt()
        if not self.wait(INTERRUPT_GRACE_S):
            self.process.terminate()
            if not self.wait(TERMINATE_GRACE_S):
                self.process.kill()
                self.process.wait()
        return self.process.returncode

    def log_tail(self, lines: int = 15) -> str:
        try:
            return "\n".join(self.log_path.read_text(errors="replace").splitlines()[-lines:])
        except OSError:
            return ""


def stop_all(nodes: list[NodeProcess]) -> None:
    """Interrupt every node at once, then wait for (or force) each one's end."""
    for node in nodes:
        node.interrupt()
    deadline = time.monotonic() + INTERRUPT_GRACE_S
    for node in nodes:
        if not node.wait(max(0.0, deadline - time.monotonic())):
            node.stop()
