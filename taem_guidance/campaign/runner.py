"""A Monte Carlo campaign: flights drawn from a dispersion spec, flown on Dask, one row each.

``fly_flight`` is one flight as a row of ``ROW_SCHEMA`` (it never raises: an exception is a row
with its reason). ``run_campaign`` sends flights 0 .. N-1 to a Dask cluster (a ``LocalCluster``
of one single-threaded worker process per core on 127.0.0.1, or an existing scheduler), writes
finished rows to Parquet part files as they arrive (so an interrupt or a crash keeps them), and
on the way out (end, Ctrl-C, SIGTERM) joins them into ``flights.parquet``, sorted by flight.
``resume=True`` continues an interrupted campaign in its folder: it flies only the flights that
have no row yet, with the folder's own spec and settings, so the rows equal an uninterrupted run's.
A part is written under a temporary name and renamed whole, so a SIGKILL mid-write leaves a
``.tmp`` file that a resume drops (its flights are flown again), never half a part.

A campaign folder holds ``campaign.json`` (seed, flight count, loop and guidance settings, the
dispersion spec: everything ``rerun_flight`` needs; and the code that flew it, ``code_version``),
``dispersions.yaml`` (the spec as flown),
``flights.parquet``, and what ``campaign.report`` adds (summary and figures).
"""

import json
import math
import os
import subprocess
import time
import warnings
from collections.abc import Callable, Iterable, Mapping
from dataclasses import asdict, dataclass, field, replace
from functools import cache
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq
import yaml

from taem_guidance.campaign.flight import (
    GUIDANCE_CONTROLLER, FlightResult, LoopSettings, PlanLatency, estimate_errors, final_errors, fly_closed_loop,
    max_ld_range_ft, solve_time_stats,
)
from taem_guidance.campaign.reference import oracle_guidance, perfect_knowledge
from taem_guidance.campaign.spec import QUANTITY_KEYS, DispersionSpec, FlightDraw, parsed_file
from taem_guidance.guidance import PARAMETER_DEFAULTS, CommandSource, GuidanceCore, GuidanceSettings
from taem_guidance.prediction.banked import Target, wrapped_rad
from taem_sim.constants import FT_TO_M, RAD_TO_DEG
from taem_sim.truth import EndReason, TruthVehicle

CAMPAIGN_FILE = "campaign.json"
SPEC_FILE = "dispersions.yaml"
RESULTS_FILE = "flights.parquet"
PARTS_DIR = "flights.parts"
CAMPAIGN_FORMAT = 1
# Rows are written in part files of at most this many rows, or this often: an interrupt loses none.
FLUSH_ROWS = 50
FLUSH_PERIOD_S = 10.0
# The end reason of a flight that raised (the others are taem_sim.truth.EndReason names).
EXCEPTION_END = "EXCEPTION"
SUCCESS_CRITERIA = ("the flight reached the A&L-interface energy height (end reason INTERFACE_ENERGY): no ground "
                    "contact, no time limit, no exception")


class InjectedFlightFault(RuntimeError):
    """Raised mid-flight in the flights of ``CampaignSettings.fault_flights`` (tests only)."""


