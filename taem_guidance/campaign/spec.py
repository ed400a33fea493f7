"""Dispersion files: what varies from flight to flight in a Monte Carlo campaign, and how it is drawn.

A dispersion file is YAML. Its top-level keys are ``case`` (optional: the nominal flight case the
initial-state scatter applies to, thesis Table 3.1 by default) and any of the quantities of
``QUANTITIES``; a quantity left out is fixed at its nominal value. Each quantity is either a number
(fixed) or a mapping with a ``distribution``:

    lift_scale: {distribution: normal, three_sigma: 0.10}                 # mean: the nominal value
    density_scale: {distribution: normal, mean: 1.0, three_sigma: 0.08, truncate_at_sigma: 3}
    tailwind_fps: {distribution: uniform, low: -60, high: 60}
    alpha_time_constant_s: {distribution: fixed, value: 0.2}

``normal`` is given by its 3-sigma value, as GNC dispersion tables state them, and is optionally
truncated at ``truncate_at_sigma`` standard deviations (drawn by inverting the CDF, so a
truncated draw costs one uniform number, like any other).

Flight ``i`` of a campaign with seed ``S`` draws every quantity from its own stream,
``SeedSequence(S, spawn_key=(i, k))`` for the k-th quantity of ``QUANTITIES`` (what
``SeedSequence(S).spawn`` would give, keyed by the flight instead of by call order): a flight's
draws depend on (S, i) alone, not on which flights ran before, where, or in which order, and
changing one quantity's distribution leaves the others' draws alone. The wind-profile error's
own seed (``Dispersions.seed``) comes from the stream after the last quantity.

Bad files are refused before anything flies, with a ValueError naming the key: an unknown key, a
value that is not a number, a negative 3 sigma, ``low > high``, or a distribution whose support
reaches values the truth model refuses (a scale factor <= 0, a wind-noise correlation below its
node spacing, an initial state outside the envelope...). Those limits are checked by the model's
own types, ``FlightCase`` and ``Dispersions``, at the support's ends: one source for each bound.
Units are those of the flight model: ft, ft/s, deg, s.
"""

import itertools
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, fields, replace
from pathlib import Path

import numpy as np
import yaml
from scipy.special import ndtr, ndtri

from taem_guidance.campaign.targets import TARGET_KEY, TARGET_KEYS, TargetDraws
from taem_guidance.prediction.banked import Target
from taem_sim.air_profile import FILE, MSIS, THESIS, Atmosphere
from taem_sim.air_table import truth_air
from taem_sim.case import FlightCase
from taem_sim.dispersions import Dispersions

# An untruncated normal is checked against the model's limits this many sigmas out: a draw past
# 6 sigma has a probability of 2e-9, far below one in a campaign of millions of flights.
UNTRUNCATED_CHECK_SIGMAS = 6.0
# Largest wind-profile seed: sim_node's random_seed parameter takes 0 .. 2**31 - 1.
MAX_WIND_SEED = 2**31 - 1
CASE_KEY = "case"
ATMOSPHERE_KEY = "atmosphere"


@dataclass(frozen=True)
class Quantity:
    """A dispersed quantity: its file key, its nominal value, its unit and what it means."""

    key: str
    nominal: float
    unit: str
    meaning: str


