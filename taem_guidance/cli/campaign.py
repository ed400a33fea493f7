"""``taem campaign``: Monte Carlo campaigns of closed-loop glides on Dask, and reruns of one flight.

``run`` flies N glides, each with dispersions drawn from a dispersion file
(``config/dispersions.yaml`` documents the format), with the guidance node's decisions
(``GuidanceCore``) against the simulator's truth vehicle, in process, on a Dask cluster: a
LocalCluster of one worker process per core on 127.0.0.1 by default, or ``--scheduler`` for an
existing one. Results, summary and figures go to ``--out``. Ctrl-C stops it and keeps every
finished flight; ``run --resume DIR`` continues it, flying only the flights without a row (also
after a SIGKILL). ``rerun`` reflies one flight of a campaign in process to the same range.
``report`` writes a campaign's summary and figures again from its results, also after an
interrupt or a hard kill (it then joins the part files first). ``compare A B`` pairs two campaigns
on the same draws (dispersion file and seed) flight by flight: B's gain and interface errors less
A's, the flights that joined or left the interface box with McNemar's exact test, the change in
success.
"""

import argparse
import json
import math
import re
import signal
import sys
import time
from pathlib import Path

from taem_guidance.campaign.flight import CONTROLLERS, GUIDANCE_CONTROLLER
from taem_guidance.cli import UsageError, guidance_args
from taem_guidance.cli.launcher import node_parameters

_SCHEDULER_ADDRESS = re.compile(r"^tcp://[^\s:/]+:\d{1,5}$")