_TIME_ON_COLUMNS = {source.name: f"time_on_{source.name.lower()}_s" for source in CommandSource}
ROW_SCHEMA = pa.schema(
    [("flight", pa.int64())]
    + [(key, pa.float64()) for key in QUANTITY_KEYS]
    + [("wind_noise_seed", pa.int64()), ("atmosphere", pa.string()),
       ("initial_velocity_fps", pa.float64()), ("initial_altitude_ft", pa.float64()),
       ("initial_flight_path_angle_deg", pa.float64()),
       ("success", pa.bool_()), ("end_reason", pa.string()), ("error", pa.string()),
       ("range_ft", pa.float64()), ("max_ld_range_ft", pa.float64()), ("gain_pct", pa.float64()),
       ("flight_time_s", pa.float64()),
       ("final_velocity_fps", pa.float64()), ("final_altitude_ft", pa.float64()),
       ("final_flight_path_angle_deg", pa.float64()),
       ("final_velocity_error_fps", pa.float64()), ("final_altitude_error_ft", pa.float64()),
       ("final_flight_path_angle_error_deg", pa.float64()),
       ("final_flight_path_angle_rate_deg_s", pa.float64()),   # the hand-over's (taem_sim.handover)
       # What the guidance had learnt at the end, and how far from the truth.
       ("lift_scale_estimate", pa.float64()), ("lift_scale_estimate_error", pa.float64()),
       ("drag_scale_estimate", pa.float64()), ("drag_scale_estimate_error", pa.float64()),
       ("density_scale_estimate", pa.float64()), ("density_scale_estimate_error", pa.float64()),
       ("tailwind_estimate_fps", pa.float64()), ("tailwind_estimate_error_fps", pa.float64()),
       ("wind_scatter_estimate_fps", pa.float64()),
       # PERFECT KNOWLEDGE reference (campaign.reference), not the guidance's: null outside the sample.
       ("perfect_knowledge_range_ft", pa.float64()), ("perfect_knowledge_gain_pct", pa.float64()),
       ("gain_share_of_perfect", pa.float64()), ("perfect_knowledge_status", pa.string()),
       # To a runway: the plan on the truth from TAEM start, its miss, and whether it reaches the point.
       ("perfect_knowledge_target_miss_ft", pa.float64()), ("perfect_knowledge_target_reachable", pa.bool_()),
       # PERFECT KNOWLEDGE oracle guidance (campaign.reference), on the same sample.
       ("oracle_range_ft", pa.float64()), ("oracle_gain_pct", pa.float64()), ("regret_pct", pa.float64()),
       ("gain_share_of_oracle", pa.float64()), ("oracle_end_reason", pa.string()),
       ("oracle_target_miss_ft", pa.float64()), ("oracle_target_reachable", pa.bool_()),
       # A runway target (the file's target section): the point and heading, how far the flight ended from
       # them (the miss also in the runway's axes: past the point, left of the centreline), and whether the
       # guidance said at the end that it could reach it (its last plan's miss).
       ("target_downrange_ft", pa.float64()), ("target_crossrange_ft", pa.float64()),
       ("target_heading_deg", pa.float64()), ("target_miss_ft", pa.float64()), ("target_miss_along_ft", pa.float64()),
       ("target_miss_left_ft", pa.float64()), ("heading_error_deg", pa.float64()),
       ("target_reachable", pa.bool_()), ("target_plan_miss_ft", pa.float64())]
    + [(column, pa.float64()) for column in _TIME_ON_COLUMNS.values()]
    + [("time_on_plan_fraction", pa.float64()),
       ("plans_accepted", pa.int64()), ("plans_rejected", pa.int64()), ("plans_dropped", pa.int64()),
       ("solve_failures", pa.int64()), ("solve_timeouts", pa.int64()), ("solve_exceptions", pa.int64()),
       ("solves", pa.int64()), ("solve_time_mean_s", pa.float64()), ("solve_time_median_s", pa.float64()),
       ("solve_time_max_s", pa.float64()), ("command_timeouts", pa.int64()), ("wall_time_s", pa.float64()),
       ("worker", pa.string())])
TIME_ON_COLUMNS: tuple[str, ...] = tuple(_TIME_ON_COLUMNS.values())
# The columns that measure the machine, not the flight: they differ from run to run; every other does not.
UNREPEATABLE_COLUMNS = frozenset({"wall_time_s", "worker", "solve_time_mean_s", "solve_time_median_s",
                                  "solve_time_max_s"})


