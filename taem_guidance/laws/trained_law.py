"""Trained feedback laws of angle of attack: alpha = alpha*(Mach) + f(features; theta), no solve on board.

The two law families of the heat-load study (``shared/seeds/heat_load_min_ascent_nlp.txt``, Sec. 3.5):
a polynomial of a chosen degree in the normalized features, or one hidden layer of tanh units of a
chosen width with a linear output. The features are the state the guidance has (energy height,
velocity, flight-path angle, and the dynamic pressure of the nominal atmosphere at (V, h)),
normalized as x_i = (feature_i - center_i) / scale_i; f is added to the max-L/D angle alpha*(Mach)
so that theta = 0 flies max L/D exactly. The command is kept inside [-6, 21] deg by a smooth
saturation (two softplus corners ``SATURATION_SOFTNESS_DEG`` wide: within 1e-8 deg of the raw value
more than 10 deg inside the limits, never outside them), so that the range stays a smooth function
of theta for the trainer's finite differences (``taem_guidance.laws.law_training``).

The law is evaluated by ``trained_alpha_point`` (numba): the batched predictor calls it as
``ControlLaw.TRAINED`` with one parameter row per trajectory and the law's layout
(``TrainedLaw.shared_params``) common to all; the guidance node's fallback calls it on one state
through ``trained_alpha_at_state``, in scalar arithmetic (no arrays per command). A law is saved as
JSON (form, features and normalization, parameters, how it was trained and what it achieved);
``load_law`` refuses a missing or malformed file with a one-line ValueError; ``shipped_law_path``
finds the law shipped with the package.

Units: ft, ft/s, rad for gamma, psf, deg for alpha.
"""

import itertools
import json
import math
import os
import sys
from dataclasses import dataclass, field
from functools import cached_property
from enum import IntEnum
from pathlib import Path

import numpy as np
from numba import njit

from taem_sim.aero import alpha_star_point
from taem_sim.constants import ALPHA_MAX_DEG, ALPHA_MIN_DEG
from taem_sim.dynamics import energy_height_ft, flight_condition_point

# The shipped law (made by `make trained-laws`), installed as package data in share/taem_guidance/config/.
SHIPPED_LAW_NAME = "trained_law.json"
PACKAGE = "taem_guidance"
FILE_FORMAT = "taem-trained-law"
FILE_VERSION = 1
# The features, in the order of the kernel's inputs.
FEATURES = ("energy_height_ft", "velocity_fps", "flight_path_angle_rad", "dynamic_pressure_psf")
FEATURE_COUNT = len(FEATURES)
# Width of the saturation's rounded corners (deg): small against the 9.4 deg between alpha* and the
# nearest limit, so theta = 0 is max L/D to 1e-8 deg.
SATURATION_SOFTNESS_DEG = 0.5
# Largest polynomial degree and hidden-layer width accepted (beyond them the parameter count makes
# SLSQP's dense quasi-Newton updates the cost, and nothing was gained in trials).
MAX_DEGREE = 4
MAX_NEURONS = 16


class LawForm(IntEnum):
    """Family of a trained law; the value is the form code in ``shared_params``."""

    POLYNOMIAL = 0
    NEURAL = 1

    @property
    def label(self) -> str:
        return self.name.lower()


# Layout of shared_params: [form, size, centers (4), scales (4), then for a polynomial the exponent
# table (terms x 4, row-major)]; size is the term count of a polynomial, the width of a network.
_HEADER = 2 + 2 * FEATURE_COUNT


def polynomial_exponents(degree: int) -> np.ndarray:
    """Exponents (terms, 4) of every monomial of total degree <= ``degree`` in the 4 features, constant first."""
    rows = [e for total in range(degree + 1)
            for e in itertools.product(range(total + 1), repeat=FEATURE_COUNT) if sum(e) == total]
    return np.array(rows, dtype=float).reshape(-1, FEATURE_COUNT)


