"""Atmosphere profiles: density, temperature and along-track wind against altitude. No ROS.

Three sources, one type (``AirProfile``):

* a **profile file**, CSV with a header row. The columns ``altitude_m``, ``density_kg_m3`` and
  ``temperature_k`` are required, ``tailwind_m_s`` (positive: a tailwind, along the track) is
  optional, no other is allowed (a misspelt column would otherwise be ignored). Rows in strictly
  ascending altitude, every value a finite number, density and temperature > 0, at least two rows.
  ``read_profile`` refuses anything else with one line naming the file, the line and what is allowed;
* **NRLMSIS 2.1** (``pymsis``) at a site and a UTC time, with F10.7, its 81-day mean and Ap given
  explicitly (defaults 150, 150 and 4): pymsis then never looks up, or downloads, space weather;
* the **thesis atmosphere** (``taem_sim.atmosphere``, atmos.m's layers) sampled at given altitudes.

Between rows density is interpolated log-linearly, temperature and wind linearly; outside them a
profile has no values (``require_coverage`` says whether it spans what a flight needs). Units are
SI, as in the files; ``taem atmosphere`` shows a profile against the thesis atmosphere.
"""

import csv
import datetime
import functools
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from taem_sim.atmosphere import thesis_si

ALTITUDE, DENSITY, TEMPERATURE, TAILWIND = "altitude_m", "density_kg_m3", "temperature_k", "tailwind_m_s"
REQUIRED_COLUMNS = (ALTITUDE, DENSITY, TEMPERATURE)
COLUMNS = (*REQUIRED_COLUMNS, TAILWIND)
# NRLMSIS inputs when not given: moderate solar activity, quiet geomagnetic field.
DEFAULT_F107 = 150.0
DEFAULT_F107A = 150.0
DEFAULT_AP = 4.0
F107_RANGE = (50.0, 400.0)      # solar flux units; the observed record lies inside
AP_RANGE = (0.0, 400.0)
MSIS_YEARS = (1950, 2100)
LATITUDE_RANGE_DEG = (-90.0, 90.0)
LONGITUDE_RANGE_DEG = (-180.0, 360.0)
# The altitudes a profile is made at by default (m): the ground to 100,000 ft, every 250 m.
DEFAULT_ALTITUDES_M = np.arange(0.0, 30_500.0, 250.0)


class ProfileError(ValueError):
    """A profile that cannot be used as asked; the message is one line naming the source and why."""


