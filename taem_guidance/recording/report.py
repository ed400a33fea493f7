"""Flight report from a recording: histories in the thesis's units, figures, and a summary.

Input: decoded messages (any objects with the taem_msgs field names, e.g. from
``mcap_ros2``), told apart by type name, so topic remappings do not matter. Output:

* ``energy_profiles.png``: V, h, gamma, alpha with alpha*(Mach), alpha - alpha*, qbar, Mach and
  range against energy height, as thesis Figs. 3.6-3.12 (e grows to the right, so the flight
  runs right to left);
* ``time_histories.png``: the same against time since TAEM start;
* ``guidance_timeline.png``: which law was flying (AlphaCommand.source) over time, plan arrivals
  marked (GuidancePlan, by status), and each plan's solve time;
* ``diagnostics.png``: the level (OK / WARN / ERROR / STALE) of each node's /diagnostics status
  over time, and in the summary the time at each level with the first time of each reason;
* ``estimates.png`` (when the recording has GuidanceStatus messages with estimates): what the
  guidance learnt from the state stream, the lift, drag and density factors and the wind, each
  with its 1-sigma band, and the active plan's tracking errors;
* ``ground_track.png``: the flown ground track (downrange, crossrange) in the TAEM frame, with the
  heading and bank against time (``recording.ground_track``);
* ``foxglove_views.png``: the plots of the shipped Foxglove layout (``recording.layout``), drawn
  from the recording by their message paths, in SI as Foxglove shows them;
* ``summary.json`` (ft and SI) and ``summary.md``.

Plots are in ft, ft/s, deg, psf (the thesis's units); the messages are SI (REP 103).
"""

import json
import math
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # files only, never a display
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.patches import Patch  # noqa: E402
import numpy as np  # noqa: E402

from taem_guidance.recording.air_figure import ATMOSPHERE_FIGURE_NAME, atmosphere_figure
from taem_guidance.recording.definitions import message_constants
from taem_guidance.recording.figure_style import FIGURE_DPI, FLOWN, REFERENCE, RESERVE, SCATTER, save_figure
from taem_guidance.recording.ground_track import GROUND_TRACK_FIGURE_NAME, ground_track_figure
from taem_guidance.recording.layout import draw_views
from taem_guidance.recording.mcap_io import decoded_messages, load_recording
from taem_sim.aero import alpha_star_deg  # noqa: E402
from taem_sim.constants import FT_TO_M, M_TO_FT, PSF_TO_PA, RAD_TO_DEG  # noqa: E402
from taem_sim.diagnostics import Level  # noqa: E402
from taem_sim.handover import flight_path_angle_rate_deg_s  # noqa: E402
from taem_sim.stamps import joined, seconds  # noqa: E402

STATE_TYPE = "taem_msgs/msg/VehicleState"
COMMAND_TYPE = "taem_msgs/msg/AlphaCommand"
PLAN_TYPE = "taem_msgs/msg/GuidancePlan"
SUMMARY_TYPE = "taem_msgs/msg/FlightSummary"
DIAGNOSTICS_TYPE = "diagnostic_msgs/msg/DiagnosticArray"
STATUS_TYPE = "taem_msgs/msg/GuidanceStatus"
FOOTPRINT_TYPE = "geometry_msgs/msg/PolygonStamped"
REPORT_TYPES = (STATE_TYPE, COMMAND_TYPE, PLAN_TYPE, SUMMARY_TYPE, STATUS_TYPE, DIAGNOSTICS_TYPE, FOOTPRINT_TYPE)

PROFILE_FIGSIZE_IN = (12.0, 14.0)
TIMELINE_FIGSIZE_IN = (12.0, 7.0)
ESTIMATES_FIGSIZE_IN = (12.0, 12.0)
FIGURE_NAMES = ("energy_profiles.png", "time_histories.png", "guidance_timeline.png", "diagnostics.png")
ESTIMATES_FIGURE_NAME = "estimates.png"
VIEWS_FIGURE_NAME = "foxglove_views.png"
LEVEL_COLORS = {Level.OK: "tab:green", Level.WARN: "tab:orange", Level.ERROR: "tab:red", Level.STALE: "tab:gray"}
# Distinct reasons listed per diagnostic status in the summary.
MAX_REASONS = 20


class ReportError(Exception):
    """The messages cannot make a report (e.g. no vehicle state at all)."""


def _stamp_s(stamp) -> float:
    """Seconds of a decoded builtin_interfaces/Time."""
    return seconds(joined(stamp.sec, stamp.nanosec))


