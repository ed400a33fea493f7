"""The ground track of a flight in the TAEM frame, for the flight report (``ground_track.png``).

The TAEM frame (``msg_defs/msg/VehicleState.msg``): origin on the runway plane below the vehicle at
TAEM start, x (downrange) along its initial heading, y (crossrange) to the left of it, z up. The
track is drawn as seen from above with x to the right, so that left of the track is up on the page,
over the footprint of the first plan (/taem/footprint) when the recording has one; beside it, the
heading and the bank flown against time.
"""

from pathlib import Path
from typing import Protocol

from taem_guidance.recording.figure_style import FLOWN, save_figure  # first: it picks the file-only backend

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

GROUND_TRACK_FIGURE_NAME = "ground_track.png"
GROUND_TRACK_FIGSIZE_IN = (12.0, 6.0)
FT_PER_NMI = 6076.12


class TrackStates(Protocol):
    """What the figure reads of a recording's states (``report.StateHistory``)."""

    time_s: np.ndarray
    downrange_ft: np.ndarray
    crossrange_ft: np.ndarray
    heading_deg: np.ndarray
    bank_deg: np.ndarray


def ground_track_figure(states: TrackStates, title: str, path: Path,
                        footprint_ft: tuple[tuple[float, float], ...] = ()) -> None:
    """Write the ground track (nmi, equal axes) over ``footprint_ft`` (an edge ring, ft; none: not drawn), the
    heading and the bank (deg) against time to ``path``."""
    figure = plt.figure(figsize=GROUND_TRACK_FIGSIZE_IN, layout="constrained")
    track_axis, heading_axis, bank_axis = figure.subplot_mosaic([["track", "heading"], ["track", "bank"]],
                                                                width_ratios=[1.6, 1.0]).values()
    x_nmi, y_nmi = states.downrange_ft / FT_PER_NMI, states.crossrange_ft / FT_PER_NMI
    if footprint_ft:
        ring = np.array([*footprint_ft, footprint_ft[0]]) / FT_PER_NMI
        track_axis.fill(ring[:, 0], ring[:, 1], alpha=0.15, color="tab:green", label="footprint of the first plan")
    track_axis.plot(x_nmi, y_nmi, label="flown", **FLOWN)
    track_axis.plot(x_nmi[:1], y_nmi[:1], "o", color="k", label="TAEM start")
    track_axis.plot(x_nmi[-1:], y_nmi[-1:], "s", color="k", label="end (A&L interface)")
    track_axis.set_aspect("equal", adjustable="datalim")
    track_axis.set_xlabel("Downrange x (nmi)")
    track_axis.set_ylabel("Crossrange y (nmi, left of the initial track)")
    track_axis.legend(loc="best", fontsize=9)
    for axis, values, label in ((heading_axis, states.heading_deg, "Heading ψ (deg, left +)"),
                                (bank_axis, states.bank_deg, "Bank σ (deg, right wing down +)")):
        axis.plot(states.time_s, values, **FLOWN)
        axis.set_ylabel(label)
    bank_axis.set_xlabel("Time since TAEM start, t (s)")
    for axis in (track_axis, heading_axis, bank_axis):
        axis.grid(True, alpha=0.3)
    save_figure(figure, title, path)
