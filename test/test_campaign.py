"""`taem campaign`: campaigns on real Dask clusters end to end, reruns, bad input, interrupts.

Flights are shortened (the A&L interface moved up to 60,000 ft, 5 plan nodes: ~150 s of sim time,
about a second of wall time each) so that a 20-flight campaign takes well under a minute.
"""

import json
import math
import os
import signal
import subprocess
import uuid
import time

import numpy as np
import pyarrow.parquet as pq
import pytest
import yaml

from conftest import VENV_BIN
from taem_guidance.campaign.report import FIGURE_NAMES, clopper_pearson, summarize
from taem_guidance.campaign.runner import (
    CAMPAIGN_FILE, PARTS_DIR, RESULTS_FILE, ROW_SCHEMA, UNREPEATABLE_COLUMNS, CampaignSettings, ResultWriter,
    read_results, write_campaign_files,
)
from taem_guidance.campaign.spec import DispersionSpec
from taem_guidance.cli.main import main

pytestmark = pytest.mark.campaign  # Dask clusters and campaigns: not in `make test-fast`

SHORT_SPEC = {
    "case": {"final_altitude_ft": 60000.0},
    "initial_velocity_offset_fps": {"distribution": "normal", "three_sigma": 30.0, "truncate_at_sigma": 3.0},
    "tailwind_fps": {"distribution": "normal", "three_sigma": 60.0, "truncate_at_sigma": 3.0},
    "wind_noise_sigma_fps": {"distribution": "uniform", "low": 0.0, "high": 10.0},
    "lift_scale": {"distribution": "normal", "three_sigma": 0.10},
    "drag_scale": {"distribution": "normal", "three_sigma": 0.10},
    "density_scale": {"distribution": "uniform", "low": 0.95, "high": 1.05},
    "alpha_time_constant_s": 0.2,
    "alpha_rate_limit_deg_s": {"distribution": "uniform", "low": 5.0, "high": 10.0},
}
SHORT_OPTIONS = ["--nodes", "5", "--seed", "11"]
FLIGHTS = 20
FAULT_FLIGHT = 7
TAEM = str(VENV_BIN / "taem")


def _env(mark: str = "") -> dict:
    return {**os.environ, "OPENBLAS_NUM_THREADS": "1", "TAEM_TEST_MARK": mark}


def processes_marked(mark: str) -> list[int]:
    """Pids of processes whose environment carries TAEM_TEST_MARK=mark (Dask workers inherit it)."""
    pids = []
    for entry in os.listdir("/proc"):
        try:
            environ = open(f"/proc/{entry}/environ", "rb").read().split(b"\0")
        except OSError:
            continue
        if f"TAEM_TEST_MARK={mark}".encode() in environ:
            pids.append(int(entry))
    return pids


def _run(args: list[str], timeout_s: float = 600) -> subprocess.CompletedProcess:
    return subprocess.run([TAEM, *args], capture_output=True, text=True, timeout=timeout_s, env=_env())


@pytest.fixture(scope="module")
def spec_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("spec") / "short.yaml"
    path.write_text(yaml.safe_dump(SHORT_SPEC))
    return path


@pytest.fixture(scope="module")
def campaign(spec_file, tmp_path_factory):
    """A 20-flight campaign on a 2-worker LocalCluster, flight 7 made to raise: (folder, --json output)."""
    out = tmp_path_factory.mktemp("campaign") / "c"
    result = _run(["campaign", "run", "--flights", str(FLIGHTS), "--dispersions", str(spec_file), "--out", str(out),
                   "--workers", "2", "--inject-fault-flights", str(FAULT_FLIGHT), "--json", *SHORT_OPTIONS])
    assert result.returncode == 0, result.stderr[-3000:]
    return out, json.loads(result.stdout)