@dataclass(frozen=True, eq=False)
class AirProfile:
    """Density, temperature and (optionally) the along-track wind at ascending altitudes, SI.
    (Compared by identity: two readings of one file are two profiles.)"""

    source: str                     # where it came from: a file name, or "NRLMSIS 2.1 at ..."
    altitude_m: np.ndarray
    density_kg_m3: np.ndarray
    temperature_k: np.ndarray
    tailwind_m_s: np.ndarray | None = None   # None: the profile says nothing about the wind

    def at(self, altitude_m) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(density, temperature, tailwind) at ``altitude_m`` (inside the profile; vectorized).
        Density log-linear between rows, temperature and wind linear; no wind: zero."""
        h = np.asarray(altitude_m, dtype=float)
        if np.any(h < self.altitude_m[0]) or np.any(h > self.altitude_m[-1]):
            raise ProfileError(f"{self.source}: altitudes outside its {self.span_text}")
        density = np.exp(np.interp(h, self.altitude_m, np.log(self.density_kg_m3)))
        temperature = np.interp(h, self.altitude_m, self.temperature_k)
        wind = np.zeros_like(h) if self.tailwind_m_s is None else np.interp(h, self.altitude_m, self.tailwind_m_s)
        return density, temperature, wind

    @property
    def span_text(self) -> str:
        return f"span of {self.altitude_m[0]:,.0f}-{self.altitude_m[-1]:,.0f} m"

    def require_coverage(self, low_m: float, high_m: float) -> None:
        """ProfileError unless the profile spans [low_m, high_m] (a flight's altitudes)."""
        if self.altitude_m[0] > low_m or self.altitude_m[-1] < high_m:
            raise ProfileError(f"{self.source}: covers only the {self.span_text}; the flight needs "
                               f"{low_m:,.0f}-{high_m:,.0f} m")

    def against_thesis(self, altitude_m) -> tuple[np.ndarray, np.ndarray]:
        """(density ratio to the thesis atmosphere, temperature minus the thesis's, K) at ``altitude_m``."""
        density, temperature, _ = self.at(altitude_m)
        thesis_density, thesis_temperature = thesis_si(np.asarray(altitude_m, dtype=float))
        return density / thesis_density, temperature - thesis_temperature

    def write_csv(self, path: Path) -> None:
        """The profile as a profile file (``read_profile`` reads it back to the last digit)."""
        columns = [self.altitude_m, self.density_kg_m3, self.temperature_k]
        header = list(REQUIRED_COLUMNS)
        if self.tailwind_m_s is not None:
            columns.append(self.tailwind_m_s)
            header.append(TAILWIND)
        with open(path, "w", newline="") as stream:
            writer = csv.writer(stream)
            writer.writerow(header)
            writer.writerows([repr(float(value)) for value in row] for row in zip(*columns))


def _number(text: str, column: str, where: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise ProfileError(f"{where}: {column} = {text!r} is not a number") from None
    if not math.isfinite(value):
        raise ProfileError(f"{where}: {column} = {text} is not allowed: every value must be a finite number")
    return value


def read_profile(path: Path) -> AirProfile:
    """The profile file at ``path``; ProfileError (one line: the file, the line, what is allowed) if it is not one."""
    path = Path(path)
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as error:
        raise ProfileError(f"{path}: cannot be read ({getattr(error, 'strerror', None) or error})") from None
    rows = list(csv.reader(text.splitlines()))
    if not rows:
        raise ProfileError(f"{path}: is empty; a profile file starts with the header {','.join(REQUIRED_COLUMNS)}")
    header = [name.strip() for name in rows[0]]
    missing = [name for name in REQUIRED_COLUMNS if name not in header]
    unknown = [name for name in header if name not in COLUMNS]
    if missing or unknown or len(set(header)) != len(header):
        problem = (f"lacks {', '.join(missing)}" if missing else f"has the unknown column {unknown[0]!r}"
                   if unknown else "names a column twice")
        raise ProfileError(f"{path} line 1: the header {problem}; allowed: {', '.join(REQUIRED_COLUMNS)} "
                           f"(required) and {TAILWIND} (optional)")
    values: dict[str, list[float]] = {name: [] for name in header}
    for number, row in enumerate(rows[1:], start=2):
        if not any(field.strip() for field in row):
            continue  # a blank line
        where = f"{path} line {number}"
        if len(row) != len(header):
            raise ProfileError(f"{where}: {len(row)} values for the header's {len(header)} columns")
        for name, field in zip(header, row):
            values[name].append(_number(field.strip(), name, where))
        for name in (DENSITY, TEMPERATURE):
            if values[name][-1] <= 0.0:
                raise ProfileError(f"{where}: {name} = {values[name][-1]:g} is not allowed: it must be > 0")
        altitudes = values[ALTITUDE]
        if len(altitudes) > 1 and altitudes[-1] <= altitudes[-2]:
            raise ProfileError(f"{where}: {ALTITUDE} = {altitudes[-1]:g} does not ascend (the row before has "
                               f"{altitudes[-2]:g}); rows must be in strictly ascending altitude")
    if len(values[ALTITUDE]) < 2:
        raise ProfileError(f"{path}: has {len(values[ALTITUDE])} rows of values; a profile needs at least 2")
    arrays = {name: np.array(column) for name, column in values.items()}
    return AirProfile(str(path), arrays[ALTITUDE], arrays[DENSITY], arrays[TEMPERATURE], arrays.get(TAILWIND))


def thesis_profile(altitude_m=DEFAULT_ALTITUDES_M) -> AirProfile:
    """The thesis atmosphere sampled at ``altitude_m`` (no wind)."""
    h = np.asarray(altitude_m, dtype=float)
    density, temperature = thesis_si(h)
    return AirProfile("the thesis atmosphere (atmos.m)", h, density, temperature)


def _check_range(name: str, value: float, low: float, high: float) -> None:
    if not (isinstance(value, (int, float)) and math.isfinite(value) and low <= value <= high):
        raise ProfileError(f"{name} = {value!r} is outside the allowed range [{low:g}, {high:g}]")


def _check_msis_inputs(latitude_deg: float, longitude_deg: float, f107: float, f107a: float, ap: float) -> None:
    for name, value, bounds in (("latitude", latitude_deg, LATITUDE_RANGE_DEG),
                                ("longitude", longitude_deg, LONGITUDE_RANGE_DEG), ("F10.7", f107, F107_RANGE),
                                ("F10.7 81-day mean", f107a, F107_RANGE), ("Ap", ap, AP_RANGE)):
        _check_range(name, value, *bounds)


def msis_profile(latitude_deg: float, longitude_deg: float, time_utc: datetime.datetime,
                 altitude_m=DEFAULT_ALTITUDES_M, f107: float = DEFAULT_F107, f107a: float = DEFAULT_F107A,
                 ap: float = DEFAULT_AP) -> AirProfile:
    """NRLMSIS 2.1 (``pymsis``) above a site at a UTC time: total mass density and temperature.

    ``f107`` is the previous day's F10.7, ``f107a`` its 81-day mean, ``ap`` the daily Ap (used for
    every Ap slot), all explicit so that nothing is looked up. Altitudes are geodetic (WGS84)."""
    _check_msis_inputs(latitude_deg, longitude_deg, f107, f107a, ap)
    if not isinstance(time_utc, datetime.datetime) or not MSIS_YEARS[0] <= time_utc.year <= MSIS_YEARS[1]:
        raise ProfileError(f"time = {time_utc!r} is not allowed: a UTC date and time in the years "
                           f"{MSIS_YEARS[0]}-{MSIS_YEARS[1]}")
    if time_utc.tzinfo is not None:
        time_utc = time_utc.astimezone(datetime.UTC).replace(tzinfo=None)
    import pymsis  # here: the other sources do not need it

    h = np.asarray(altitude_m, dtype=float)
    n = h.size
    output = pymsis.calculate(np.full(n, np.datetime64(time_utc, "s")), np.full(n, float(longitude_deg)),
                              np.full(n, float(latitude_deg)), h / 1000.0, np.full(n, float(f107)),
                              np.full(n, float(f107a)), np.full((n, 7), float(ap)), version=2.1)
    source = (f"NRLMSIS 2.1 at {latitude_deg:g} deg N {longitude_deg:g} deg E, {time_utc:%Y-%m-%d %H:%M} UTC "
              f"(F10.7 {f107:g}, mean {f107a:g}, Ap {ap:g})")
    return AirProfile(source, h, output[:, pymsis.Variable.MASS_DENSITY].astype(float),
                      output[:, pymsis.Variable.TEMPERATURE].astype(float))


THESIS, FILE, MSIS = "thesis", "file", "msis"
ATMOSPHERE_KINDS = (THESIS, FILE, MSIS)


def parse_time_utc(text: str) -> datetime.datetime:
    """An ISO 8601 date and time (2026-07-15T12:00; no zone: UTC); ProfileError saying what is allowed."""
    try:
        return datetime.datetime.fromisoformat(text)
    except (TypeError, ValueError):
        raise ProfileError(f"time {text!r} is not an ISO date and time (e.g. 2026-07-15T12:00), UTC") from None


@dataclass(frozen=True)
class Atmosphere:
    """Which mean atmosphere a flight flies, as parameters and dispersion files name it.

    ``kind`` is ``thesis`` (atmos.m's layers), ``file`` (the profile file ``file``) or ``msis``
    (NRLMSIS 2.1 above ``latitude_deg``, ``longitude_deg`` at ``time_utc``, ISO text, with
    ``f107``, ``f107a`` and ``ap``). A choice that cannot be made is refused at once (ProfileError);
    ``profile`` reads the file or runs NRLMSIS, once per process for each choice.
    """

    kind: str = THESIS
    file: str = ""
    latitude_deg: float = 0.0
    longitude_deg: float = 0.0
    time_utc: str = ""
    f107: float = DEFAULT_F107
    f107a: float = DEFAULT_F107A
    ap: float = DEFAULT_AP

    def __post_init__(self) -> None:
        if self.kind not in ATMOSPHERE_KINDS:
            raise ProfileError(f"atmosphere {self.kind!r} is not allowed; choose one of {', '.join(ATMOSPHERE_KINDS)}")
        if self.kind == FILE and not self.file:
            raise ProfileError("atmosphere file needs the profile file's name")
        if self.kind == MSIS:
            parse_time_utc(self.time_utc)
            _check_msis_inputs(self.latitude_deg, self.longitude_deg, self.f107, self.f107a, self.ap)

    def describe(self) -> str:
        if self.kind == FILE:
            return f"the profile file {self.file}"
        if self.kind == MSIS:
            return (f"NRLMSIS 2.1 at {self.latitude_deg:g} deg N {self.longitude_deg:g} deg E, {self.time_utc} UTC "
                    f"(F10.7 {self.f107:g}, mean {self.f107a:g}, Ap {self.ap:g})")
        return "the thesis atmosphere (atmos.m)"

    def profile(self) -> AirProfile | None:
        """The profile (None: the thesis atmosphere); ProfileError if the file is not a profile file."""
        return None if self.kind == THESIS else _profile_of(self)


@functools.lru_cache(maxsize=64)
def _profile_of(atmosphere: Atmosphere) -> AirProfile:
    if atmosphere.kind == FILE:
        return read_profile(Path(atmosphere.file))
    return msis_profile(atmosphere.latitude_deg, atmosphere.longitude_deg, parse_time_utc(atmosphere.time_utc),
                        f107=atmosphere.f107, f107a=atmosphere.f107a, ap=atmosphere.ap)
