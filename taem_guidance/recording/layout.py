"""The Foxglove layout of a flight (``config/foxglove_layout.json``), and the same plots drawn from a recording.

The views are data (``TABS``): plots of message paths (Foxglove's syntax: ``/topic.field``, and
``/topic.field[:]`` for every element of an array in the latest message), the command's source as
state transitions, the guidance status and /diagnostics. ``foxglove_layout`` builds the layout with
the SDK's own layout types (``foxglove.layouts``), so the file is what Foxglove imports (Layouts >
Import from file), for a live flight (``taem fly --live``) or an opened recording alike;
``tools/foxglove_layout.py`` writes it and ``test_live`` checks that it is up to date and that every
path names a field of its topic's message. ``draw_views`` draws the same plots from a recording
with matplotlib, for the README and for readers without Foxglove. Values are SI, as on the wire.
"""

from collections.abc import Iterable
from dataclasses import dataclass

import foxglove.layouts as fl
import numpy as np

from taem_sim.ros import qos


@dataclass(frozen=True)
class Series:
    """One line of a plot: ``path`` against sim time, or against ``x_path`` (same topic)."""

    path: str
    label: str
    x_path: str = ""
    latest: bool = False    # only the newest message's arrays (a plan's track), not every message


@dataclass(frozen=True)
class Plot:
    title: str
    y_label: str
    series: tuple[Series, ...]
    x_label: str = "sim time [s]"


@dataclass(frozen=True)
class Transitions:
    """A state-transitions panel of integer fields (an enum such as the command's source)."""

    title: str
    series: tuple[Series, ...]


def _state(field: str) -> str:
    return f"{qos.STATE_TOPIC}.{field}"


def _status(field: str) -> str:
    return f"{qos.STATUS_TOPIC}.{field}"


def _plan(field: str) -> str:
    return f"{qos.PLAN_TOPIC}.{field}[:]"


FLIGHT_VIEWS = (
    Plot("altitude", "m", (Series(_state("altitude"), "altitude"),)),
    Plot("velocity", "m/s", (Series(_state("velocity"), "airspeed V"),)),
    Plot("flight-path angle", "rad", (Series(_state("flight_path_angle"), "gamma"),)),
    Plot("angle of attack: commanded and flown", "rad",
         (Series(f"{qos.COMMAND_TOPIC}.alpha", "commanded"), Series(_state("alpha"), "flown"))),
    Transitions("command source (AlphaCommand.SOURCE_*: 0 plan, 1 max-L/D, 2 CDPQEG, 3 CVQEG, 4 trained)",
                (Series(f"{qos.COMMAND_TOPIC}.source", "command source"),
                 Series(_status("active_source"), "guidance active source"))),
)
PLAN_VIEWS = (
    Plot("energy profile: the plan's predicted track and the flown one", "m/s",
         (Series(_plan("predicted_velocity"), "plan (latest)", _plan("predicted_energy_height"), latest=True),
          Series(_state("velocity"), "flown", _state("energy_height"))),
         x_label="energy height [m]"),
    Plot("learnt model factors", "1",
         (Series(_status("lift_scale"), "lift"), Series(_status("drag_scale"), "drag"),
          Series(_status("density_scale"), "density"))),
    Plot("wind estimate", "m/s",
         (Series(_status("tailwind"), "tailwind at the vehicle"), Series(_status("tailwind_sigma"), "1 sigma"),
          Series(_status("wind_scatter"), "scatter about the fitted line"))),
)
TABS = (("flight", FLIGHT_VIEWS), ("plan and estimate", PLAN_VIEWS))


def _topic_and_field(path: str) -> tuple[str, str, bool]:
    """``/topic.field[:]`` -> (topic, field, is an array)."""
    topic, _, field = path.partition(".")
    return topic, field.removesuffix("[:]"), field.endswith("[:]")


def message_paths() -> list[str]:
    """Every message path of the layout's views."""
    return [path for _, views in TABS for view in views for series in view.series
            for path in (series.path, series.x_path) if path]


def path_fields() -> dict[str, set[str]]:
    """The message fields each topic's paths name (for checking them against the message definitions)."""
    fields: dict[str, set[str]] = {}
    for path in message_paths():
        topic, field, _ = _topic_and_field(path)
        fields.setdefault(topic, set()).add(field.split(".")[0])
    return fields


def _plot_panel(view: Plot) -> fl.PlotPanel:
    expression = any(series.x_path for series in view.series)
    paths = [fl.PlotSeries(value=series.path, label=series.label, enabled=True,
                           timestamp_method=None if expression else "headerStamp",
                           x_value_path=series.x_path or None,
                           time_range=("latest" if series.latest else "all") if expression else None)
             for series in view.series]
    return fl.PlotPanel(title=view.title, config=fl.PlotConfig(
        paths=paths, x_axis_val="custom" if expression else "timestamp", x_axis_label=view.x_label,
        y_axis_label=view.y_label, show_legend=True, is_synced=not expression))


