"""Node parameters as data: name, default, unit, allowed values, and the check of a value.

The parameter tables of the nodes (``taem_sim.sim_settings.PARAMETERS``,
``taem_guidance.guidance.PARAMETERS``, ``taem_guidance.recording.settings.PARAMETERS``) are tuples of ``ParameterSpec``. The nodes declare their
ROS parameters from them (``taem_sim.ros.parameters``) and check every value with
``ParameterSpec.problem``, at start-up and at run time; the pure cores check their settings with
the same specs. No ROS here.

A parameter's kind is the type of its default: bool, int, str (one of ``choices``) or float. A
float parameter also takes a whole number (``-p lift_scale:=2``), converted by ``convert``.
Parameters are SI; ``CoreUnit`` says how one reads in the flight model's units (ft, deg), both ways.
"""

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, replace

from taem_sim.constants import DEG_TO_RAD, FT_TO_M, M_TO_FT, RAD_TO_DEG

ParameterValue = bool | int | float | str | tuple[str, ...]


@dataclass(frozen=True)
class CoreUnit:
    """How a parameter in SI reads in the flight model's units: core = SI * to_core, SI = core * to_si.

    Both factors are the constants of ``taem_sim.constants`` (neither computed as the other's
    reciprocal here), so a value converted to SI meets a bound written as ``bound_ft * FT_TO_M``
    exactly.
    """

    unit: str
    to_core: float
    to_si: float


FEET = CoreUnit("ft", M_TO_FT, FT_TO_M)
FEET_PER_S = CoreUnit("ft/s", M_TO_FT, FT_TO_M)
DEGREES = CoreUnit("deg", RAD_TO_DEG, DEG_TO_RAD)
DEGREES_PER_S = CoreUnit("deg/s", RAD_TO_DEG, DEG_TO_RAD)


@dataclass(frozen=True)
class ParameterSpec:
    """One node parameter: default, meaning and unit, the values allowed, read-only or not.

    Numbers must lie in [low, high]: ``low_open`` leaves ``low`` itself out, and a ``high`` of inf
    lets inf in. NaN is allowed only where ``nan_means`` says what it stands for (e.g. "free").
    A string is one of ``choices``, or any text where ``any_text`` says so (a file name); a tuple
    default makes a list of strings. ``unit`` is empty for counts and factors.
    """

    name: str
    default: ParameterValue
    unit: str
    description: str
    low: float | None = None
    high: float | None = None
    low_open: bool = False
    choices: tuple[str, ...] = ()
    nan_means: str = ""
    read_only: bool = False
    any_text: bool = False

    def __post_init__(self) -> None:
        if isinstance(self.default, str) and not (self.choices or self.any_text):
            raise ValueError(f"parameter {self.name}: a string parameter needs its choices (or any_text)")
        if self.is_number and (self.low is None or self.high is None):
            raise ValueError(f"parameter {self.name}: a number parameter needs low and high")

    @property
    def is_number(self) -> bool:
        return isinstance(self.default, (int, float)) and not isinstance(self.default, bool)

    @property
    def is_string_list(self) -> bool:
        return isinstance(self.default, tuple)

    @property
    def is_integer(self) -> bool:
        return self.is_number and isinstance(self.default, int)

    @property
    def is_float(self) -> bool:
        return isinstance(self.default, float)

    @property
    def closed_range(self) -> bool:
        """True when the numbers allowed are the finite closed interval [low, high] (what a ROS range says)."""
        return self.is_number and not self.low_open and math.isfinite(self.low) and math.isfinite(self.high)

    @property
    def allowed(self) -> str:
        """The allowed values in words: 'true or false', 'one of: a, b', '[2, 65]', '> 0 and <= 10 s',
        '> 0 rad/s (inf allowed)', 'NaN (free) or in [-1.5, 0.5] rad'."""
        if isinstance(self.default, bool):
            return "true or false"
        if self.is_string_list:
            return "a list of strings"
        if isinstance(self.default, str):
            return "any text" if self.any_text else "one of: " + ", ".join(self.choices)
        if self.nan_means:
            return f"NaN ({self.nan_means}) or {'in ' if self.closed_range else ''}{self._bounds()}"
        return self._bounds()

    def problem(self, value: object) -> str | None:
        """Why ``value`` is not allowed (one sentence naming the parameter and what is allowed), or None."""
        if isinstance(self.default, bool):
            return None if isinstance(value, bool) else f"{self.name} must be true or false, got {value!r}"
        if self.is_string_list:
            if isinstance(value, (list, tuple)) and all(isinstance(item, str) for item in value):
                return None
            return f"{self.name} must be a list of strings, got {value!r}"
        if isinstance(self.default, str):
            if value in self.choices or (self.any_text and isinstance(value, str)):
                return None
            return f"{self.name} = {value!r} is not allowed; choose one of {', '.join(self.choices)}"
        if isinstance(value, bool) or not isinstance(value, int if self.is_integer else (int, float)):
            return f"{self.name} must be {'an integer' if self.is_integer else 'a number'}, got {value!r}"
        if self.nan_means and math.isnan(value):
            return None
        # NaN fails both comparisons; inf passes only a high of inf.
        above_low = value > self.low if self.low_open else value >= self.low
        if above_low and value <= self.high:
            return None
        unit = f" {self.unit}" if self.unit else ""
        if self.closed_range:
            return f"{self.name} = {value!r}{unit} is outside the allowed range {self._bounds()}"
        return f"{self.name} = {value!r}{unit} is not allowed: it must be {self._bounds()}"

    def convert(self, value: ParameterValue) -> ParameterValue:
        """An allowed ``value`` as the parameter's type: a whole number of a float parameter as a
        float, a list of strings as a tuple."""
        if self.is_string_list:
            return tuple(value)
        return float(value) if self.is_float else value

    def in_unit(self, name: str, unit: str, factor: float) -> "ParameterSpec":
        """This spec as seen through another name and unit, value_there = value_here * factor (a
        negative factor swaps the bounds): says what a command-line option that becomes this
        parameter allows, in the option's own unit."""
        if not self.is_number:
            return replace(self, name=name)
        low, high = self.low * factor, self.high * factor
        if factor < 0:
            if self.low_open:
                raise ValueError(f"parameter {self.name}: an open lower bound cannot become an upper one")
            low, high = high, low
        default = self.default * factor + 0.0 if self.is_float else self.default  # + 0.0: no -0
        return replace(self, name=name, unit=unit, default=default, low=low, high=high)

    def _bounds(self) -> str:
        unit = f" {self.unit}" if self.unit else ""
        if self.closed_range:
            return f"[{self.low:.10g}, {self.high:.10g}]{unit}"
        low = f"{'>' if self.low_open else '>='} {self.low:.10g}"
        if math.isinf(self.high):
            return f"{low}{unit} (inf allowed)"
        return f"{low} and <= {self.high:.10g}{unit}"


def parameter_problems(specs: Iterable[ParameterSpec], values: Mapping[str, object]) -> list[str]:
    """Every reason why ``values`` (by parameter name) are not allowed: missing parameters, then bad values."""
    specs = tuple(specs)
    problems = [f"missing parameter {spec.name}" for spec in specs if spec.name not in values]
    return problems + [problem for spec in specs
                       if spec.name in values and (problem := spec.problem(values[spec.name])) is not None]
