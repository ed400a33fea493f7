"""``taem report`` plots what the guidance learnt: the estimates of GuidanceStatus, with their sigmas."""

import json

import numpy as np
import pytest
from PIL import Image

from taem_guidance.cli.main import main as taem
from taem_guidance.recording.mcap_io import RecordingWriter, decoded_messages, load_recording
from taem_guidance.recording.report import ESTIMATES_FIGSIZE_IN, FIGURE_DPI, flight_data
from taem_sim.constants import M_TO_FT
from test_recording import encoder, topic_info
from test_report import START_S, STATE, header, write_synthetic_flight

STATUS = "taem_msgs/msg/GuidanceStatus"


def status(t_s: float) -> dict:
    fraction = t_s / 200.0
    return {"header": header(t_s), "active_source": 0, "active_plan_id": 1, "plan_age": 1.0,
            "last_solve_time": 0.2, "plans_accepted": 1, "plans_rejected": 0, "solve_failures": 0,
            "solve_timeouts": 0, "solve_exceptions": 0, "invalid_states": 0, "stale_states": 0, "state_stale": False,
            "last_event": "", "lift_scale": 1.0 - 0.1 * fraction, "lift_scale_sigma": 0.05 * (1 - fraction),
            "drag_scale": 1.0 + 0.1 * fraction, "drag_scale_sigma": 0.01, "density_scale": 1.08,
            "density_scale_sigma": 0.001, "tailwind": -20.0, "tailwind_sigma": 1.0, "tailwind_shear": 1e-3,
            "estimate_samples": int(10 * t_s), "plan_velocity_error": 0.5, "plan_flight_path_angle_error": float("nan"),
            # The terminal correction flies the last 20 s (NaN before, as the node publishes it).
            "terminal_offset": -0.02 if t_s >= 180.0 else float("nan"),
            "terminal_predicted_velocity": 164.0 if t_s >= 180.0 else float("nan")}


def test_estimates_are_plotted_and_the_last_ones_summarised(tmp_path, capsys):
    path = tmp_path / "flight.mcap"
    write_synthetic_flight(path)
    # A second recording with the same flight plus the guidance statuses.
    with_status = tmp_path / "with_status.mcap"
    encode = encoder(STATUS)
    with RecordingWriter(with_status) as writer:
        channel = writer.add_topic(topic_info("/taem/guidance_status", STATUS))
        state_channel = writer.add_topic(topic_info("/taem/state", STATE))
        state_encode = encoder(STATE)
        for t in np.arange(0.0, 200.0, 1.0):
            ns = round((START_S + t) * 1e9)
            writer.write(channel, encode(status(float(t))), ns, ns)
            writer.write(state_channel, state_encode({
                "header": header(float(t)), "velocity": 450.0, "flight_path_angle": -0.1, "altitude": 20000.0 - 50 * t,
                "downrange": 100.0 * t, "energy_height": 30000.0 - 50 * t, "mach": 1.2, "dynamic_pressure": 7000.0,
                "alpha": 0.1, "time_since_start": float(t)}), ns, ns)
    out = tmp_path / "report"
    assert taem(["report", str(with_status), "--out", str(out)]) == 0
    printed = capsys.readouterr().out.split()
    assert str(out / "estimates.png") in printed
    with Image.open(out / "estimates.png") as image:
        assert image.size == (round(ESTIMATES_FIGSIZE_IN[0] * FIGURE_DPI), round(ESTIMATES_FIGSIZE_IN[1] * FIGURE_DPI))
    # The terminal correction's offset (deg) and predicted interface velocity (ft/s), NaN before its span.
    recording = load_recording(with_status)
    estimates = flight_data(((m.type_name, d) for m, d in decoded_messages(recording, {STATUS, STATE})), {}).estimates
    terminal = estimates.time_s >= 180.0
    assert np.all(np.isnan(estimates.terminal_offset_deg[~terminal]))
    assert estimates.terminal_offset_deg[terminal] == pytest.approx(np.degrees(-0.02))
    assert estimates.terminal_predicted_velocity_fps[terminal] == pytest.approx(164.0 * M_TO_FT)
    final = json.loads((out / "summary.json").read_text())["final_estimate"]
    last = status(199.0)
    assert final["lift_scale"] == pytest.approx(last["lift_scale"])
    assert final["drag_scale"] == pytest.approx(last["drag_scale"])
    assert final["tailwind_fps"] == pytest.approx(-20.0 * M_TO_FT)
    # A recording without statuses has no estimates figure and no final estimate.
    assert taem(["report", str(path), "--out", str(tmp_path / "plain")]) == 0
    assert "estimates.png" not in capsys.readouterr().out
    assert json.loads((tmp_path / "plain" / "summary.json").read_text())["final_estimate"] is None
