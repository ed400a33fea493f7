"""``taem report``: from a recording of a known (synthetic) flight, real PNGs of the right size and
a summary whose every number is the one the messages carry or follows from them by hand."""

import json

import numpy as np
import pytest
from PIL import Image

from taem_guidance.cli.main import main as taem
from taem_guidance.recording.mcap_io import RecordingWriter
from taem_guidance.recording.ground_track import GROUND_TRACK_FIGSIZE_IN
from taem_guidance.recording.air_figure import ATMOSPHERE_FIGSIZE_IN
from taem_guidance.recording.report import FIGURE_DPI, PROFILE_FIGSIZE_IN, TIMELINE_FIGSIZE_IN
from taem_sim.constants import M_TO_FT, RAD_TO_DEG
from test_recording import encoder, topic_info

STATE, COMMAND = "taem_msgs/msg/VehicleState", "taem_msgs/msg/AlphaCommand"
PLAN, SUMMARY = "taem_msgs/msg/GuidancePlan", "taem_msgs/msg/FlightSummary"
DIAGNOSTICS = "diagnostic_msgs/msg/DiagnosticArray"
FOOTPRINT = "geometry_msgs/msg/PolygonStamped"
START_S = 50.0          # sim time at TAEM start: report times are relative to it
FLIGHT_TIME_S = 199.0
MAX_LD, OPTIMAL, CVQEG = 1, 0, 3
PLANS = [(8.0, 0, 0.4), (60.0, 1, 0.1), (120.0, 0, 0.25)]   # (t, status, solve time)


