"""The report's ``atmosphere.png``: the air the vehicle met, from its states alone, against the guidance's
model atmosphere (the thesis's) and what the guidance learnt of it, by altitude."""

from pathlib import Path
from typing import TYPE_CHECKING

from taem_guidance.recording.figure_style import FLOWN, REFERENCE, SCATTER, save_figure  # first: the backend

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from taem_sim.atmosphere import piecewise_thermal, temperature_k  # noqa: E402

if TYPE_CHECKING:  # the report's histories, which import this module
    from taem_guidance.recording.report import EstimateHistory, StateHistory

ATMOSPHERE_FIGURE_NAME = "atmosphere.png"
ATMOSPHERE_FIGSIZE_IN = (11.0, 5.5)


def air_met(states: "StateHistory") -> tuple[np.ndarray, np.ndarray]:
    """The air the vehicle met, from its states alone: (density ratio to the thesis atmosphere, temperature
    minus the thesis's, K) at each state, by rho = 2 qbar / V^2 and a = V / Mach (V relative to the air)."""
    density = 2.0 * states.dynamic_pressure_psf / states.velocity_fps**2
    thesis_density, thesis_sound_speed, _ = piecewise_thermal(states.altitude_ft)
    return (density / thesis_density,
            temperature_k(states.velocity_fps / states.mach) - temperature_k(thesis_sound_speed))


def atmosphere_figure(states: "StateHistory", estimates: "EstimateHistory | None", atmosphere: str, title: str,
                      path: Path) -> None:
    """The truth's air (``atmosphere``: its words, "" if not recorded) against the guidance's model (the thesis
    atmosphere) and what guidance learnt, by altitude."""
    ratio, difference = air_met(states)
    figure, (density_axis, temperature_axis) = plt.subplots(1, 2, figsize=ATMOSPHERE_FIGSIZE_IN, sharey=True,
                                                            layout="constrained")
    altitude_kft = states.altitude_ft / 1000.0
    density_axis.plot(ratio, altitude_kft, label="truth (met by the vehicle)", **FLOWN)
    temperature_axis.plot(difference, altitude_kft, label="truth (met by the vehicle)", **FLOWN)
    density_axis.axvline(1.0, label="guidance model (thesis atmosphere)", **REFERENCE)
    temperature_axis.axvline(0.0, label="guidance model (thesis atmosphere)", **REFERENCE)
    if estimates is not None and estimates.time_s.size:
        learnt_altitude_kft = np.interp(estimates.time_s, states.time_s, altitude_kft)
        density_axis.plot(estimates.density_scale, learnt_altitude_kft, label="learnt density factor",
                          **SCATTER)
        # The speed of sound learnt, as a temperature: T is proportional to a^2.
        thesis_k = temperature_k(piecewise_thermal(np.interp(estimates.time_s, states.time_s,
                                                             states.altitude_ft))[1])
        temperature_axis.plot(thesis_k * (estimates.sound_speed_scale ** 2 - 1.0), learnt_altitude_kft,
                              label="learnt (speed of sound factor)", **SCATTER)
    density_axis.set_xlabel("Density / thesis atmosphere")
    temperature_axis.set_xlabel("Temperature − thesis atmosphere (K)")
    density_axis.set_ylabel("Altitude, h (1,000 ft)")
    for axis in (density_axis, temperature_axis):
        axis.grid(True, alpha=0.3)
        axis.legend(loc="best", fontsize=9)
    save_figure(figure, f"{title}: {atmosphere or 'the air met'}", path, fontsize=10)
