"""What the guidance learns about the vehicle and its air while it flies, from the state stream only.

FNPEG's lesson (GNC_PRACTICE.md): the predictor must fly the vehicle it has, not the one in the
tables. The model (``taem_sim.dynamics``) is corrected by five numbers, the ones the predictor
and the optimizer take: factors on lift and drag, a factor on air density, and an along-track
wind W(h) = W_0 + (dW/dh) h. ``ModelEstimator`` infers them from consecutive vehicle states
(air-relative V and gamma, altitude, downrange, dynamic pressure and the flown alpha), never from
the truth:

* density: the published dynamic pressure holds the true density, rho = 2 q / V^2, against the
  model atmosphere's rho(h);
* wind: the ground speed dR/dt (downrange over one sample interval) minus the air-relative
  V cos(gamma) (trapezoidal over the same interval) is the along-track wind at the mid altitude;
* lift and drag per unit mass from the point-mass equations (``dynamics.time_rates``) solved for
  the forces with central differences of V and gamma over two intervals, including the shear
  terms with the wind's own rate dW/dt:
  D/m = -dV/dt - g sin(gamma) - dW/dt cos(gamma), L/m = V dgamma/dt + g cos(gamma) - dW/dt sin(gamma),
  against the model's forces at the flown alpha, the Mach number and the measured dynamic pressure
  (so that the density error does not leak into the aerodynamic factors).

Differentiating a 10 Hz signal amplifies its noise, so no instantaneous force is used: each
factor is a fading-memory (exponentially weighted, time constant tau) least-squares fit of the
measured force on the model's, k = sum(w x y) / sum(w x^2), which weights each sample by the
model force it explains (a small lift at low alpha says little about the lift factor). The wind
is a fading-memory straight-line fit W = W_0 + s h with a prior on the shear s (ridge), so a
short stretch of altitude cannot make the extrapolated shear wild.

The line cannot follow the wind-profile error, correlated over a few thousand feet of altitude: what
the vehicle meets now departs from it, and will still depart below in the mean (for an error
correlated over L, by d exp(-dh / L)). The departure at the vehicle, the wind measured over the last
WIND_DEPARTURE_AVERAGE_S less the line, is carried in the model's wind as a constant, its mean over
the descent left (``ModelEstimate.wind_departure_fps``; guidance parameter wind_departure_depth_m,
to a runway by default), so that the predicted ground track drifts as it is expected to.

Uncertainty (1 sigma) of a factor: the weighted least-squares standard error, the residual
variance times sum(w^2 x^2) / (sum(w x^2))^2, with the prior's sigma until MIN_SAMPLES
measurements have been taken; of the wind: the fit's covariance propagated to the current
altitude. The wind's scatter (the RMS of its measurements about the line) is the wind-profile
error the line cannot follow: what the guidance keeps a reserve against (``guidance``).
Estimates that are not finite or leave the physically meaningful range are not used
(``ModelEstimate.model`` falls back to the prior). ``ModelEstimate.model`` is what prediction and
optimization fly with (``predict.PredictionModel``): each estimate weighed against its prior by
the two uncertainties, so that a young, uncertain estimate stays near nominal.

Units: ft, ft/s, s, rad; scale factors are dimensionless (1 = the model).
"""

import math
from collections import deque
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numba import njit

from taem_guidance.prediction import model_air
from taem_guidance.prediction.model_air import ModelAir, air_factors
from taem_guidance.prediction.predict import PredictionModel
from taem_sim.aero import polynomial_coefficients
from taem_sim.atmosphere import piecewise_thermal_scalar
from taem_sim.constants import DEG_TO_RAD, GRAVITY_FPS2, MASS_SLUG, WING_AREA_FT2