# The order is part of the reproducibility contract: quantity k draws from spawn key (flight, k).
# Append new quantities at the end.
QUANTITIES: tuple[Quantity, ...] = (
    Quantity("initial_velocity_offset_fps", 0.0, "ft/s", "added to the case's initial velocity"),
    Quantity("initial_altitude_offset_ft", 0.0, "ft", "added to the case's initial altitude"),
    Quantity("initial_flight_path_angle_offset_deg", 0.0, "deg", "added to the case's initial flight-path angle"),
    Quantity("tailwind_fps", 0.0, "ft/s", "wind along the track at h = 0 (negative: headwind)"),
    Quantity("tailwind_shear_per_s", 0.0, "1/s", "wind gradient dW/dh, (ft/s)/ft"),
    Quantity("wind_noise_sigma_fps", 0.0, "ft/s", "standard deviation of the random wind-profile error"),
    Quantity("wind_noise_correlation_ft", Dispersions().wind_noise_correlation_ft, "ft",
             "correlation length in altitude of the wind-profile error"),
    Quantity("lift_scale", 1.0, "", "factor on C_L"),
    Quantity("drag_scale", 1.0, "", "factor on C_D"),
    Quantity("density_scale", 1.0, "", "factor on the air density"),
    Quantity("alpha_time_constant_s", 0.0, "s", "first-order lag of the flown alpha behind the command"),
    Quantity("alpha_rate_limit_deg_s", math.inf, "deg/s", "largest |d alpha/dt| flown (.inf: none)"),
    # Earth-GRAM-style perturbations of the atmosphere (taem_sim.air_perturbations), from the wind seed.
    Quantity("density_perturbation_sigma", 0.0, "", "1-sigma relative density perturbation, correlated in altitude"),
    Quantity("temperature_perturbation_sigma_k", 0.0, "K", "1-sigma temperature perturbation"),
    Quantity("perturbation_correlation_ft", Dispersions().perturbation_correlation_ft, "ft",
             "correlation length in altitude of both perturbations"),
    Quantity("jet_peak_tailwind_fps", 0.0, "ft/s", "a jet stream's peak along-track wind (negative: headwind)"),
    Quantity("jet_altitude_ft", Dispersions().jet_altitude_ft, "ft", "the jet stream's altitude"),
    Quantity("jet_thickness_ft", Dispersions().jet_thickness_ft, "ft", "its full width at half the peak"),
    Quantity("crosswind_fps", 0.0, "ft/s", "wind across the initial track at h = 0 (positive: to its left)"),
    Quantity("crosswind_shear_per_s", 0.0, "1/s", "crosswind gradient with altitude, (ft/s)/ft"),
)
QUANTITY_KEYS: tuple[str, ...] = tuple(q.key for q in QUANTITIES)
# Spawn-key streams: quantity k draws from (flight, k), except that the wind seed keeps the stream
# it had before the quantities after it were appended, and the atmosphere's choice has its own.
_WIND_SEED_STREAM = 12
_ATMOSPHERE_STREAM = 1000
_TARGET_STREAM = 1001
_NOMINAL = {q.key: q.nominal for q in QUANTITIES}
_OFFSETS = {"initial_velocity_offset_fps": "velocity_fps", "initial_altitude_offset_ft": "altitude_ft",
            "initial_flight_path_angle_offset_deg": "flight_path_angle_deg"}
_CASE_KEYS = tuple(f.name for f in fields(FlightCase))