def _panel(view: Plot | Transitions):
    if isinstance(view, Transitions):
        return fl.StateTransitionsPanel(title=view.title, config=fl.StateTransitionsConfig(
            paths=[fl.StateTransitionsSeries(value=series.path, label=series.label, timestamp_method="headerStamp")
                   for series in view.series]))
    return _plot_panel(view)


def _column(panels: Iterable) -> fl.SplitContainer:
    return fl.SplitContainer(direction="column", items=[fl.SplitItem(proportion=1, content=p) for p in panels])


def foxglove_layout() -> fl.Layout:
    """The layout: a tab of the flight, one of the plan and the estimates, one of the guidance
    status and /diagnostics."""
    status_tab = fl.SplitContainer(direction="row", items=[
        fl.SplitItem(proportion=1, content=fl.Panel(panel_type="RawMessages", version=1, title="guidance status",
                                                     config={"topicPath": qos.STATUS_TOPIC, "expansion": "all"})),
        fl.SplitItem(proportion=1, content=_column([
            fl.DiagnosticsSummaryPanel(title="/diagnostics"),
            fl.DiagnosticsDetailPanel(title="diagnostic detail",
                                      config=fl.DiagnosticsDetailConfig(topic_to_render=qos.DIAGNOSTICS_TOPIC)),
        ])),
    ])
    tabs = [fl.TabItem(title=title, content=_column(_panel(view) for view in views)) for title, views in TABS]
    tabs.append(fl.TabItem(title="status and diagnostics", content=status_tab))
    return fl.Layout(content=fl.TabContainer(tabs=tabs))


def layout_json() -> str:
    """The layout file's text: the SDK's JSON, indented for review, with a final newline."""
    import json

    return json.dumps(json.loads(foxglove_layout().to_json()), indent=2) + "\n"


def draw_views(messages_by_topic: dict[str, list], title: str = ""):
    """The layout's plots from decoded messages (``{topic: [(log_time_ns, message), ...]}``, each
    message with a ``header``), one axis per view; returns the matplotlib figure."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    views = [view for _, tab in TABS for view in tab]
    figure, axes = plt.subplots((len(views) + 1) // 2, 2, figsize=(13, 2.6 * ((len(views) + 1) // 2)))
    for axis, view in zip(axes.flat, views):
        for series in view.series:
            x, y = _series_values(messages_by_topic, series)
            style = {"drawstyle": "steps-post"} if isinstance(view, Transitions) else {}
            if series.latest:  # the current plan over the flown history: on top, dashed
                style = {"linestyle": "--", "linewidth": 2.0, "zorder": 3}
            axis.plot(x, y, label=series.label, **({"linewidth": 1.0} | style))
        axis.set_title(view.title, fontsize=9)
        axis.set_xlabel(view.x_label if isinstance(view, Plot) else "sim time [s]", fontsize=8)
        axis.set_ylabel(view.y_label if isinstance(view, Plot) else "source", fontsize=8)
        axis.tick_params(labelsize=7)
        axis.grid(True, alpha=0.3)
        axis.legend(fontsize=7)
    for axis in axes.flat[len(views):]:
        axis.set_visible(False)
    if title:
        figure.suptitle(title, fontsize=10)
    figure.tight_layout()
    return figure


def _value(message, field: str):
    for part in field.split("."):
        message = getattr(message, part)
    return message


def _series_values(messages_by_topic: dict[str, list], series: Series) -> tuple[np.ndarray, np.ndarray]:
    """The series' (x, y); empty where the recording lacks its topic or field (an older recording)."""
    topic, field, array = _topic_and_field(series.path)
    messages = [message for _, message in messages_by_topic.get(topic, [])]
    x_field = _topic_and_field(series.x_path)[1] if series.x_path else ""
    if messages and not all(hasattr(messages[0], name.split(".")[0]) for name in (field, x_field) if name):
        messages = []
    if series.latest:
        messages = messages[-1:]
    if array:
        y = np.concatenate([np.asarray(_value(m, field), dtype=float) for m in messages]) if messages else np.array([])
    else:
        y = np.array([float(_value(m, field)) for m in messages])
    if x_field:
        x = np.concatenate([np.atleast_1d(np.asarray(_value(m, x_field), dtype=float)) for m in messages]) \
            if messages else np.array([])
    else:
        x = np.array([m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec for m in messages])
    return x, y
