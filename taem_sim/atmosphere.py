"""Atmosphere models (App. B.9, atmos.m): density, speed of sound and density gradient.

Both models take altitude in ft and return English units, vectorized over numpy arrays (a scalar
works too). The functions are compiled with numba so the optimizer's batched predictions can call
them from compiled loops; they are ordinary numpy code otherwise (``NUMBA_DISABLE_JIT=1``).
"""

import math

import numpy as np
from numba import njit

from taem_sim.constants import FT_TO_M, M_TO_FT

# Piecewise-thermal layers (atmos.m, after Nelson pp. 14-19), SI: base altitude (m), base
# temperature (K), base density (kg/m^3), lapse rate (K/m).
_LAYER_BASE_M = np.array([0.0, 11e3, 20e3, 32e3, 47e3])
_LAYER_TEMPERATURE_K = np.array([288.15, 216.65, 216.65, 228.65, 270.65])
_LAYER_DENSITY_KG_M3 = np.array([1.225, 3.639e-1, 8.803e-2, 1.332e-2, 1.427e-3])
_LAYER_LAPSE_K_PER_M = np.array([-6.5e-3, 0.0, 1e-3, 2.8e-3, 0.0])
_GAS_CONSTANT_J_KG_K = 287.0
_HEAT_CAPACITY_RATIO = 1.400253219
_GRAVITY_MPS2 = 9.806
# atmos.m converts density with the ratio of the two sea-level densities rather than the exact
# slug/ft^3 factor; kept so the trajectories match the thesis to the foot.
_DENSITY_SI_TO_SLUG_FT3 = 2.3769e-3 / 1.225

# Exponential model (atmos.m, atmosflag = 1).
EXPONENTIAL_SEA_LEVEL_DENSITY_SLUG_FT3 = 0.00237717347417292
EXPONENTIAL_SCALE_HEIGHT_FT = 30500.0


@njit(cache=True)
def piecewise_thermal(altitude_ft):
    """Density (slug/ft^3), speed of sound (ft/s) and d(density)/dh (slug/ft^4) at ``altitude_ft``.

    Lapse-rate layers with breaks at 0, 11, 20, 32 and 47 km; below sea level the first layer is
    extrapolated, as in atmos.m.
    """
    h_m = altitude_ft * FT_TO_M
    layer = np.maximum(np.searchsorted(_LAYER_BASE_M, h_m, side="right") - 1, 0)
    base_m = _LAYER_BASE_M[layer]
    base_temperature_k = _LAYER_TEMPERATURE_K[layer]
    base_density = _LAYER_DENSITY_KG_M3[layer]
    lapse = _LAYER_LAPSE_K_PER_M[layer]
    dh_m = h_m - base_m
    is_gradient = lapse != 0.0
    safe_lapse = np.where(is_gradient, lapse, 1.0)
    exponent = -(1.0 + _GRAVITY_MPS2 / (_GAS_CONSTANT_J_KG_K * safe_lapse))
    temperature_k = base_temperature_k + lapse * dh_m
    ratio = temperature_k / base_temperature_k
    density_gradient_layer = base_density * ratio**exponent
    ddensity_gradient_layer = base_density * exponent * ratio ** (exponent - 1.0) / base_temperature_k * lapse
    isothermal_decay = np.exp(-_GRAVITY_MPS2 * dh_m / (_GAS_CONSTANT_J_KG_K * base_temperature_k))
    density_isothermal = base_density * isothermal_decay
    ddensity_isothermal = -_GRAVITY_MPS2 / (_GAS_CONSTANT_J_KG_K * base_temperature_k) * density_isothermal
    density_si = np.where(is_gradient, density_gradient_layer, density_isothermal)
    ddensity_si = np.where(is_gradient, ddensity_gradient_layer, ddensity_isothermal)
    sound_speed_mps = np.sqrt(_HEAT_CAPACITY_RATIO * _GAS_CONSTANT_J_KG_K * temperature_k)
    density = density_si * _DENSITY_SI_TO_SLUG_FT3
    density_gradient = ddensity_si * _DENSITY_SI_TO_SLUG_FT3 * FT_TO_M
    return density, sound_speed_mps * M_TO_FT, density_gradient


