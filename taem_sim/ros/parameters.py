"""The ROS side of ``taem_sim.parameters``: declare a node's parameters from their specs, read them
back, and refuse changes that the node's settings would not accept.

Float parameters are declared with dynamic typing, so that a whole number (``-p lift_scale:=2``,
an INTEGER to ROS) is not refused by rclpy's static typing; the spec's check then decides, at
start-up and at run time, and refuses anything that is not a number (a string, a bool, an unset
value) with its own message. The other kinds keep ROS's static typing.
"""

from collections.abc import Callable, Iterable, Sequence

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter

from taem_sim.parameters import ParameterSpec


def parameter_descriptor(spec: ParameterSpec) -> ParameterDescriptor:
    """ROS descriptor of ``spec``: description with its unit, read-only, the allowed values in words,
    and a ROS range where one says exactly what is allowed (a closed interval, no NaN)."""
    unit = f" [{spec.unit}]" if spec.unit else ""
    descriptor = ParameterDescriptor(description=spec.description + unit, read_only=spec.read_only,
                                     additional_constraints=spec.allowed, dynamic_typing=spec.is_float)
    if spec.is_integer and spec.closed_range:
        descriptor.integer_range = [IntegerRange(from_value=int(spec.low), to_value=int(spec.high), step=1)]
    elif spec.closed_range and not spec.nan_means:
        descriptor.floating_point_range = [FloatingPointRange(from_value=float(spec.low), to_value=float(spec.high),
                                                              step=0.0)]
    return descriptor


def declare_parameters(node: Node, specs: Iterable[ParameterSpec]) -> None:
    """Declare every parameter of ``specs`` on ``node`` with its default and descriptor.

    An empty list of strings is declared by its type (ROS cannot tell the type of ``[]``); it
    reads back as None, which ``parameter_values`` gives as the empty tuple."""
    for spec in specs:
        default = spec.default
        if spec.is_string_list:
            default = list(default) if default else Parameter.Type.STRING_ARRAY
        node.declare_parameter(spec.name, default, parameter_descriptor(spec))


def parameter_values(node: Node, specs: Iterable[ParameterSpec],
                     changes: Sequence[Parameter] = ()) -> dict[str, object]:
    """The node's values of ``specs`` by name, with the requested ``changes`` (of those) applied."""
    specs = tuple(specs)
    # get_parameter_or: an unset list of strings (declared by its type alone) reads as None.
    values = {spec.name: node.get_parameter_or(spec.name).value for spec in specs}
    values.update({change.name: change.value for change in changes if change.name in values})
    for spec in specs:
        if spec.is_string_list and values[spec.name] is None:
            values[spec.name] = ()
    return values


def change_validator(node: Node, specs: Sequence[ParameterSpec], settings_from: Callable[[dict], object]
                     ) -> Callable[[list[Parameter]], SetParametersResult]:
    """An on-set-parameters callback: a change is accepted when ``settings_from`` (the node's
    settings from all its values) accepts the values it would leave, else refused with the
    ValueError's message."""
    def validate(changes: list[Parameter]) -> SetParametersResult:
        try:
            settings_from(parameter_values(node, specs, changes))
        except ValueError as error:
            return SetParametersResult(successful=False, reason=str(error))
        return SetParametersResult(successful=True)
    return validate