# Fading memory of the factor and wind fits: the truth's errors are slow (a vehicle's lift error
# drifts with Mach over minutes), the flight lasts 10-15 minutes and a plan is solved every minute.
FACTOR_TIME_CONSTANT_S = 30.0
WIND_TIME_CONSTANT_S = 60.0
# Before this many force or wind measurements (1 s at 10 Hz) an estimate is its prior.
MIN_SAMPLES = 10
# Prior 1-sigma of the factors (GNC teams carry 10-20 % 3-sigma on C_L and C_D, 5-10 % on density)
# and of the wind (tens of ft/s) and its shear (tens of ft/s over the 60,000 ft of the glide).
FACTOR_PRIOR_SIGMA = 0.05
WIND_PRIOR_SIGMA_FPS = 30.0
SHEAR_PRIOR_SIGMA_PER_S = 5e-4
# The scatter of a wind measurement about the fitted line (the wind-profile error the line cannot
# follow), which weighs the shear prior against the measurements.
WIND_MEASUREMENT_SIGMA_FPS = 5.0
# Factors outside this range are not a vehicle this model can describe: not used.
FACTOR_RANGE = (0.3, 3.0)
# A speed-of-sound factor this close to 1 is 1 (the thesis atmosphere's, to round-off): no model air.
UNIT_FACTOR_TOLERANCE = 1e-9
# Consecutive states further apart than this (a gap, a restart) are not differentiated.
MAX_SAMPLE_INTERVAL_S = 1.0
# Time constant of the average of the measured wind whose departure from the line is carried below
# the vehicle (``ModelEstimate.wind_departure_depth_ft``): a few samples, against the differences' noise.
WIND_DEPARTURE_AVERAGE_S = 1.0
# Altitudes about which the wind is fitted, for conditioning (the middle of the glide).
WIND_REFERENCE_ALTITUDE_FT = 30000.0


@dataclass(frozen=True)
class StateMeasurement:
    """One vehicle state as the estimator needs it (air-relative V and gamma, the flown alpha)."""

    time_s: float
    velocity_fps: float
    flight_path_angle_rad: float
    altitude_ft: float
    range_ft: float
    dynamic_pressure_psf: float
    alpha_deg: float
    mach: float = math.nan   # NaN: unknown (then no speed-of-sound factor is learnt)
    heading_rad: float = 0.0  # of the air-relative velocity, from the initial track (x), positive left
    bank_deg: float = 0.0     # flown, positive right wing down