@njit(cache=True, inline="always")
def _layer_at(altitude_ft):
    """The layer of one altitude (a float) and its values there: (layer, base temperature K, base density
    kg/m^3, lapse K/m, height above the base m, temperature K); the first layer extends below sea level."""
    h_m = altitude_ft * FT_TO_M
    layer = 0
    for j in range(1, _LAYER_BASE_M.size):
        if h_m >= _LAYER_BASE_M[j]:
            layer = j
    base_temperature_k = _LAYER_TEMPERATURE_K[layer]
    lapse = _LAYER_LAPSE_K_PER_M[layer]
    dh_m = h_m - _LAYER_BASE_M[layer]
    return (layer, base_temperature_k, _LAYER_DENSITY_KG_M3[layer], lapse, dh_m,
            base_temperature_k + lapse * dh_m)


@njit(cache=True, inline="always")
def piecewise_thermal_scalar(altitude_ft):
    """``piecewise_thermal`` at one altitude (a float) with the array form's own arithmetic, the layer's
    branch alone: equal to it to the bit (test_atmosphere.py). The array form called on a float from
    compiled code evaluates both branches of every layer (two powers and an exponential), about 450 ns
    a call against 20 ns here; the truth's RK4 calls it at every stage."""
    _, base_temperature_k, base_density, lapse, dh_m, temperature_k = _layer_at(altitude_ft)
    if lapse != 0.0:
        exponent = -(1.0 + _GRAVITY_MPS2 / (_GAS_CONSTANT_J_KG_K * lapse))
        ratio = temperature_k / base_temperature_k
        density_si = base_density * ratio**exponent
        ddensity_si = base_density * exponent * ratio ** (exponent - 1.0) / base_temperature_k * lapse
    else:
        density_si = base_density * math.exp(-_GRAVITY_MPS2 * dh_m / (_GAS_CONSTANT_J_KG_K * base_temperature_k))
        ddensity_si = -_GRAVITY_MPS2 / (_GAS_CONSTANT_J_KG_K * base_temperature_k) * density_si
    sound_speed_mps = math.sqrt(_HEAT_CAPACITY_RATIO * _GAS_CONSTANT_J_KG_K * temperature_k)
    return (density_si * _DENSITY_SI_TO_SLUG_FT3, sound_speed_mps * M_TO_FT,
            ddensity_si * _DENSITY_SI_TO_SLUG_FT3 * FT_TO_M)


@njit(cache=True)
def exponential(altitude_ft):
    """Density (slug/ft^3) and d(density)/dh (slug/ft^4) of the exponential atmosphere.

    rho = rho0 exp(-h / H) with rho0 = 0.00237717 slug/ft^3 and H = 30,500 ft. It has no
    temperature, hence no speed of sound: it serves the constant-drag-polar analyses only.
    """
    density = EXPONENTIAL_SEA_LEVEL_DENSITY_SLUG_FT3 * np.exp(-altitude_ft / EXPONENTIAL_SCALE_HEIGHT_FT)
    return density, -density / EXPONENTIAL_SCALE_HEIGHT_FT


# Per-layer exponent of the lapse-rate density law, rho = rho_b (T / T_b)^exponent (0 where isothermal).
_LAYER_DENSITY_EXPONENT = np.where(_LAYER_LAPSE_K_PER_M != 0.0,
                                   -(1.0 + _GRAVITY_MPS2 / (_GAS_CONSTANT_J_KG_K
                                                            * np.where(_LAYER_LAPSE_K_PER_M != 0.0,
                                                                       _LAYER_LAPSE_K_PER_M, 1.0))), 0.0)


@njit(cache=True, inline="always")
def piecewise_thermal_point(altitude_ft):
    """``piecewise_thermal`` at one altitude (a float), lean enough for the predictor's inner loop,
    and the gradient of the speed of sound: (density, sound speed, d density/dh, d sound speed/dh).

    Same model and units (slug/ft^3, ft/s, slug/ft^4, 1/s); equal to ``piecewise_thermal`` to
    round-off (test_atmosphere.py). A scalar branch instead of array selects: the array function
    called on a float costs ~18 us, this ~30 ns.
    """
    layer, base_temperature_k, base_density, lapse, dh_m, temperature_k = _layer_at(altitude_ft)
    if lapse != 0.0:
        exponent = _LAYER_DENSITY_EXPONENT[layer]
        density_si = base_density * (temperature_k / base_temperature_k) ** exponent
        ddensity_si = density_si * exponent * lapse / temperature_k
    else:
        density_si = base_density * math.exp(-_GRAVITY_MPS2 * dh_m / (_GAS_CONSTANT_J_KG_K * base_temperature_k))
        ddensity_si = -_GRAVITY_MPS2 / (_GAS_CONSTANT_J_KG_K * base_temperature_k) * density_si
    sound_speed_mps = math.sqrt(_HEAT_CAPACITY_RATIO * _GAS_CONSTANT_J_KG_K * temperature_k)
    # a = sqrt(k R T): da/dh = k R lapse / (2 a), the same in ft/ft as in m/m.
    sound_speed_gradient = _HEAT_CAPACITY_RATIO * _GAS_CONSTANT_J_KG_K * lapse / (2.0 * sound_speed_mps)
    return (density_si * _DENSITY_SI_TO_SLUG_FT3, sound_speed_mps * M_TO_FT,
            ddensity_si * _DENSITY_SI_TO_SLUG_FT3 * FT_TO_M, sound_speed_gradient)


