"""The simulator's parameters: the table sim_node declares, and the settings the pure core flies by.

``PARAMETERS`` is the one source of every default, bound, unit and description of sim_node's
parameters (SI and radians, REP 103). ``settings_from`` checks a full set of values and converts
them to the flight model's units (``SimSettings``: ft, deg). ``CORE_UNITS`` says, for every
parameter whose unit differs there, how it converts both ways: ``settings_from`` reads it, and so
does ``taem fly``, whose options are in ft and deg. No ROS here.
"""

import math
from collections.abc import Mapping
from dataclasses import dataclass

from taem_sim import air_perturbations as perturbations
from taem_sim.air_profile import (
    AP_RANGE, ATMOSPHERE_KINDS, DEFAULT_AP, DEFAULT_F107, DEFAULT_F107A, F107_RANGE, LATITUDE_RANGE_DEG,
    LONGITUDE_RANGE_DEG, Atmosphere,
)
from taem_sim.case import ALTITUDE_RANGE_FT, FLIGHT_PATH_ANGLE_RANGE_DEG, VELOCITY_RANGE_FPS, FlightCase
from taem_sim.constants import (
    INTERFACE_ALTITUDE_FT, INTERFACE_VELOCITY_FPS, NOMINAL_ALTITUDE_FT, NOMINAL_FLIGHT_PATH_ANGLE_DEG,
    NOMINAL_VELOCITY_FPS,
)
from taem_sim.dispersions import WIND_NOISE_NODE_SPACING_FT, Dispersions
from taem_sim.parameters import (
    DEGREES, DEGREES_PER_S, FEET, FEET_PER_S, CoreUnit, ParameterSpec, ParameterValue, parameter_problems,
)
from taem_sim.truth import DEFAULT_MAX_FLIGHT_TIME_S, DEFAULT_STEP_S

# (parameter, field of FlightCase / Dispersions, the field's unit; None: the same number).
CASE_FIELDS: tuple[tuple[str, str, CoreUnit], ...] = (
    ("initial_velocity_mps", "velocity_fps", FEET_PER_S),
    ("initial_altitude_m", "altitude_ft", FEET),
    ("initial_flight_path_angle_rad", "flight_path_angle_deg", DEGREES),
    ("interface_velocity_mps", "final_velocity_fps", FEET_PER_S),
    ("interface_altitude_m", "final_altitude_ft", FEET),
)
DISPERSION_FIELDS: tuple[tuple[str, str, CoreUnit | None], ...] = (
    ("tailwind_mps", "tailwind_fps", FEET_PER_S),
    ("tailwind_shear_per_s", "tailwind_shear_per_s", None),   # (m/s)/m = (ft/s)/ft
    ("crosswind_mps", "crosswind_fps", FEET_PER_S),
    ("crosswind_shear_per_s", "crosswind_shear_per_s", None),
    ("wind_noise_sigma_mps", "wind_noise_sigma_fps", FEET_PER_S),
    ("wind_noise_correlation_m", "wind_noise_correlation_ft", FEET),
    ("lift_scale", "lift_scale", None),
    ("drag_scale", "drag_scale", None),
    ("density_scale", "density_scale", None),
    ("alpha_time_constant_s", "alpha_time_constant_s", None),
    ("alpha_rate_limit_rad_s", "alpha_rate_limit_deg_s", DEGREES_PER_S),
    ("random_seed", "seed", None),
    ("density_perturbation_sigma", "density_perturbation_sigma", None),
    ("temperature_perturbation_sigma_k", "temperature_perturbation_sigma_k", None),
    ("perturbation_correlation_m", "perturbation_correlation_ft", FEET),
    ("jet_peak_tailwind_mps", "jet_peak_tailwind_fps", FEET_PER_S),
    ("jet_altitude_m", "jet_altitude_ft", FEET),
    ("jet_thickness_m", "jet_thickness_ft", FEET),
)
# (parameter, field of Atmosphere): the truth's mean atmosphere, in the same units.
ATMOSPHERE_FIELDS: tuple[tuple[str, str], ...] = (
    ("atmosphere", "kind"), ("atmosphere_file", "file"), ("msis_latitude_deg", "latitude_deg"),
    ("msis_longitude_deg", "longitude_deg"), ("msis_time_utc", "time_utc"), ("msis_f107", "f107"),
    ("msis_f107a", "f107a"), ("msis_ap", "ap"),
)
CORE_UNITS: dict[str, CoreUnit] = {name: unit for name, _, unit in CASE_FIELDS + DISPERSION_FIELDS if unit}