def _constant_names(definition: str, prefix: str) -> dict[int, str]:
    """{value: NAME} of the constants ``PREFIX_NAME`` of a message definition (from the recording)."""
    return {value: name[len(prefix):] for name, value in message_constants(definition).items()
            if name.startswith(prefix) and isinstance(value, int)}


@dataclass(frozen=True)
class StateHistory:
    """VehicleState messages as arrays in the thesis's units; time since TAEM start."""

    time_s: np.ndarray
    velocity_fps: np.ndarray
    flight_path_angle_deg: np.ndarray
    altitude_ft: np.ndarray
    downrange_ft: np.ndarray
    energy_height_ft: np.ndarray
    mach: np.ndarray
    dynamic_pressure_psf: np.ndarray
    alpha_deg: np.ndarray
    crossrange_ft: np.ndarray    # TAEM frame; zeros in recordings from before the bank (the vertical plane)
    heading_deg: np.ndarray
    bank_deg: np.ndarray

    @property
    def alpha_star_deg(self) -> np.ndarray:
        """alpha of maximum L/D at the recorded Mach (AeroX34AlphaStar.m)."""
        return alpha_star_deg(self.mach)


@dataclass(frozen=True)
class CommandHistory:
    """AlphaCommand messages: time since TAEM start, alpha, and the law (source) of each."""

    time_s: np.ndarray
    alpha_deg: np.ndarray
    source: np.ndarray


@dataclass(frozen=True)
class PlanHistory:
    """GuidancePlan messages, one entry per plan received."""

    time_s: np.ndarray
    plan_id: np.ndarray
    status: np.ndarray
    solve_time_s: np.ndarray
    predicted_range_ft: np.ndarray
    # Sim time from the state a plan was solved from to the state it began to fly from (its anchor): in
    # lockstep whole seconds when the solve waited for the CPU (NaN: a recording without the stamps).
    latency_s: np.ndarray


@dataclass(frozen=True)
class EstimateHistory:
    """The estimates of GuidanceStatus messages (ft, ft/s, rad; factors dimensionless), time since TAEM start."""

    time_s: np.ndarray
    lift_scale: np.ndarray
    lift_scale_sigma: np.ndarray
    drag_scale: np.ndarray
    drag_scale_sigma: np.ndarray
    density_scale: np.ndarray
    density_scale_sigma: np.ndarray
    sound_speed_scale: np.ndarray   # NaN in recordings made before it was learnt
    tailwind_fps: np.ndarray
    tailwind_sigma_fps: np.ndarray
    # The wind's scatter about its line and the interface reserve it buys (NaN in older recordings).
    wind_scatter_fps: np.ndarray
    interface_reserve_fps: np.ndarray
    plan_velocity_error_fps: np.ndarray
    plan_flight_path_angle_error_deg: np.ndarray
    # The terminal correction (NaN outside its span, and in recordings made before it).
    terminal_offset_deg: np.ndarray
    terminal_predicted_velocity_fps: np.ndarray

    def final(self) -> dict | None:
        """The last estimates (the summary's ``final_estimate``), or None when none were recorded."""
        if self.time_s.size == 0:
            return None
        last = int(np.argmax(self.time_s))
        names = ("lift_scale", "lift_scale_sigma", "drag_scale", "drag_scale_sigma", "density_scale",
                 "density_scale_sigma", "sound_speed_scale", "tailwind_fps", "tailwind_sigma_fps", "wind_scatter_fps",
                 "interface_reserve_fps")
        return {name: float(getattr(self, name)[last]) for name in names}


@dataclass(frozen=True)
class FlightEnd:
    """The FlightSummary message in both unit systems."""

    end_reason: str
    range_ft: float
    flight_time_s: float
    final_velocity_fps: float
    final_altitude_ft: float
    final_flight_path_angle_deg: float
    final_energy_height_ft: float
    target_velocity_fps: float
    target_altitude_ft: float
    target_energy_height_ft: float
    steps: int
    command_timeouts: int
    atmosphere: str = ""   # the truth's atmosphere in words ("" in recordings made before it was recorded)
    final_crossrange_ft: float = 0.0   # TAEM frame (0 in recordings from before the bank: the vertical plane)
    final_heading_deg: float = 0.0


@dataclass(frozen=True)
class DiagnosticSample:
    """One DiagnosticStatus of a /diagnostics message, at its header stamp (time since TAEM start)."""

    time_s: float
    name: str
    level: Level
    message: str


