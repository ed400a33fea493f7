"""The prediction model's atmosphere: factors on the thesis atmosphere against altitude. No ROS.

The predictor (``taem_guidance.prediction.predict``) flies the thesis atmosphere unless a
``ModelAir`` says otherwise: on a uniform altitude grid, a factor f(h) on the thesis's density,
a factor s(h) on its speed of sound, and a tailwind w(h) added to the model's wind line. Factors
rather than absolute values because what guidance learns in flight is a ratio (the density met
over the model's, ``taem_guidance.estimation``), and because with none the kernels' arithmetic
is the thesis's to the bit. Three sources:

* a profile (``taem_sim.air_profile``): a forecast or balloon profile handed to guidance_node;
* the truth's ``AirTable``: the PERFECT-KNOWLEDGE oracle of the campaigns only
  (``taem_guidance.campaign.reference``), never the guidance;
* ``blended``: a model whose factor at the vehicle is what guidance has learnt there and relaxes
  with depth below it to the prior model (the estimator's picture of the air below).

Between grid nodes linear, beyond them the end values held. Units: ft, ft/s; factors dimensionless.
"""

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from taem_sim.air_profile import AirProfile
from taem_sim.air_table import AirTable
from taem_sim.atmosphere import density_slug_ft3, piecewise_thermal, sound_speed_fps
from taem_sim.constants import FT_TO_M

GRID_START_FT = 0.0
GRID_STEP_FT = 500.0
GRID_END_FT = 100_000.0
GRID_FT = np.arange(GRID_START_FT, GRID_END_FT + GRID_STEP_FT / 2, GRID_STEP_FT)
# Where the factors of ``ModelAir`` start in the kernels' model array: [lift, drag, density scale,
# W0, shear, n, h0, dh, f (n), s (n), w (n)].
ARRAY_HEADER = 5


@dataclass(frozen=True)
class ModelAir:
    """Factors on the thesis atmosphere's density and speed of sound, and a tailwind (ft/s), at ``GRID_FT``."""

    source: str
    density_factor: tuple[float, ...]
    sound_speed_factor: tuple[float, ...]
    tailwind_fps: tuple[float, ...]

    def __post_init__(self) -> None:
        for name in ("density_factor", "sound_speed_factor", "tailwind_fps"):
            values = np.asarray(getattr(self, name), dtype=float)
            if values.shape != GRID_FT.shape or not np.all(np.isfinite(values)):
                raise ValueError(f"{name} must be {GRID_FT.size} finite numbers (one per grid altitude)")
        for name in ("density_factor", "sound_speed_factor"):
            if min(getattr(self, name)) <= 0.0:
                raise ValueError(f"{name} must be > 0 everywhere")

    def kernel_tail(self) -> np.ndarray:
        """What follows the model array's header: n, h0, dh, then f, s and w."""
        return np.concatenate(([GRID_FT.size, GRID_START_FT, GRID_STEP_FT], self.density_factor,
                               self.sound_speed_factor, self.tailwind_fps))


def _thesis_at(altitude_ft: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    density, sound_speed, _ = piecewise_thermal(altitude_ft)
    return density, sound_speed


def from_profile(profile: AirProfile) -> ModelAir:
    """A forecast: ``profile`` against the thesis atmosphere (beyond its rows: its end rows' ratios)."""
    altitude_m = np.clip(GRID_FT * FT_TO_M, profile.altitude_m[0], profile.altitude_m[-1])
    density_kg_m3, temperature_k, tailwind_m_s = profile.at(altitude_m)
    held_ft = altitude_m / FT_TO_M
    density, sound_speed = _thesis_at(held_ft)
    return ModelAir(profile.source, tuple(density_slug_ft3(density_kg_m3) / density),
                    tuple(sound_speed_fps(temperature_k) / sound_speed), tuple(tailwind_m_s / FT_TO_M))


def from_air_table(table: AirTable) -> ModelAir:
    """PERFECT KNOWLEDGE: the truth's air as the predictor's model (the campaigns' oracle only)."""
    density, sound_speed, tailwind = table.at(GRID_FT)
    thesis_density, thesis_sound_speed = _thesis_at(GRID_FT)
    return ModelAir(table.source, tuple(density / thesis_density), tuple(sound_speed / thesis_sound_speed),
                    tuple(tailwind))


def blended(prior: ModelAir | None, altitude_ft: float, density_factor: float, sound_speed_factor: float,
            depth_ft: float) -> ModelAir:
    """The air below ``altitude_ft`` as guidance pictures it: the factors learnt there (relative to
    ``prior``; None: the thesis atmosphere), their departure from the prior decaying as
    exp(-(altitude_ft - h) / depth_ft) below (and held above), on top of the prior's shape."""
    below_ft = np.maximum(altitude_ft - GRID_FT, 0.0)
    weight = np.exp(-below_ft / depth_ft) if math.isfinite(depth_ft) else np.ones_like(GRID_FT)
    density = np.ones_like(GRID_FT) if prior is None else np.asarray(prior.density_factor)
    sound = np.ones_like(GRID_FT) if prior is None else np.asarray(prior.sound_speed_factor)
    wind = np.zeros_like(GRID_FT) if prior is None else np.asarray(prior.tailwind_fps)
    source = "the thesis atmosphere" if prior is None else prior.source
    return ModelAir(f"{source}, learnt at {altitude_ft:,.0f} ft", tuple(density * density_factor ** weight),
                    tuple(sound * sound_speed_factor ** weight), tuple(wind))


@njit(cache=True, inline="always")
def air_factors(altitude_ft, model):
    """(f, df/dh, s, ds/dh, w, dw/dh) of the model array's ``ModelAir`` at ``altitude_ft``; none: the thesis's."""
    if model.size <= ARRAY_HEADER:
        return 1.0, 0.0, 1.0, 0.0, 0.0, 0.0
    n = int(model[ARRAY_HEADER])
    start, step = model[ARRAY_HEADER + 1], model[ARRAY_HEADER + 2]
    base = ARRAY_HEADER + 3
    position = (altitude_ft - start) / step
    if position <= 0.0 or position >= n - 1:
        k = 0 if position <= 0.0 else n - 1
        return model[base + k], 0.0, model[base + n + k], 0.0, model[base + 2 * n + k], 0.0
    k = int(position)
    weight = position - k
    f_rise = model[base + k + 1] - model[base + k]
    s_rise = model[base + n + k + 1] - model[base + n + k]
    w_rise = model[base + 2 * n + k + 1] - model[base + 2 * n + k]
    return (model[base + k] + weight * f_rise, f_rise / step, model[base + n + k] + weight * s_rise, s_rise / step,
            model[base + 2 * n + k] + weight * w_rise, w_rise / step)
