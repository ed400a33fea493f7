"""What the figures of a flight report share: resolution, line styles, and how a figure is saved."""

from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # files only, never a display
import matplotlib.pyplot as plt  # noqa: E402

FIGURE_DPI = 100
FLOWN = {"linewidth": 1.4}
REFERENCE = {"linewidth": 1.0, "linestyle": "--", "color": "k"}
SCATTER = {"linewidth": 1.0, "linestyle": ":"}
RESERVE = {"linewidth": 1.0, "linestyle": "-."}


def save_figure(figure, title: str, path: Path, **title_options) -> None:
    """Give ``figure`` its title, write it to ``path`` at FIGURE_DPI and close it."""
    figure.suptitle(title, **title_options)
    figure.savefig(path, dpi=FIGURE_DPI)
    plt.close(figure)
