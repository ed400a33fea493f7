"""Test-side helpers for the guidance process tests: start the nodes, watch their topics, feed states.

``GuidanceProbe`` is a ROS node in the test process that records every AlphaCommand,
GuidancePlan, GuidanceStatus and FlightSummary it receives (with the topic QoS of
``taem_sim.ros.qos``), can publish VehicleState messages and set another node's parameters.
"""

import math
import signal
import subprocess
import time
from pathlib import Path

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter, parameter_value_to_python
from rclpy.parameter_client import AsyncParameterClient
from taem_msgs.msg import AlphaCommand, FlightSummary, GuidancePlan, GuidanceStatus, VehicleState

from conftest import spin_until
from taem_guidance.ros.graph import with_depth
from taem_sim.constants import ALPHA_MAX_DEG, ALPHA_MIN_DEG, DEG_TO_RAD
from taem_sim.ros.qos import (
    COMMAND_QOS, COMMAND_TOPIC, PLAN_QOS, PLAN_TOPIC, STATE_QOS, STATE_TOPIC, STATUS_QOS, STATUS_TOPIC, SUMMARY_QOS,
    SUMMARY_TOPIC,
)

PROBE_READER_DEPTH = 100000

NS_PER_S = 1_000_000_000
COMMAND_SOURCES = {AlphaCommand.SOURCE_OPTIMAL_PLAN, AlphaCommand.SOURCE_MAX_LD, AlphaCommand.SOURCE_CDPQEG,
                   AlphaCommand.SOURCE_CVQEG, AlphaCommand.SOURCE_TRAINED}


def stamp_ns(stamp) -> int:
    return stamp.sec * NS_PER_S + stamp.nanosec


def start_node(ros_env, log_dir: Path, executable: str, *parameters: str, name: str | None = None):
    """Start ``executable`` with ``-p`` ``parameters`` (``"name:=value"``), output to ``log_dir/<name>.log``."""
    name = name or executable
    args = [ros_env.bin(executable)]
    if parameters:
        args += ["--ros-args"] + [item for p in parameters for item in ("-p", p)]
    log = open(log_dir / f"{name}.log", "a")
    proc = ros_env.popen(args, stdout=log, stderr=subprocess.STDOUT)
    log.close()
    return proc


def start_guidance(ros_env, log_dir: Path, *parameters: str, name: str = "guidance_node"):
    """guidance_node with the given ``-p`` parameters."""
    return start_node(ros_env, log_dir, "guidance_node", *parameters, name=name)


def start_sim(ros_env, log_dir: Path, *parameters: str, lockstep: bool = True, name: str = "sim_node"):
    """sim_node flying one flight: lockstep, or else real time x1000 (no guidance needed).

    It stays up after the flight (its summary is latched, so a subscriber that discovers it late
    still gets it); ``stop`` it once the summary is in.
    """
    pacing = ("lockstep:=true",) if lockstep else ("real_time_factor:=1000.0",)
    return start_node(ros_env, log_dir, "sim_node", *pacing, *parameters, name=name)


def stop(proc, timeout_s: float = 10.0) -> None:
    """SIGINT, then SIGKILL if it has not ended after ``timeout_s``."""
    proc.send_signal(signal.SIGINT)
    try:
        proc.wait(timeout_s)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()


def log_text(log_dir: Path, name: str) -> str:
    path = log_dir / f"{name}.log"
    return path.read_text() if path.exists() else ""


def unsafe_commands(commands: list[AlphaCommand]) -> list[AlphaCommand]:
    """Commands that are not finite, outside [-6, 21] deg or of an unknown source."""
    low, high = ALPHA_MIN_DEG * DEG_TO_RAD, ALPHA_MAX_DEG * DEG_TO_RAD
    return [c for c in commands
            if not (math.isfinite(c.alpha) and low - 1e-12 <= c.alpha <= high + 1e-12 and c.source in COMMAND_SOURCES)]


