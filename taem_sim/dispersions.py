"""Truth dispersions: how the simulated vehicle and its air differ from the guidance model.

The guidance predicts with the nominal model of ``taem_sim.dynamics`` (no wind, nominal
aerodynamics and density, alpha followed instantly). The truth vehicle of ``taem_sim.truth``
flies with a ``Dispersions``:

* a horizontal wind along the track, W(h) = W_0 + (dW/dh) h + w'(h): a surface value, a linear
  shear, and an optional random wind-profile error w'(h) (positive W = tailwind, negative =
  headwind). w'(h) is a first-order Gauss-Markov process in altitude (standard deviation
  ``wind_noise_sigma_fps``, correlation length ``wind_noise_correlation_ft``), drawn once from
  ``seed`` at nodes every ``WIND_NOISE_NODE_SPACING_FT`` and linear between them: a frozen
  profile, like the difference between the forecast and the air actually met. Same seed, same
  profile, same flight.
* scale factors on lift, drag and air density;
* the angle-of-attack response: a first-order lag (time constant, s) with a rate limit (deg/s)
  between the commanded and the flown alpha (``alpha_response_deg``);
* the atmosphere: the thesis's, a profile file or NRLMSIS (``taem_sim.air_profile.Atmosphere``),
  with Earth-GRAM-style perturbations and a jet stream (``taem_sim.air_perturbations``) drawn from
  ``seed``; ``air_table`` is what the truth then flies (``taem_sim.air_table``).

Units are those of the flight model: ft, ft/s, deg for alpha, s.
"""

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from taem_sim.air_perturbations import Perturbations, gauss_markov
from taem_sim.air_profile import Atmosphere
from taem_sim.air_table import AirTable, truth_air
from taem_sim.case import ALTITUDE_RANGE_FT, FlightCase

# Resolution of the random wind-profile error; the correlation length may not be shorter.
WIND_NOISE_NODE_SPACING_FT = 100.0


@njit(cache=True)
def wind_at(altitude_ft, surface_tailwind_fps, tailwind_shear_per_s, node_spacing_ft, noise_fps):
    """Tailwind W (ft/s) and its gradient dW/dh (1/s) at ``altitude_ft`` (a scalar).

    ``noise_fps`` is the wind-profile error at altitudes 0, spacing, 2 spacing, ...; it is linear
    between nodes and held constant outside them.
    """
    position = altitude_ft / node_spacing_ft
    last = noise_fps.size - 1
    if position <= 0.0:
        noise, noise_gradient = noise_fps[0], 0.0
    elif position >= last:
        noise, noise_gradient = noise_fps[last], 0.0
    else:
        k = int(position)
        rise = noise_fps[k + 1] - noise_fps[k]
        noise = noise_fps[k] + (position - k) * rise
        noise_gradient = rise / node_spacing_ft
    return (surface_tailwind_fps + tailwind_shear_per_s * altitude_ft + noise,
            tailwind_shear_per_s + noise_gradient)


@njit(cache=True)
def alpha_response_deg(alpha_start_deg, alpha_command_deg, elapsed_s, time_constant_s, rate_limit_deg_s):
    """Alpha flown (deg) ``elapsed_s`` after the command was set, the command being held since.

    Exact solution of dalpha/dt = clip((command - alpha) / tau, -rate, +rate): the rate-limited
    ramp while the lag would ask for more than the rate limit, then the exponential approach.
    tau = 0 is a pure rate limit; rate = inf a pure lag; both: alpha jumps to the command.
    """
    error = alpha_command_deg - alpha_start_deg
    size = abs(error)
    direction = 1.0 if error >= 0.0 else -1.0
    if math.isinf(rate_limit_deg_s):
        ramp_time, remaining = 0.0, size
    else:
        # The lag's own rate, |error| / tau, exceeds the limit until |error| = rate * tau.
        band = rate_limit_deg_s * time_constant_s
        ramp_time = (size - band) / rate_limit_deg_s if size > band else 0.0
        remaining = min(size, band)
    if elapsed_s < ramp_time:
        return alpha_start_deg + direction * rate_limit_deg_s * elapsed_s
    if time_constant_s == 0.0:
        return alpha_command_deg
    return alpha_command_deg - direction * remaining * math.exp(-(elapsed_s - ramp_time) / time_constant_s)


@dataclass(frozen=True)
class WindProfile:
    """A drawn wind profile W(h): surface tailwind, linear shear and the wind-profile error nodes along
    the initial track, and a crosswind (to its left) with a linear shear."""

    surface_tailwind_fps: float
    tailwind_shear_per_s: float
    node_spacing_ft: float
    noise_fps: np.ndarray
    crosswind_fps: float = 0.0
    crosswind_shear_per_s: float = 0.0

    def at(self, altitude_ft: float) -> tuple[float, float]:
        """(W ft/s, dW/dh 1/s) at ``altitude_ft``."""
        return wind_at(altitude_ft, self.surface_tailwind_fps, self.tailwind_shear_per_s, self.node_spacing_ft,
                       self.noise_fps)


def _require(condition: bool, message: str) -> None:
    if not condition:
        raise ValueError(message)