@dataclass(frozen=True)
class CampaignSettings:
    """What a campaign flies: how many flights, the seed, and how each flight is flown.

    ``guidance_parameters`` are guidance_node parameter values (SI, ``guidance.PARAMETERS``
    names) over the node's defaults; the interface comes from the spec's case.
    ``reference_sample``: the perfect-knowledge references (``campaign.reference``: the oracle guidance
    when the guidance flies, and the open-loop optimum) are computed for
    flights 0 .. K-1 only (flight i's draw depends on i alone, so they are a random sample of the
    campaign); None: for every flight. ``open_loop_reference`` False: the oracle guidance alone.
    ``fault_flights``: FAULT INJECTION FOR TESTS ONLY, these flights raise ``InjectedFlightFault``.
    """

    flights: int
    seed: int = 0
    step_s: float = LoopSettings.step_s
    state_rate_hz: float = LoopSettings.state_rate_hz
    max_flight_time_s: float = LoopSettings.max_flight_time_s
    plan_latency_s: PlanLatency = LoopSettings.plan_latency_s
    check_latency_s: PlanLatency = LoopSettings.check_latency_s
    guidance_parameters: Mapping[str, object] = field(default_factory=dict)
    reference_sample: int | None = None
    open_loop_reference: bool = True
    fault_flights: tuple[int, ...] = ()
    controller: str = LoopSettings.controller

    def __post_init__(self) -> None:
        if isinstance(self.flights, bool) or not isinstance(self.flights, int) or self.flights < 1:
            raise ValueError(f"flights must be an integer >= 1, got {self.flights!r}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise ValueError(f"seed must be an integer >= 0, got {self.seed!r}")
        sample = self.reference_sample
        if sample is not None and (isinstance(sample, bool) or not isinstance(sample, int) or sample < 0):
            raise ValueError(f"reference_sample must be an integer >= 0 (flights 0 .. K-1) or None (every flight), "
                             f"got {sample!r}")
        unknown = sorted(set(self.guidance_parameters) - set(PARAMETER_DEFAULTS))
        if unknown:
            raise ValueError(f"unknown guidance parameter(s) {', '.join(unknown)}")
        self.loop_settings(DispersionSpec())  # every value checked before anything flies

    def loop_settings(self, spec: DispersionSpec) -> LoopSettings:
        """The in-process loop's settings for flights of ``spec`` (its interface is the guidance's)."""
        values = {**PARAMETER_DEFAULTS, **self.guidance_parameters,
                  "interface_velocity_mps": spec.case.final_velocity_fps * FT_TO_M,
                  "interface_altitude_m": spec.case.final_altitude_ft * FT_TO_M}
        return LoopSettings(self.step_s, self.state_rate_hz, self.max_flight_time_s, self.plan_latency_s,
                            self.check_latency_s, GuidanceSettings.from_parameters(values), self.controller)

    def has_reference(self, flight: int) -> bool:
        """Whether flight ``flight`` gets the perfect-knowledge reference."""
        return self.reference_sample is None or flight < self.reference_sample

    def to_mapping(self) -> dict:
        return {**asdict(self), "guidance_parameters": dict(self.guidance_parameters),
                "fault_flights": list(self.fault_flights)}

    @classmethod
    def from_mapping(cls, data: Mapping) -> "CampaignSettings":
        # JSON gives a tuple of latencies back as a list.
        latencies = {name: tuple(data[name]) for name in ("plan_latency_s", "check_latency_s")
                     if isinstance(data.get(name), list)}
        return cls(**{**data, "fault_flights": tuple(data.get("fault_flights", ())), **latencies})


@cache
def warm_up() -> None:
    """Compile (or load from numba's cache) every kernel of a flight, once per process."""
    settings = GuidanceSettings.from_parameters(PARAMETER_DEFAULTS)
    GuidanceCore(settings).warm_up()
    vehicle = TruthVehicle(DispersionSpec().case)
    vehicle.step()


def _nan_row(flight: int) -> dict:
    row = {name: None for name in ROW_SCHEMA.names}
    row["flight"] = flight
    return row


def fly_flight(spec: DispersionSpec, settings: CampaignSettings, flight: int) -> dict:
    """Fly flight ``flight`` of the campaign in process; its row (never raises)."""
    started = time.perf_counter()
    warm_up()
    row = _nan_row(flight)
    row["worker"] = f"{os.uname().nodename}:{os.getpid()}"
    try:
        draw = spec.draw(settings.seed, flight)
        row.update(draw.values)
        row.update(wind_noise_seed=draw.dispersions.seed, atmosphere=draw.dispersions.atmosphere.describe(),
                   initial_velocity_fps=draw.case.velocity_fps,
                   initial_altitude_ft=draw.case.altitude_ft,
                   initial_flight_path_angle_deg=draw.case.flight_path_angle_deg)
        on_state = None
        if flight in settings.fault_flights:
            def on_state(state):
                if state.time_s > 1.0:
                    raise InjectedFlightFault(f"fault injected in flight {flight} at t = {state.time_s:.1f} s")
        loop = settings.loop_settings(spec)
        if draw.target is not None:
            loop = replace(loop, guidance=replace(loop.guidance, target=draw.target))
        result = fly_closed_loop(draw.case, draw.dispersions, loop, on_state=on_state)
        max_ld_ft = max_ld_range_ft(draw.case, draw.dispersions, loop.step_s)
        final = result.final
        time_on = {_TIME_ON_COLUMNS[name]: seconds for name, seconds in result.time_on_source_s.items()}
        row.update(
            success=result.end_reason is EndReason.INTERFACE_ENERGY, end_reason=result.end_reason.name, error="",
            range_ft=result.range_ft, max_ld_range_ft=max_ld_ft, gain_pct=100.0 * (result.range_ft / max_ld_ft - 1.0),
            flight_time_s=final.time_s, final_velocity_fps=final.velocity_fps, final_altitude_ft=final.altitude_ft,
            final_flight_path_angle_deg=final.flight_path_angle_rad * RAD_TO_DEG,
            final_flight_path_angle_rate_deg_s=result.final_flight_path_angle_rate_deg_s,
            **final_errors(result, draw.case), **estimate_errors(result, draw.dispersions), **time_on,
            time_on_plan_fraction=result.time_on_source_s[CommandSource.OPTIMAL_PLAN.name] / final.time_s
            if final.time_s > 0 else math.nan,
            plans_accepted=result.plans_accepted, plans_rejected=result.plans_rejected,
            plans_dropped=result.plans_dropped, solve_failures=result.solve_failures,
            solve_timeouts=result.solve_timeouts, solve_exceptions=result.solve_exceptions,
            command_timeouts=result.command_timeouts, **solve_time_stats(result.solve_times_s))
        if draw.target is not None:
            row.update(_target_columns(draw.target, result))
        if settings.has_reference(flight) and settings.open_loop_reference:
            try:
                row.update(_reference_columns(perfect_knowledge(draw.case, draw.dispersions, loop.guidance,
                                                                loop.step_s, max_ld_ft), row))
            except Exception as error:  # noqa: BLE001 -- the reference failing is no failure of the flight
                row["perfect_knowledge_status"] = f"EXCEPTION: {type(error).__name__}: {error}"
        if settings.has_reference(flight):
            try:
                if loop.controller == GUIDANCE_CONTROLLER:  # the oracle of a law flown alone is that law
                    row.update(_oracle_columns(oracle_guidance(draw.case, draw.dispersions, loop), max_ld_ft, row,
                                               draw.target))
            except Exception as error:  # noqa: BLE001 -- as the reference above
                row["oracle_end_reason"] = f"{EXCEPTION_END}: {type(error).__name__}: {error}"
    except Exception as error:  # noqa: BLE001 -- a failed flight is a row with its reason, never the end
        row.update(success=False, end_reason=EXCEPTION_END, error=f"{type(error).__name__}: {error}")
    row["wall_time_s"] = time.perf_counter() - started
    return row


def _target_columns(target: Target, result: FlightResult) -> dict:
    """The row's runway-target columns."""
    final = result.final
    along_ft, left_ft = target.along_and_left_ft(final.range_ft, final.crossrange_ft)
    return {"target_downrange_ft": target.downrange_ft, "target_crossrange_ft": target.crossrange_ft,
            "target_heading_deg": target.heading_rad * RAD_TO_DEG,
            "target_miss_ft": target.miss_ft(final.range_ft, final.crossrange_ft),
            "target_miss_along_ft": along_ft, "target_miss_left_ft": left_ft,
            "heading_error_deg": wrapped_rad(final.heading_rad - target.heading_rad) * RAD_TO_DEG,
            "target_reachable": result.target_reachable, "target_plan_miss_ft": result.target_plan_miss_ft}


def _reference_columns(reference, row: dict) -> dict:
    """The row's PERFECT KNOWLEDGE columns; the share only for a flight that succeeded against a gain > 0."""
    gain_pct = reference.gain_pct
    share = row["gain_pct"] / gain_pct if row["success"] and math.isfinite(gain_pct) and gain_pct > 0.0 else math.nan
    return {"perfect_knowledge_range_ft": reference.range_ft, "perfect_knowledge_gain_pct": gain_pct,
            "gain_share_of_perfect": share, "perfect_knowledge_status": reference.status,
            "perfect_knowledge_target_miss_ft": reference.target_miss_ft,
            "perfect_knowledge_target_reachable": reference.target_reachable}


def _oracle_columns(oracle: FlightResult, max_ld_ft: float, row: dict, target: Target | None) -> dict:
    """The row's PERFECT KNOWLEDGE oracle columns; the regret and the share only where both the flight and
    the oracle reached the interface (the share against an oracle gain > 0); to a runway, the oracle's miss
    (where it reached the interface) and its last plan's word on the point."""
    reached = oracle.end_reason is EndReason.INTERFACE_ENERGY
    range_ft = oracle.range_ft if reached else math.nan
    gain_pct = 100.0 * (range_ft / max_ld_ft - 1.0)
    both = reached and row["success"]
    columns = {"oracle_range_ft": range_ft, "oracle_gain_pct": gain_pct, "oracle_end_reason": oracle.end_reason.name,
               "regret_pct": 100.0 * (range_ft - row["range_ft"]) / range_ft if both else math.nan,
               "gain_share_of_oracle": row["gain_pct"] / gain_pct if both and gain_pct > 0.0 else math.nan}
    if target is not None:
        columns.update(oracle_target_miss_ft=target.miss_ft(oracle.final.range_ft, oracle.final.crossrange_ft)
                       if reached else math.nan, oracle_target_reachable=oracle.target_reachable)
    return columns


def rows_table(rows: Iterable[dict]) -> pa.Table:
    return pa.Table.from_pylist(list(rows), schema=ROW_SCHEMA)


class ResultWriter:
    """Rows to Parquet part files in ``out/flights.parts`` as they come; ``finish`` joins them."""

    def __init__(self, out: Path) -> None:
        self._parts = out / PARTS_DIR
        self._parts.mkdir(parents=True, exist_ok=True)
        self._results = out / RESULTS_FILE
        self._pending: list[dict] = []
        for partial in self._parts.glob("*.tmp"):  # a part a SIGKILL caught mid-write: its flights fly again
            partial.unlink()
        self._count = len(list(self._parts.glob("part-*.parquet")))
        self._flushed_at = time.monotonic()

    def add(self, row: dict) -> None:
        self._pending.append(row)
        if len(self._pending) >= FLUSH_ROWS or time.monotonic() - self._flushed_at >= FLUSH_PERIOD_S:
            self.flush()

    def flush(self) -> None:
        if self._pending:
            path = self._parts / f"part-{self._count:05d}.parquet"
            pq.write_table(rows_table(self._pending), path.with_suffix(".tmp"))
            path.with_suffix(".tmp").rename(path)  # a part is whole or absent
            self._count += 1
            self._pending = []
        self._flushed_at = time.monotonic()

    def finish(self) -> Path:
        """Flush, join the parts into ``flights.parquet`` (sorted by flight), remove the parts.

        With no row at all (an interrupt before the first flight ended) the table is empty but
        readable. Calling it again, or on a folder whose parts are already joined, keeps every row.
        """
        self.flush()
        parts = sorted(self._parts.glob("part-*.parquet"))
        tables = [pq.read_table(path, schema=ROW_SCHEMA) for path in parts]
        if self._results.exists():
            tables.insert(0, pq.read_table(self._results, schema=ROW_SCHEMA))
        table = pa.concat_tables(tables) if tables else rows_table([])
        table = _one_row_per_flight(table.sort_by("flight"))
        pq.write_table(table, self._results.with_suffix(".tmp"))
        self._results.with_suffix(".tmp").rename(self._results)
        for path in parts:
            path.unlink()
        if self._parts.exists():
            self._parts.rmdir()
        return self._results


def _one_row_per_flight(table: pa.Table) -> pa.Table:
    """The first row of each flight: a kill between writing the joined table and removing the parts
    leaves both, and joining again must not count a flight twice."""
    flights = table["flight"].to_pylist()
    first = [i for i, flight in enumerate(flights) if i == 0 or flights[i - 1] != flight]
    return table if len(first) == len(flights) else table.take(first)


# A campaign's code when no checkout tells it (installed from a wheel, or flown before campaign.json recorded it).
UNKNOWN_CODE = {"commit": None, "modified": None}


def code_version() -> dict:
    """The code flying the flights: the git commit of the checkout this package is loaded from, and whether its
    packages' tracked files differ from it (both None outside such a checkout, e.g. installed from a wheel)."""
    root = Path(__file__).resolve().parents[2]

    def git(*args: str) -> str:
        return subprocess.run(["git", "-C", str(root), *args], capture_output=True, text=True, timeout=10,
                              check=True).stdout

    try:
        top, commit = git("rev-parse", "--show-toplevel", "HEAD").split()
        if Path(top).resolve() != root:   # an installed copy inside someone else's repository
            raise ValueError(top)
        modified = bool(git("status", "--porcelain", "--untracked-files=no", "--", "taem_guidance", "taem_sim").strip())
    except (OSError, ValueError, subprocess.SubprocessError):
        return dict(UNKNOWN_CODE)
    return {"commit": commit, "modified": modified}


def describe_code(code: dict) -> str:
    """A ``code_version``, short: the commit's first 7 digits and whether its files differed, or "unknown"."""
    if code["commit"] is None:
        return "unknown"
    return code["commit"][:7] + (" with changes" if code["modified"] else "")


def write_campaign_files(out: Path, spec: DispersionSpec, settings: CampaignSettings) -> None:
    """``campaign.json`` and ``dispersions.yaml`` in ``out``: everything a rerun needs, and the code's version."""
    (out / SPEC_FILE).write_text(yaml.safe_dump(spec.to_mapping(), sort_keys=False))
    (out / CAMPAIGN_FILE).write_text(json.dumps({"format": CAMPAIGN_FORMAT, "settings": settings.to_mapping(),
                                                 "dispersions": spec.to_mapping(), "code": code_version()},
                                                indent=2) + "\n")


def campaign_code(out: Path) -> dict:
    """``code_version`` as the campaign in ``out`` recorded it (both None for a campaign flown before it did)."""
    data = json.loads((Path(out) / CAMPAIGN_FILE).read_text())
    return data.get("code") or dict(UNKNOWN_CODE)


def code_change(out: Path) -> str | None:
    """What a resume of the campaign in ``out`` should be told: that the code now is not the code it was started
    with (another commit, or files changed since, which a recorded commit cannot tell apart); None if it is the
    same, or unknown."""
    then, now = campaign_code(out), code_version()
    if then["commit"] is None or now["commit"] is None:
        return None
    if then["commit"] == now["commit"] and not then["modified"] and not now["modified"]:
        return None
    return (f"the campaign in {out} was started with commit {describe_code(then)} and goes on with "
            f"{describe_code(now)}: its rows mix the two")


def load_campaign(out: Path) -> tuple[DispersionSpec, CampaignSettings]:
    """The spec and settings of the campaign in ``out``; ValueError says what is missing or wrong."""
    path = Path(out) / CAMPAIGN_FILE
    data = parsed_file(path, json.loads, json.JSONDecodeError, "JSON")
    if not isinstance(data, dict) or data.get("format") != CAMPAIGN_FORMAT:
        raise ValueError(f"{path}: not a campaign file of format {CAMPAIGN_FORMAT}")
    return DispersionSpec.from_mapping(data["dispersions"]), CampaignSettings.from_mapping(data["settings"])


def campaign_flight(out: Path, flight: int) -> tuple[DispersionSpec, CampaignSettings, FlightDraw]:
    """The campaign in ``out`` and its flight ``flight``'s draw; ValueError if there is no such flight.

    The kernels are warmed up before the draw, as a campaign's worker does: with a cold numba cache the
    order in which kernels compile changes their last bits (fastmath contraction), and a target drawn
    with the footprint's kernels compiled first lay 1,024 ft from the campaign's (flight 0, seed 2027)."""
    spec, settings = load_campaign(out)
    if isinstance(flight, bool) or not isinstance(flight, int) or not 0 <= flight < settings.flights:
        raise ValueError(f"--flight must be in 0 .. {settings.flights - 1} (the flights of {out}), got {flight!r}")
    warm_up()
    return spec, settings, spec.draw(settings.seed, flight)


def read_results(out: Path) -> pa.Table:
    """The results table of the campaign in ``out`` (joined, or its part files after a hard kill)."""
    path = Path(out) / RESULTS_FILE
    if path.exists():
        return pq.read_table(path, schema=ROW_SCHEMA)
    parts = sorted((Path(out) / PARTS_DIR).glob("part-*.parquet"))
    if not parts:
        raise ValueError(f"{out}: no {RESULTS_FILE} (and no part files): not a campaign folder, or no flight finished")
    return _one_row_per_flight(pa.concat_tables([pq.read_table(p, schema=ROW_SCHEMA) for p in parts]).sort_by("flight"))


def flights_done(out: Path) -> set[int]:
    """The flights of the campaign in ``out`` that have a row, joined or in part files (none: empty)."""
    tables = [pq.read_table(path, columns=["flight"]) for path in
              [Path(out) / RESULTS_FILE, *sorted((Path(out) / PARTS_DIR).glob("part-*.parquet"))] if path.exists()]
    return {flight for table in tables for flight in table["flight"].to_pylist()}


def flight_row(out: Path, flight: int) -> dict:
    """The recorded row of ``flight`` in the campaign in ``out``; ValueError if there is none."""
    table = read_results(out)
    rows = table.filter(pa.compute.equal(table["flight"], flight)).to_pylist()
    if not rows:
        raise ValueError(f"flight {flight} is not in {out / RESULTS_FILE} ({table.num_rows} flights recorded)")
    return rows[0]


@dataclass(frozen=True)
class CampaignOutcome:
    results: Path
    flights_done: int      # flown by this call
    flights_before: int    # rows the folder had already (a resumed campaign's)
    interrupted: bool
    wall_time_s: float


def run_campaign(spec: DispersionSpec, settings: CampaignSettings, out: Path, scheduler: str | None = None,
                 workers: int | None = None, progress: Callable[[dict], None] | None = None,
                 resume: bool = False) -> CampaignOutcome:
    """Fly the campaign on Dask and write ``out/flights.parquet``; KeyboardInterrupt keeps every finished row.

    ``scheduler``: address of an existing Dask scheduler (tcp://HOST:PORT); else a LocalCluster of
    ``workers`` processes (default: one per core), one thread each, on 127.0.0.1 with no dashboard.
    ``progress(row)`` is called with each finished row. ``resume``: ``out`` holds this campaign
    (``load_campaign``), and only its flights without a row are flown.
    """
    from distributed import Client, LocalCluster, as_completed

    started = time.monotonic()
    out.mkdir(parents=True, exist_ok=True)
    if not resume:
        write_campaign_files(out, spec, settings)
    writer = ResultWriter(out)  # drops a part a SIGKILL left half-written before the rows are counted
    before = flights_done(out) if resume else set()
    todo = [flight for flight in range(settings.flights) if flight not in before]
    done = 0
    interrupted = False
    cluster = None
    # LocalCluster's worker processes inherit this before they import numpy: one OpenBLAS thread
    # each (SLSQP's small algebra gains nothing from more); workers of another cluster need it set.
    os.environ["OPENBLAS_NUM_THREADS"] = "1"
    # The scheduler's HTTP server (127.0.0.1, no dashboard) takes a free port when 8787 is busy
    # (another campaign): that is no news for the user.
    warnings.filterwarnings("ignore", message="Port 8787 is already in use", category=UserWarning)
    try:
        if scheduler is None:
            cluster = LocalCluster(n_workers=workers or os.cpu_count() or 1, threads_per_worker=1, processes=True,
                                   host="127.0.0.1", dashboard_address=None, silence_logs=40)
            client = Client(cluster)
        else:
            client = Client(scheduler, timeout="30s")
        try:
            futures = client.map(fly_flight, [spec] * len(todo), [settings] * len(todo), todo, pure=False)
            flight_of = {future.key: flight for flight, future in zip(todo, futures)}
            try:
                for future in as_completed(futures):
                    try:
                        row = future.result()
                    except Exception as error:  # noqa: BLE001 -- a worker lost mid-flight: that flight's row
                        row = {**_nan_row(flight_of[future.key]), "success": False, "end_reason": EXCEPTION_END,
                               "error": f"{type(error).__name__}: {error}"}
                    writer.add(row)
                    done += 1
                    if progress is not None:
                        progress(row)
            except KeyboardInterrupt:
                interrupted = True
                client.cancel(futures)
        finally:
            client.close()
    except KeyboardInterrupt:
        interrupted = True
    finally:
        try:
            if cluster is not None:
                cluster.close()
        except KeyboardInterrupt:  # a second Ctrl-C while the workers stop: the rows are joined all the same
            interrupted = True
        results = writer.finish()
    return CampaignOutcome(results, done, len(before), interrupted, time.monotonic() - started)