def stamp(t_s: float) -> dict:
    ns = round((START_S + t_s) * 1e9)
    return {"sec": ns // 10**9, "nanosec": ns % 10**9}


def header(t_s: float) -> dict:
    return {"stamp": stamp(t_s), "frame_id": "taem"}


def law_at(t_s: float) -> int:
    return MAX_LD if t_s < 10 else OPTIMAL if t_s < 150 else CVQEG


def guidance_level_at(t_s: float) -> int:
    """The guidance's diagnostic level: WARN (1) from 100 to 130 s, ERROR (2) from 130 to 135 s."""
    return 1 if 100 <= t_s < 130 else 2 if 130 <= t_s < 135 else 0


def diagnostics(t_s: float) -> dict:
    level = guidance_level_at(t_s)
    message = ["flying plan 2", "flying the max-L/D fallback (plan 2 dropped)", "state stale"][level]
    return {"header": header(t_s), "status": [
        {"level": level, "name": "guidance_node: guidance", "message": message, "hardware_id": "taem",
         "values": [{"key": "active plan", "value": "2"}]}]}


def write_synthetic_flight(path, with_summary=True, with_states=True) -> None:
    encode = {name: encoder(name) for name in (STATE, COMMAND, PLAN, SUMMARY, DIAGNOSTICS, FOOTPRINT)}
    with RecordingWriter(path) as writer:
        channels = {name: writer.add_topic(topic_info(topic, name)) for topic, name in (
            ("/taem/state", STATE), ("/taem/alpha_command", COMMAND), ("/taem/plan", PLAN),
            ("/taem/flight_summary", SUMMARY), ("/diagnostics", DIAGNOSTICS), ("/taem/footprint", FOOTPRINT))}

        def write(name: str, t_s: float, message: dict) -> None:
            ns = round((START_S + t_s) * 1e9)
            writer.write(channels[name], encode[name](message), ns, ns)

        for step in range(int(FLIGHT_TIME_S * 2) + 1):
            t = step * 0.5
            if with_states and step % 2 == 0:
                fraction = t / FLIGHT_TIME_S
                write(STATE, t, {"header": header(t), "velocity": 457.2 - 297.2 * fraction,
                                 "flight_path_angle": -0.13 + 0.03 * fraction, "altitude": 21336.0 - 18336.0 * fraction,
                                 "downrange": 150000.0 * fraction, "energy_height": 32000.0 - 27576.0 * fraction,
                                 "mach": 1.5 - 1.1 * fraction, "dynamic_pressure": 7000.0 - 900.0 * fraction,
                                 "alpha": 0.1 + 0.02 * np.sin(t / 20.0), "time_since_start": t,
                                 "crossrange": -2000.0 * fraction**2, "heading": -0.2 * fraction, "bank": 0.1})
            if step % 2 == 0 or guidance_level_at(t) != guidance_level_at(t - 0.5):  # 1 Hz and on change
                write(DIAGNOSTICS, t, diagnostics(t))
            if t < FLIGHT_TIME_S:
                write(COMMAND, t, {"header": header(t), "alpha": 0.1, "source": law_at(t), "plan_id": 0,
                                   "state_stamp": stamp(t)})
        write(FOOTPRINT, 8.0, {"header": header(7.0), "polygon": {"points": [
            {"x": 0.0, "y": 0.0, "z": 0.0}, {"x": 160000.0, "y": -20000.0, "z": 0.0},
            {"x": 160000.0, "y": 20000.0, "z": 0.0}]}})
        for plan_id, (t, status, solve) in enumerate(PLANS, start=1):
            write(PLAN, t, {"header": header(t), "plan_id": plan_id, "status": status, "message": "",
                            "state_stamp": stamp(t - 1), "anchor_stamp": stamp(t - 1 + 2.0 * solve),
                            "energy_nodes": [4424.0, 32000.0],
                            "alpha_deviation_nodes": [0.0, 0.0], "predicted_range": 151000.0,
                            "predicted_final_velocity": 164.0, "predicted_final_altitude": 3048.0,
                            "predicted_final_flight_path_angle": -0.1, "predicted_flight_time": 200.0,
                            "solve_time": solve, "iterations": 10})
        if with_summary:
            write(SUMMARY, FLIGHT_TIME_S, {
                "header": header(FLIGHT_TIME_S), "end_reason": 0, "range": 150000.0, "flight_time": FLIGHT_TIME_S,
                "final_velocity": 160.0, "final_altitude": 3000.0, "final_flight_path_angle": -0.1,
                "final_energy_height": 4424.12, "final_crossrange": -2000.0, "final_heading": -0.2,
                "target_velocity": 164.2872, "target_altitude": 3048.0,
                "target_energy_height": 4424.12, "steps": 3980, "command_timeouts": 3})


def run_report(tmp_path, capsys, **flight) -> dict:
    path = tmp_path / "flight.mcap"
    write_synthetic_flight(path, **flight)
    out = tmp_path / "report"
    assert taem(["report", str(path), "--out", str(out)]) == 0
    printed = capsys.readouterr().out.split()
    assert printed == [str(out / name) for name in ("energy_profiles.png", "time_histories.png",
                                                    "guidance_timeline.png", "diagnostics.png",
                                                    "atmosphere.png", "ground_track.png", "foxglove_views.png",
                                                    "summary.json",
                                                    "summary.md")]
    return json.loads((out / "summary.json").read_text())


def test_figures_are_real_images_of_the_right_size(tmp_path, capsys):
    run_report(tmp_path, capsys)
    for name, figsize in (("energy_profiles.png", PROFILE_FIGSIZE_IN), ("time_histories.png", PROFILE_FIGSIZE_IN),
                          ("guidance_timeline.png", TIMELINE_FIGSIZE_IN), ("atmosphere.png", ATMOSPHERE_FIGSIZE_IN),
                          ("ground_track.png", GROUND_TRACK_FIGSIZE_IN)):
        with Image.open(tmp_path / "report" / name) as image:
            assert image.format == "PNG"
            assert image.size == (round(figsize[0] * FIGURE_DPI), round(figsize[1] * FIGURE_DPI))
            pixels = np.asarray(image.convert("L"), dtype=float)
        # Mostly white paper with drawn lines and text: not blank, not a solid fill.
        assert 0.5 < (pixels > 250).mean() < 0.99 and pixels.min() < 50
    with Image.open(tmp_path / "report" / "diagnostics.png") as image:  # one row: OK, WARN, ERROR spans
        colors = {tuple(c) for c in np.asarray(image.convert("RGB")).reshape(-1, 3)[::7]}
    assert {(44, 160, 44), (255, 127, 14), (214, 39, 40)} <= colors  # tab:green, tab:orange, tab:red


def test_summary_numbers_come_from_the_messages(tmp_path, capsys):
    summary = run_report(tmp_path, capsys)
    assert summary["end_state_from"] == "FlightSummary" and summary["end_reason"] == "INTERFACE_ENERGY"
    assert summary["range"] == {"ft": pytest.approx(150000.0 * M_TO_FT), "m": pytest.approx(150000.0)}
    assert summary["flight_time_s"] == FLIGHT_TIME_S
    assert summary["final"]["velocity_fps"] == pytest.approx(160.0 * M_TO_FT)
    assert summary["final"]["velocity_mps"] == pytest.approx(160.0)
    assert summary["final"]["flight_path_angle_deg"] == pytest.approx(-0.1 * RAD_TO_DEG)
    assert summary["final"]["crossrange_m"] == pytest.approx(-2000.0)
    assert summary["final"]["heading_deg"] == pytest.approx(-0.2 * RAD_TO_DEG)
    assert summary["target"]["altitude_m"] == pytest.approx(3048.0)
    assert summary["final_minus_target"]["velocity_mps"] == pytest.approx(160.0 - 164.2872)
    assert summary["final_minus_target"]["altitude_ft"] == pytest.approx(-48.0 * M_TO_FT)
    assert summary["states"] == 200 and summary["footprints"] == 1
    assert summary["plans"] == {"count": 3, "replans": 2, "by_status": {"CONVERGED": 2, "ITERATION_LIMIT": 1}}
    assert summary["solve_time_s"] == {"min": 0.1, "median": 0.25, "max": 0.4}
    # Each plan flew twice its solve time after its state (sim time): 0.2, 0.5 and 0.8 s.
    assert summary["plan_latency_s"] == {"median": pytest.approx(0.5), "max": pytest.approx(0.8)}
    # Each command holds until the next; the last (t = 198.5 s) until the flight ends at 199 s.
    assert summary["time_on_law_s"] == {"MAX_LD": pytest.approx(10.0), "OPTIMAL_PLAN": pytest.approx(140.0),
                                        "CVQEG": pytest.approx(49.0)}
    assert summary["commands"] == {"count": 398, "by_source": {"MAX_LD": 20, "OPTIMAL_PLAN": 280, "CVQEG": 98}}
    assert (summary["steps"], summary["command_timeouts"]) == (3980, 3)
    markdown = (tmp_path / "report" / "summary.md").read_text()
    assert "Range: **492,126.0 ft** (150,000.0 m)" in markdown and "3 (2 replans)" in markdown
    assert "Plan latency (sim time from a plan's state to its first command): median 0.50 s, max 0.80 s" in markdown
    # Each diagnostic status holds until the next; the last until the flight ends.
    assert summary["diagnostics"] == {"guidance_node: guidance": {
        "worst": "ERROR",
        "seconds_at_level": {"OK": pytest.approx(164.0), "WARN": pytest.approx(30.0), "ERROR": pytest.approx(5.0)},
        "problems": [{"time_s": pytest.approx(100.0), "level": "WARN",
                      "message": "flying the max-L/D fallback (plan 2 dropped)"},
                     {"time_s": pytest.approx(130.0), "level": "ERROR", "message": "state stale"}]}}
    assert "| guidance_node: guidance | ERROR | OK 164.0 s, WARN 30.0 s, ERROR 5.0 s | 100.0 s WARN" in markdown


def test_without_a_flight_summary_the_last_state_ends_the_flight(tmp_path, capsys):
    summary = run_report(tmp_path, capsys, with_summary=False)
    assert summary["end_state_from"].startswith("last VehicleState")
    assert summary["end_reason"] is None and summary["target"] is None and summary["steps"] is None
    assert summary["range"]["m"] == pytest.approx(150000.0)
    assert summary["final"]["velocity_fps"] == pytest.approx(160.0 * M_TO_FT)
    assert summary["flight_time_s"] == FLIGHT_TIME_S
    assert summary["time_on_law_s"]["CVQEG"] == pytest.approx(49.0)


def test_report_bad_input_exits_2(tmp_path, capsys):
    path = tmp_path / "no_states.mcap"
    write_synthetic_flight(path, with_states=False)
    assert taem(["report", str(path), "--out", str(tmp_path / "report")]) == 2
    err = capsys.readouterr().err
    assert "no taem_msgs/msg/VehicleState messages" in err and err.count("\n") == 1
    not_a_directory = tmp_path / "file.txt"
    not_a_directory.write_text("")
    assert taem(["report", str(path), "--out", str(not_a_directory)]) == 2
    assert "is not a directory" in capsys.readouterr().err