def parameter_count(form: LawForm, size: int) -> int:
    """Length of theta: the term count of a polynomial of degree ``size``, 6 K + 1 for K neurons."""
    if form is LawForm.POLYNOMIAL:
        return polynomial_exponents(size).shape[0]
    return size * (FEATURE_COUNT + 2) + 1


@njit(cache=True)
def _softplus(x, softness):
    return np.maximum(x, 0.0) + softness * np.log1p(np.exp(-np.abs(x) / softness))


@njit(cache=True)
def saturate_alpha_deg(alpha_deg):
    """alpha kept inside [ALPHA_MIN_DEG, ALPHA_MAX_DEG] by a smooth saturation (see the module docstring)."""
    smooth = (ALPHA_MIN_DEG + _softplus(alpha_deg - ALPHA_MIN_DEG, SATURATION_SOFTNESS_DEG)
              - _softplus(alpha_deg - ALPHA_MAX_DEG, SATURATION_SOFTNESS_DEG))
    # Far outside, the two softplus terms cancel only to round-off: never past a limit.
    return np.minimum(np.maximum(smooth, ALPHA_MIN_DEG), ALPHA_MAX_DEG)


@njit(cache=True)
def trained_deviation_point(x, theta_row, shared_params):
    """f(x; theta) (deg) at one state: ``x`` the 4 normalized features, ``theta_row`` the law's (P,) parameters."""
    form = int(shared_params[0])
    size = int(shared_params[1])
    total = 0.0
    if form == 0:
        for term in range(size):
            value = theta_row[term]
            for i in range(FEATURE_COUNT):
                power = int(shared_params[_HEADER + term * FEATURE_COUNT + i])
                for _ in range(power):
                    value *= x[i]
            total += value
    else:
        # theta = [W1 (K x 4, row-major), b1 (K), w2 (K), b2]
        w2_start = size * FEATURE_COUNT + size
        for k in range(size):
            activation = theta_row[size * FEATURE_COUNT + k]
            for i in range(FEATURE_COUNT):
                activation += theta_row[k * FEATURE_COUNT + i] * x[i]
            total += theta_row[w2_start + k] * math.tanh(activation)
        total += theta_row[w2_start + size]
    return total


@njit(cache=True)
def trained_alpha_point(energy_ft, velocity_fps, flight_path_angle_rad, dynamic_pressure_psf, mach, theta_row,
                        shared_params):
    """The command (deg) at one state from its features (``dynamic_pressure_psf`` of the nominal atmosphere)
    and its alpha*(Mach): the point form a scalar predictor kernel calls."""
    x = np.empty(FEATURE_COUNT)
    x[0] = (energy_ft - shared_params[2]) / shared_params[2 + FEATURE_COUNT]
    x[1] = (velocity_fps - shared_params[3]) / shared_params[3 + FEATURE_COUNT]
    x[2] = (flight_path_angle_rad - shared_params[4]) / shared_params[4 + FEATURE_COUNT]
    x[3] = (dynamic_pressure_psf - shared_params[5]) / shared_params[5 + FEATURE_COUNT]
    return saturate_alpha_deg(alpha_star_point(mach)[0] + trained_deviation_point(x, theta_row, shared_params))


@njit(cache=True)
def trained_alpha_at_state(velocity_fps, flight_path_angle_rad, altitude_ft, theta_row, shared_params):
    """The command (deg) at one state (floats) of the law with (P,) parameters ``theta_row``, its
    features from the state (``dynamics.flight_condition_point``): scalar arithmetic, no arrays, as the
    guidance node's fallback commands at every state."""
    mach, dynamic_pressure_psf = flight_condition_point(velocity_fps, altitude_ft)
    return trained_alpha_point(energy_height_ft(velocity_fps, altitude_ft), velocity_fps, flight_path_angle_rad,
                               dynamic_pressure_psf, mach, theta_row, shared_params)