@dataclass(frozen=True)
class ModelEstimate:
    """The estimates, each with its 1-sigma uncertainty, and the wind at ``altitude_ft``."""

    lift_scale: float
    lift_scale_sigma: float
    drag_scale: float
    drag_scale_sigma: float
    density_scale: float
    density_scale_sigma: float
    surface_tailwind_fps: float
    tailwind_shear_per_s: float
    altitude_ft: float           # where the wind below was evaluated (the last state's altitude)
    tailwind_fps: float
    tailwind_sigma_fps: float
    samples: int                 # force measurements taken
    # RMS of the wind measurements about the fitted line over its memory: the wind-profile error the
    # line cannot follow, and so what the wind may still do unforeseen (0 until MIN_SAMPLES).
    wind_scatter_fps: float = 0.0
    # The model atmosphere the density factor is relative to (a forecast; None: the thesis atmosphere),
    # and the depth below the vehicle over which the factor relaxes to it (inf: held all the way down).
    prior_air: ModelAir | None = None
    density_memory_ft: float = math.inf
    # The speed of sound met (V / Mach) over the model atmosphere's: a temperature error (1 until learnt).
    sound_speed_scale: float = 1.0
    sound_speed_scale_sigma: float = FACTOR_PRIOR_SIGMA
    # The wind measured at the vehicle (a WIND_DEPARTURE_AVERAGE_S average) less the line there, the depth
    # below the vehicle over which the model carries it on (0: the line alone; ``wind_departure_fps``) and
    # the altitude it is carried down to (the interface's).
    tailwind_departure_fps: float = 0.0
    wind_departure_depth_ft: float = 0.0
    wind_departure_floor_ft: float = 0.0

    @property
    def wind_departure_fps(self) -> float:
        """The tailwind the model adds to its line for the wind's departure at the vehicle: the departure's
        conditional mean d exp(-(h0 - h) / depth) (a departure correlated over ``wind_departure_depth_ft``)
        averaged over the descent left to the floor, so that the predicted ground track drifts as the
        departure is expected to carry it. A constant, not a profile: a profile's slope under the vehicle
        would be a shear the optimizer flies for (dives through it), moving down with the vehicle."""
        depth_ft, departure_fps = self.wind_departure_depth_ft, self.tailwind_departure_fps
        if not (depth_ft > 0.0 and math.isfinite(departure_fps)):
            return 0.0
        span_ft = max(self.altitude_ft - self.wind_departure_floor_ft, 0.0)
        ratio = span_ft / depth_ft
        mean_factor = 1.0 if ratio < 1e-9 else -math.expm1(-ratio) / ratio
        return departure_fps * mean_factor

    @property
    def model(self) -> PredictionModel:
        """The model to predict with: each estimate combined with its prior by their uncertainties.

        An estimate is a measurement of its quantity with its 1-sigma standard error, the prior
        (1, or still air) another, with the prior's sigma: the combination weighs the estimate by
        prior_sigma^2 / (prior_sigma^2 + sigma^2), so an estimate the estimator is still unsure
        of stays near nominal and a converged one is used as it is. A factor outside FACTOR_RANGE
        or not finite, or a wind that is not finite, is not used (the prior).
        """
        def combined(value: float, sigma: float, prior: float, prior_sigma: float) -> float:
            if not (math.isfinite(value) and math.isfinite(sigma)):
                return prior
            weight = prior_sigma ** 2 / (prior_sigma ** 2 + sigma ** 2)
            return prior + weight * (value - prior)

        def factor(value: float, sigma: float) -> float:
            if not (math.isfinite(value) and FACTOR_RANGE[0] <= value <= FACTOR_RANGE[1]):
                return 1.0
            return combined(value, sigma, 1.0, FACTOR_PRIOR_SIGMA)

        # The wind line is scaled as a whole by the weight of the wind at the vehicle (the value its
        # sigma is of), so that the shear never outgrows the wind it was fitted with.
        wind_weight = combined(1.0, self.tailwind_sigma_fps, 0.0, WIND_PRIOR_SIGMA_FPS)
        wind_ok = math.isfinite(self.surface_tailwind_fps) and math.isfinite(self.tailwind_shear_per_s)
        density = factor(self.density_scale, self.density_scale_sigma)
        sound_speed = factor(self.sound_speed_scale, self.sound_speed_scale_sigma)
        air = self.prior_air
        memory_ft = self.density_memory_ft
        if math.isfinite(memory_ft) or abs(sound_speed - 1.0) > UNIT_FACTOR_TOLERANCE:
            # The factors learnt here, relaxing to the prior below when a memory is set (the air's error
            # changes with altitude); without one the density factor stays the model's density scale.
            air = model_air.blended(air, self.altitude_ft, density if math.isfinite(memory_ft) else 1.0,
                                    sound_speed, memory_ft)
            if math.isfinite(memory_ft):
                density = 1.0
        return PredictionModel(factor(self.lift_scale, self.lift_scale_sigma),
                               factor(self.drag_scale, self.drag_scale_sigma), density,
                               (wind_weight * self.surface_tailwind_fps if wind_ok else 0.0) + self.wind_departure_fps,
                               wind_weight * self.tailwind_shear_per_s if wind_ok else 0.0, air)


PRIOR_ESTIMATE = ModelEstimate(1.0, FACTOR_PRIOR_SIGMA, 1.0, FACTOR_PRIOR_SIGMA, 1.0, FACTOR_PRIOR_SIGMA, 0.0, 0.0,
                               0.0, 0.0, WIND_PRIOR_SIGMA_FPS, 0)


class FadingRatio:
    """Fading-memory least-squares factor k of y = k x, with its standard error (see the module docstring)."""

    def __init__(self, time_constant_s: float) -> None:
        self.time_constant_s = time_constant_s
        self.reset()

    def reset(self) -> None:
        self._xy = self._xx = self._yy = self._w2xx = self._w = 0.0
        self.count = 0

    def update(self, x: float, y: float, dt_s: float) -> None:
        """Fade the memory by ``dt_s`` and add the measurement y (model value x)."""
        fade = math.exp(-dt_s / self.time_constant_s)
        self._xy = fade * self._xy + x * y
        self._xx = fade * self._xx + x * x
        self._yy = fade * self._yy + y * y
        self._w2xx = fade * fade * self._w2xx + x * x
        self._w = fade * self._w + 1.0
        self.count += 1

    def estimate(self, prior: float, prior_sigma: float) -> tuple[float, float]:
        """(k, sigma); the prior until MIN_SAMPLES measurements."""
        if self.count < MIN_SAMPLES or self._xx <= 0.0:
            return prior, prior_sigma
        k = self._xy / self._xx
        residual = max(self._yy - k * self._xy, 0.0) / self._w   # weighted mean square residual
        return k, math.sqrt(residual * self._w2xx) / self._xx


