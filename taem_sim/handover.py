"""How steadily a flight arrives at the approach-and-landing interface: the hand-over's flight-path
angle rate, which an approach-and-landing guidance must capture its glide slope from.

One definition for every reader of a flight (``taem fly --json``'s ``final``, ``taem report``, a
campaign's rows): the least-squares slope of gamma over the last ``HANDOVER_SPAN_S`` of states.
"""

import math

import numpy as np

HANDOVER_SPAN_S = 1.0


def flight_path_angle_rate_deg_s(time_s: np.ndarray, flight_path_angle_deg: np.ndarray,
                                 span_s: float = HANDOVER_SPAN_S) -> float:
    """dgamma/dt at the end of a flight (deg/s): the least-squares slope of ``flight_path_angle_deg`` over
    the states of the last ``span_s`` (at least the last two; NaN with fewer than two states)."""
    time_s, gamma_deg = np.asarray(time_s, dtype=float), np.asarray(flight_path_angle_deg, dtype=float)
    if time_s.size < 2:
        return math.nan
    last = time_s >= time_s[-1] - span_s
    if np.count_nonzero(last) < 2:
        last = np.arange(time_s.size) >= time_s.size - 2
    return float(np.polyfit(time_s[last], gamma_deg[last], 1)[0])