@dataclass(frozen=True)
class FlightData:
    """Everything a report needs, plus the names of the message constants (from the schemas)."""

    states: StateHistory
    commands: CommandHistory
    plans: PlanHistory
    end: FlightEnd | None
    source_names: dict[int, str]
    status_names: dict[int, str]
    diagnostics: tuple[DiagnosticSample, ...] = ()
    estimates: EstimateHistory | None = None   # None: the recording's statuses carry no estimates
    # /taem/footprint: each plan's edge ring (x, y) in the TAEM frame, ft, in the order received
    footprints_ft: tuple[tuple[tuple[float, float], ...], ...] = ()


def flight_data(messages: Iterable[tuple[str, object]], definitions: dict[str, str]) -> FlightData:
    """Collect (type name, decoded message) pairs into histories.

    ``definitions`` are the ros2msg texts by type name (the recording's schemas), read for the
    SOURCE_*, STATUS_* and END_* constant names. Times of commands and plans are their header
    stamps made relative to TAEM start (first state's stamp minus its time_since_start).
    """
    by_type: dict[str, list] = {name: [] for name in REPORT_TYPES}
    for type_name, message in messages:
        if type_name in by_type:
            by_type[type_name].append(message)
    states = by_type[STATE_TYPE]
    if not states:
        raise ReportError(f"no {STATE_TYPE} messages: nothing to report")
    start_s = _stamp_s(states[0].header.stamp) - states[0].time_since_start

    def column(items, read, scale=1.0):
        return np.array([read(item) for item in items], dtype=float) * scale

    state_history = StateHistory(
        time_s=column(states, lambda s: s.time_since_start),
        velocity_fps=column(states, lambda s: s.velocity, M_TO_FT),
        flight_path_angle_deg=column(states, lambda s: s.flight_path_angle, RAD_TO_DEG),
        altitude_ft=column(states, lambda s: s.altitude, M_TO_FT),
        downrange_ft=column(states, lambda s: s.downrange, M_TO_FT),
        energy_height_ft=column(states, lambda s: s.energy_height, M_TO_FT),
        mach=column(states, lambda s: s.mach),
        dynamic_pressure_psf=column(states, lambda s: s.dynamic_pressure, 1.0 / PSF_TO_PA),
        alpha_deg=column(states, lambda s: s.alpha, RAD_TO_DEG),
        crossrange_ft=column(states, lambda s: getattr(s, "crossrange", 0.0), M_TO_FT),
        heading_deg=column(states, lambda s: getattr(s, "heading", 0.0), RAD_TO_DEG),
        bank_deg=column(states, lambda s: getattr(s, "bank", 0.0), RAD_TO_DEG))
    commands = by_type[COMMAND_TYPE]
    command_history = CommandHistory(
        time_s=column(commands, lambda c: _stamp_s(c.header.stamp) - start_s),
        alpha_deg=column(commands, lambda c: c.alpha, RAD_TO_DEG),
        source=np.array([c.source for c in commands], dtype=int))
    plans = by_type[PLAN_TYPE]
    plan_history = PlanHistory(
        time_s=column(plans, lambda p: _stamp_s(p.header.stamp) - start_s),
        plan_id=np.array([p.plan_id for p in plans], dtype=int),
        status=np.array([p.status for p in plans], dtype=int),
        solve_time_s=column(plans, lambda p: p.solve_time),
        predicted_range_ft=column(plans, lambda p: p.predicted_range, M_TO_FT),
        latency_s=column(plans, lambda p: _stamp_s(p.anchor_stamp) - _stamp_s(p.state_stamp)
                         if hasattr(p, "anchor_stamp") else math.nan))

    # Statuses of recordings made before the estimator have no estimate fields: no estimates then.
    statuses = [status for status in by_type[STATUS_TYPE] if hasattr(status, "lift_scale")]
    estimates = None
    if statuses:
        estimates = EstimateHistory(
            time_s=column(statuses, lambda m: _stamp_s(m.header.stamp) - start_s),
            lift_scale=column(statuses, lambda m: m.lift_scale),
            lift_scale_sigma=column(statuses, lambda m: m.lift_scale_sigma),
            drag_scale=column(statuses, lambda m: m.drag_scale),
            drag_scale_sigma=column(statuses, lambda m: m.drag_scale_sigma),
            density_scale=column(statuses, lambda m: m.density_scale),
            density_scale_sigma=column(statuses, lambda m: m.density_scale_sigma),
            sound_speed_scale=column(statuses, lambda m: getattr(m, "sound_speed_scale", math.nan)),
            tailwind_fps=column(statuses, lambda m: m.tailwind, M_TO_FT),
            tailwind_sigma_fps=column(statuses, lambda m: m.tailwind_sigma, M_TO_FT),
            wind_scatter_fps=column(statuses, lambda m: getattr(m, "wind_scatter", math.nan), M_TO_FT),
            interface_reserve_fps=column(statuses, lambda m: getattr(m, "interface_reserve", math.nan), M_TO_FT),
            plan_velocity_error_fps=column(statuses, lambda m: m.plan_velocity_error, M_TO_FT),
            plan_flight_path_angle_error_deg=column(statuses, lambda m: m.plan_flight_path_angle_error, RAD_TO_DEG),
            terminal_offset_deg=column(statuses, lambda m: getattr(m, "terminal_offset", math.nan), RAD_TO_DEG),
            terminal_predicted_velocity_fps=column(
                statuses, lambda m: getattr(m, "terminal_predicted_velocity", math.nan), M_TO_FT))

    summaries = by_type[SUMMARY_TYPE]
    end_names = _constant_names(definitions.get(SUMMARY_TYPE, ""), "END_")
    end = None
    if summaries:
        last = summaries[-1]
        end = FlightEnd(
            end_reason=end_names.get(last.end_reason, str(last.end_reason)), range_ft=last.range * M_TO_FT,
            flight_time_s=last.flight_time, final_velocity_fps=last.final_velocity * M_TO_FT,
            final_altitude_ft=last.final_altitude * M_TO_FT,
            final_flight_path_angle_deg=last.final_flight_path_angle * RAD_TO_DEG,
            final_energy_height_ft=last.final_energy_height * M_TO_FT,
            target_velocity_fps=last.target_velocity * M_TO_FT, target_altitude_ft=last.target_altitude * M_TO_FT,
            target_energy_height_ft=last.target_energy_height * M_TO_FT, steps=last.steps,
            command_timeouts=last.command_timeouts, atmosphere=getattr(last, "atmosphere", ""),
            final_crossrange_ft=getattr(last, "final_crossrange", 0.0) * M_TO_FT,
            final_heading_deg=getattr(last, "final_heading", 0.0) * RAD_TO_DEG)
    diagnostics = sorted((DiagnosticSample(_stamp_s(array.header.stamp) - start_s, status.name,
                                           Level(_level_value(status.level)), status.message)
                          for array in by_type[DIAGNOSTICS_TYPE] for status in array.status),
                         key=lambda sample: sample.time_s)
    footprints = tuple(tuple((point.x * M_TO_FT, point.y * M_TO_FT) for point in message.polygon.points)
                       for message in by_type[FOOTPRINT_TYPE])
    return FlightData(state_history, command_history, plan_history, end, footprints_ft=footprints,
                      source_names=_constant_names(definitions.get(COMMAND_TYPE, ""), "SOURCE_"),
                      status_names=_constant_names(definitions.get(PLAN_TYPE, ""), "STATUS_"), estimates=estimates,
                      diagnostics=tuple(diagnostics))