@pytest.mark.slow
@pytest.mark.timeout(600)
def test_campaign_on_a_local_cluster_writes_rows_summary_and_figures(campaign):
    out, summary = campaign
    table = pq.read_table(out / RESULTS_FILE)
    assert table.schema.equals(ROW_SCHEMA)
    rows = table.to_pylist()
    assert [row["flight"] for row in rows] == list(range(FLIGHTS))
    assert not (out / PARTS_DIR).exists()
    # Two worker processes flew them.
    assert len({row["worker"] for row in rows}) == 2
    fault = rows[FAULT_FLIGHT]
    assert fault["end_reason"] == "EXCEPTION" and not fault["success"]
    assert "InjectedFlightFault" in fault["error"] and fault["range_ft"] is None
    others = [row for row in rows if row["flight"] != FAULT_FLIGHT]
    assert all(row["success"] and row["end_reason"] == "INTERFACE_ENERGY" and row["error"] == "" for row in others)
    for row in others:
        assert row["gain_pct"] == pytest.approx(100 * (row["range_ft"] / row["max_ld_range_ft"] - 1))
        assert 100_000 < row["range_ft"] < 250_000
        assert row["plans_accepted"] >= 1 and row["solves"] >= row["plans_accepted"]
        on_laws = sum(row[name] for name in ("time_on_optimal_plan_s", "time_on_max_ld_s", "time_on_cdpqeg_s",
                                             "time_on_cvqeg_s", "time_on_trained_s"))
        assert on_laws == pytest.approx(row["flight_time_s"], abs=1e-6)
        assert row["final_velocity_error_fps"] == pytest.approx(row["final_velocity_fps"] - 539.0)
        assert row["final_altitude_error_ft"] == pytest.approx(row["final_altitude_ft"] - 60000.0)
        assert math.isfinite(row["final_flight_path_angle_rate_deg_s"])  # the hand-over's (taem_sim.handover)
        # Every flight has its PERFECT KNOWLEDGE reference (the default), on the same truth: in state
        # mode on this short glide both pay for the interface altitude (max L/D does not meet it).
        assert row["perfect_knowledge_status"] == "CONVERGED"
        assert row["perfect_knowledge_gain_pct"] == pytest.approx(
            100 * (row["perfect_knowledge_range_ft"] / row["max_ld_range_ft"] - 1))
        if abs(row["final_altitude_error_ft"]) < 500.0:  # the same problem solved: the same range, about
            assert abs(row["perfect_knowledge_gain_pct"] - row["gain_pct"]) < 3.0
        if row["perfect_knowledge_gain_pct"] > 0:
            assert row["gain_share_of_perfect"] == pytest.approx(row["gain_pct"] / row["perfect_knowledge_gain_pct"])
        else:  # no gain to share
            assert math.isnan(row["gain_share_of_perfect"])
    # What the guidance learnt, against the truth: closer to it than the nominal model is.
    for name in ("lift_scale", "drag_scale", "density_scale"):
        for row in others:
            assert row[f"{name}_estimate_error"] == pytest.approx(row[f"{name}_estimate"] - row[name])
        learnt = np.median([abs(row[f"{name}_estimate_error"]) for row in others])
        assert learnt < np.median([abs(row[name] - 1.0) for row in others]), name
    assert all(math.isfinite(row["tailwind_estimate_error_fps"]) for row in others)
    # The dispersions drawn vary from flight to flight and are recorded.
    assert len({row["lift_scale"] for row in rows}) == FLIGHTS
    assert all(row["alpha_time_constant_s"] == 0.2 for row in rows)

    assert summary["flights"] == FLIGHTS and summary["succeeded"] == FLIGHTS - 1
    assert summary["success_rate"] == pytest.approx((FLIGHTS - 1) / FLIGHTS)
    assert summary["success_rate_ci95"] == pytest.approx(list(clopper_pearson(FLIGHTS - 1, FLIGHTS)))
    assert "INTERFACE_ENERGY" in summary["success_criteria"]
    assert summary["failed_flights"] == [FAULT_FLIGHT]
    gains = sorted(row["gain_pct"] for row in others)
    assert gains[0] <= summary["gain_pct"]["p1"] <= summary["gain_pct"]["p50"] <= summary["gain_pct"]["p99"] <= gains[-1]
    assert set(summary["range_ft"]) == {"p1", "p5", "p50", "p95", "p99"}
    assert 0.5 < summary["time_on_plan_fraction"]["p5"] <= summary["time_on_plan_fraction"]["p50"] <= 1.0
    assert summary["perfect_knowledge_flights"] == FLIGHTS - 1  # not the flight that raised
    perfect = sorted(row["perfect_knowledge_gain_pct"] for row in others)
    assert perfect[0] <= summary["perfect_knowledge_gain_pct"]["p50"] <= perfect[-1]
    assert set(summary["gain_share_of_perfect"]) == {"p5", "p50"}
    within = sum(abs(row["final_altitude_error_ft"]) <= 500 and abs(row["final_velocity_error_fps"]) <= 30
                 for row in others)
    assert summary["within_interface_window"]["flights"] == within
    assert summary["within_interface_window"]["share"] == pytest.approx(within / (FLIGHTS - 1))
    assert summary["wall_time_s"] > 0 and summary["results"] == str(out / RESULTS_FILE)
    assert json.loads((out / "summary.json").read_text()) == summary
    markdown = (out / "summary.md").read_text()
    assert f"success: {FLIGHTS - 1} (95.00 %)" in markdown and "Clopper-Pearson" in markdown
    assert "share of the perfect-knowledge gain" in markdown and "PERFECT KNOWLEDGE gain" in markdown
    assert [os.path.basename(path) for path in summary["figures"]] == list(FIGURE_NAMES)
    for path in summary["figures"]:
        data = open(path, "rb").read()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000, path
    saved = json.loads((out / CAMPAIGN_FILE).read_text())
    assert saved["settings"]["seed"] == 11 and saved["settings"]["guidance_parameters"] == {"node_count": 5}


