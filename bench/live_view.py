"""What the live view costs a lockstep flight: `taem fly` with the live stream off, and on with one
Foxglove client subscribed to every recorded topic, in alternating rounds of the same run.

Each flight is the short lockstep glide of the tests (interface moved up to 60,000 ft, energy mode)
unless ``--full`` (the nominal glide). Measured per flight: the wall time from the simulator's
activation (the line `taem fly` prints) to the exit of `taem fly` (the flight, the report and the
max-L/D reference, the same work in both), the range, and every command of the recording. Printed:
the median and each round's times, their ratios (on / off, target <= 1.10), and what the client
received against what the recording holds.

A lockstep flight is not bit-reproducible from run to run: a plan starts flying after its solve's
wall time times the lockstep's speed-up, which the machine's load moves (test_campaign_vs_fly). So
the commands are compared where no solve has answered yet, the fallback law's commands before the
first plan, which must be the same to the bit, and the ranges with the stream on are set beside
the spread of those with it off.
"""

import argparse
import json
import os
import socket
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from _common import publish

ROOT = Path(__file__).resolve().parent.parent
CLIENT = ROOT / "test" / "foxglove_client" / "client.mjs"
SHORT = ["--hf-ft", "60000", "--interface-mode", "energy"]
TOPICS = ("/clock", "/taem/state", "/taem/alpha_command", "/taem/plan", "/taem/guidance_status",
          "/taem/flight_summary", "/diagnostics")
SIM_ACTIVATED = "/sim_node       activate"
BENCH_DOMAIN_ID = "92"


def free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def recorded(mcap: Path) -> tuple[dict[str, int], list[tuple[float, int]]]:
    """Message counts by topic and the (alpha, source) of every command, read by mcap_ros2."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    counts: dict[str, int] = {}
    commands = []
    with open(mcap, "rb") as stream:
        for _, channel, _, message in make_reader(stream, decoder_factories=[DecoderFactory()]).iter_decoded_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            if channel.topic == "/taem/alpha_command":
                stamp = message.state_stamp.sec * 1_000_000_000 + message.state_stamp.nanosec
                commands.append((stamp, message.alpha, message.source, message.plan_id))
    return counts, commands


def before_first_plan(commands: list[tuple[int, float, int, int]]) -> dict[int, tuple[float, int]]:
    """State stamp -> (alpha, source) of each state's first answer, up to the first command made
    from a plan (plan_id 0: no plan yet). (How many answers a state gets depends on timing too.)"""
    answers: dict[int, tuple[float, int]] = {}
    for stamp, alpha, source, plan_id in commands:
        if plan_id:
            break
        answers.setdefault(stamp, (alpha, source))
    return answers


def fly(live: bool, flight_args: list[str], out: Path, environment: dict) -> dict:
    """One `taem fly`; with ``live`` a client is connected for the whole flight."""
    command = [str(Path(sys.executable).parent / "taem"), "fly", "--json", "--out", str(out), *flight_args]
    client = None
    if live:
        port = free_port()
        command += ["--live", "--live-port", str(port)]
        client = subprocess.Popen(["node", str(CLIENT), f"ws://127.0.0.1:{port}", str(out.with_suffix(".jsonl")),
                                   *TOPICS], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    process = subprocess.Popen(command, env=environment, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    activated = None
    for line in process.stderr:
        if activated is None and SIM_ACTIVATED in line:
            activated = time.monotonic()
    stdout = process.stdout.read()
    process.wait()
    ended = time.monotonic()
    if process.returncode != 0 or activated is None:
        raise SystemExit(f"taem fly failed (exit {process.returncode}); logs in {out / 'logs'}")
    summary = json.loads(stdout)
    counts, commands = recorded(Path(summary["mcap"]))
    result = {"seconds": ended - activated, "range_ft": summary["range_ft"], "commands": commands, "counts": counts}
    if client is not None:
        client.wait(60)
        lines = out.with_suffix(".jsonl").read_text().splitlines()
        result["received"] = json.loads(lines[-1])["counts"]
    return result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--rounds", type=int, default=5, help="flights with the stream off and on, alternating "
                        "(default 5 of each)")
    parser.add_argument("--full", action="store_true", help="the nominal glide instead of the short one")
    parser.add_argument("--out", type=Path, default=None, help="also write the table to this markdown file")
    args = parser.parse_args()
    if args.rounds < 1:
        parser.error(f"--rounds must be >= 1, got {args.rounds}")
    environment = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    environment.setdefault("ROS_DOMAIN_ID", BENCH_DOMAIN_ID)
    flight_args = [] if args.full else SHORT
    flights: dict[bool, list[dict]] = {False: [], True: []}
    with tempfile.TemporaryDirectory(prefix="taem-live-bench-") as scratch:
        for round_index in range(args.rounds):
            for live in (False, True):
                out = Path(scratch) / f"{'on' if live else 'off'}-{round_index}"
                flights[live].append(fly(live, flight_args, out, environment))
    off, on = (statistics.median(f["seconds"] for f in flights[live]) for live in (False, True))
    paired = [f_on["seconds"] / f_off["seconds"] for f_off, f_on in zip(flights[False], flights[True])]
    answers = [before_first_plan(f["commands"]) for f in flights[False] + flights[True]]
    common = set.intersection(*(set(a) for a in answers))
    same = all(a[stamp] == answers[0][stamp] for a in answers for stamp in common)
    ranges = {live: [f["range_ft"] for f in flights[live]] for live in (False, True)}
    whole = all(f["received"] == {t: f["counts"][t] for t in f["received"]} and
                set(f["received"]) == set(TOPICS) & set(f["counts"]) for f in flights[True])
    lines = [
        f"Lockstep `taem fly` ({'nominal glide' if args.full else 'short glide: ' + ' '.join(SHORT)}), "
        f"live stream off and on (one Foxglove client on every topic), {args.rounds} alternating rounds; "
        "wall time from the simulator's activation to the end of `taem fly`.",
        "",
        "| live stream | median (s) | each round (s) |",
        "|---|---|---|",
        *(f"| {'on, 1 client' if live else 'off'} | {statistics.median(f['seconds'] for f in flights[live]):.2f} | "
          f"{', '.join(format(f['seconds'], '.2f') for f in flights[live])} |" for live in (False, True)),
        "",
        f"Ratio on / off of the medians: **{on / off:.3f}**; median of the rounds' paired ratios: "
        f"**{statistics.median(paired):.3f}** ({', '.join(format(r, '.3f') for r in paired)}; target <= 1.10).",
        f"The answers to the {len(common)} states that every flight answered before its first plan the same to "
        f"the bit in all {2 * args.rounds} flights: **{same}**. Range (ft) with the stream off "
        f"{min(ranges[False]):,.1f} - {max(ranges[False]):,.1f}, on {min(ranges[True]):,.1f} - {max(ranges[True]):,.1f}.",
        f"The client received every recorded message of its topics in every flight: **{whole}** "
        f"({', '.join(f'{t} {n}' for t, n in sorted(flights[True][0]['received'].items()))}).",
        "",
    ]
    publish("\n".join(lines), args.out)


if __name__ == "__main__":
    main()
