"""Command latency of guidance_node seen from a third process, during solves and outside them.

sim_node flies the nominal glide paced at real time (``real_time_factor`` 1, not lockstep) and
publishes states at ``--state-rate-hz``; guidance_node answers each one and solves every
``--replan-period-s`` of sim time. This script, a third process on the same loopback domain,
receives both streams and measures for each state the answer time: from the state's publication
(the DDS source timestamp of the sim's writer) to the receipt here of the first command that
answers it (the DDS reception timestamp of this reader; both on this machine's clock), so the
path is sim -> middleware -> guidance callback -> middleware -> here.

A state is "during a solve" when it was published while a solve ran: each solve's outcome is on
/taem/guidance_status (a counter changes) with its duration, so a solve spans [status receipt -
duration, status receipt]. The outcome is collected at the guidance's next callback after the
solve ends (within one state or timer period), so a solve's true start can be up to
``START_UNCERTAINTY_S`` before that span: states published there count in neither set.

Both solve workers of guidance_node (parameter ``solve_worker``) fly in the same run, in
alternating rounds of ``--duration-s`` each, so a load change of the machine hits both: the
process (the node's default) and the thread (a solve holding the node's GIL; the baseline).
Printed: p50/p99/max of each set, and the ratio p99(during)/p99(outside), target <= 1.5.
Uses $ROS_DOMAIN_ID, or domain 91 when it is not set.
"""

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # before numpy/scipy load OpenBLAS

import argparse  # noqa: E402
import shutil  # noqa: E402
import signal  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from dataclasses import dataclass, field  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

from _common import publish  # noqa: E402

BENCH_DOMAIN_ID = "91"
START_UNCERTAINTY_S = 0.1
STARTUP_TIMEOUT_S = 300.0     # a cold numba cache compiles the flight model first
DISCOVERY_SETTLE_S = 3.5      # one participant-announcement period (as taem fly)
STOP_TIMEOUT_S = 15.0
WORKERS = ("process", "thread")
NS_PER_S = 1_000_000_000


@dataclass
class Samples:
    """Answer times (ms) of the states of one worker, during solves and outside them."""

    during_ms: list[float] = field(default_factory=list)
    outside_ms: list[float] = field(default_factory=list)
    unanswered: int = 0
    ambiguous: int = 0
    solves: int = 0


def percentiles(values_ms: list[float]) -> tuple[float, float, float]:
    array = np.asarray(values_ms)
    return float(np.percentile(array, 50)), float(np.percentile(array, 99)), float(array.max())


def stamp_ns(stamp) -> int:
    return stamp.sec * NS_PER_S + stamp.nanosec