@pytest.mark.slow
@pytest.mark.timeout(300)
def test_rerun_reflies_a_flight_to_the_same_range(campaign):
    out, _ = campaign
    recorded = pq.read_table(out / RESULTS_FILE).to_pylist()[3]
    result = _run(["campaign", "rerun", str(out), "--flight", "3", "--json"])
    assert result.returncode == 0, result.stderr
    row = json.loads(result.stdout)
    assert row["agrees"] and abs(row["range_difference_ft"]) <= 1.0
    assert row["range_ft"] == pytest.approx(recorded["range_ft"], abs=1.0)
    assert {key: row[key] for key in ("lift_scale", "tailwind_fps", "wind_noise_seed", "plans_accepted")} == \
           {key: recorded[key] for key in ("lift_scale", "tailwind_fps", "wind_noise_seed", "plans_accepted")}
    # The flight that raised raises again, with the same reason.
    result = _run(["campaign", "rerun", str(out), "--flight", str(FAULT_FLIGHT)])
    assert result.returncode == 0 and "agrees with the campaign" in result.stdout, result.stdout
    result = _run(["campaign", "rerun", str(out), "--flight", str(FLIGHTS)])
    assert result.returncode == 2 and result.stderr.count("\n") == 1 and "--flight must be in 0 .. 19" in result.stderr