@dataclass(frozen=True)
class TrainedLaw:
    """A trained law: its form and size, the features' normalization, the parameters, and its record.

    ``size`` is the polynomial degree or the number of hidden neurons. ``training`` says how the law
    was made and what it achieved (a JSON-able mapping, stored as is; not used to command).
    """

    form: LawForm
    size: int
    centers: tuple[float, ...]
    scales: tuple[float, ...]
    theta: tuple[float, ...]
    training: dict = field(default_factory=dict, compare=False, repr=False)

    def __post_init__(self) -> None:
        form = LawForm(self.form)
        limit = MAX_DEGREE if form is LawForm.POLYNOMIAL else MAX_NEURONS
        low = 0 if form is LawForm.POLYNOMIAL else 1
        if isinstance(self.size, bool) or not isinstance(self.size, int) or not low <= self.size <= limit:
            what = "degree" if form is LawForm.POLYNOMIAL else "neuron count"
            raise ValueError(f"a {form.label} law's {what} must be a whole number in [{low}, {limit}], "
                             f"got {self.size!r}")
        if len(self.centers) != FEATURE_COUNT or len(self.scales) != FEATURE_COUNT:
            raise ValueError(f"a law needs a center and a scale for each of the {FEATURE_COUNT} features "
                             f"{', '.join(FEATURES)}, got {len(self.centers)} and {len(self.scales)}")
        if not all(math.isfinite(c) for c in self.centers) or not all(math.isfinite(s) and s > 0.0
                                                                       for s in self.scales):
            raise ValueError("feature centers must be finite and scales finite and > 0")
        expected = parameter_count(form, self.size)
        if len(self.theta) != expected:
            raise ValueError(f"a {form.label} law of size {self.size} has {expected} parameters, got {len(self.theta)}")
        if not all(math.isfinite(t) for t in self.theta):
            raise ValueError("law parameters must be finite numbers")

    @cached_property
    def theta_array(self) -> np.ndarray:
        """theta as a (P,) array (computed once: do not modify)."""
        return np.array(self.theta, dtype=float)

    @cached_property
    def shared_params(self) -> np.ndarray:
        """The law's layout for ``trained_alpha_point`` and ``ControlLaw.TRAINED`` (computed once: do not modify)."""
        header = [float(self.form), float(self.parameter_terms), *self.centers, *self.scales]
        table = polynomial_exponents(self.size).ravel() if self.form is LawForm.POLYNOMIAL else np.zeros(0)
        return np.concatenate([np.array(header, dtype=float), table])

    @property
    def parameter_terms(self) -> int:
        """The term count of a polynomial, the width of a network (``shared_params[1]``)."""
        return parameter_count(self.form, self.size) if self.form is LawForm.POLYNOMIAL else self.size

    def with_theta(self, theta: np.ndarray, training: dict | None = None) -> "TrainedLaw":
        return TrainedLaw(self.form, self.size, self.centers, self.scales, tuple(float(t) for t in theta),
                          self.training if training is None else training)

    def alpha_deg(self, velocity_fps: float, flight_path_angle_rad: float, altitude_ft: float) -> float:
        """The command (deg) at one state, as the guidance node's fallback flies it."""
        return trained_alpha_at_state(float(velocity_fps), float(flight_path_angle_rad), float(altitude_ft),
                                      self.theta_array, self.shared_params)

    def to_json(self) -> dict:
        return {
            "format": FILE_FORMAT,
            "version": FILE_VERSION,
            "form": self.form.label,
            "size": self.size,
            "size_means": "degree" if self.form is LawForm.POLYNOMIAL else "hidden tanh neurons",
            "law": "alpha = saturate(alpha*(Mach) + f(x; theta)), x_i = (feature_i - center_i) / scale_i",
            "alpha_limits_deg": [ALPHA_MIN_DEG, ALPHA_MAX_DEG],
            "saturation_softness_deg": SATURATION_SOFTNESS_DEG,
            "features": [{"name": name, "center": c, "scale": s}
                         for name, c, s in zip(FEATURES, self.centers, self.scales)],
            "parameter_layout": ("monomial coefficients, exponents as taem_guidance.laws.trained_law.polynomial_exponents"
                                 if self.form is LawForm.POLYNOMIAL else "W1 (K x 4, row-major), b1 (K), w2 (K), b2"),
            "parameters": list(self.theta),
            "training": self.training,
        }