class GuidanceProbe:
    """Records what the guidance stack publishes; publishes states; sets parameters."""

    def __init__(self, context, name: str = "guidance_probe") -> None:
        self.node = rclpy.create_node(name, context=context)
        self.commands: list[AlphaCommand] = []
        self.command_wall_s: list[float] = []
        self.plans: list[GuidancePlan] = []
        self.statuses: list[GuidanceStatus] = []
        self.summaries: list[FlightSummary] = []
        # The probe keeps everything it is sent: deep reader histories (a keep-last-10 reader
        # drops samples that arrive in a burst while the test is not spinning).
        self.node.create_subscription(AlphaCommand, COMMAND_TOPIC, self._on_command,
                                      with_depth(COMMAND_QOS, PROBE_READER_DEPTH))
        self.node.create_subscription(GuidancePlan, PLAN_TOPIC, self.plans.append, PLAN_QOS)
        self.node.create_subscription(GuidanceStatus, STATUS_TOPIC, self.statuses.append,
                                      with_depth(STATUS_QOS, PROBE_READER_DEPTH))
        self.node.create_subscription(FlightSummary, SUMMARY_TOPIC, self.summaries.append, SUMMARY_QOS)
        self.state_publisher = self.node.create_publisher(VehicleState, STATE_TOPIC, STATE_QOS)
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)
        self._parameter_clients: dict[str, AsyncParameterClient] = {}

    def _on_command(self, msg: AlphaCommand) -> None:
        self.commands.append(msg)
        self.command_wall_s.append(time.monotonic())

    def spin_until(self, predicate, timeout_s: float = 10.0):
        return spin_until(self.executor, predicate, timeout_s)

    def spin_for(self, seconds: float) -> None:
        spin_until(self.executor, lambda: False, seconds)

    def wait_for_guidance(self, timeout_s: float = 120.0) -> bool:
        """True once a node subscribes to the state and publishes commands (discovery done)."""
        return self.spin_until(lambda: self.node.count_subscribers(STATE_TOPIC) > 0
                               and self.node.count_publishers(COMMAND_TOPIC) > 0, timeout_s)

    def publish_state(self, time_s: float, velocity_mps: float, flight_path_angle_rad: float, altitude_m: float,
                      downrange_m: float = 0.0) -> int:
        """Publish a VehicleState stamped ``time_s`` of sim time; returns its stamp in ns."""
        stamp = round(time_s * NS_PER_S)
        msg = VehicleState(velocity=velocity_mps, flight_path_angle=flight_path_angle_rad, altitude=altitude_m,
                           downrange=downrange_m, time_since_start=time_s)
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp, NS_PER_S)
        self.state_publisher.publish(msg)
        return stamp

    def latest_state_time_s(self) -> float:
        """Sim time of the newest state a received command answers (-1 before any)."""
        return self.latest_state_ns() / NS_PER_S

    def latest_state_ns(self) -> int:
        return max((stamp_ns(c.state_stamp) for c in self.commands[-50:]), default=-NS_PER_S)

    def wait_for_sim_time(self, time_s: float, timeout_s: float = 120.0) -> bool:
        return self.spin_until(lambda: self.latest_state_time_s() >= time_s, timeout_s)

    def wait_for_summary(self, count: int = 1, timeout_s: float = 240.0) -> FlightSummary:
        """The ``count``-th FlightSummary received (waiting for it)."""
        assert self.spin_until(lambda: len(self.summaries) >= count, timeout_s), "no flight summary"
        return self.summaries[count - 1]

    def fly_alone(self, ros_env, log_dir: Path, *sim_parameters: str) -> FlightSummary:
        """A flight of the simulator without guidance: it flies its max-L/D backup alpha*(Mach)."""
        count = len(self.summaries) + 1
        sim = start_sim(ros_env, log_dir, *sim_parameters, lockstep=False, name="sim_alone")
        summary = self.wait_for_summary(count)
        stop(sim)
        return summary

    def answer_to_last_state(self) -> AlphaCommand:
        """The first command answering the newest state (later ones may come from the timer)."""
        return self.commands_answering(self.latest_state_ns())[0]

    def commands_answering(self, stamp: int) -> list[AlphaCommand]:
        return [c for c in self.commands if stamp_ns(c.state_stamp) == stamp]

    def latest_status(self) -> GuidanceStatus | None:
        return self.statuses[-1] if self.statuses else None

    def status_where(self, predicate, timeout_s: float = 10.0) -> GuidanceStatus | None:
        """Spin until a received status satisfies ``predicate``; that status, or None."""
        found = self.spin_until(lambda: next((s for s in reversed(self.statuses) if predicate(s)), None), timeout_s)
        return found or None

    def set_parameters(self, node_name: str, timeout_s: float = 10.0, **values):
        """Set parameters of ``node_name``; the list of SetParametersResult."""
        client = self._parameter_clients.get(node_name)
        if client is None:
            client = self._parameter_clients[node_name] = AsyncParameterClient(self.node, node_name)
            assert self.spin_until(client.services_are_ready, timeout_s), f"{node_name}'s parameter services"
        future = client.set_parameters([Parameter(name, value=value) for name, value in values.items()])
        assert self.spin_until(future.done, timeout_s), f"no answer from {node_name} setting {values}"
        return future.result().results

    def get_parameter(self, node_name: str, name: str, timeout_s: float = 10.0):
        """A parameter's value (after ``set_parameters`` on the same node)."""
        client = self._parameter_clients[node_name]
        future = client.get_parameters([name])
        assert self.spin_until(future.done, timeout_s), f"no answer from {node_name} getting {name}"
        return parameter_value_to_python(future.result().values[0])

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
