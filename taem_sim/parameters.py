"""Node parameters as data: name, default, unit, allowed values, and the check of a value.

The parameter tables of the nodes (``taem_sim.ros.sim_node.PARAMETERS``,
``taem_guidance.guidance.PARAMETERS``) are tuples of ``ParameterSpec``. The nodes declare their
ROS parameters from them (``taem_sim.ros.parameters``) and check every value with
``ParameterSpec.problem``, at start-up and at run time; the pure cores check their settings with
the same specs. No ROS here.

A parameter's kind is the type of its default: bool, int, str (one of ``choices``) or float. A
float parameter also takes a whole number (``-p lift_scale:=2``), converted by ``convert``.
"""

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass

ParameterValue = bool | int | float | str


@dataclass(frozen=True)
class ParameterSpec:
    """One node parameter: default, meaning and unit, the values allowed, read-only or not.

    Numbers must lie in [low, high]: ``low_open`` leaves ``low`` itself out, and a ``high`` of inf
    lets inf in. NaN is allowed only where ``nan_means`` says what it stands for (e.g. "free").
    ``unit`` is empty for counts and factors.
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

    def __post_init__(self) -> None:
        if isinstance(self.default, str) and not self.choices:
            raise ValueError(f"parameter {self.name}: a string parameter needs its choices")
        if self.is_number and (self.low is None or self.high is None):
            raise ValueError(f"parameter {self.name}: a number parameter needs low and high")

    @property
    def is_number(self) -> bool:
        return isinstance(self.default, (int, float)) and not isinstance(self.default, bool)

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
        if isinstance(self.default, str):
            return "one of: " + ", ".join(self.choices)
        if self.nan_means:
            return f"NaN ({self.nan_means}) or {'in ' if self.closed_range else ''}{self._bounds()}"
        return self._bounds()

    def problem(self, value: object) -> str | None:
        """Why ``value`` is not allowed (one sentence naming the parameter and what is allowed), or None."""
        if isinstance(self.default, bool):
            return None if isinstance(value, bool) else f"{self.name} must be true or false, got {value!r}"
        if isinstance(self.default, str):
            if value in self.choices:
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
        """An allowed ``value`` as the parameter's type: a whole number of a float parameter as a float."""
        return float(value) if self.is_float else value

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