def fly_round(worker: str, args: argparse.Namespace, environment: dict, log_dir: Path, into: Samples) -> None:
    """One round: guidance_node with ``solve_worker:=worker`` and sim_node paced at real time."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from taem_msgs.msg import AlphaCommand, GuidanceStatus, VehicleState

    from taem_guidance.ros.graph import with_depth
    from taem_sim.ros.qos import (
        COMMAND_QOS, COMMAND_TOPIC, STATE_QOS, STATE_TOPIC, STATUS_QOS, STATUS_TOPIC,
    )

    state_sent_ns: dict[int, int] = {}           # state stamp -> source timestamp
    answered_ns: dict[int, int] = {}             # state stamp -> first answer's reception timestamp
    statuses: list[tuple[int, GuidanceStatus]] = []

    def on_state(msg, info) -> None:
        state_sent_ns[stamp_ns(msg.header.stamp)] = info["source_timestamp"]

    def on_command(msg, info) -> None:
        answered_ns.setdefault(stamp_ns(msg.state_stamp), info["received_timestamp"])

    def on_status(msg, info) -> None:
        statuses.append((info["received_timestamp"], msg))

    context = rclpy.Context()
    rclpy.init(context=context, domain_id=int(environment["ROS_DOMAIN_ID"]))
    node = rclpy.create_node("latency_probe", context=context)
    deep = 100000
    node.create_subscription(VehicleState, STATE_TOPIC, on_state, with_depth(STATE_QOS, deep))
    node.create_subscription(AlphaCommand, COMMAND_TOPIC, on_command, with_depth(COMMAND_QOS, deep))
    node.create_subscription(GuidanceStatus, STATUS_TOPIC, on_status, with_depth(STATUS_QOS, deep))
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)

    def spin_for(seconds: float, until=lambda: False) -> bool:
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            if until():
                return True
            executor.spin_once(timeout_sec=0.05)
        return until()

    bin_dir = Path(sys.executable).parent
    processes = []

    def start(executable: str, *parameters: str) -> subprocess.Popen:
        log = open(log_dir / f"{executable}-{worker}.log", "ab")
        arguments = [str(bin_dir / executable), "--ros-args", *[item for p in parameters for item in ("-p", p)]]
        process = subprocess.Popen(arguments, env=environment, stdout=log, stderr=subprocess.STDOUT)
        log.close()
        processes.append(process)
        return process

    try:
        start("guidance_node", f"solve_worker:={worker}", f"replan_period_s:={args.replan_period_s}")
        if not spin_for(STARTUP_TIMEOUT_S, lambda: statuses and node.count_subscribers(STATE_TOPIC) > 0):
            raise SystemExit(f"guidance_node ({worker}) did not come up; see {log_dir}")
        spin_for(DISCOVERY_SETTLE_S)
        start("sim_node", "lockstep:=false", "real_time_factor:=1.0", f"state_rate_hz:={args.state_rate_hz}",
              "start_subscribers:=2")
        if not spin_for(STARTUP_TIMEOUT_S, lambda: state_sent_ns):
            raise SystemExit(f"sim_node ({worker}) sent no state; see {log_dir}")
        spin_for(args.duration_s)
    finally:
        for process in reversed(processes):
            process.send_signal(signal.SIGINT)
        for process in reversed(processes):
            try:
                process.wait(STOP_TIMEOUT_S)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait()
        executor.shutdown()
        node.destroy_node()
        context.try_shutdown()

    # Solve spans from the outcomes' statuses: a counter of solve outcomes changed.
    spans_ns = []
    previous = None
    for received_ns, status in statuses:
        count = status.plans_accepted + status.plans_rejected + status.solve_exceptions + status.solve_timeouts
        if previous is not None and count != previous:
            spans_ns.append((received_ns - round(status.last_solve_time * NS_PER_S), received_ns))
        previous = count
    into.solves += len(spans_ns)
    uncertainty_ns = round(START_UNCERTAINTY_S * NS_PER_S)
    for stamp, sent_ns in state_sent_ns.items():
        received_ns = answered_ns.get(stamp)
        if received_ns is None:
            into.unanswered += 1
            continue
        latency_ms = (received_ns - sent_ns) / 1e6
        if any(start_ns <= sent_ns <= end_ns for start_ns, end_ns in spans_ns):
            into.during_ms.append(latency_ms)
        elif any(start_ns - uncertainty_ns <= sent_ns < start_ns for start_ns, _ in spans_ns):
            into.ambiguous += 1
        else:
            into.outside_ms.append(latency_ms)


def table(samples: dict[str, Samples], args: argparse.Namespace) -> str:
    lines = [f"Command latency of guidance_node from a third process (state published -> command received), "
             f"sim paced at real time, {args.state_rate_hz:g} Hz states, a solve every {args.replan_period_s:g} s, "
             f"{args.rounds} x {args.duration_s:g} s per worker",
             "",
             "| solve worker | solves | states during / outside | during p50 / p99 / max | "
             "outside p50 / p99 / max | p99 during / outside |",
             "|---|---|---|---|---|---|"]
    ratios = {}
    for worker, s in samples.items():
        if not s.during_ms or not s.outside_ms:
            lines.append(f"| {worker} | {s.solves} | {len(s.during_ms)} / {len(s.outside_ms)} | n/a | n/a | n/a |")
            continue
        during, outside = percentiles(s.during_ms), percentiles(s.outside_ms)
        ratios[worker] = during[1] / outside[1]
        lines.append(f"| {worker} | {s.solves} | {len(s.during_ms)} / {len(s.outside_ms)} | "
                     + " / ".join(f"{v:.1f}" for v in during) + " ms | "
                     + " / ".join(f"{v:.1f}" for v in outside) + f" ms | {ratios[worker]:.2f} |")
    lines.append("")
    lines.append("unanswered states: " + ", ".join(f"{w} {s.unanswered}" for w, s in samples.items())
                 + f"; states in the {START_UNCERTAINTY_S:g} s before a solve's span (in neither set): "
                 + ", ".join(f"{w} {s.ambiguous}" for w, s in samples.items()))
    if "process" in ratios:
        verdict = "met" if ratios["process"] <= 1.5 else "NOT met"
        line = f"target p99(during)/p99(outside) <= 1.5 with the process worker: {verdict} ({ratios['process']:.2f})"
        if "thread" in ratios:
            line += f"; thread worker (baseline, same run): {ratios['thread']:.2f}"
        lines.append(line)
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--duration-s", type=float, default=30.0, help="wall time of each round (default 30)")
    parser.add_argument("--rounds", type=int, default=3, help="rounds per worker, alternating (default 3)")
    parser.add_argument("--replan-period-s", type=float, default=5.0, help="guidance_node's replan_period_s (default 5)")
    parser.add_argument("--state-rate-hz", type=float, default=20.0, help="sim_node's state_rate_hz (default 20)")
    parser.add_argument("--workers", nargs="+", choices=WORKERS, default=list(WORKERS))
    parser.add_argument("--out", type=Path, default=None, help="also write the table to this markdown file")
    args = parser.parse_args()
    environment = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    environment.setdefault("ROS_DOMAIN_ID", BENCH_DOMAIN_ID)
    samples = {worker: Samples() for worker in args.workers}
    logs = Path(tempfile.mkdtemp(prefix="taem-latency-"))  # kept when a round fails
    for _ in range(args.rounds):
        for worker in args.workers:
            fly_round(worker, args, environment, logs, samples[worker])
    shutil.rmtree(logs)
    publish(table(samples, args), args.out)


if __name__ == "__main__":
    main()