def _si_range(bounds: tuple[float, float], unit: CoreUnit) -> dict:
    return {"low": bounds[0] * unit.to_si, "high": bounds[1] * unit.to_si}


_POSITIVE = {"low": 0.0, "low_open": True}
_DEFAULT_PERTURBATIONS = perturbations.Perturbations()

# The longest lockstep wait for an answer (`taem fly` waits this long for a solve run while the simulator waits).
MAX_LOCKSTEP_TIMEOUT_S = 60.0

PARAMETERS: tuple[ParameterSpec, ...] = (
    # Flight case (thesis Table 3.1 by default): where TAEM starts and the A&L interface to reach.
    ParameterSpec("initial_velocity_mps", NOMINAL_VELOCITY_FPS * FEET_PER_S.to_si, "m/s", "airspeed at TAEM start",
                  **_si_range(VELOCITY_RANGE_FPS, FEET_PER_S), read_only=True),
    ParameterSpec("initial_altitude_m", NOMINAL_ALTITUDE_FT * FEET.to_si, "m", "altitude at TAEM start",
                  **_si_range(ALTITUDE_RANGE_FT, FEET), read_only=True),
    ParameterSpec("initial_flight_path_angle_rad", NOMINAL_FLIGHT_PATH_ANGLE_DEG * DEGREES.to_si, "rad",
                  "flight-path angle at TAEM start, positive up", **_si_range(FLIGHT_PATH_ANGLE_RANGE_DEG, DEGREES),
                  read_only=True),
    ParameterSpec("interface_velocity_mps", INTERFACE_VELOCITY_FPS * FEET_PER_S.to_si, "m/s",
                  "airspeed of the A&L interface (with interface_altitude_m: the final energy height)",
                  **_si_range(VELOCITY_RANGE_FPS, FEET_PER_S), read_only=True),
    ParameterSpec("interface_altitude_m", INTERFACE_ALTITUDE_FT * FEET.to_si, "m",
                  "altitude of the A&L interface (the flight ends at its energy height)",
                  **_si_range(ALTITUDE_RANGE_FT, FEET), read_only=True),
    # Time: integration, publishing and pacing.
    ParameterSpec("step_s", DEFAULT_STEP_S, "s", "integration step, sim time (command held over a step)",
                  high=1.0, **_POSITIVE, read_only=True),
    ParameterSpec("state_rate_hz", 10.0, "Hz", "VehicleState publishing rate, sim time (at most 1/step_s)",
                  high=1000.0, **_POSITIVE),
    ParameterSpec("real_time_factor", 1.0, "", "sim seconds per wall second in real-time mode",
                  high=1e6, **_POSITIVE),
    ParameterSpec("lockstep", False, "", "true: after each state, wait for the command answering it "
                  "(or lockstep_timeout_s) instead of pacing by the wall clock; the first state also waits "
                  "for a /taem/state subscriber"),
    ParameterSpec("lockstep_timeout_s", 0.5, "s", "wall-clock wait for the command answering a state in lockstep; "
                  "then the held command is flown and the steps counted as command timeouts",
                  high=MAX_LOCKSTEP_TIMEOUT_S, **_POSITIVE),
    ParameterSpec("command_timeout_s", 1.0, "s", "sim time without a valid AlphaCommand after which the vehicle "
                  "flies its max-L/D backup alpha*(Mach)", high=3600.0, **_POSITIVE),
    ParameterSpec("paused", False, "", "true: sim time stands still (no steps, no states, no /clock)"),
    ParameterSpec("start_subscribers", 0, "", "the flight starts (its first state) only once this many "
                  "subscriptions have matched /taem/state, e.g. guidance and recorder, so that none misses "
                  "the start (0: at once)", low=0, high=100),
    ParameterSpec("max_flight_time_s", DEFAULT_MAX_FLIGHT_TIME_S, "s",
                  "sim time after which a flight that has not ended is stopped (END_ABORTED)",
                  high=86400.0, **_POSITIVE, read_only=True),
    ParameterSpec("exit_on_finish", False, "", "true: exit (status 0) about 1 s after publishing the flight summary"),
    # Truth dispersions (taem_sim.dispersions): all zero / one is the guidance model itself.
    ParameterSpec("tailwind_mps", 0.0, "m/s", "horizontal wind along the track at h = 0 (negative: headwind)",
                  low=-150.0, high=150.0, read_only=True),
    ParameterSpec("tailwind_shear_per_s", 0.0, "1/s", "wind gradient dW/dh, (m/s)/m: W(h) = tailwind_mps + shear h",
                  low=-0.05, high=0.05, read_only=True),
    ParameterSpec("crosswind_mps", 0.0, "m/s", "horizontal wind across the initial track at h = 0 (positive: "
                  "blowing to its left, the TAEM frame's +y)", low=-150.0, high=150.0, read_only=True),
    ParameterSpec("crosswind_shear_per_s", 0.0, "1/s", "crosswind gradient with altitude, (m/s)/m",
                  low=-0.05, high=0.05, read_only=True),
    ParameterSpec("wind_noise_sigma_mps", 0.0, "m/s", "standard deviation of the random wind-profile error "
                  "(Gauss-Markov in altitude, drawn from random_seed; 0: none)", low=0.0, high=50.0, read_only=True),
    ParameterSpec("wind_noise_correlation_m", 2000.0 * FEET.to_si, "m",
                  "correlation length in altitude of the wind-profile error",
                  low=WIND_NOISE_NODE_SPACING_FT * FEET.to_si, high=1e5, read_only=True),
    ParameterSpec("lift_scale", 1.0, "", "factor on the lift coefficient", high=10.0, **_POSITIVE, read_only=True),
    ParameterSpec("drag_scale", 1.0, "", "factor on the drag coefficient", high=10.0, **_POSITIVE, read_only=True),
    ParameterSpec("density_scale", 1.0, "", "factor on the air density", high=10.0, **_POSITIVE, read_only=True),
    ParameterSpec("alpha_time_constant_s", 0.0, "s", "first-order lag of the flown alpha behind the command (0: none)",
                  low=0.0, high=10.0, read_only=True),
    ParameterSpec("alpha_rate_limit_rad_s", math.inf, "rad/s", "largest |d alpha/dt| flown (inf: none)",
                  high=math.inf, **_POSITIVE, read_only=True),
    ParameterSpec("random_seed", 0, "", "seed of the random wind-profile error and the atmosphere's perturbations "
                  "(same seed, same flight)", low=0, high=2**31 - 1, read_only=True),
    # Truth atmosphere (taem_sim.air_profile): the mean, then Earth-GRAM-style perturbations of it.
    ParameterSpec("atmosphere", "thesis", "", "the truth's mean atmosphere: thesis (atmos.m), file (atmosphere_file) "
                  "or msis (NRLMSIS 2.1 at msis_latitude_deg, msis_longitude_deg, msis_time_utc)",
                  choices=ATMOSPHERE_KINDS, read_only=True),
    ParameterSpec("atmosphere_file", "", "", "with atmosphere file: the profile file, CSV with the header "
                  "altitude_m,density_kg_m3,temperature_k[,tailwind_m_s], covering the flight's altitudes",
                  any_text=True, read_only=True),
    ParameterSpec("msis_latitude_deg", 0.0, "deg", "with atmosphere msis: the site's geodetic latitude",
                  low=LATITUDE_RANGE_DEG[0], high=LATITUDE_RANGE_DEG[1], read_only=True),
    ParameterSpec("msis_longitude_deg", 0.0, "deg", "with atmosphere msis: the site's longitude, east",
                  low=LONGITUDE_RANGE_DEG[0], high=LONGITUDE_RANGE_DEG[1], read_only=True),
    ParameterSpec("msis_time_utc", "", "", "with atmosphere msis: the UTC date and time, ISO 8601 "
                  "(2026-07-15T12:00)", any_text=True, read_only=True),
    ParameterSpec("msis_f107", DEFAULT_F107, "sfu", "with atmosphere msis: the previous day's F10.7 solar flux "
                  "(never looked up)", low=F107_RANGE[0], high=F107_RANGE[1], read_only=True),
    ParameterSpec("msis_f107a", DEFAULT_F107A, "sfu", "with atmosphere msis: F10.7's 81-day mean",
                  low=F107_RANGE[0], high=F107_RANGE[1], read_only=True),
    ParameterSpec("msis_ap", DEFAULT_AP, "", "with atmosphere msis: the daily geomagnetic Ap index",
                  low=AP_RANGE[0], high=AP_RANGE[1], read_only=True),
    ParameterSpec("density_perturbation_sigma", 0.0, "", "1-sigma relative density perturbation, correlated in "
                  "altitude (0.02: 2 %; drawn from random_seed)", low=perturbations.DENSITY_SIGMA_RANGE[0],
                  high=perturbations.DENSITY_SIGMA_RANGE[1], read_only=True),
    ParameterSpec("temperature_perturbation_sigma_k", 0.0, "K", "1-sigma temperature perturbation, correlated in "
                  "altitude", low=perturbations.TEMPERATURE_SIGMA_RANGE_K[0],
                  high=perturbations.TEMPERATURE_SIGMA_RANGE_K[1], read_only=True),
    ParameterSpec("perturbation_correlation_m", _DEFAULT_PERTURBATIONS.correlation_ft * FEET.to_si, "m",
                  "correlation length in altitude of both perturbations",
                  **_si_range(perturbations.CORRELATION_RANGE_FT, FEET), read_only=True),
    ParameterSpec("jet_peak_tailwind_mps", 0.0, "m/s", "a jet stream's peak along-track wind (negative: headwind; "
                  "0: none)", **_si_range(perturbations.JET_PEAK_RANGE_FPS, FEET_PER_S), read_only=True),
    ParameterSpec("jet_altitude_m", _DEFAULT_PERTURBATIONS.jet_altitude_ft * FEET.to_si, "m",
                  "the jet stream's altitude", **_si_range(ALTITUDE_RANGE_FT, FEET), read_only=True),
    ParameterSpec("jet_thickness_m", _DEFAULT_PERTURBATIONS.jet_thickness_ft * FEET.to_si, "m",
                  "the jet stream's full width at half its peak",
                  **_si_range(perturbations.JET_THICKNESS_RANGE_FT, FEET), read_only=True),
)
PARAMETER_DEFAULTS: dict[str, ParameterValue] = {spec.name: spec.default for spec in PARAMETERS}