def _level_value(level) -> int:
    """DiagnosticStatus.level is a ``byte``: an int or a one-byte bytes object, depending on the decoder."""
    return level[0] if isinstance(level, (bytes, bytearray)) else int(level)


# ---------------------------------------------------------------------------------------------
# Summary
# ---------------------------------------------------------------------------------------------

def _end_time_s(data: FlightData) -> float:
    return data.end.flight_time_s if data.end else float(data.states.time_s[-1])


def time_on_each_law_s(data: FlightData) -> dict[str, float]:
    """Seconds each law was commanded: each command holds until the next, the last until the flight
    ends. Time before the first command (the simulator's own backup) is not counted."""
    commands = data.commands
    if commands.time_s.size == 0:
        return {}
    order = np.argsort(commands.time_s, kind="stable")
    times = commands.time_s[order]
    held = np.diff(np.append(times, max(_end_time_s(data), times[-1])))
    totals: dict[str, float] = {}
    for source, seconds in zip(commands.source[order], held):
        name = data.source_names.get(int(source), str(source))
        totals[name] = totals.get(name, 0.0) + float(seconds)
    return totals


def diagnostics_summary(data: FlightData) -> dict[str, dict]:
    """Per diagnostic status name: its worst level, the seconds at each level (each status holds
    until the next of the same name, the last until the flight ends) and the first time of each
    distinct reason that was not OK."""
    by_name: dict[str, list[DiagnosticSample]] = {}
    for sample in data.diagnostics:
        by_name.setdefault(sample.name, []).append(sample)
    end_s = _end_time_s(data)
    summary = {}
    for name, samples in sorted(by_name.items()):
        seconds = dict.fromkeys((level.name for level in Level), 0.0)
        reasons: dict[str, dict] = {}
        for sample, after in zip(samples, samples[1:] + [None]):
            until = after.time_s if after else max(end_s, sample.time_s)
            seconds[sample.level.name] += max(min(until, end_s) - max(sample.time_s, 0.0), 0.0)
            if sample.level is not Level.OK and sample.message not in reasons and len(reasons) < MAX_REASONS:
                reasons[sample.message] = {"time_s": sample.time_s, "level": sample.level.name,
                                           "message": sample.message}
        summary[name] = {"worst": max(sample.level for sample in samples).name,
                         "seconds_at_level": {level: s for level, s in seconds.items() if s > 0.0},
                         "problems": list(reasons.values())}
    return summary