def save_law(law: TrainedLaw, path: str | Path) -> None:
    """Write ``law`` as JSON (floats as their shortest round-trip repr: reloading is bit-identical)."""
    Path(path).write_text(json.dumps(law.to_json(), indent=1) + "\n")


def _law_from_json(data: object) -> TrainedLaw:
    if not isinstance(data, dict) or data.get("format") != FILE_FORMAT:
        raise ValueError(f"not a trained-law file (no \"format\": \"{FILE_FORMAT}\")")
    if data.get("version") != FILE_VERSION:
        raise ValueError(f"version {data.get('version')!r} is not supported (this build reads {FILE_VERSION})")
    forms = {form.label: form for form in LawForm}
    if data.get("form") not in forms:
        raise ValueError(f"form {data.get('form')!r} is not one of {', '.join(forms)}")
    features = data.get("features")
    if not isinstance(features, list) or [f.get("name") if isinstance(f, dict) else None
                                          for f in features] != list(FEATURES):
        raise ValueError(f"features must be {', '.join(FEATURES)} in that order, each with a center and a scale")
    limits = data.get("alpha_limits_deg")
    if limits != [ALPHA_MIN_DEG, ALPHA_MAX_DEG] or data.get("saturation_softness_deg") != SATURATION_SOFTNESS_DEG:
        raise ValueError(f"the law was made for alpha limits {limits!r} and saturation softness "
                         f"{data.get('saturation_softness_deg')!r}, this build flies [{ALPHA_MIN_DEG:g}, "
                         f"{ALPHA_MAX_DEG:g}] deg and {SATURATION_SOFTNESS_DEG:g} deg")
    try:
        centers = tuple(float(f["center"]) for f in features)
        scales = tuple(float(f["scale"]) for f in features)
        theta = tuple(float(t) for t in data["parameters"])
    except (KeyError, TypeError, ValueError):
        raise ValueError("feature centers, scales and parameters must be numbers") from None
    training = data.get("training", {})
    return TrainedLaw(forms[data["form"]], data.get("size"), centers, scales, theta,
                      training if isinstance(training, dict) else {})


def shipped_law_path() -> Path:
    """The shipped law's file: share/taem_guidance/config/trained_law.json of an install found like
    ament_index does ($AMENT_PREFIX_PATH, then the prefix of this module's site-packages, then this
    interpreter's), else the source tree's config/ (an editable install). ValueError if there is none."""
    relative = Path("share") / PACKAGE / "config" / SHIPPED_LAW_NAME
    package_dir = Path(__file__).resolve().parents[1]  # taem_guidance/, this module is in laws/
    candidates = [Path(prefix) / relative for prefix in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep)
                  if prefix]
    if len(package_dir.parents) > 3:  # <prefix>/lib/pythonX.Y/site-packages/taem_guidance
        candidates.append(package_dir.parents[3] / relative)
    candidates += [Path(sys.prefix) / relative, package_dir.parent / "config" / SHIPPED_LAW_NAME]
    for candidate in candidates:
        if candidate.is_file():
            return candidate
    raise ValueError(f"the shipped trained law {SHIPPED_LAW_NAME} is not installed (looked in "
                     f"{', '.join(str(c.parent) for c in candidates)}); is the package installed (make build)?")


def load_law(path: str | Path) -> TrainedLaw:
    """The law saved in ``path``; ValueError (one line naming the file and the problem) if there is none."""
    try:
        text = Path(path).read_text()
    except OSError as error:
        raise ValueError(f"trained-law file {str(path)!r}: cannot read it ({error.strerror or error})") from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as error:
        raise ValueError(f"trained-law file {str(path)!r} is not valid JSON (line {error.lineno}: {error.msg})") \
            from None
    try:
        return _law_from_json(data)
    except ValueError as error:
        raise ValueError(f"trained-law file {str(path)!r}: {error}") from None
