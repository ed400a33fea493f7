"""Earth-GRAM-style perturbations of a truth atmosphere, drawn per flight from its seed. No ROS.

GRAM, NASA's Global Reference Atmospheric Model, flies a mean atmosphere (a site and month, or a
profile such as a balloon's) plus random perturbations that are correlated in altitude; entry and
TAEM guidance are certified on thousands of such draws. ``Perturbations`` gives the truth three:

* **density**: rho(h) = rho_mean(h) exp(sigma x(h)), x a unit first-order Gauss-Markov process in
  altitude with correlation length L (for a small sigma, a relative departure of standard deviation
  sigma; the exponential keeps every draw positive);
* **temperature**: T(h) = T_mean(h) + sigma_T y(h), y an independent process of the same length,
  which moves the speed of sound, hence Mach at a given airspeed;
* a **jet stream**: W(h) = peak exp(-4 ln 2 ((h - h_jet) / thickness)^2) along the track
  (positive: tailwind), a layer whose full width at half its peak is ``thickness``: winter jets
  reach 100-170 ft/s at 30,000-40,000 ft in a layer a few thousand feet thick.

The processes are drawn once per flight at nodes every ``NODE_SPACING_FT`` from the ground to the
top of the flight envelope and are linear between them: a frozen profile, like the day's air
against its climatology. The streams are ``default_rng((seed, 1))`` and ``((seed, 2))``, apart from
the wind-profile error's ``default_rng(seed)``: adding perturbations leaves that error alone.
Units are the flight model's (ft, ft/s, K).
"""

import math
from dataclasses import dataclass

import numpy as np

from taem_sim.case import ALTITUDE_RANGE_FT

NODE_SPACING_FT = 250.0
# What each quantity allows (the node parameters and dispersion files read the same bounds).
DENSITY_SIGMA_RANGE = (0.0, 0.3)
TEMPERATURE_SIGMA_RANGE_K = (0.0, 25.0)
CORRELATION_RANGE_FT = (NODE_SPACING_FT, 1e6)
JET_PEAK_RANGE_FPS = (-400.0, 400.0)
# Jet-stream layers thinner than this would be sampled by too few of the truth table's nodes.
JET_THICKNESS_RANGE_FT = (4.0 * NODE_SPACING_FT, 1e6)
_DENSITY_STREAM, _TEMPERATURE_STREAM = 1, 2
_FOUR_LN2 = 4.0 * math.log(2.0)


@dataclass(frozen=True)
class Perturbations:
    """The perturbation quantities of one flight; the defaults are none.

    density_sigma             standard deviation of the density's relative departure (0.02 = 2 %)
    temperature_sigma_k       standard deviation of the temperature departure, K
    correlation_ft            correlation length in altitude of both departures, ft
    jet_peak_tailwind_fps     the jet stream's peak along-track wind, ft/s (negative: headwind)
    jet_altitude_ft           the altitude of its peak, ft
    jet_thickness_ft          its full width at half the peak, ft
    """

    density_sigma: float = 0.0
    temperature_sigma_k: float = 0.0
    correlation_ft: float = 15000.0
    jet_peak_tailwind_fps: float = 0.0
    jet_altitude_ft: float = 35000.0
    jet_thickness_ft: float = 8000.0

    def problems(self) -> list[str]:
        """Why these quantities are impossible (sentences naming the quantity and what is allowed)."""
        found = [f"{name} must be a finite number, got {value!r}" for name, value in vars(self).items()
                 if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value)]
        if found:
            return found
        for name, value, (low, high), unit in (
                ("density_sigma", self.density_sigma, DENSITY_SIGMA_RANGE, ""),
                ("temperature_sigma_k", self.temperature_sigma_k, TEMPERATURE_SIGMA_RANGE_K, " K"),
                ("correlation_ft", self.correlation_ft, CORRELATION_RANGE_FT, " ft"),
                ("jet_peak_tailwind_fps", self.jet_peak_tailwind_fps, JET_PEAK_RANGE_FPS, " ft/s"),
                ("jet_altitude_ft", self.jet_altitude_ft, ALTITUDE_RANGE_FT, " ft"),
                ("jet_thickness_ft", self.jet_thickness_ft, JET_THICKNESS_RANGE_FT, " ft")):
            if not low <= value <= high:
                found.append(f"{name} = {value:g}{unit} is outside the allowed range [{low:g}, {high:g}]{unit}")
        return found

    @property
    def any(self) -> bool:
        return self.density_sigma > 0.0 or self.temperature_sigma_k > 0.0 or self.jet_peak_tailwind_fps != 0.0

    def describe(self) -> str:
        """The perturbations in words, for the record of a flight ('' if none)."""
        parts = []
        if self.density_sigma > 0.0 or self.temperature_sigma_k > 0.0:
            parts.append(f"density {100.0 * self.density_sigma:.3g} % and temperature {self.temperature_sigma_k:.3g} K "
                         f"(1 sigma, correlated over {self.correlation_ft:,.0f} ft)")
        if self.jet_peak_tailwind_fps != 0.0:
            parts.append(f"a jet stream of {self.jet_peak_tailwind_fps:+.0f} ft/s at {self.jet_altitude_ft:,.0f} ft, "
                         f"{self.jet_thickness_ft:,.0f} ft thick")
        return "; ".join(parts)

    def draw(self, seed: int, altitude_ft: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """At ``altitude_ft``: (ln density factor, temperature departure K, jet tailwind ft/s) of the
        flight of ``seed``; the same seed gives the same profiles."""
        nodes_ft = np.arange(ALTITUDE_RANGE_FT[0], ALTITUDE_RANGE_FT[1] + NODE_SPACING_FT, NODE_SPACING_FT)
        altitude_ft = np.asarray(altitude_ft, dtype=float)
        step = NODE_SPACING_FT / self.correlation_ft
        density_nodes = gauss_markov((int(seed), _DENSITY_STREAM), nodes_ft.size, step)
        temperature_nodes = gauss_markov((int(seed), _TEMPERATURE_STREAM), nodes_ft.size, step)
        density = self.density_sigma * np.interp(altitude_ft, nodes_ft, density_nodes)
        temperature = self.temperature_sigma_k * np.interp(altitude_ft, nodes_ft, temperature_nodes)
        jet = self.jet_peak_tailwind_fps * np.exp(-_FOUR_LN2 * ((altitude_ft - self.jet_altitude_ft)
                                                                / self.jet_thickness_ft) ** 2)
        return density, temperature, jet


def gauss_markov(entropy: int | tuple[int, int], count: int, spacing_over_length: float) -> np.ndarray:
    """``count`` nodes of a stationary unit first-order Gauss-Markov process (AR(1), every node of
    variance 1), nodes ``spacing_over_length`` correlation lengths apart, from ``default_rng(entropy)``."""
    correlation = math.exp(-spacing_over_length)
    draws = np.random.default_rng(entropy).standard_normal(count)
    values = np.empty(count)
    values[0] = draws[0]
    innovation = math.sqrt(1.0 - correlation * correlation)
    for k in range(1, count):
        values[k] = correlation * values[k - 1] + innovation * draws[k]
    return values