@dataclass(frozen=True)
class Dispersions:
    """Differences of the truth from the guidance model; the defaults are none at all.

    tailwind_fps              W at h = 0, ft/s (negative: headwind)
    tailwind_shear_per_s      dW/dh, (ft/s)/ft
    crosswind_fps             wind across the initial track at h = 0, ft/s (positive: blowing to its left)
    crosswind_shear_per_s     its gradient with altitude, (ft/s)/ft
    wind_noise_sigma_fps      standard deviation of the random wind-profile error, ft/s (0: none)
    wind_noise_correlation_ft its correlation length in altitude, ft
    lift_scale, drag_scale    factors on C_L and C_D (> 0)
    density_scale             factor on the air density (> 0)
    alpha_time_constant_s     first-order lag of the flown alpha behind the command, s (0: none)
    alpha_rate_limit_deg_s    largest |dalpha/dt| flown, deg/s (inf: none)
    seed                      seed of the random wind-profile error and the atmosphere's perturbations
                              (integer >= 0)
    atmosphere                the mean atmosphere (``Atmosphere``: the thesis's, a profile file or NRLMSIS)
    density_perturbation_sigma, temperature_perturbation_sigma_k, perturbation_correlation_ft,
    jet_peak_tailwind_fps, jet_altitude_ft, jet_thickness_ft
                              its perturbations (``Perturbations``: 0 sigma and no jet, none)
    """

    tailwind_fps: float = 0.0
    tailwind_shear_per_s: float = 0.0
    crosswind_fps: float = 0.0
    crosswind_shear_per_s: float = 0.0
    wind_noise_sigma_fps: float = 0.0
    wind_noise_correlation_ft: float = 2000.0
    lift_scale: float = 1.0
    drag_scale: float = 1.0
    density_scale: float = 1.0
    alpha_time_constant_s: float = 0.0
    alpha_rate_limit_deg_s: float = math.inf
    seed: int = 0
    atmosphere: Atmosphere = Atmosphere()
    density_perturbation_sigma: float = 0.0
    temperature_perturbation_sigma_k: float = 0.0
    perturbation_correlation_ft: float = Perturbations.correlation_ft
    jet_peak_tailwind_fps: float = 0.0
    jet_altitude_ft: float = Perturbations.jet_altitude_ft
    jet_thickness_ft: float = Perturbations.jet_thickness_ft

    def __post_init__(self) -> None:
        for name in ("tailwind_fps", "tailwind_shear_per_s", "crosswind_fps", "crosswind_shear_per_s",
                     "wind_noise_sigma_fps", "wind_noise_correlation_ft",
                     "lift_scale", "drag_scale", "density_scale", "alpha_time_constant_s"):
            value = getattr(self, name)
            _require(isinstance(value, (int, float)) and math.isfinite(value),
                     f"{name} must be a finite number, got {value!r}")
        for name in ("lift_scale", "drag_scale", "density_scale"):
            value = getattr(self, name)
            _require(value > 0.0, f"{name} must be > 0 (1 = nominal), got {value:g}")
        _require(self.wind_noise_sigma_fps >= 0.0,
                 f"wind_noise_sigma_fps must be >= 0 (0 = no wind-profile error), got {self.wind_noise_sigma_fps:g}")
        _require(self.wind_noise_correlation_ft >= WIND_NOISE_NODE_SPACING_FT,
                 f"wind_noise_correlation_ft must be >= {WIND_NOISE_NODE_SPACING_FT:g} ft (the node spacing of the "
                 f"wind-profile error), got {self.wind_noise_correlation_ft:g}")
        _require(self.alpha_time_constant_s >= 0.0,
                 f"alpha_time_constant_s must be >= 0 (0 = no lag), got {self.alpha_time_constant_s:g}")
        rate = self.alpha_rate_limit_deg_s
        _require(isinstance(rate, (int, float)) and not math.isnan(rate) and rate > 0.0,
                 f"alpha_rate_limit_deg_s must be > 0 (inf = no limit), got {rate!r}")
        _require(isinstance(self.seed, int) and not isinstance(self.seed, bool) and self.seed >= 0,
                 f"seed must be an integer >= 0, got {self.seed!r}")
        _require(isinstance(self.atmosphere, Atmosphere), f"atmosphere must be an Atmosphere, got {self.atmosphere!r}")
        problems = self.perturbations.problems()
        _require(not problems, "; ".join(problems))

    @property
    def perturbations(self) -> Perturbations:
        return Perturbations(self.density_perturbation_sigma, self.temperature_perturbation_sigma_k,
                             self.perturbation_correlation_ft, self.jet_peak_tailwind_fps, self.jet_altitude_ft,
                             self.jet_thickness_ft)

    def air_table(self, case: FlightCase | None = None) -> AirTable:
        """The air the truth flies: the atmosphere with its perturbations drawn from ``seed``; with ``case``,
        an atmosphere that does not cover the flight's altitudes is refused (ProfileError)."""
        return truth_air(self.atmosphere.profile(), self.perturbations, self.seed, case)

    def wind_profile(self) -> WindProfile:
        """Draw the wind profile: the same seed always gives the same profile."""
        count = int(math.ceil(ALTITUDE_RANGE_FT[1] / WIND_NOISE_NODE_SPACING_FT)) + 1
        noise = gauss_markov(self.seed, count, WIND_NOISE_NODE_SPACING_FT / self.wind_noise_correlation_ft)
        return WindProfile(float(self.tailwind_fps), float(self.tailwind_shear_per_s), WIND_NOISE_NODE_SPACING_FT,
                           noise * self.wind_noise_sigma_fps, float(self.crosswind_fps),
                           float(self.crosswind_shear_per_s))
