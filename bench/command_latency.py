"""Command latency of guidance_node seen from a third process, during solves and outside them.

sim_node flies the nominal glide paced at real time (``real_time_factor`` 1, not lockstep) and
publishes states at ``--state-rate-hz``; guidance_node answers each one and solves every
``--replan-period-s`` of sim time. This script, a third process on the same loopback domain,
receives both streams and measures for each state the answer time: from the state's publication
(the DDS source timestamp of the sim's writer) to the receipt here of the first command that
answers it (the DDS reception timestamp of this reader; both on this machine's clock), so the
path is sim -> middleware -> guidance callback -> middleware -> here.

A state is "during a solve" when it was published between the state the solve started from and
the receipt here of the plan it made: the solve, its result's collection at the guidance's next
callback, the plan's check (its prediction from where the vehicle is then) and the plan's
publication. Each accepted plan on /taem/plan names the state it was solved from. A solve that
made no plan (rejected, failed, timed out) shows only as a changed counter on
/taem/guidance_status with its duration: the states published from ``UNPLANNED_MARGIN_S`` before
[status receipt - duration] to that receipt count in neither set. Every other answered state is
"outside".

Five solve workers of guidance_node fly in the same run, in alternating rounds of
``--duration-s`` each, so a load change of the machine hits all: the process at the lowest CPU
priority (``SCHED_IDLE``, the node's default), ``process-before`` (the same defaults, the node
of commit ``LATENCY_BASELINE_COMMIT``: before its objects were frozen out of the garbage
collector's reach at configure, ``taem_sim.ros.lifecycle``), ``process-normal`` (the solve
process at the node's own priority, the default before), the thread (a solve holding the node's
GIL), and ``process-pinned`` (at normal priority), which
partitions the cores: the solve process alone on the last CPU (guidance_node's
``solve_cpu``), this probe and the nodes it starts (which inherit its affinity, as under
``taskset``) on the others: whether what remains during solves is the node's work or a core
taken by the solve.
Printed: the counts, p50/p95/p99/max of each set, the ratios p99(during)/p99(outside) (target
<= 1.3 with the default worker, and its p99 outside solves <= 5 ms) and p95(during)/p95(outside),
with a bootstrap 90 % interval of the p99 ratio, and the machine's load average before and after.
The defaults (a solve every second of flight, three minutes per worker) put a few hundred states
in the "during" set, so that its p99 is not its maximum. Uses $ROS_DOMAIN_ID, or domain 91 when it is not set.

The live view's cost (``--workers process+recorder process+live``): the default solve worker with a
recorder_node beside it, recording every topic, without and with its live stream on
(``live:=true``) and one Foxglove client (test/foxglove_client, npm ci there first) subscribed to
every topic of it for the whole round.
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

from _baseline import baseline_tree  # noqa: E402
from _common import publish  # noqa: E402

BENCH_DOMAIN_ID = "91"
UNPLANNED_MARGIN_S = 0.2        # a solve without a plan began up to a callback and a check before its span
BOOTSTRAP_RESAMPLES = 2000
STARTUP_TIMEOUT_S = 300.0     # a cold numba cache compiles the flight model first
DISCOVERY_SETTLE_S = 3.5      # one participant-announcement period (as taem fly)
STOP_TIMEOUT_S = 15.0
NS_PER_S = 1_000_000_000
ROOT = Path(__file__).resolve().parent.parent
LIVE_CLIENT = ROOT / "test" / "foxglove_client" / "client.mjs"
LIVE_TOPICS = ("/clock", "/taem/state", "/taem/alpha_command", "/taem/plan", "/taem/guidance_status",
               "/diagnostics")
ALL_CPUS = frozenset(os.sched_getaffinity(0))
SOLVE_CPU = max(ALL_CPUS)  # process-pinned: the solve process's core, kept free of the others
LATENCY_BASELINE_COMMIT = "376eb88"  # main before gc.freeze at configure
TARGET_P99_RATIO = 1.3
TARGET_P99_OUTSIDE_MS = 5.0
# Each worker's guidance_node parameters.
WORKERS = {"process": ("solve_worker:=process",),
           "process-before": ("solve_worker:=process",),
           "process-normal": ("solve_worker:=process", "solve_priority:=normal"),
           "thread": ("solve_worker:=thread",),
           "process-pinned": ("solve_worker:=process", f"solve_cpu:={SOLVE_CPU}", "solve_priority:=normal")}
# The recorder beside the default worker: its parameters, without and with the live stream.
RECORDERS = {"process+recorder": ("live:=false",), "process+live": ("live:=true",)}
WORKERS |= {name: WORKERS["process"] for name in RECORDERS}


def pin(cpus: set[int]) -> None:
    """Every thread of this process on ``cpus`` (the processes it starts inherit them)."""
    for task in Path("/proc/self/task").iterdir():
        os.sched_setaffinity(int(task.name), cpus)


@dataclass
class Samples:
    """Answer times (ms) of the states of one worker, during solves and outside them."""

    during_ms: list[float] = field(default_factory=list)
    outside_ms: list[float] = field(default_factory=list)
    unanswered: int = 0
    ambiguous: int = 0
    solves: int = 0
    plans: int = 0


PERCENTILES = (50, 95, 99)


def percentiles(values_ms: list[float]) -> tuple[float, ...]:
    """p50, p95, p99 and the maximum (ms)."""
    array = np.asarray(values_ms)
    return (*(float(value) for value in np.percentile(array, PERCENTILES)), float(array.max()))


def p99_ratio_interval(during_ms: list[float], outside_ms: list[float]) -> tuple[float, float]:
    """A bootstrap 90 % interval of p99(during)/p99(outside) (both sets resampled)."""
    generator = np.random.default_rng(0)
    during, outside = np.asarray(during_ms), np.asarray(outside_ms)
    ratios = [np.percentile(generator.choice(during, during.size), 99)
              / np.percentile(generator.choice(outside, outside.size), 99) for _ in range(BOOTSTRAP_RESAMPLES)]
    low, high = np.percentile(ratios, [5, 95])
    return float(low), float(high)


def free_port() -> int:
    import socket

    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def load_average() -> str:
    one, five, _ = os.getloadavg()
    return f"{one:.2f} (1 min), {five:.2f} (5 min) on {os.cpu_count()} CPUs"


def stamp_ns(stamp) -> int:
    return stamp.sec * NS_PER_S + stamp.nanosec


def fly_round(worker: str, args: argparse.Namespace, environment: dict, log_dir: Path, into: Samples) -> None:
    """One round: guidance_node with ``WORKERS[worker]`` and sim_node paced at real time."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from taem_msgs.msg import AlphaCommand, GuidancePlan, GuidanceStatus, VehicleState

    from taem_guidance.ros.graph import with_depth
    from taem_sim.ros.qos import (
        COMMAND_QOS, COMMAND_TOPIC, PLAN_QOS, PLAN_TOPIC, STATE_QOS, STATE_TOPIC, STATUS_QOS, STATUS_TOPIC,
    )

    state_sent_ns: dict[int, int] = {}           # state stamp -> source timestamp
    answered_ns: dict[int, int] = {}             # state stamp -> first answer's reception timestamp
    statuses: list[tuple[int, GuidanceStatus]] = []
    plans: list[tuple[int, int]] = []            # (reception timestamp, stamp of the state solved from)

    def on_state(msg, info) -> None:
        state_sent_ns[stamp_ns(msg.header.stamp)] = info["source_timestamp"]

    def on_command(msg, info) -> None:
        answered_ns.setdefault(stamp_ns(msg.state_stamp), info["received_timestamp"])

    def on_status(msg, info) -> None:
        statuses.append((info["received_timestamp"], msg))

    def on_plan(msg, info) -> None:
        plans.append((info["received_timestamp"], stamp_ns(msg.state_stamp)))

    context = rclpy.Context()
    rclpy.init(context=context, domain_id=int(environment["ROS_DOMAIN_ID"]))
    node = rclpy.create_node("latency_probe", context=context)
    deep = 100000
    node.create_subscription(VehicleState, STATE_TOPIC, on_state, with_depth(STATE_QOS, deep))
    node.create_subscription(AlphaCommand, COMMAND_TOPIC, on_command, with_depth(COMMAND_QOS, deep))
    node.create_subscription(GuidanceStatus, STATUS_TOPIC, on_status, with_depth(STATUS_QOS, deep))
    node.create_subscription(GuidancePlan, PLAN_TOPIC, on_plan, with_depth(PLAN_QOS, deep))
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
        command, env = [str(bin_dir / executable)], environment
        if executable == "guidance_node" and worker == "process-before":
            command = [sys.executable, "-m", "taem_guidance.ros.guidance_node"]
            env = dict(environment, PYTHONPATH=str(baseline_tree(LATENCY_BASELINE_COMMIT)))
        arguments = [*command, "--ros-args", *[item for p in parameters for item in ("-p", p)]]
        process = subprocess.Popen(arguments, env=env, stdout=log, stderr=subprocess.STDOUT)
        log.close()
        processes.append(process)
        return process

    try:
        if worker == "process-pinned":
            pin(ALL_CPUS - {SOLVE_CPU})
        start("guidance_node", *WORKERS[worker], f"replan_period_s:={args.replan_period_s}")
        if worker in RECORDERS:
            port = free_port()
            start("recorder_node", f"output_path:={log_dir / f'bag-{worker}-{time.time_ns()}'}",
                  f"live_port:={port}", *RECORDERS[worker])
            if worker == "process+live":
                client = subprocess.Popen(["node", str(LIVE_CLIENT), f"ws://127.0.0.1:{port}",
                                           str(log_dir / f"client-{time.time_ns()}.jsonl"), *LIVE_TOPICS],
                                          stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
                processes.append(client)
        if not spin_for(STARTUP_TIMEOUT_S, lambda: statuses and node.count_subscribers(STATE_TOPIC) > 0):
            raise SystemExit(f"guidance_node ({worker}) did not come up; see {log_dir}")
        spin_for(DISCOVERY_SETTLE_S)
        start("sim_node", "lockstep:=false", "real_time_factor:=1.0", f"state_rate_hz:={args.state_rate_hz}",
              "start_subscribers:=2")
        if not spin_for(STARTUP_TIMEOUT_S, lambda: state_sent_ns):
            raise SystemExit(f"sim_node ({worker}) sent no state; see {log_dir}")
        spin_for(args.duration_s)
    finally:
        pin(ALL_CPUS)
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

    # A plan's span: from its solve's state to the plan's receipt here. The outcomes without a plan:
    # the status receipts where a counter of outcomes grew by more than the plans accepted.
    spans_ns = [(state_sent_ns[state], received_ns) for received_ns, state in plans if state in state_sent_ns]
    unplanned_ns = []
    previous = None
    margin_ns = round(UNPLANNED_MARGIN_S * NS_PER_S)
    for received_ns, status in statuses:
        unplanned = status.plans_rejected + status.solve_exceptions + status.solve_timeouts
        if previous is not None and unplanned != previous:
            unplanned_ns.append((received_ns - round(status.last_solve_time * NS_PER_S) - margin_ns, received_ns))
        previous = unplanned
    into.solves += len(plans) + len(unplanned_ns)
    into.plans += len(plans)
    into.ambiguous += len(plans) - len(spans_ns)  # a plan from a state sent before this probe listened
    for stamp, sent_ns in state_sent_ns.items():
        received_ns = answered_ns.get(stamp)
        if received_ns is None:
            into.unanswered += 1
            continue
        latency_ms = (received_ns - sent_ns) / 1e6
        if any(start_ns <= sent_ns <= end_ns for start_ns, end_ns in spans_ns):
            into.during_ms.append(latency_ms)
        elif any(start_ns <= sent_ns <= end_ns for start_ns, end_ns in unplanned_ns):
            into.ambiguous += 1
        else:
            into.outside_ms.append(latency_ms)


def table(samples: dict[str, Samples], args: argparse.Namespace, load_before: str, load_after: str) -> str:
    lines = [f"Command latency of guidance_node from a third process (state published -> command received), "
             f"sim paced at real time, {args.state_rate_hz:g} Hz states, a solve every {args.replan_period_s:g} s, "
             f"{args.rounds} x {args.duration_s:g} s per worker, alternating",
             "",
             f"load average before {load_before}; after {load_after}",
             "",
             "| solve worker | solves (plans) | states during / outside | during p50 / p95 / p99 / max | "
             "outside p50 / p95 / p99 / max | p95 during / outside | p99 during / outside (90 % interval) |",
             "|---|---|---|---|---|---|---|"]
    ratios = {}
    for worker, s in samples.items():
        counts = f"| {worker} | {s.solves} ({s.plans}) | {len(s.during_ms)} / {len(s.outside_ms)} |"
        if not s.during_ms or not s.outside_ms:
            lines.append(counts + " n/a | n/a | n/a | n/a |")
            continue
        during, outside = percentiles(s.during_ms), percentiles(s.outside_ms)
        ratios[worker] = during[2] / outside[2]
        low, high = p99_ratio_interval(s.during_ms, s.outside_ms)
        lines.append(counts + " " + " / ".join(f"{v:.1f}" for v in during) + " ms | "
                     + " / ".join(f"{v:.1f}" for v in outside) + f" ms | {during[1] / outside[1]:.2f} | "
                     f"{ratios[worker]:.2f} ({low:.2f}-{high:.2f}) |")
    lines.append("")
    lines.append("unanswered states: " + ", ".join(f"{w} {s.unanswered}" for w, s in samples.items())
                 + "; states about a solve without a plan, or of a plan from before this probe (in neither set): "
                 + ", ".join(f"{w} {s.ambiguous}" for w, s in samples.items()))
    if "process" in ratios:
        verdict = "met" if ratios["process"] <= TARGET_P99_RATIO else "NOT met"
        line = (f"target p99(during)/p99(outside) <= {TARGET_P99_RATIO} with the process worker: {verdict} "
                f"({ratios['process']:.2f})")
        line += "".join(f"; {worker} (same run): {ratios[worker]:.2f}" for worker in ratios if worker != "process")
        lines.append(line)
        outside_ms = percentiles(samples["process"].outside_ms)[2]
        verdict = "met" if outside_ms <= TARGET_P99_OUTSIDE_MS else "NOT met"
        line = (f"target p99 outside solves <= {TARGET_P99_OUTSIDE_MS:g} ms with the process worker: {verdict} "
                f"({outside_ms:.1f} ms)")
        line += "".join(f"; {worker} (same run): {percentiles(s.outside_ms)[2]:.1f} ms"
                        for worker, s in samples.items() if worker != "process" and s.outside_ms)
        lines.append(line)
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--duration-s", type=float, default=60.0, help="wall time of each round (default 60)")
    parser.add_argument("--rounds", type=int, default=3, help="rounds per worker, alternating (default 3)")
    parser.add_argument("--replan-period-s", type=float, default=1.0, help="guidance_node's replan_period_s "
                        "(default 1, its lower bound: the most solves per round)")
    parser.add_argument("--state-rate-hz", type=float, default=20.0, help="sim_node's state_rate_hz (default 20)")
    parser.add_argument("--workers", nargs="+", choices=WORKERS,
                        default=[worker for worker in WORKERS if worker not in RECORDERS])
    parser.add_argument("--out", type=Path, default=None, help="also write the table to this markdown file")
    args = parser.parse_args()
    environment = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    environment.setdefault("ROS_DOMAIN_ID", BENCH_DOMAIN_ID)
    samples = {worker: Samples() for worker in args.workers}
    logs = Path(tempfile.mkdtemp(prefix="taem-latency-"))  # kept when a round fails
    load_before = load_average()
    for _ in range(args.rounds):
        for worker in args.workers:
            fly_round(worker, args, environment, logs, samples[worker])
    shutil.rmtree(logs)
    publish(table(samples, args, load_before, load_average()), args.out)


if __name__ == "__main__":
    main()