def _length(feet: float) -> dict[str, float]:
    return {"ft": feet, "m": feet * FT_TO_M}


def flight_summary(data: FlightData) -> dict:
    """The numbers of the report, in ft (thesis) and SI. ``source`` says where the end state comes
    from: the FlightSummary message, or the last VehicleState when the recording has none."""
    states, plans, end = data.states, data.plans, data.end
    if end:
        final = {"velocity_fps": end.final_velocity_fps, "altitude_ft": end.final_altitude_ft,
                 "flight_path_angle_deg": end.final_flight_path_angle_deg,
                 "energy_height_ft": end.final_energy_height_ft, "crossrange_ft": end.final_crossrange_ft,
                 "heading_deg": end.final_heading_deg}
        target = {"velocity_fps": end.target_velocity_fps, "altitude_ft": end.target_altitude_ft,
                  "energy_height_ft": end.target_energy_height_ft}
        miss = {key: final[key] - target[key] for key in target}
    else:
        final = {"velocity_fps": float(states.velocity_fps[-1]), "altitude_ft": float(states.altitude_ft[-1]),
                 "flight_path_angle_deg": float(states.flight_path_angle_deg[-1]),
                 "energy_height_ft": float(states.energy_height_ft[-1]),
                 "crossrange_ft": float(states.crossrange_ft[-1]), "heading_deg": float(states.heading_deg[-1])}
        target = miss = None
    final["flight_path_angle_rate_deg_s"] = flight_path_angle_rate_deg_s(states.time_s, states.flight_path_angle_deg)

    def si(values: dict | None) -> dict | None:
        if values is None:
            return None
        converted = dict(values)
        for key, value in values.items():
            if key.endswith("_fps"):
                converted[key[:-4] + "_mps"] = value * FT_TO_M
            elif key.endswith("_ft"):
                converted[key[:-3] + "_m"] = value * FT_TO_M
        return converted

    range_ft = end.range_ft if end else float(states.downrange_ft[-1])
    solve = plans.solve_time_s
    latency = plans.latency_s[np.isfinite(plans.latency_s)]
    by_status: dict[str, int] = {}
    for status in plans.status:
        name = data.status_names.get(int(status), str(status))
        by_status[name] = by_status.get(name, 0) + 1
    by_source: dict[str, int] = {}
    for source in data.commands.source:
        name = data.source_names.get(int(source), str(source))
        by_source[name] = by_source.get(name, 0) + 1
    return {
        "end_state_from": "FlightSummary" if end else "last VehicleState (no FlightSummary recorded)",
        "end_reason": end.end_reason if end else None,
        "atmosphere": end.atmosphere if end and end.atmosphere else None,
        "range": _length(range_ft),
        "flight_time_s": _end_time_s(data),
        "final": si(final),
        "target": si(target),
        "final_minus_target": si(miss),
        "states": int(states.time_s.size),
        "footprints": len(data.footprints_ft),
        "plans": {"count": int(plans.plan_id.size), "replans": max(int(plans.plan_id.size) - 1, 0),
                  "by_status": by_status},
        "solve_time_s": {"min": float(solve.min()), "median": float(np.median(solve)), "max": float(solve.max())}
        if solve.size else None,
        "plan_latency_s": {"median": float(np.median(latency)), "max": float(latency.max())}
        if latency.size else None,
        "time_on_law_s": time_on_each_law_s(data),
        "commands": {"count": int(data.commands.source.size), "by_source": by_source},
        "steps": end.steps if end else None,
        "command_timeouts": end.command_timeouts if end else None,
        "final_estimate": data.estimates.final() if data.estimates else None,
        "diagnostics": diagnostics_summary(data),
    }