@dataclass(frozen=True)
class SimSettings:
    """The parameters converted to the flight model's units and validated (``settings_from``)."""

    case: FlightCase
    dispersions: Dispersions
    step_s: float
    state_period_s: float
    real_time_factor: float
    lockstep: bool
    lockstep_timeout_s: float
    command_timeout_s: float
    paused: bool
    start_subscribers: int
    max_flight_time_s: float
    exit_on_finish: bool


def parameters_of(case: FlightCase, dispersions: Dispersions) -> dict[str, ParameterValue]:
    """sim_node's parameter values that fly ``case`` with ``dispersions`` (``settings_from``'s inverse)."""
    def si(values, fields) -> dict:
        return {name: getattr(values, field) * (unit.to_si if unit else 1) for name, field, unit in fields}

    return {**si(case, CASE_FIELDS), **si(dispersions, DISPERSION_FIELDS),
            **{name: getattr(dispersions.atmosphere, field) for name, field in ATMOSPHERE_FIELDS}}


def to_core(name: str, value: ParameterValue) -> ParameterValue:
    """The value of parameter ``name`` in the flight model's unit (the same number where they agree)."""
    unit = CORE_UNITS.get(name)
    return value if unit is None else value * unit.to_core


def settings_from(values: Mapping[str, object]) -> SimSettings:
    """Check every parameter value and build the settings; ValueError names what is wrong."""
    problems = parameter_problems(PARAMETERS, values)
    if problems:
        raise ValueError("; ".join(problems))
    values = {spec.name: spec.convert(values[spec.name]) for spec in PARAMETERS}
    if values["state_rate_hz"] * values["step_s"] > 1.0 + 1e-12:
        raise ValueError(f"state_rate_hz = {values['state_rate_hz']:g} is not allowed: at most one state per step, "
                         f"1/step_s = {1.0 / values['step_s']:g} Hz")
    try:
        case = FlightCase(**{field: to_core(name, values[name]) for name, field, _ in CASE_FIELDS})
    except ValueError as error:
        raise ValueError(f"initial_* / interface_* parameters: {error}") from None
    fields = {field: to_core(name, values[name]) for name, field, _ in DISPERSION_FIELDS}
    # max(): a smallest allowed value in m (30.48 m) must not fall below its bound in ft (100 ft) by rounding.
    for name, low_ft in (("wind_noise_correlation_ft", WIND_NOISE_NODE_SPACING_FT),
                         ("perturbation_correlation_ft", perturbations.CORRELATION_RANGE_FT[0]),
                         ("jet_thickness_ft", perturbations.JET_THICKNESS_RANGE_FT[0])):
        fields[name] = max(fields[name], low_ft)
    atmosphere = Atmosphere(**{field: values[name] for name, field in ATMOSPHERE_FIELDS})
    dispersions = Dispersions(**fields, atmosphere=atmosphere)
    # The profile is read (or NRLMSIS run) now: a bad file or short coverage is refused before the flight.
    dispersions.air_table(case)
    return SimSettings(case, dispersions, values["step_s"], 1.0 / values["state_rate_hz"],
                       values["real_time_factor"], values["lockstep"], values["lockstep_timeout_s"],
                       values["command_timeout_s"], values["paused"], values["start_subscribers"],
                       values["max_flight_time_s"], values["exit_on_finish"])