def thesis_si(altitude_m):
    """The thesis atmosphere in SI at ``altitude_m`` (vectorized): (density kg/m^3, temperature K),
    atmos.m's layers before its conversion of density to slug/ft^3 (``piecewise_thermal`` is this in
    the flight model's units). For comparing other atmospheres with it, and for writing it as a
    profile (``taem_sim.air_profile``)."""
    density, sound_speed, _ = piecewise_thermal(np.asarray(altitude_m, dtype=float) * M_TO_FT)
    return density / _DENSITY_SI_TO_SLUG_FT3, temperature_k(sound_speed)


def sound_speed_fps(kelvin):
    """The speed of sound (ft/s) at a temperature (K), by the thesis's gas constants (vectorized)."""
    return np.sqrt(_HEAT_CAPACITY_RATIO * _GAS_CONSTANT_J_KG_K * kelvin) * M_TO_FT


def temperature_k(speed_fps):
    """The temperature (K) whose speed of sound is ``speed_fps``, by the same gas constants (vectorized)."""
    speed_mps = speed_fps * FT_TO_M
    return speed_mps * speed_mps / (_HEAT_CAPACITY_RATIO * _GAS_CONSTANT_J_KG_K)


def density_slug_ft3(density_kg_m3):
    """A density in kg/m^3 in the flight model's slug/ft^3, by atmos.m's factor (vectorized): a
    profile of the thesis atmosphere's own values then flies the thesis atmosphere."""
    return density_kg_m3 * _DENSITY_SI_TO_SLUG_FT3


@njit(cache=True)
def tabulated(altitude_ft, air):
    """Density (slug/ft^3), speed of sound (ft/s), tailwind (ft/s) and its gradient dW/dh (1/s) of a
    tabulated atmosphere at one altitude (ft): what the truth vehicle flies (``taem_sim.air_table``).

    ``air`` is (altitude_ft, ln_density_slug_ft3, temperature_k, tailwind_fps, edges): rows in
    ascending altitude, log-linear in density and linear in temperature and wind between them.
    Below the first row and above the last, the thesis atmosphere continues with the end row's
    density ratio and temperature difference (``edges``: ln ratio and K below, then above) and the
    end row's wind: a vehicle leaving the table meets no step. With no rows it is the thesis
    atmosphere itself, ``piecewise_thermal`` to the bit, and no wind.
    """
    altitudes, ln_density, temperature, tailwind, edges = air
    last = altitudes.size - 1
    if last < 0:
        density, sound_speed, _ = piecewise_thermal_scalar(altitude_ft)
        return density, sound_speed, 0.0, 0.0
    if altitude_ft <= altitudes[0] or altitude_ft >= altitudes[last]:
        side = 0 if altitude_ft <= altitudes[0] else 2
        density, sound_speed, _ = piecewise_thermal_scalar(altitude_ft)
        sound_speed_mps = sound_speed * FT_TO_M
        # The thesis's temperature there, a^2 / (k R), plus the end row's difference.
        kelvin = sound_speed_mps * sound_speed_mps / (_HEAT_CAPACITY_RATIO * _GAS_CONSTANT_J_KG_K) + edges[side + 1]
        wind_fps = tailwind[0] if side == 0 else tailwind[last]
        return (density * math.exp(edges[side]),
                math.sqrt(_HEAT_CAPACITY_RATIO * _GAS_CONSTANT_J_KG_K * kelvin) * M_TO_FT, wind_fps, 0.0)
    k = np.searchsorted(altitudes, altitude_ft, side="right") - 1
    span = altitudes[k + 1] - altitudes[k]
    weight = (altitude_ft - altitudes[k]) / span
    density = math.exp(ln_density[k] + weight * (ln_density[k + 1] - ln_density[k]))
    kelvin = temperature[k] + weight * (temperature[k + 1] - temperature[k])
    wind_rise = tailwind[k + 1] - tailwind[k]
    return (density, math.sqrt(_HEAT_CAPACITY_RATIO * _GAS_CONSTANT_J_KG_K * kelvin) * M_TO_FT,
            tailwind[k] + weight * wind_rise, wind_rise / span)