class FadingLine:
    """Fading-memory straight-line fit y = a + b (z - z_ref), with a ridge prior b ~ N(0, slope_prior_sigma).

    The prior is weighed as a Bayesian one with measurements of ``measurement_sigma`` each: the
    ridge adds (measurement_sigma / slope_prior_sigma)^2 to the normal matrix, so the slope is
    held near zero until the measurements span enough of z to say otherwise.
    """

    def __init__(self, time_constant_s: float, reference: float, measurement_sigma: float,
                 slope_prior_sigma: float, prior_sigma: float) -> None:
        self.time_constant_s = time_constant_s
        self.reference = reference
        self.ridge = (measurement_sigma / slope_prior_sigma) ** 2
        self.prior_sigma = prior_sigma
        self.reset()

    def reset(self) -> None:
        # The normal matrix [[n00, n01], [n01, n11]] and right-hand side (r0, r1) as floats: an update on
        # every state costs a few float operations, not numpy calls (the same arithmetic as with arrays).
        self._n00 = self._n01 = self._n11 = self._r0 = self._r1 = 0.0
        self._yy = self._w = 0.0
        self.count = 0

    def update(self, z: float, y: float, dt_s: float) -> None:
        """Fade the memory by ``dt_s`` and add the measurement y at z (the row (1, z - reference))."""
        fade = math.exp(-dt_s / self.time_constant_s)
        dz = z - self.reference
        self._n00 = fade * self._n00 + 1.0
        self._n01 = fade * self._n01 + dz
        self._n11 = fade * self._n11 + dz * dz
        self._r0 = fade * self._r0 + y
        self._r1 = fade * self._r1 + dz * y
        self._yy = fade * self._yy + y * y
        self._w = fade * self._w + 1.0
        self.count += 1

    def estimate(self, z: float) -> tuple[float, float, float, float, float]:
        """(a, b, y at z, sigma of y at z, scatter: the RMS of the measurements about the line); zeros
        and the prior sigma until MIN_SAMPLES measurements."""
        if self.count < MIN_SAMPLES:
            return 0.0, 0.0, 0.0, self.prior_sigma, 0.0
        measured = np.array([[self._n00, self._n01], [self._n01, self._n11]])
        rhs = np.array([self._r0, self._r1])
        normal = measured + np.diag([0.0, self.ridge])
        coefficients = np.linalg.solve(normal, rhs)
        a, b = float(coefficients[0]), float(coefficients[1])
        # Weighted mean square residual of the measurements (the ridge's own term left out).
        residual = max(self._yy - 2.0 * coefficients @ rhs + coefficients @ measured @ coefficients, 0.0) / self._w
        row = np.array([1.0, z - self.reference])
        sigma = math.sqrt(residual * float(row @ np.linalg.solve(normal, row)))
        return a, b, a + b * (z - self.reference), sigma, math.sqrt(residual)


# The estimator's two model look-ups, each one compiled call (it runs at every state): the same
# array functions as the predictor's tables, on one value.
@njit(cache=True)
def _model_forces_per_mass(alpha_deg, mach, dynamic_pressure_psf):
    """Model lift and drag per unit mass (ft/s^2) at the flown alpha, a Mach number and the measured
    dynamic pressure."""
    lift_coefficient, drag_coefficient = polynomial_coefficients(np.array([alpha_deg]), np.array([mach]))
    force_per_coefficient = dynamic_pressure_psf * WING_AREA_FT2 / MASS_SLUG
    return force_per_coefficient * lift_coefficient[0], force_per_coefficient * drag_coefficient[0]


@njit(cache=True)
def _model_air_point(altitude_ft, prior_array):
    """The model atmosphere's density (slug/ft^3) and speed of sound (ft/s): the thesis's, times the
    factors of ``prior_array`` (a ``PredictionModel`` array; empty: none)."""
    density, sound_speed, _ = piecewise_thermal_scalar(altitude_ft)
    if prior_array.size == 0:
        return density, sound_speed
    factors = air_factors(altitude_ft, prior_array)
    return density * factors[0], sound_speed * factors[2]


class Estimator(Protocol):
    """What the guidance core learns from: every valid state in, the current estimate out."""

    def update(self, state: StateMeasurement) -> None: ...

    def estimate(self) -> ModelEstimate: ...