def add_parser(subparsers) -> None:
    parser = subparsers.add_parser("campaign", help="Monte Carlo dispersion campaigns of closed-loop glides on Dask",
                                   description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    commands = parser.add_subparsers(dest="campaign_command", required=True,
                                     metavar="{run,rerun,report,compare}")

    run_parser = commands.add_parser("run", help="fly N dispersed closed-loop glides and report their statistics")
    run_parser.add_argument("--flights", type=int, help="number of flights N (flights 0 .. N-1); required unless "
                                                        "--resume")
    run_parser.add_argument("--dispersions", type=Path,
                            help="dispersion file (YAML; see config/dispersions.yaml); required unless --resume")
    run_parser.add_argument("--out", type=Path, help="new (or empty) folder for results and figures; required unless "
                                                     "--resume")
    run_parser.add_argument("--resume", type=Path, metavar="DIR",
                            help="continue the interrupted campaign in DIR as it was started (its dispersions, seed "
                                 "and settings): only the flights without a row fly; only --workers, --scheduler and "
                                 "--json go with it")
    run_parser.add_argument("--seed", type=int, default=0, help="campaign seed: flight i draws from (seed, i) alone")
    run_parser.add_argument("--workers", type=int, help="LocalCluster worker processes (default: one per core)")
    run_parser.add_argument("--scheduler", help="address of an existing Dask scheduler, tcp://HOST:PORT, instead of "
                                                "a LocalCluster (its workers need OPENBLAS_NUM_THREADS=1 and this "
                                                "package installed)")
    run_parser.add_argument("--plan-latency-s", default=None,
                            help="sim time between a solve's request and its plan flying, s, or 'measured' (each "
                                 "solve's wall time, as at real-time factor 1); default: fixed "
                                 "DEFAULT_PLAN_LATENCY_S (0.5 s), reproducible on any machine")
    run_parser.add_argument("--reference-sample", type=int, default=None, metavar="K",
                            help="compute the PERFECT KNOWLEDGE references (the oracle guidance: the same guidance "
                                 "knowing the truth, flown on it; and the optimum on the truth, flown open loop) for "
                                 "flights 0 .. K-1 only (default: every flight)")
    run_parser.add_argument("--no-open-loop-reference", dest="open_loop_reference", action="store_false",
                            help="compute the oracle guidance alone, not the open-loop optimum (its solve on the "
                                 "truth costs several seconds a flight)")
    run_parser.add_argument("--max-flight-time-s", type=float, default=None, help="sim time limit of a flight, s")
    run_parser.add_argument("--controller", choices=CONTROLLERS, default=GUIDANCE_CONTROLLER,
                            help="what flies: the guidance (receding horizon and its --fallback law) or a fallback "
                                 "law alone, never solving (trained: the law of --trained-law); default guidance")
    guidance_args.add_guidance_options(run_parser.add_argument_group("guidance (guidance_node parameters)"))
    run_parser.add_argument("--inject-fault-flights", default="",
                            help="FAULT INJECTION FOR TESTS ONLY: comma-separated flights that raise mid-flight")
    run_parser.add_argument("--json", action="store_true", help="print the summary as one JSON object "
                                                                "(progress on stderr)")
    # What each option is when not given: --resume refuses any other option given with it.
    run_parser.set_defaults(func=run, parser_defaults={action.dest: action.default for action in run_parser._actions
                                                       if action.dest != "help"})

    rerun_parser = commands.add_parser("rerun", help="refly one flight of a campaign in process")
    rerun_parser.add_argument("dir", type=Path, help="the campaign's folder (--out of campaign run)")
    rerun_parser.add_argument("--flight", type=int, required=True, help="the flight's index")
    rerun_parser.add_argument("--json", action="store_true", help="print the flight's row as one JSON object")
    rerun_parser.set_defaults(func=rerun)

    report_parser = commands.add_parser("report", help="write a campaign's summary and figures again from its "
                                                      "results (also of an interrupted campaign)")
    report_parser.add_argument("dir", type=Path, help="the campaign's folder (--out of campaign run)")
    report_parser.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    report_parser.set_defaults(func=report)

    compare_parser = commands.add_parser("compare", help="pair two campaigns on the same draws flight by flight "
                                                        "(B against A)")
    compare_parser.add_argument("a", type=Path, help="campaign A's folder (before)")
    compare_parser.add_argument("b", type=Path, help="campaign B's folder (after), same dispersion file and seed")
    compare_parser.add_argument("--out", type=Path, help="folder for comparison.json, comparison.md and "
                                                         "comparison.png (default: B/compare-<A's name>)")
    compare_parser.add_argument("--json", action="store_true", help="print the comparison as one JSON object")
    compare_parser.set_defaults(func=compare)


def _plan_latency(text: str | None) -> float | None | str:
    """The --plan-latency-s value: a float, None for 'measured', or the default marker."""
    if text is None:
        return "default"
    if text == "measured":
        return None
    try:
        value = float(text)
    except ValueError:
        raise UsageError(f"--plan-latency-s must be a number of seconds >= 0 or 'measured', got {text!r}") from None
    if not (math.isfinite(value) and value >= 0.0):
        raise UsageError(f"--plan-latency-s must be a finite number >= 0 s or 'measured', got {text}")
    return value


def _guidance_parameters(args: argparse.Namespace) -> dict:
    """The guidance_node parameters of the options given, each checked against the node's table."""
    from taem_guidance.guidance import PARAMETERS

    return node_parameters(args, "guidance_node", PARAMETERS,
                           (option for option, _ in guidance_args.GUIDANCE_OPTIONS))


def _fault_flights(text: str) -> tuple[int, ...]:
    try:
        return tuple(int(part) for part in text.split(",") if part.strip())
    except ValueError:
        raise UsageError(f"--inject-fault-flights must be comma-separated flight indices, got {text!r}") from None


def _settings(args: argparse.Namespace):
    from taem_guidance.campaign.runner import CampaignSettings

    latency = _plan_latency(args.plan_latency_s)
    options = {"plan_latency_s": latency} if latency != "default" else {}
    if args.max_flight_time_s is not None:
        options["max_flight_time_s"] = args.max_flight_time_s
    try:
        return CampaignSettings(flights=args.flights, seed=args.seed, guidance_parameters=_guidance_parameters(args),
                                fault_flights=_fault_flights(args.inject_fault_flights), controller=args.controller,
                                reference_sample=args.reference_sample,
                                open_loop_reference=args.open_loop_reference, **options)
    except ValueError as error:
        message = str(error)
        for name, flag in (("flights", "--flights"), ("seed", "--seed"), ("max_flight_time_s", "--max-flight-time-s"),
                           ("controller", "--controller"), ("reference_sample", "--reference-sample")):
            if message.startswith(name):
                message = flag + message[len(name):]
        raise UsageError(message) from None


def _check_out(out: Path) -> None:
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise UsageError(f"--out {out} exists and is not an empty folder; each campaign gets a new one")


def _raise_interrupt(signum, frame) -> None:
    raise KeyboardInterrupt


# The options a resumed campaign takes; every other one is the campaign's own, from its folder.
_RESUME_OPTIONS = {"resume", "workers", "scheduler", "json"}


def _resumed(args: argparse.Namespace, parser_defaults: dict):
    """The spec and settings of the campaign ``--resume`` continues; UsageError for an option that
    would change it, or a folder that holds no campaign."""
    from taem_guidance.campaign.runner import code_change, load_campaign

    given = sorted(f"--{name.replace('_', '-')}" for name, value in vars(args).items()
                   if name in parser_defaults and name not in _RESUME_OPTIONS and value != parser_defaults[name])
    if given:
        raise UsageError(f"--resume continues the campaign as it was started: {', '.join(given)} cannot go with it "
                         f"(allowed: --workers, --scheduler, --json)")
    try:
        resumed = load_campaign(args.resume)
    except ValueError as error:
        raise UsageError(f"--resume {error}") from None
    change = code_change(args.resume)
    if change is not None:
        print(f"warning: {change}", file=sys.stderr)
    return resumed


def run(args: argparse.Namespace) -> int:
    from taem_guidance.campaign.spec import DispersionSpec

    if args.resume is not None:
        spec, settings = _resumed(args, args.parser_defaults)
        out_dir = args.resume
    else:
        missing = [flag for flag, value in (("--flights", args.flights), ("--dispersions", args.dispersions),
                                            ("--out", args.out)) if value is None]
        if missing:
            raise UsageError(f"{', '.join(missing)} {'is' if len(missing) == 1 else 'are'} required (or --resume DIR)")
        try:
            spec = DispersionSpec.load(args.dispersions)
        except ValueError as error:
            raise UsageError(f"--dispersions {error}") from None
        settings = _settings(args)
        out_dir = args.out
    if args.workers is not None and args.workers < 1:
        raise UsageError(f"--workers must be at least 1, got {args.workers}")
    if args.scheduler is not None and not _SCHEDULER_ADDRESS.match(args.scheduler):
        raise UsageError(f"--scheduler must be a Dask scheduler address tcp://HOST:PORT, got {args.scheduler!r}")
    if args.scheduler is not None and args.workers is not None:
        raise UsageError("--workers is for the LocalCluster; an existing cluster (--scheduler) has its own workers")
    if args.resume is None:
        _check_out(args.out)

    # Imported once the arguments are good: Dask, pyarrow and matplotlib take a while.
    from tqdm import tqdm

    from taem_guidance.campaign.runner import flights_done, run_campaign

    out = out_dir.resolve()
    earlier_wall_time_s = _recorded_wall_time_s(out) if args.resume is not None else 0.0
    stream = sys.stderr if args.json else sys.stdout
    interactive = stream.isatty()
    bar = tqdm(total=settings.flights, initial=len(flights_done(out)) if args.resume is not None else 0,
               unit="flight", file=stream, dynamic_ncols=interactive,
               mininterval=0.5 if interactive else 10.0, desc="flights", smoothing=0.1)
    failed = 0

    def progress(row: dict) -> None:
        nonlocal failed
        failed += not row["success"]
        bar.set_postfix(failed=failed, refresh=False)
        bar.update(1)

    previous = signal.signal(signal.SIGTERM, _raise_interrupt)
    started = time.monotonic()
    try:
        outcome = run_campaign(spec, settings, out, scheduler=args.scheduler, workers=args.workers,
                               progress=progress, resume=args.resume is not None)
    except OSError as error:
        raise UsageError(f"--scheduler {args.scheduler}: cannot connect ({error})") from None
    finally:
        bar.close()
        signal.signal(signal.SIGTERM, previous)
    summary = _write_report(out, spec, settings, earlier_wall_time_s + time.monotonic() - started,
                            outcome.interrupted)
    _print_summary(out, summary, args.json)
    if outcome.interrupted:
        print(f"interrupted: {outcome.flights_before + outcome.flights_done} of {settings.flights} flights finished "
              f"and kept in {outcome.results}; `taem campaign run --resume {out}` continues it", file=sys.stderr)
        return 130
    return 0


def _recorded_wall_time_s(out: Path) -> float:
    """The wall time the campaign in ``out`` had spent before (its last summary's), 0 if unknown."""
    try:
        return float(json.loads((out / "summary.json").read_text()).get("wall_time_s") or 0.0)
    except (OSError, ValueError):
        return 0.0


def _write_report(out: Path, spec, settings, wall_time_s: float | None, interrupted: bool) -> dict:
    """summary.json (with the paths of the results and figures), summary.md and the figures of ``out``."""
    from taem_guidance.campaign.report import write_report
    from taem_guidance.campaign.runner import RESULTS_FILE, read_results

    summary, figures = write_report(read_results(out), spec, out, wall_time_s, settings.flights, interrupted)
    summary = {**summary, "results": str(out / RESULTS_FILE), "summary_json": str(out / "summary.json"),
               "summary_md": str(out / "summary.md"), "figures": [str(path) for path in figures]}
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    return summary


def _print_summary(out: Path, summary: dict, as_json: bool) -> None:
    if as_json:
        print(json.dumps(summary))
    else:
        print((out / "summary.md").read_text())
        print(f"results  {summary['results']}")
        print("figures  " + "\n         ".join(summary["figures"]))


def report(args: argparse.Namespace) -> int:
    from taem_guidance.campaign.runner import PARTS_DIR, ResultWriter, load_campaign, read_results

    out = args.dir.resolve()
    try:
        spec, settings = load_campaign(out)
    except ValueError as error:
        raise UsageError(str(error)) from None
    if (out / PARTS_DIR).exists():  # a campaign killed before it could join its rows: join them now
        ResultWriter(out).finish()
    try:
        before = json.loads((out / "summary.json").read_text())
    except (OSError, ValueError):
        before = {}  # killed before its first summary: the wall time is unknown
    interrupted = before.get("interrupted", read_results(out).num_rows < settings.flights)
    _print_summary(out, _write_report(out, spec, settings, before.get("wall_time_s"), interrupted), args.json)
    return 0


def compare(args: argparse.Namespace) -> int:
    from taem_guidance.campaign.compare import write_comparison

    for name, folder in (("A", args.a), ("B", args.b)):
        if not folder.is_dir():
            raise UsageError(f"campaign {name}: {folder} is not a folder")
    out = args.out if args.out is not None else args.b / f"compare-{args.a.resolve().name}"
    try:
        summary, paths = write_comparison(args.a.resolve(), args.b.resolve(), out.resolve())
    except ValueError as error:
        raise UsageError(str(error)) from None
    if args.json:
        print(json.dumps(summary))
    else:
        print((out / "comparison.md").read_text())
        print("written  " + "\n         ".join(str(path) for path in paths))
    return 0


# A rerun must land within this of the recorded range (the campaign's reproducibility contract).
RERUN_TOLERANCE_FT = 1.0


def rerun(args: argparse.Namespace) -> int:
    from taem_guidance.campaign.runner import campaign_flight, flight_row, fly_flight

    try:
        spec, settings, _ = campaign_flight(args.dir, args.flight)
        recorded = flight_row(args.dir, args.flight)
    except ValueError as error:
        raise UsageError(str(error)) from None
    row = fly_flight(spec, settings, args.flight)
    before, now = recorded["range_ft"], row["range_ft"]
    difference = None if before is None or now is None else now - before
    agrees = ((difference is not None and abs(difference) <= RERUN_TOLERANCE_FT)
              or (before is None and now is None and row["error"] == recorded["error"]))
    result = {**row, "recorded_range_ft": before, "range_difference_ft": difference, "agrees": agrees}
    if args.json:
        print(json.dumps(result))
    else:
        print(f"flight {args.flight}: {row['end_reason']}" + (f" ({row['error']})" if row["error"] else ""))
        if now is not None:
            print(f"range          {now:12,.1f} ft (recorded {before:,.1f} ft, difference {difference:+.3f} ft)")
            print(f"vs max-L/D     {row['gain_pct']:+11.2f} %  (max-L/D, same truth: {row['max_ld_range_ft']:,.0f} ft)")
            print(f"plans          accepted {row['plans_accepted']}, rejected {row['plans_rejected']}, dropped "
                  f"{row['plans_dropped']}; time on plan {100 * row['time_on_plan_fraction']:.1f} %")
        print("agrees with the campaign" if agrees else
              f"DIFFERS from the campaign (tolerance {RERUN_TOLERANCE_FT:g} ft)")
    return 0 if agrees else 1
