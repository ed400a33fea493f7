"""Start, watch and stop the stack's nodes as separate processes: what a ROS 2 launch file would do.

ros2launch is not installable from PyPI, so ``taem fly`` uses this: each node runs its installed
executable with ``--ros-args -p name:=value`` parameters, in a session of its own (so that only
the launcher decides when a node is interrupted), with its output in a log file. Every process
gets ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``.

Command-line options that become node parameters are checked before any process starts against
that node's own parameter table (``NodeOption``, ``node_parameters``): a bad value is one line
naming the option and what it allows, in the option's unit.
"""

import argparse
import math
import os
import shutil
import signal
import subprocess
import sys
import time
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path

from taem_guidance.cli import UsageError
from taem_sim.parameters import CoreUnit, ParameterSpec, ParameterValue

# How long a node may take to finish after SIGINT before it is terminated, then killed.
INTERRUPT_GRACE_S = 10.0
TERMINATE_GRACE_S = 3.0


@dataclass(frozen=True)
class NodeOption:
    """A command-line option that becomes the node parameter ``parameter``: parameter = option x
    ``sign``, converted from ``unit`` (the option's, e.g. ft/s; None: the parameter's) to SI."""

    flag: str
    parameter: str
    unit: CoreUnit | None = None
    sign: float = 1.0

    @property
    def dest(self) -> str:
        """The option's attribute in argparse's namespace."""
        return self.flag.lstrip("-").replace("-", "_")

    def parameter_value(self, value: ParameterValue) -> ParameterValue:
        if self.sign != 1.0:
            value = self.sign * value
        return value * self.unit.to_si if self.unit is not None else value

    def option_spec(self, spec: ParameterSpec) -> ParameterSpec:
        """The parameter's spec as this option sees it: its name, unit, default and bounds."""
        if self.unit is None:
            return spec.in_unit(self.flag, spec.unit, self.sign)
        return spec.in_unit(self.flag, self.unit.unit, self.sign * self.unit.to_core)

    def help(self, spec: ParameterSpec, text: str) -> str:
        """``text`` with the default the node takes when the option is not given, in the option's unit."""
        default = self.option_spec(spec).default
        shown = f"{default:.6g}" if isinstance(default, float) else str(default) or "none"
        unit = f" {self.unit.unit if self.unit else spec.unit}" if (self.unit or spec.unit) else ""
        return f"{text} (default: {shown}{unit})"


def node_parameters(args: argparse.Namespace, node: str, specs: Iterable[ParameterSpec],
                    options: Iterable[NodeOption]) -> dict[str, ParameterValue]:
    """The parameters of ``node`` set by ``options`` (those given: None is left out), each checked
    against the node's own spec; UsageError names the first bad option and what it allows."""
    by_name = {spec.name: spec for spec in specs}
    parameters = {}
    for option in options:
        value = getattr(args, option.dest)
        if value is None:
            continue
        spec = by_name[option.parameter]
        parameter = option.parameter_value(value)
        if spec.problem(parameter) is not None:
            allowed = option.option_spec(spec)
            shown = f"{value:g}" if isinstance(value, float) else str(value)
            raise UsageError(f"{option.flag} {shown} is not allowed: it must be {'in ' if allowed.closed_range and not allowed.nan_means else ''}"
                             f"{allowed.allowed} ({node} parameter {spec.name})")
        parameters[option.parameter] = spec.convert(parameter)
    return parameters


def add_node_options(group, specs: Iterable[ParameterSpec], options: Iterable[tuple[NodeOption, str]]) -> None:
    """Add each (option, help) to the argparse ``group``, typed by its parameter's spec in ``specs``
    (choices, a file or a number), its help ending with the node's default in the option's unit."""
    by_name = {spec.name: spec for spec in specs}
    for option, text in options:
        spec = by_name[option.parameter]
        if spec.choices:
            kind = {"choices": spec.choices}
        elif spec.any_text:  # a file: absolute, since the nodes need not share our working directory
            kind = {"type": lambda text: str(Path(text).resolve())}
        else:
            kind = {"type": int if spec.is_integer else float}
        group.add_argument(option.flag, **kind, help=option.help(spec, text))


def parameter_argument(name: str, value: ParameterValue) -> str:
    """``name:=value`` with the value written so that ROS's YAML parsing gives back its type."""
    if isinstance(value, tuple):
        text = "[" + ", ".join(value) + "]"
    elif isinstance(value, bool):
        text = "true" if value else "false"
    elif isinstance(value, float) and math.isnan(value):
        text = ".nan"
    elif isinstance(value, float):
        text = (".inf" if value > 0 else "-.inf") if math.isinf(value) else repr(value)
    elif isinstance(value, str):
        # Quoted: rcl cannot parse an empty value, and YAML would read some texts as other types.
        text = "'" + value.replace("'", "''") + "'"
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