@pytest.mark.slow
@pytest.mark.timeout(300)
def test_campaign_on_a_separate_scheduler_and_worker_gives_the_same_flights(campaign, spec_file, tmp_path):
    """A scheduler and a worker started as their own processes on 127.0.0.1; the same flights fly the same."""
    scheduler_file = tmp_path / "scheduler.json"
    processes = [subprocess.Popen([str(VENV_BIN / "dask"), "scheduler", "--host", "127.0.0.1", "--port", "0",
                                   "--no-dashboard", "--scheduler-file", str(scheduler_file)],
                                  env=_env(), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    try:
        deadline = time.monotonic() + 120
        while not scheduler_file.exists() and time.monotonic() < deadline:
            time.sleep(0.2)
        address = json.loads(scheduler_file.read_text())["address"]
        assert address.startswith("tcp://127.0.0.1:")
        processes.append(subprocess.Popen([str(VENV_BIN / "dask"), "worker", address, "--nthreads", "1",
                                           "--nworkers", "1", "--host", "127.0.0.1", "--no-dashboard"],
                                          env=_env(), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        out = tmp_path / "remote"
        result = _run(["campaign", "run", "--flights", "4", "--dispersions", str(spec_file), "--out", str(out),
                       "--scheduler", address, "--json", *SHORT_OPTIONS], timeout_s=240)
        assert result.returncode == 0, result.stderr[-3000:]
    finally:
        for process in reversed(processes):
            process.send_signal(signal.SIGINT)
        for process in reversed(processes):
            try:
                process.wait(30)
            except subprocess.TimeoutExpired:
                process.kill()
    remote = pq.read_table(out / RESULTS_FILE).to_pylist()
    local = pq.read_table(campaign[0] / RESULTS_FILE).to_pylist()[:4]
    assert [row["worker"] for row in remote] == [remote[0]["worker"]] * 4  # the one external worker
    assert remote[0]["worker"] not in {row["worker"] for row in local}
    for mine, theirs in zip(remote, local):
        assert mine["range_ft"] == pytest.approx(theirs["range_ft"], abs=1.0)
        assert mine["lift_scale"] == theirs["lift_scale"]


def _main_error(capsys, argv) -> str:
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1, err
    return err


@pytest.mark.parametrize("content, named", [
    ("lift_scael: 1.0\n", "lift_scael: unknown key"),
    ("drag_scale: {distribution: normal, three_sigma: ten}\n", "drag_scale.three_sigma: must be a number"),
    ("density_scale: {distribution: normal, three_sigma: -0.05}\n", "density_scale.three_sigma: must be >= 0"),
    ("lift_scale: {distribution: uniform, low: -1.0, high: 1.0}\n", "lift_scale: the distribution reaches -1"),
])
def test_bad_dispersion_file_is_refused_with_one_line_before_anything_runs(capsys, tmp_path, content, named):
    bad = tmp_path / "bad.yaml"
    bad.write_text(content)
    out = tmp_path / "out"
    err = _main_error(capsys, ["campaign", "run", "--flights", "3", "--dispersions", str(bad), "--out", str(out)])
    assert err.startswith(f"taem campaign: error: --dispersions {bad}: {named}"), err
    assert not out.exists()


@pytest.mark.parametrize("options, named", [
    (["--flights", "0"], "--flights must be an integer >= 1"),
    (["--flights", "2", "--seed", "-3"], "--seed must be an integer >= 0"),
    (["--flights", "2", "--plan-latency-s", "-1"], "--plan-latency-s must be a finite number >= 0"),
    (["--flights", "2", "--nodes", "1"], "--nodes 1 is not allowed: it must be in [2, 65] (guidance_node parameter node_count)"),
    (["--flights", "2", "--interface-mode", "altitude"], "argument --interface-mode: invalid choice"),
    (["--flights", "2", "--tracking-frequency-rad-s", "-1"], "--tracking-frequency-rad-s -1 is not allowed: it must be in [0, 2] rad/s"),
    (["--flights", "2", "--scheduler", "localhost"], "--scheduler must be a Dask scheduler address"),
    (["--flights", "2", "--workers", "0"], "--workers must be at least 1"),
    (["--flights", "2", "--reference-sample", "-1"], "--reference-sample must be an integer >= 0"),
])
def test_bad_options_are_refused_with_one_line(capsys, tmp_path, spec_file, options, named):
    out = tmp_path / "out"
    err = _main_error(capsys, ["campaign", "run", "--dispersions", str(spec_file), "--out", str(out), *options])
    assert named in err
    assert not out.exists()


def test_rerun_of_a_folder_that_is_no_campaign_is_refused(capsys, tmp_path):
    err = _main_error(capsys, ["campaign", "rerun", str(tmp_path), "--flight", "0"])
    assert "campaign.json: cannot be read" in err


@pytest.mark.slow
@pytest.mark.timeout(300)
def test_ctrl_c_stops_the_campaign_and_keeps_every_finished_flight(spec_file, tmp_path):
    out = tmp_path / "interrupted"
    mark = uuid.uuid4().hex
    process = subprocess.Popen([TAEM, "campaign", "run", "--flights", "500", "--dispersions", str(spec_file),
                                "--out", str(out), "--workers", "2", "--json", *SHORT_OPTIONS],
                               env=_env(mark), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 240
        # The first part file: rows are on disk (written every 10 s of a running campaign).
        while not list((out / PARTS_DIR).glob("part-*.parquet")) and time.monotonic() < deadline:
            assert process.poll() is None, process.communicate()[1][-3000:]
            time.sleep(0.5)
        process.send_signal(signal.SIGINT)
        stdout, stderr = process.communicate(timeout=120)
    finally:
        if process.poll() is None:
            process.kill()
    assert process.returncode == 130, stderr[-3000:]
    summary = json.loads(stdout)
    rows = pq.read_table(out / RESULTS_FILE).to_pylist()
    assert summary["interrupted"] and 1 <= summary["flights"] == len(rows) < 500
    assert len({row["flight"] for row in rows}) == len(rows)
    assert all(row["success"] for row in rows)
    assert "interrupted:" in stderr
    # The LocalCluster's worker processes are gone with it.
    deadline = time.monotonic() + 30
    while processes_marked(mark) and time.monotonic() < deadline:
        time.sleep(0.5)
    assert processes_marked(mark) == []


def test_a_campaign_stopped_before_its_first_flight_ended_leaves_an_empty_readable_table(tmp_path):
    """ResultWriter.finish with no row (Ctrl-C before the first flight ended), then once more."""
    writer = ResultWriter(tmp_path)
    path = writer.finish()
    assert path == tmp_path / RESULTS_FILE and not (tmp_path / PARTS_DIR).exists()
    table = read_results(tmp_path)
    assert table.num_rows == 0 and table.schema.equals(ROW_SCHEMA)
    summary = summarize(table, None, 4, True)
    assert summary["flights"] == 0 and summary["success_rate"] is None and summary["flights_per_minute"] is None
    assert summary["within_interface_window"]["share"] is None
    # Joining again (e.g. `taem campaign report` after a kill) keeps what is there and adds the new parts.
    writer = ResultWriter(tmp_path)
    writer.add({"flight": 2, "success": False, "end_reason": "EXCEPTION", "error": "x"})
    writer.finish()
    assert ResultWriter(tmp_path).finish() == path
    assert read_results(tmp_path)["flight"].to_pylist() == [2]


@pytest.mark.timeout(120)
def test_report_writes_the_summary_and_figures_of_an_interrupted_campaign_again(spec_file, tmp_path, capsys):
    """A campaign killed before any row was joined: `taem campaign report` joins the parts and reports."""
    out = tmp_path / "killed"
    spec = DispersionSpec.load(spec_file)
    settings = CampaignSettings(flights=5, seed=11)
    out.mkdir()
    write_campaign_files(out, spec, settings)
    ResultWriter(out).flush()  # the part folder of a campaign killed (-9) before its first flight ended
    assert main(["campaign", "report", str(out), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["flights"] == 0 and summary["flights_requested"] == 5 and summary["interrupted"]
    assert summary["wall_time_s"] is None and not (out / PARTS_DIR).exists()
    assert [os.path.basename(path) for path in summary["figures"]] == list(FIGURE_NAMES)
    assert all(os.path.getsize(path) > 1000 for path in summary["figures"])
    assert json.loads((out / "summary.json").read_text()) == summary
    assert "0 of 5 requested (interrupted)" in (out / "summary.md").read_text()


def test_guidance_options_become_the_campaign_s_guidance_parameters(spec_file, tmp_path):
    """The options are guidance_node's own (``guidance.PARAMETERS``), in the same units as `taem fly`'s."""
    from taem_guidance.cli.campaign import _settings
    from taem_guidance.cli.main import build_parser

    args = build_parser().parse_args(["campaign", "run", "--flights", "2", "--dispersions", str(spec_file), "--out",
                                      str(tmp_path / "out"), "--interface-mode", "energy",
                                      "--tracking-frequency-rad-s", "0", "--interface-gamma-deg", "-20",
                                      "--interface-gamma-window-deg", "5", "--nodes", "9"])
    parameters = _settings(args).guidance_parameters
    assert parameters.pop("interface_mode") == "energy" and parameters.pop("node_count") == 9
    assert parameters == pytest.approx({"tracking_frequency_rad_s": 0.0,
                                        "interface_flight_path_angle_rad": math.radians(-20.0),
                                        "interface_flight_path_angle_tolerance_rad": math.radians(5.0)})


# Resume: flights cut short (60 s of sim time, max L/D alone: a few hundredths of a second each),
# so that part files (one every FLUSH_ROWS rows) come fast enough to kill the campaign between them.
RESUME_OPTIONS = ["--controller", "max_ld", "--max-flight-time-s", "60", "--reference-sample", "0", "--seed", "5"]
RESUME_FLIGHTS = 200


def _repeatable(rows: list[dict]) -> list[dict]:
    """The rows less their wall-clock columns, NaN as a string (NaN equals nothing, not even itself)."""
    return [{key: "NaN" if isinstance(value, float) and math.isnan(value) else value for key, value in row.items()
             if key not in UNREPEATABLE_COLUMNS} for row in rows]


@pytest.mark.slow
@pytest.mark.campaign
@pytest.mark.timeout(600)
def test_a_campaign_killed_mid_write_resumes_to_the_rows_of_an_uninterrupted_one(spec_file, tmp_path):
    from taem_guidance.campaign.runner import FLUSH_ROWS, fly_flight, load_campaign

    out = tmp_path / "killed"
    mark = uuid.uuid4().hex
    process = subprocess.Popen([TAEM, "campaign", "run", "--flights", str(RESUME_FLIGHTS), "--dispersions",
                                str(spec_file), "--out", str(out), "--workers", "2", "--json", *RESUME_OPTIONS],
                               env=_env(mark), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                               start_new_session=True)
    try:
        deadline = time.monotonic() + 240
        while not list((out / PARTS_DIR).glob("part-*.parquet")) and time.monotonic() < deadline:
            assert process.poll() is None, process.communicate()[1][-3000:]
            time.sleep(0.05)
        os.killpg(process.pid, signal.SIGKILL)  # the campaign and its cluster, with no chance to clean up
        process.wait(timeout=30)
    finally:
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGKILL)
    for pid in processes_marked(mark):  # a worker the kill did not reach (it is in its own session)
        os.kill(pid, signal.SIGKILL)
    assert not (out / RESULTS_FILE).exists()
    kept = read_results(out).num_rows
    assert FLUSH_ROWS <= kept < RESUME_FLIGHTS
    # A part caught mid-write: what a SIGKILL inside pq.write_table leaves. The resume drops it.
    (out / PARTS_DIR / "part-99999.tmp").write_bytes(b"PAR1 half a part")

    resumed = _run(["campaign", "run", "--resume", str(out), "--workers", "2", "--json"])
    assert resumed.returncode == 0, resumed.stderr[-3000:]
    summary = json.loads(resumed.stdout)
    assert summary["flights"] == RESUME_FLIGHTS and not summary["interrupted"]
    rows = pq.read_table(out / RESULTS_FILE).to_pylist()
    assert [row["flight"] for row in rows] == list(range(RESUME_FLIGHTS))
    assert not (out / PARTS_DIR).exists()

    spec, settings = load_campaign(out)
    uninterrupted = [fly_flight(spec, settings, flight) for flight in range(RESUME_FLIGHTS)]
    assert _repeatable(rows) == _repeatable(uninterrupted)

    again = _run(["campaign", "run", "--resume", str(out), "--json"])  # nothing left to fly
    assert again.returncode == 0, again.stderr[-3000:]
    assert _repeatable(pq.read_table(out / RESULTS_FILE).to_pylist()) == _repeatable(rows)


@pytest.mark.parametrize("options, named", [
    (["--seed", "3"], "--seed"), (["--flights", "10"], "--flights"), (["--nodes", "9"], "--nodes"),
])
def test_resume_refuses_an_option_that_would_change_the_campaign(capsys, tmp_path, options, named):
    write_campaign_files(tmp_path, DispersionSpec.from_mapping(SHORT_SPEC), CampaignSettings(flights=3))
    assert main(["campaign", "run", "--resume", str(tmp_path), *options]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and named in err and "--resume" in err


def test_resume_of_a_folder_that_is_no_campaign_is_refused(capsys, tmp_path):
    assert main(["campaign", "run", "--resume", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "campaign.json" in err


def test_run_without_its_required_options_says_which(capsys):
    assert main(["campaign", "run", "--flights", "3"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "--dispersions, --out are required" in err


def test_joining_again_after_a_kill_between_join_and_cleanup_counts_each_flight_once(tmp_path):
    writer = ResultWriter(tmp_path)
    rows = [{name: None for name in ROW_SCHEMA.names} | {"flight": i, "success": True} for i in range(3)]
    for row in rows:
        writer.add(row)
    writer.flush()
    parts = list((tmp_path / PARTS_DIR).glob("part-*.parquet"))
    kept = [path.read_bytes() for path in parts]
    writer.finish()
    for path, data in zip(parts, kept):  # the parts back, as if the kill came before their removal
        (tmp_path / PARTS_DIR).mkdir(exist_ok=True)
        path.write_bytes(data)
    assert read_results(tmp_path)["flight"].to_pylist() == [0, 1, 2]
    assert ResultWriter(tmp_path).finish() and read_results(tmp_path)["flight"].to_pylist() == [0, 1, 2]
