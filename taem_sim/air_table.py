"""The truth's air as a table: what the truth vehicle's kernels fly. No ROS.

An ``AirTable`` is density, temperature and along-track wind at ascending altitudes in the flight
model's units, the form ``taem_sim.atmosphere.tabulated`` evaluates inside the compiled RK4 step.
``truth_air`` builds it from a flight's atmosphere and perturbations:

* the thesis atmosphere and no perturbations: the empty table, which *is* the thesis atmosphere
  (``piecewise_thermal``, to the bit: every thesis result stays pinned);
* a profile (a file or NRLMSIS, ``taem_sim.air_profile``) and no perturbations: the profile's own
  rows, density log-linear and temperature and wind linear between them, as the file format says;
* with perturbations (``taem_sim.air_perturbations``): the profile's rows (or the thesis atmosphere)
  and every perturbation node inside them, each carrying the mean times the perturbation.

The density scale factor of ``Dispersions`` applies on top, in the truth's step. Outside the rows
the thesis atmosphere continues with the end rows' density ratio and temperature difference.
Units: ft, slug/ft^3, K, ft/s.
"""

from dataclasses import dataclass

import numpy as np

from taem_sim.air_perturbations import NODE_SPACING_FT, Perturbations
from taem_sim.air_profile import AirProfile, ProfileError, thesis_profile
from taem_sim.atmosphere import density_slug_ft3, piecewise_thermal, tabulated, temperature_k
from taem_sim.case import ALTITUDE_RANGE_FT, FlightCase
from taem_sim.constants import FT_TO_M, M_TO_FT

THESIS_SOURCE = "the thesis atmosphere (atmos.m)"


@dataclass(frozen=True, eq=False)
class AirTable:
    """Rows of the truth's air (ascending altitude) and its continuation beyond them; no rows: the thesis's."""

    source: str
    altitude_ft: np.ndarray
    ln_density_slug_ft3: np.ndarray
    temperature_k: np.ndarray
    tailwind_fps: np.ndarray
    edges: np.ndarray  # (ln density ratio, temperature difference K) to the thesis below the rows, then above

    @property
    def is_thesis(self) -> bool:
        return self.altitude_ft.size == 0

    @property
    def kernel_args(self) -> tuple[np.ndarray, ...]:
        """The tuple ``tabulated`` takes."""
        return (self.altitude_ft, self.ln_density_slug_ft3, self.temperature_k, self.tailwind_fps, self.edges)

    def at(self, altitude_ft) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(density slug/ft^3, speed of sound ft/s, tailwind ft/s) at ``altitude_ft`` (vectorized)."""
        h = np.atleast_1d(np.asarray(altitude_ft, dtype=float))
        values = np.array([tabulated(float(x), self.kernel_args)[:3] for x in h]).reshape(h.size, 3)
        return values[:, 0], values[:, 1], values[:, 2]

    def against_thesis(self, altitude_ft) -> tuple[np.ndarray, np.ndarray]:
        """(density ratio to the thesis atmosphere, temperature minus the thesis's, K) at ``altitude_ft``."""
        h = np.atleast_1d(np.asarray(altitude_ft, dtype=float))
        density, sound_speed, _ = self.at(h)
        thesis_density, thesis_sound_speed, _ = piecewise_thermal(h)
        return density / thesis_density, temperature_k(sound_speed) - temperature_k(thesis_sound_speed)


THESIS_AIR = AirTable(THESIS_SOURCE, *(np.empty(0) for _ in range(4)), np.zeros(4))


def flight_span_ft(case: FlightCase) -> tuple[float, float]:
    """The altitudes a flight of ``case`` needs its atmosphere to cover: the A&L interface's to TAEM start's."""
    return min(case.final_altitude_ft, case.altitude_ft), case.altitude_ft


def truth_air(profile: AirProfile | None, perturbations: Perturbations = Perturbations(), seed: int = 0,
              case: FlightCase | None = None) -> AirTable:
    """The table the truth flies: ``profile`` (None: the thesis atmosphere) with ``perturbations`` drawn
    from ``seed``. With ``case``, a profile that does not cover the flight's altitudes is refused
    (ProfileError, one line naming the profile and the span)."""
    if profile is not None and case is not None:
        low_ft, high_ft = flight_span_ft(case)
        profile.require_coverage(low_ft * FT_TO_M, high_ft * FT_TO_M)
    if profile is None and not perturbations.any:
        return THESIS_AIR
    if profile is None:
        grid_m = np.arange(ALTITUDE_RANGE_FT[0], ALTITUDE_RANGE_FT[1] + NODE_SPACING_FT, NODE_SPACING_FT) * FT_TO_M
        profile = thesis_profile(grid_m)
        source = THESIS_SOURCE
    else:
        source = profile.source
    rows_m = profile.altitude_m
    if perturbations.any:
        grid_m = np.arange(0.0, ALTITUDE_RANGE_FT[1] + NODE_SPACING_FT, NODE_SPACING_FT) * FT_TO_M
        inside = grid_m[(grid_m > rows_m[0]) & (grid_m < rows_m[-1])]
        rows_m = np.union1d(rows_m, inside)
    density_kg_m3, kelvin, tailwind_m_s = profile.at(rows_m)
    altitude_ft = rows_m * M_TO_FT
    ln_density = np.log(density_slug_ft3(density_kg_m3))
    tailwind_fps = tailwind_m_s * M_TO_FT
    if perturbations.any:
        ln_factor, temperature_offset_k, jet_fps = perturbations.draw(seed, altitude_ft)
        ln_density = ln_density + ln_factor
        kelvin = kelvin + temperature_offset_k
        tailwind_fps = tailwind_fps + jet_fps
        source = f"{source} with perturbations: {perturbations.describe()} (seed {seed})"
        if np.any(kelvin <= 0.0):
            raise ProfileError(f"{source}: a temperature perturbation reaches {kelvin.min():.1f} K")
    # Beyond the rows: the thesis atmosphere with the end rows' density ratio and temperature difference.
    thesis_density, thesis_sound_speed, _ = piecewise_thermal(altitude_ft[[0, -1]])
    ln_ratio = ln_density[[0, -1]] - np.log(thesis_density)
    difference_k = kelvin[[0, -1]] - temperature_k(thesis_sound_speed)
    edges = np.array([ln_ratio[0], difference_k[0], ln_ratio[1], difference_k[1]])
    return AirTable(source, altitude_ft, ln_density, kelvin, tailwind_fps, edges)