class ModelEstimator:
    """Fading-memory estimates of the lift, drag and density factors and of the wind (module docstring).

    ``update`` with every valid state, in time order; ``estimate`` at any time. Sim time going
    backwards (a new flight, a restarted simulator) starts over; a gap longer than
    MAX_SAMPLE_INTERVAL_S restarts the differences but keeps what was learnt.
    """

    def __init__(self, prior_air: ModelAir | None = None, density_memory_ft: float = math.inf,
                 wind_departure_depth_ft: float = 0.0, wind_departure_floor_ft: float = 0.0) -> None:
        """``prior_air``: the model atmosphere (a forecast) the density factor is learnt against (None:
        the thesis atmosphere); ``density_memory_ft``, ``wind_departure_depth_ft`` and
        ``wind_departure_floor_ft``: see ``ModelEstimate``."""
        self._prior_air = prior_air
        self._wind_departure = (wind_departure_depth_ft, wind_departure_floor_ft)
        self._prior_factors = np.empty(0) if prior_air is None else PredictionModel(air=prior_air).as_array()
        self._density_memory_ft = density_memory_ft
        self._lift = FadingRatio(FACTOR_TIME_CONSTANT_S)
        self._drag = FadingRatio(FACTOR_TIME_CONSTANT_S)
        self._density = FadingRatio(FACTOR_TIME_CONSTANT_S)
        self._sound_speed = FadingRatio(FACTOR_TIME_CONSTANT_S)
        self._wind = FadingLine(WIND_TIME_CONSTANT_S, WIND_REFERENCE_ALTITUDE_FT, WIND_MEASUREMENT_SIGMA_FPS,
                                SHEAR_PRIOR_SIGMA_PER_S, WIND_PRIOR_SIGMA_FPS)
        # The wind met over the last WIND_DEPARTURE_AVERAGE_S: a fading mean (a ratio on x = 1).
        self._local_wind = FadingRatio(WIND_DEPARTURE_AVERAGE_S)
        self.reset()

    def reset(self) -> None:
        """Forget everything: back to the prior."""
        for fit in (self._lift, self._drag, self._density, self._sound_speed, self._wind, self._local_wind):
            fit.reset()
        self._states: deque[StateMeasurement] = deque(maxlen=3)
        self._winds: deque[tuple[float, float]] = deque(maxlen=2)  # (time s, W ft/s) at the last two midpoints
        self._altitude_ft = 0.0

    def update(self, state: StateMeasurement) -> None:
        """Learn from one more state (ignored when its kinematic values are not finite)."""
        isfinite = math.isfinite
        if not (isfinite(state.time_s) and isfinite(state.velocity_fps) and isfinite(state.flight_path_angle_rad)
                and isfinite(state.altitude_ft) and isfinite(state.range_ft)) or state.velocity_fps <= 0.0:
            return
        if self._states:
            interval_s = state.time_s - self._states[-1].time_s
            if interval_s < 0.0:
                self.reset()
            elif interval_s == 0.0:
                return
            elif interval_s > MAX_SAMPLE_INTERVAL_S:
                self._states.clear()
                self._winds.clear()
        self._altitude_ft = state.altitude_ft
        previous = self._states[-1] if self._states else None
        self._states.append(state)
        if previous is None:
            self._update_air(state, 0.0)
            return
        dt_s = state.time_s - previous.time_s
        self._update_air(state, dt_s)
        self._update_wind(previous, state, dt_s)
        if len(self._states) == 3 and len(self._winds) == 2:
            self._update_forces(dt_s)

    def _model_air(self, altitude_ft: float) -> tuple[float, float]:
        """The model atmosphere's density (slug/ft^3) and speed of sound (ft/s): the thesis's times the
        prior's factors."""
        return _model_air_point(float(altitude_ft), self._prior_factors)

    def _update_air(self, state: StateMeasurement, dt_s: float) -> None:
        model_density, model_sound_speed = self._model_air(state.altitude_ft)
        if math.isfinite(state.dynamic_pressure_psf) and state.dynamic_pressure_psf > 0.0:
            measured_density = 2.0 * state.dynamic_pressure_psf / state.velocity_fps ** 2
            self._density.update(1.0, measured_density / model_density, dt_s)
        if math.isfinite(state.mach) and state.mach > 0.0:
            self._sound_speed.update(1.0, state.velocity_fps / state.mach / model_sound_speed, dt_s)

    def _update_wind(self, previous: StateMeasurement, state: StateMeasurement, dt_s: float) -> None:
        # The wind along x (the initial track), the predictor's: ground speed along x less the air's.
        ground_speed_fps = (state.range_ft - previous.range_ft) / dt_s
        air_speed_fps = 0.5 * (previous.velocity_fps * math.cos(previous.flight_path_angle_rad)
                               * math.cos(previous.heading_rad)
                               + state.velocity_fps * math.cos(state.flight_path_angle_rad)
                               * math.cos(state.heading_rad))
        tailwind_fps = ground_speed_fps - air_speed_fps
        self._wind.update(0.5 * (previous.altitude_ft + state.altitude_ft), tailwind_fps, dt_s)
        self._winds.append((0.5 * (previous.time_s + state.time_s), tailwind_fps))
        self._local_wind.update(1.0, tailwind_fps, dt_s)

    def _update_forces(self, dt_s: float) -> None:
        before, centre, after = self._states
        if not (math.isfinite(centre.alpha_deg) and math.isfinite(centre.dynamic_pressure_psf)
                and centre.dynamic_pressure_psf > 0.0):
            return
        span_s = after.time_s - before.time_s
        velocity_rate = (after.velocity_fps - before.velocity_fps) / span_s
        gamma_rate = (after.flight_path_angle_rad - before.flight_path_angle_rad) / span_s
        heading_rate = (after.heading_rad - before.heading_rad) / span_s
        (t0, w0), (t1, w1) = self._winds
        # The x wind's rate, and its share along the horizontal velocity (banked_time_rates_in_air).
        wind_rate = (w1 - w0) / (t1 - t0)
        sin_psi, cos_psi = math.sin(centre.heading_rad), math.cos(centre.heading_rad)
        along_rate = wind_rate * cos_psi
        sin_gamma, cos_gamma = math.sin(centre.flight_path_angle_rad), math.cos(centre.flight_path_angle_rad)
        drag = -velocity_rate - GRAVITY_FPS2 * sin_gamma - along_rate * cos_gamma
        # The lift's vertical (L cos(sigma)) and horizontal (-L sin(sigma)) shares, projected on the lift:
        # wings level, the vertical equation alone.
        vertical = centre.velocity_fps * gamma_rate + GRAVITY_FPS2 * cos_gamma - along_rate * sin_gamma
        across = centre.velocity_fps * cos_gamma * heading_rate - wind_rate * sin_psi
        bank_rad = centre.bank_deg * DEG_TO_RAD
        lift = vertical * math.cos(bank_rad) - across * math.sin(bank_rad)
        # The coefficients at the Mach number met (the state's), else the model atmosphere's.
        mach = centre.mach if math.isfinite(centre.mach) and centre.mach > 0.0 else \
            centre.velocity_fps / self._model_air(centre.altitude_ft)[1]
        model_lift, model_drag = _model_forces_per_mass(centre.alpha_deg, mach, centre.dynamic_pressure_psf)
        self._lift.update(model_lift, lift, dt_s)
        self._drag.update(model_drag, drag, dt_s)

    def estimate(self) -> ModelEstimate:
        """The current estimates and their 1-sigma uncertainties."""
        lift, lift_sigma = self._lift.estimate(1.0, FACTOR_PRIOR_SIGMA)
        drag, drag_sigma = self._drag.estimate(1.0, FACTOR_PRIOR_SIGMA)
        density, density_sigma = self._density.estimate(1.0, FACTOR_PRIOR_SIGMA)
        sound_speed, sound_speed_sigma = self._sound_speed.estimate(1.0, FACTOR_PRIOR_SIGMA)
        a, shear, tailwind, tailwind_sigma, scatter = self._wind.estimate(self._altitude_ft)
        # Before MIN_SAMPLES both are their priors: the line's 0, the local wind the line's, no departure.
        departure = self._local_wind.estimate(tailwind, 0.0)[0] - tailwind
        return ModelEstimate(lift, lift_sigma, drag, drag_sigma, density, density_sigma,
                             a - shear * WIND_REFERENCE_ALTITUDE_FT, shear, self._altitude_ft, tailwind,
                             tailwind_sigma, self._lift.count, scatter, self._prior_air, self._density_memory_ft,
                             sound_speed, sound_speed_sigma, departure, *self._wind_departure)