def summary_markdown(summary: dict, title: str) -> str:
    """A short human-readable version of ``flight_summary``."""
    final, target, miss = summary["final"], summary["target"], summary["final_minus_target"]
    lines = [f"# Flight report: {title}", "",
             f"- Range: **{summary['range']['ft']:,.1f} ft** ({summary['range']['m']:,.1f} m)",
             f"- Flight time: {summary['flight_time_s']:.2f} s; end: {summary['end_reason'] or 'not recorded'} "
             f"(end state from {summary['end_state_from']})",
             f"- Truth atmosphere: {summary['atmosphere'] or 'not recorded'}",
             f"- Plans: {summary['plans']['count']} ({summary['plans']['replans']} replans) "
             + ", ".join(f"{k} {v}" for k, v in summary["plans"]["by_status"].items())]
    if summary["solve_time_s"]:
        solve = summary["solve_time_s"]
        lines.append(f"- Solve time: min {solve['min']:.3f} s, median {solve['median']:.3f} s, max {solve['max']:.3f} s")
    if summary["plan_latency_s"]:
        latency = summary["plan_latency_s"]
        lines.append(f"- Plan latency (sim time from a plan's state to its first command): median "
                     f"{latency['median']:.2f} s, max {latency['max']:.2f} s")
    lines.append(f"- Commands: {summary['commands']['count']}; time on each law: "
                 + (", ".join(f"{k} {v:.2f} s" for k, v in summary["time_on_law_s"].items()) or "none"))
    lines += ["", "| | velocity (ft/s) | altitude (ft) | energy height (ft) | flight-path angle (deg) |",
              "|---|---|---|---|---|",
              f"| final | {final['velocity_fps']:.1f} | {final['altitude_ft']:.1f} | {final['energy_height_ft']:.1f} "
              f"| {final['flight_path_angle_deg']:.2f} |"]
    if target:
        lines += [f"| A&L target | {target['velocity_fps']:.1f} | {target['altitude_ft']:.1f} "
                  f"| {target['energy_height_ft']:.1f} | |",
                  f"| final - target | {miss['velocity_fps']:+.1f} | {miss['altitude_ft']:+.1f} "
                  f"| {miss['energy_height_ft']:+.1f} | |"]
    if summary["diagnostics"]:
        lines += ["", "| /diagnostics status | worst | time at each level | first problems |", "|---|---|---|---|"]
        for name, entry in summary["diagnostics"].items():
            levels = ", ".join(f"{level} {s:.1f} s" for level, s in entry["seconds_at_level"].items())
            problems = "; ".join(f"{p['time_s']:.1f} s {p['level']}: {p['message']}" for p in entry["problems"][:3])
            lines.append(f"| {name} | {entry['worst']} | {levels} | {problems or '-'} |")
    return "\n".join(lines) + "\n"


# ---------------------------------------------------------------------------------------------
# Figures
# ---------------------------------------------------------------------------------------------



def _profile_panels(data: FlightData) -> list[tuple[str, list[tuple[np.ndarray, str, dict]]]]:
    """(y label, [(values, legend, line style)]) of each panel of the two history figures."""
    s = data.states
    return [
        ("Velocity, V (ft/s)", [(s.velocity_fps, "", FLOWN)]),
        ("Altitude, h (ft)", [(s.altitude_ft, "", FLOWN)]),
        ("Flight-path angle, γ (deg)", [(s.flight_path_angle_deg, "", FLOWN)]),
        ("Angle of attack, α (deg)", [(s.alpha_deg, "α flown", FLOWN),
                                      (s.alpha_star_deg, "α*(Mach), max L/D", REFERENCE)]),
        ("α − α*(Mach) (deg)", [(s.alpha_deg - s.alpha_star_deg, "", FLOWN)]),
        ("Dynamic pressure, q̄ (psf)", [(s.dynamic_pressure_psf, "", FLOWN)]),
        ("Mach number, M", [(s.mach, "", FLOWN)]),
        ("Range, R (ft)", [(s.downrange_ft, "", FLOWN)]),
    ]


def _history_figure(data: FlightData, x: np.ndarray, x_label: str, title: str, path: Path) -> None:
    figure, axes = plt.subplots(4, 2, figsize=PROFILE_FIGSIZE_IN, sharex=True, layout="constrained")
    for axis, (label, series) in zip(axes.flat, _profile_panels(data)):
        for values, legend, style in series:
            axis.plot(x, values, label=legend or None, **style)
        axis.set_ylabel(label)
        axis.grid(True, alpha=0.3)
        if any(legend for _, legend, _ in series):
            axis.legend(loc="best", fontsize=9)
    for axis in axes[-1]:
        axis.set_xlabel(x_label)
    save_figure(figure, title, path)