def _number(key: str, value: object, allow_inf: bool = False) -> float:
    """``value`` as a float, or ValueError naming ``key``."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"{key}: must be a number, got {value!r}")
    value = float(value)
    if math.isnan(value) or (math.isinf(value) and not allow_inf):
        raise ValueError(f"{key}: must be a finite number, got {value!r}")
    return value


def parsed_file(path: Path, parse: Callable[[str], object], errors: type[Exception], kind: str) -> object:
    """``parse`` of the text of ``path``; ValueError naming the file if it cannot be read or parsed."""
    try:
        return parse(path.read_text())
    except OSError as error:
        raise ValueError(f"{path}: cannot be read ({error.strerror})") from None
    except errors as error:
        raise ValueError(f"{path}: not valid {kind} ({str(error).splitlines()[0]})") from None


# -- distributions ------------------------------------------------------------------------------

@dataclass(frozen=True)
class Fixed:
    """Always ``value``."""

    value: float

    def draw(self, rng: np.random.Generator) -> float:
        return self.value

    def support(self) -> tuple[float, float]:
        return (self.value, self.value)

    def to_mapping(self) -> dict:
        return {"distribution": "fixed", "value": self.value}


@dataclass(frozen=True)
class Uniform:
    """Uniform on [low, high]."""

    low: float
    high: float

    def draw(self, rng: np.random.Generator) -> float:
        return float(self.low + (self.high - self.low) * rng.random())

    def support(self) -> tuple[float, float]:
        return (self.low, self.high)

    def to_mapping(self) -> dict:
        return {"distribution": "uniform", "low": self.low, "high": self.high}


@dataclass(frozen=True)
class Normal:
    """Normal with ``mean`` and standard deviation ``three_sigma / 3``, optionally truncated at
    ``mean +- truncate_at_sigma`` standard deviations (None: not truncated)."""

    mean: float
    three_sigma: float
    truncate_at_sigma: float | None = None

    @property
    def sigma(self) -> float:
        return self.three_sigma / 3.0

    def draw(self, rng: np.random.Generator) -> float:
        # Inverse CDF of one uniform number: truncated or not, one draw per quantity and flight.
        k = math.inf if self.truncate_at_sigma is None else self.truncate_at_sigma
        low, high = float(ndtr(-k)), float(ndtr(k))
        return float(self.mean + self.sigma * ndtri(low + (high - low) * rng.random()))

    def support(self) -> tuple[float, float]:
        k = UNTRUNCATED_CHECK_SIGMAS if self.truncate_at_sigma is None else self.truncate_at_sigma
        return (self.mean - k * self.sigma, self.mean + k * self.sigma)

    def to_mapping(self) -> dict:
        mapping = {"distribution": "normal", "mean": self.mean, "three_sigma": self.three_sigma}
        if self.truncate_at_sigma is not None:
            mapping["truncate_at_sigma"] = self.truncate_at_sigma
        return mapping


Distribution = Fixed | Uniform | Normal
_DISTRIBUTION_KEYS = {"fixed": ("value",), "uniform": ("low", "high"),
                      "normal": ("mean", "three_sigma", "truncate_at_sigma")}


def parse_distribution(key: str, value: object, nominal: float) -> Distribution:
    """The distribution of quantity ``key`` written as ``value`` in a file; ValueError names the key."""
    allow_inf = math.isinf(nominal)  # only the rate limit: .inf means none
    if not isinstance(value, Mapping):
        return Fixed(_number(key, value, allow_inf))
    kind = value.get("distribution")
    if kind not in _DISTRIBUTION_KEYS:
        raise ValueError(f"{key}.distribution: must be one of {', '.join(_DISTRIBUTION_KEYS)}, got {kind!r}")
    allowed = _DISTRIBUTION_KEYS[kind]
    for name in value:
        if name != "distribution" and name not in allowed:
            raise ValueError(f"{key}.{name}: unknown key for a {kind} distribution (allowed: "
                             f"{', '.join(allowed)})")
    required = {"fixed": ("value",), "uniform": ("low", "high"), "normal": ("three_sigma",)}[kind]
    for name in required:
        if name not in value:
            raise ValueError(f"{key}.{name}: missing (a {kind} distribution needs {', '.join(required)})")
    if kind == "fixed":
        return Fixed(_number(f"{key}.value", value["value"], allow_inf))
    if kind == "uniform":
        low, high = _number(f"{key}.low", value["low"]), _number(f"{key}.high", value["high"])
        if low > high:
            raise ValueError(f"{key}: low ({low:g}) must not be above high ({high:g})")
        return Uniform(low, high)
    if math.isinf(nominal) and "mean" not in value:
        raise ValueError(f"{key}.mean: required (the nominal value is {nominal:g})")
    mean = _number(f"{key}.mean", value.get("mean", nominal))
    three_sigma = _number(f"{key}.three_sigma", value["three_sigma"])
    if three_sigma < 0.0:
        raise ValueError(f"{key}.three_sigma: must be >= 0, got {three_sigma:g}")
    truncate = value.get("truncate_at_sigma")
    if truncate is not None:
        truncate = _number(f"{key}.truncate_at_sigma", truncate)
        if truncate <= 0.0:
            raise ValueError(f"{key}.truncate_at_sigma: must be > 0 (standard deviations), got {truncate:g}")
    return Normal(mean, three_sigma, truncate)


# -- the atmosphere ------------------------------------------------------------------------------

_MSIS_KEYS = ("sites", "months", "year", "day", "hour_utc", "f107", "f107a", "ap")
_SITE_KEYS = ("name", "latitude_deg", "longitude_deg")
_CHOICE_KEYS = tuple(f.name for f in fields(Atmosphere))


@dataclass(frozen=True)
class Atmospheres:
    """The mean atmosphere of each flight: one of ``choices``, drawn uniformly (one choice: always it).

    In a file, ``atmosphere:`` is ``thesis`` (the default), or a mapping with one of

    * ``msis``: ``sites`` (a list of ``{name, latitude_deg, longitude_deg}``) and ``months`` (1-12),
      every site in every month on ``day`` (15) at ``hour_utc`` (12) of ``year`` (2026), with
      ``f107``, ``f107a`` and ``ap`` (150, 150, 4);
    * ``files``: a list of profile files, relative to the dispersion file's folder;
    * ``choices``: a list of ``Atmosphere`` fields (what ``to_mapping`` writes).
    """

    choices: tuple[Atmosphere, ...] = (Atmosphere(),)

    def draw(self, rng: np.random.Generator) -> Atmosphere:
        if len(self.choices) == 1:
            return self.choices[0]
        return self.choices[int(rng.integers(len(self.choices)))]

    def to_mapping(self) -> dict | str:
        if self.choices == (Atmosphere(),):
            return THESIS
        return {"choices": [{name: getattr(choice, name) for name in _CHOICE_KEYS} for choice in self.choices]}

    def check(self, case: FlightCase) -> None:
        """Read every profile file (or run NRLMSIS) and check it covers ``case``'s altitudes; ValueError."""
        for choice in self.choices:
            truth_air(choice.profile(), case=case)

    @classmethod
    def from_mapping(cls, data: object, folder: Path) -> "Atmospheres":
        key = ATMOSPHERE_KEY
        if data is None or data == THESIS:
            return cls()
        if not isinstance(data, Mapping) or len(data) != 1 or next(iter(data)) not in (MSIS, "files", "choices"):
            raise ValueError(f"{key}: must be thesis, or a mapping with one of msis, files or choices")
        kind, value = next(iter(data.items()))
        if kind == "files":
            if not isinstance(value, list) or not value or not all(isinstance(item, str) for item in value):
                raise ValueError(f"{key}.files: must be a non-empty list of profile files")
            return cls(tuple(Atmosphere(FILE, file=str((folder / item).resolve())) for item in value))
        if kind == "choices":
            if not isinstance(value, list) or not value or not all(isinstance(item, Mapping) for item in value):
                raise ValueError(f"{key}.choices: must be a non-empty list of mappings of {', '.join(_CHOICE_KEYS)}")
            for item in value:
                for name in item:
                    if name not in _CHOICE_KEYS:
                        raise ValueError(f"{key}.choices.{name}: unknown key (allowed: {', '.join(_CHOICE_KEYS)})")
            return cls(tuple(Atmosphere(**item) for item in value))
        return cls(_msis_choices(value))