def _timeline_figure(data: FlightData, title: str, path: Path) -> None:
    commands, plans = data.commands, data.plans
    figure, (law_axis, alpha_axis, solve_axis) = plt.subplots(
        3, 1, figsize=TIMELINE_FIGSIZE_IN, sharex=True, layout="constrained", height_ratios=[1.2, 1.5, 1.0])
    names = data.source_names or {int(v): str(v) for v in np.unique(commands.source)}
    if commands.time_s.size:
        order = np.argsort(commands.time_s, kind="stable")
        law_axis.step(commands.time_s[order], commands.source[order], where="post", color="k", linewidth=1.5)
        alpha_axis.plot(commands.time_s[order], commands.alpha_deg[order], label="α commanded", linewidth=1.2)
    else:
        law_axis.text(0.5, 0.5, "no AlphaCommand recorded (without commands the simulator flies its max-L/D backup)",
                      transform=law_axis.transAxes, ha="center", va="center")
        law_axis.set_yticks([])
    if names:
        levels = sorted(names)
        law_axis.set_yticks(levels, [names[level] for level in levels])
        law_axis.set_ylim(min(levels) - 0.5, max(levels) + 0.5)
    law_axis.set_ylabel("Law flying")
    alpha_axis.plot(data.states.time_s, data.states.alpha_deg, label="α flown", linewidth=1.0, alpha=0.8)
    alpha_axis.plot(data.states.time_s, data.states.alpha_star_deg, label="α*(Mach)", **REFERENCE)
    alpha_axis.set_ylabel("Angle of attack (deg)")
    alpha_axis.legend(loc="best", fontsize=9)
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for index, status in enumerate(sorted(set(plans.status.tolist()))):
        arrived = plans.status == status
        label = f"plan arrived: {data.status_names.get(status, status)}"
        for axis in (law_axis, alpha_axis):
            for time_s in plans.time_s[arrived]:
                axis.axvline(time_s, color=colors[(index + 2) % len(colors)], linewidth=0.8, alpha=0.6)
        solve_axis.plot(plans.time_s[arrived], plans.solve_time_s[arrived], "o",
                        color=colors[(index + 2) % len(colors)], label=label)
    if plans.time_s.size:
        solve_axis.legend(loc="best", fontsize=9)
    else:
        solve_axis.text(0.5, 0.5, "no GuidancePlan recorded", transform=solve_axis.transAxes, ha="center")
    solve_axis.set_ylabel("Solve time (s)")
    solve_axis.set_xlabel("Time since TAEM start, t (s)")
    for axis in (law_axis, alpha_axis, solve_axis):
        axis.grid(True, alpha=0.3)
    save_figure(figure, title, path)


def _diagnostics_figure(data: FlightData, title: str, path: Path) -> None:
    """One row per diagnostic status: its level as coloured spans over time."""
    names = sorted({sample.name for sample in data.diagnostics})
    figure, axis = plt.subplots(figsize=(12.0, 1.0 + 0.6 * max(len(names), 1)), layout="constrained")
    end_s = _end_time_s(data)
    for row, name in enumerate(names):
        samples = [sample for sample in data.diagnostics if sample.name == name]
        for sample, after in zip(samples, samples[1:] + [None]):
            until = after.time_s if after else max(end_s, sample.time_s)
            axis.broken_barh([(sample.time_s, max(until - sample.time_s, 0.0))], (row - 0.35, 0.7),
                             color=LEVEL_COLORS[sample.level])
    if names:
        axis.set_yticks(range(len(names)), names)
        axis.set_ylim(-0.6, len(names) - 0.4)
    else:
        axis.text(0.5, 0.5, "no /diagnostics recorded", transform=axis.transAxes, ha="center", va="center")
        axis.set_yticks([])
    handles = [Patch(color=color, label=level.name) for level, color in LEVEL_COLORS.items()]
    axis.legend(handles=handles, loc="upper right", ncols=len(handles), fontsize=9)
    axis.set_xlabel("Time since TAEM start, t (s)")
    axis.grid(True, axis="x", alpha=0.3)
    save_figure(figure, title, path)


def _estimates_figure(estimates: EstimateHistory, target_velocity_fps: float, title: str, path: Path) -> None:
    order = np.argsort(estimates.time_s, kind="stable")
    t = estimates.time_s[order]
    figure, axes = plt.subplots(4, 2, figsize=ESTIMATES_FIGSIZE_IN, sharex=True, layout="constrained")
    panels = [("Lift factor (C_L / model)", estimates.lift_scale, estimates.lift_scale_sigma),
              ("Drag factor (C_D / model)", estimates.drag_scale, estimates.drag_scale_sigma),
              ("Density factor (ρ / model)", estimates.density_scale, estimates.density_scale_sigma),
              ("Tailwind at the vehicle, W (ft/s)", estimates.tailwind_fps, estimates.tailwind_sigma_fps)]
    for axis, (label, value, sigma) in zip(axes.flat, panels):
        axis.plot(t, value[order], label="estimate", **FLOWN)
        axis.fill_between(t, (value - sigma)[order], (value + sigma)[order], alpha=0.3, label="±1σ")
        axis.set_ylabel(label)
    wind_axis = axes.flat[3]
    wind_axis.plot(t, estimates.wind_scatter_fps[order], label="scatter about the line", **SCATTER)
    wind_axis.plot(t, estimates.interface_reserve_fps[order], label="interface reserve", **RESERVE)
    for axis in axes.flat[:4]:
        axis.legend(loc="best", fontsize=9)
    lines = [("Tracking: V − V_plan(e) (ft/s)", estimates.plan_velocity_error_fps, 0.0),
             ("Tracking: γ − γ_plan(e) (deg)", estimates.plan_flight_path_angle_error_deg, 0.0),
             ("Terminal correction: α offset (deg)", estimates.terminal_offset_deg, 0.0),
             ("Terminal correction: predicted V_f (ft/s)", estimates.terminal_predicted_velocity_fps,
              target_velocity_fps)]
    for axis, (label, value, reference) in zip(axes[2:].flat, lines):
        axis.plot(t, value[order], **FLOWN)   # NaN (no plan flying, outside the terminal span) leaves gaps
        axis.ticklabel_format(axis="y", useOffset=False)   # V_f in ft/s, not "+5.39e2" and small steps
        if math.isfinite(reference):
            axis.axhline(reference, **REFERENCE)
        axis.set_ylabel(label)
    for axis in axes[3]:
        axis.set_xlabel("Time since TAEM start, t (s)")
    for axis in axes.flat:
        axis.grid(True, alpha=0.3)
    save_figure(figure, title, path)


def report_from_recording(recording_path: Path, out_dir: Path, title: str) -> tuple[list[Path], dict]:
    """Read a flight recording and write its report into ``out_dir``; returns the written paths and
    the summary. Raises RecordingError or ReportError on a file that cannot be reported."""
    recording = load_recording(recording_path)
    definitions = {info.type_name: info.definition for info in recording.topics.values()}
    decoded = list(decoded_messages(recording, set(REPORT_TYPES)))
    data = flight_data(((message.type_name, message_data) for message, message_data in decoded), definitions)
    paths = write_report(data, out_dir, title)
    by_topic: dict[str, list] = {}
    for message, message_data in decoded:
        by_topic.setdefault(message.topic, []).append((message.log_time_ns, message_data))
    figure = draw_views(by_topic, f"{title}: the Foxglove layout's plots (config/foxglove_layout.json), SI")
    views_path = out_dir / VIEWS_FIGURE_NAME
    figure.savefig(views_path, dpi=FIGURE_DPI)
    plt.close(figure)
    paths.insert(len(paths) - 2, views_path)  # after the other figures, before the summaries
    return paths, flight_summary(data)


def write_report(data: FlightData, out_dir: Path, title: str) -> list[Path]:
    """Write the figures, summary.json and summary.md into ``out_dir`` (created); returns the paths."""
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = [out_dir / name for name in FIGURE_NAMES]
    _history_figure(data, data.states.energy_height_ft, "Energy height, e (ft)  [flight runs right to left]",
                    f"{title}: profiles against energy height", paths[0])
    _history_figure(data, data.states.time_s, "Time since TAEM start, t (s)", f"{title}: time histories", paths[1])
    _timeline_figure(data, f"{title}: guidance timeline", paths[2])
    _diagnostics_figure(data, f"{title}: /diagnostics levels", paths[3])
    if data.estimates is not None:
        paths.append(out_dir / ESTIMATES_FIGURE_NAME)
        _estimates_figure(data.estimates, data.end.target_velocity_fps if data.end else math.nan,
                          f"{title}: what guidance learnt, its tracking and terminal correction", paths[-1])
    if data.states.time_s.size:
        paths.append(out_dir / ATMOSPHERE_FIGURE_NAME)
        atmosphere_figure(data.states, data.estimates, data.end.atmosphere if data.end else "", title, paths[-1])
        paths.append(out_dir / GROUND_TRACK_FIGURE_NAME)
        ground_track_figure(data.states, f"{title}: ground track in the TAEM frame", paths[-1],
                            data.footprints_ft[0] if data.footprints_ft else ())
    summary = flight_summary(data)
    summary_path, markdown_path = out_dir / "summary.json", out_dir / "summary.md"
    summary_path.write_text(json.dumps(summary, indent=2) + "\n")
    markdown_path.write_text(summary_markdown(summary, title))
    return paths + [summary_path, markdown_path]