def _msis_choices(value: object) -> tuple[Atmosphere, ...]:
    key = f"{ATMOSPHERE_KEY}.{MSIS}"
    if not isinstance(value, Mapping):
        raise ValueError(f"{key}: must be a mapping of {', '.join(_MSIS_KEYS)}")
    for name in value:
        if name not in _MSIS_KEYS:
            raise ValueError(f"{key}.{name}: unknown key (allowed: {', '.join(_MSIS_KEYS)})")
    sites, months = value.get("sites"), value.get("months")
    if not isinstance(sites, list) or not sites or not all(isinstance(site, Mapping) for site in sites):
        raise ValueError(f"{key}.sites: must be a non-empty list of {{{', '.join(_SITE_KEYS)}}}")
    for site in sites:
        if set(site) != set(_SITE_KEYS):
            raise ValueError(f"{key}.sites: each site needs exactly {', '.join(_SITE_KEYS)}, got {', '.join(site)}")
    if not isinstance(months, list) or not months or not all(
            isinstance(month, int) and not isinstance(month, bool) and 1 <= month <= 12 for month in months):
        raise ValueError(f"{key}.months: must be a non-empty list of months 1-12")
    year, day, hour = (value.get(name, default) for name, default in (("year", 2026), ("day", 15), ("hour_utc", 12)))
    solar = {name: _number(f"{key}.{name}", value[name]) for name in ("f107", "f107a", "ap") if name in value}
    return tuple(Atmosphere(MSIS, latitude_deg=_number(f"{key}.sites.latitude_deg", site["latitude_deg"]),
                            longitude_deg=_number(f"{key}.sites.longitude_deg", site["longitude_deg"]),
                            time_utc=f"{year}-{month:02d}-{day:02d}T{hour:02d}:00", **solar)
                 for site in sites for month in months)


# -- the file and the draws -----------------------------------------------------------------------

@dataclass(frozen=True)
class FlightDraw:
    """One flight's dispersions: its case, the truth's dispersions, and every quantity drawn."""

    flight: int
    case: FlightCase
    dispersions: Dispersions
    values: Mapping[str, float]  # every key of QUANTITY_KEYS
    target: Target | None = None  # a runway target (the file's ``target`` section), None: maximum range


def _build(case: FlightCase, values: Mapping[str, float], wind_seed: int,
           atmosphere: Atmosphere = Atmosphere()) -> tuple[FlightCase, Dispersions]:
    """The case and dispersions of drawn ``values``; ValueError (from the model's own checks) if impossible."""
    offsets = {name: getattr(case, name) + values[key] for key, name in _OFFSETS.items()}
    drawn_case = replace(case, **offsets)
    dispersions = Dispersions(**{key: values[key] for key in QUANTITY_KEYS if key not in _OFFSETS}, seed=wind_seed,
                              atmosphere=atmosphere)
    return drawn_case, dispersions


@dataclass(frozen=True)
class DispersionSpec:
    """A parsed, checked dispersion file: the nominal case and a distribution for every quantity."""

    case: FlightCase = FlightCase()
    distributions: Mapping[str, Distribution] = field(
        default_factory=lambda: {q.key: Fixed(q.nominal) for q in QUANTITIES})
    atmospheres: Atmospheres = Atmospheres()
    targets: TargetDraws | None = None

    @classmethod
    def from_mapping(cls, data: object, folder: Path = Path(".")) -> "DispersionSpec":
        """The spec of a file's parsed YAML (profile files relative to ``folder``); ValueError names the
        first bad key."""
        if data is None:
            data = {}
        if not isinstance(data, Mapping):
            raise ValueError(f"the file must be a mapping of quantity: distribution, got {type(data).__name__}")
        for key in data:
            if key not in (CASE_KEY, ATMOSPHERE_KEY, TARGET_KEY) and key not in _NOMINAL:
                raise ValueError(f"{key}: unknown key (allowed: {CASE_KEY}, {ATMOSPHERE_KEY}, {TARGET_KEY}, "
                                 f"{', '.join(QUANTITY_KEYS)})")
        case = FlightCase()
        if CASE_KEY in data:
            case_data = data[CASE_KEY]
            if not isinstance(case_data, Mapping):
                raise ValueError(f"{CASE_KEY}: must be a mapping of {', '.join(_CASE_KEYS)}")
            for key in case_data:
                if key not in _CASE_KEYS:
                    raise ValueError(f"{CASE_KEY}.{key}: unknown key (allowed: {', '.join(_CASE_KEYS)})")
            try:
                case = FlightCase(**{key: _number(f"{CASE_KEY}.{key}", value) for key, value in case_data.items()})
            except ValueError as error:
                raise ValueError(f"{CASE_KEY}: {error}") from None
        distributions = {q.key: parse_distribution(q.key, data[q.key], q.nominal) if q.key in data
                         else Fixed(q.nominal) for q in QUANTITIES}
        try:
            atmospheres = Atmospheres.from_mapping(data.get(ATMOSPHERE_KEY), folder)
            atmospheres.check(case)
        except ValueError as error:
            raise ValueError(f"{ATMOSPHERE_KEY}: {error}") from None
        spec = cls(case, distributions, atmospheres, _parse_targets(data.get(TARGET_KEY)))
        spec._check_support()
        return spec

    @classmethod
    def load(cls, path: Path) -> "DispersionSpec":
        """Read and check a dispersion file; ValueError names the file and what is wrong."""
        path = Path(path)
        data = parsed_file(path, yaml.safe_load, yaml.YAMLError, "YAML")
        try:
            return cls.from_mapping(data, path.parent)
        except ValueError as error:
            raise ValueError(f"{path}: {error}") from None

    def to_mapping(self) -> dict:
        """The spec as a file's mapping (``from_mapping`` of it gives the same spec)."""
        targets = {} if self.targets is None else {TARGET_KEY: self.targets.to_mapping()}
        return {CASE_KEY: {name: getattr(self.case, name) for name in _CASE_KEYS},
                ATMOSPHERE_KEY: self.atmospheres.to_mapping(),
                **{key: dist.to_mapping() for key, dist in self.distributions.items()}, **targets}

    def dispersed_keys(self) -> tuple[str, ...]:
        """The quantities that vary (a support wider than one value), in ``QUANTITIES`` order (the
        atmosphere's choice is not a quantity: ``atmospheres``)."""
        return tuple(key for key in QUANTITY_KEYS
                     if self.distributions[key].support()[0] != self.distributions[key].support()[1])

    def _check_support(self) -> None:
        """Every corner of the initial-state offsets' supports, and each other quantity's two ends,
        must make a case and dispersions the model accepts."""
        ends = {key: self.distributions[key].support() for key in QUANTITY_KEYS}
        for corner in itertools.product(*(ends[key] for key in _OFFSETS)):
            try:
                replace(self.case, **{name: getattr(self.case, name) + offset
                                      for name, offset in zip(_OFFSETS.values(), corner)})
            except ValueError as error:
                keys = ", ".join(key for key in _OFFSETS if ends[key][0] != ends[key][1]) or ", ".join(_OFFSETS)
                raise ValueError(f"{keys}: the scatter reaches an impossible initial state ({error})") from None
        reference = {key: _NOMINAL[key] for key in QUANTITY_KEYS}
        for key in QUANTITY_KEYS:
            if key in _OFFSETS:
                continue
            for end in ends[key]:
                try:
                    _build(self.case, {**reference, key: end}, 0)
                except ValueError as error:
                    raise ValueError(f"{key}: the distribution reaches {end:g}, which the truth model refuses "
                                     f"({error})") from None

    def draw(self, seed: int, flight: int) -> FlightDraw:
        """Flight ``flight``'s dispersions in the campaign of ``seed``: from (seed, flight) alone.

        A draw the model refuses (possible only past UNTRUNCATED_CHECK_SIGMAS of an untruncated
        normal) raises ValueError; the campaign records that flight as failed.
        """
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
            raise ValueError(f"seed must be an integer >= 0, got {seed!r}")
        if isinstance(flight, bool) or not isinstance(flight, (int, np.integer)) or flight < 0:
            raise ValueError(f"flight must be an integer >= 0, got {flight!r}")
        values = {}
        for k, key in enumerate(QUANTITY_KEYS):
            stream = k if k < _WIND_SEED_STREAM else k + 1
            rng = np.random.default_rng(np.random.SeedSequence(int(seed), spawn_key=(int(flight), stream)))
            values[key] = self.distributions[key].draw(rng)
        wind_stream = np.random.SeedSequence(int(seed), spawn_key=(int(flight), _WIND_SEED_STREAM))
        wind_seed = int(wind_stream.generate_state(1)[0]) & MAX_WIND_SEED
        atmosphere = self.atmospheres.draw(np.random.default_rng(
            np.random.SeedSequence(int(seed), spawn_key=(int(flight), _ATMOSPHERE_STREAM))))
        case, dispersions = _build(self.case, values, wind_seed, atmosphere)
        target = None if self.targets is None else self.targets.draw(np.random.default_rng(
            np.random.SeedSequence(int(seed), spawn_key=(int(flight), _TARGET_STREAM))), self.case)
        return FlightDraw(int(flight), case, dispersions, values, target)


def _parse_targets(data: object) -> TargetDraws | None:
    """The file's ``target`` section (``campaign.targets``), None without one; ValueError names the key."""
    if data is None:
        return None
    if not isinstance(data, Mapping) or set(data) - set(TARGET_KEYS) or "footprint_band" not in data:
        raise ValueError(f"{TARGET_KEY}: must be a mapping with footprint_band (0 < band <= 1) and optionally "
                         "heading_offset_deg (a distribution, deg)")
    return TargetDraws(_number(f"{TARGET_KEY}.footprint_band", data["footprint_band"]),
                       parse_distribution(f"{TARGET_KEY}.heading_offset_deg", data.get("heading_offset_deg", 0.0),
                                          0.0))
