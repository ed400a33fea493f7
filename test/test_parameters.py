"""ParameterSpec (taem_sim.parameters) and its ROS side (taem_sim.ros.parameters): which values each
kind of parameter takes, the words it says them in, and how a node declares and checks them."""

import math

import pytest

from taem_sim.parameters import ParameterSpec, parameter_problems

SCALE = ParameterSpec("scale", 1.0, "", "a factor", low=0.0, high=10.0, low_open=True)
RATE_LIMIT = ParameterSpec("rate_limit_rad_s", math.inf, "rad/s", "largest rate", low=0.0, high=math.inf,
                           low_open=True)
PERIOD = ParameterSpec("period_s", 60.0, "s", "time between solves", 1.0, 3600.0)
ANGLE = ParameterSpec("angle_rad", math.nan, "rad", "terminal angle", -1.5, 0.5, nan_means="free", read_only=True)
COUNT = ParameterSpec("count", 17, "", "nodes", 2, 65)
FLAG = ParameterSpec("flag", False, "", "a switch")
LAW = ParameterSpec("law", "max_ld", "", "fallback", choices=("max_ld", "cdpqeg"))
SPECS = (SCALE, RATE_LIMIT, PERIOD, ANGLE, COUNT, FLAG, LAW)


def test_every_default_is_allowed():
    assert [spec.problem(spec.default) for spec in SPECS] == [None] * len(SPECS)


def test_a_float_parameter_takes_a_whole_number_as_a_float():
    assert PERIOD.problem(60) is None and SCALE.problem(2) is None
    assert PERIOD.convert(60) == 60.0 and type(PERIOD.convert(60)) is float
    assert COUNT.convert(17) == 17 and type(COUNT.convert(17)) is int


@pytest.mark.parametrize("spec, value, says", [
    (PERIOD, "60", "period_s must be a number, got '60'"),
    (PERIOD, True, "period_s must be a number, got True"),
    (PERIOD, None, "period_s must be a number, got None"),
    (COUNT, 17.0, "count must be an integer, got 17.0"),
    (FLAG, 1, "flag must be true or false, got 1"),
    (LAW, "cvqeg", "law = 'cvqeg' is not allowed; choose one of max_ld, cdpqeg"),
])
def test_a_value_of_the_wrong_kind_is_refused(spec, value, says):
    assert spec.problem(value) == says


@pytest.mark.parametrize("spec, value, says", [
    (PERIOD, 0.5, "period_s = 0.5 s is outside the allowed range [1, 3600] s"),
    (PERIOD, 3600.5, "period_s = 3600.5 s is outside the allowed range [1, 3600] s"),
    (PERIOD, math.inf, "period_s = inf s is outside the allowed range [1, 3600] s"),
    (PERIOD, math.nan, "period_s = nan s is outside the allowed range [1, 3600] s"),
    (COUNT, 1, "count = 1 is outside the allowed range [2, 65]"),
    (SCALE, 0.0, "scale = 0.0 is not allowed: it must be > 0 and <= 10"),
    (SCALE, 11, "scale = 11 is not allowed: it must be > 0 and <= 10"),
    (RATE_LIMIT, -1.0, "rate_limit_rad_s = -1.0 rad/s is not allowed: it must be > 0 rad/s (inf allowed)"),
    (ANGLE, 1.0, "angle_rad = 1.0 rad is outside the allowed range [-1.5, 0.5] rad"),
])
def test_a_number_outside_its_bounds_is_refused_naming_them(spec, value, says):
    assert spec.problem(value) == says


def test_the_bounds_are_as_open_or_closed_as_declared():
    assert PERIOD.problem(1.0) is None and PERIOD.problem(3600) is None
    assert SCALE.problem(10.0) is None and SCALE.problem(1e-300) is None
    assert RATE_LIMIT.problem(math.inf) is None
    assert ANGLE.problem(math.nan) is None and ANGLE.problem(-1.5) is None


def test_allowed_values_in_words():
    assert [spec.allowed for spec in SPECS] == [
        "> 0 and <= 10", "> 0 rad/s (inf allowed)", "[1, 3600] s", "NaN (free) or in [-1.5, 0.5] rad", "[2, 65]",
        "true or false", "one of: max_ld, cdpqeg"]


def test_parameter_problems_lists_the_missing_then_the_bad_ones():
    values = {spec.name: spec.default for spec in SPECS if spec is not COUNT}
    values.update(period_s="soon", law="cvqeg")
    assert parameter_problems(SPECS, values) == [
        "missing parameter count", "period_s must be a number, got 'soon'",
        "law = 'cvqeg' is not allowed; choose one of max_ld, cdpqeg"]
    assert parameter_problems(SPECS, {spec.name: spec.default for spec in SPECS}) == []


def test_a_spec_without_what_its_kind_needs_is_a_programming_error():
    with pytest.raises(ValueError, match="needs low and high"):
        ParameterSpec("gain", 1.0, "", "no bounds")
    with pytest.raises(ValueError, match="needs its choices"):
        ParameterSpec("mode", "a", "", "no choices")


def test_the_descriptor_types_floats_dynamically_and_gives_ros_ranges_where_exact():
    from taem_sim.ros.parameters import parameter_descriptor

    period, count, scale, angle, law = (parameter_descriptor(spec) for spec in (PERIOD, COUNT, SCALE, ANGLE, LAW))
    assert period.dynamic_typing and period.description == "time between solves [s]"
    assert [(r.from_value, r.to_value) for r in period.floating_point_range] == [(1.0, 3600.0)]
    assert not count.dynamic_typing
    assert [(r.from_value, r.to_value, r.step) for r in count.integer_range] == [(2, 65, 1)]
    # A ROS range is a closed interval without NaN: an open bound or NaN is said in words only.
    assert not scale.floating_point_range and scale.additional_constraints == "> 0 and <= 10"
    assert not angle.floating_point_range and angle.read_only
    assert not law.dynamic_typing and law.additional_constraints == "one of: max_ld, cdpqeg"


@pytest.mark.ros
def test_a_node_takes_whole_numbers_for_floats_and_refuses_other_kinds_at_run_time(rclpy_context):
    import rclpy
    from rclpy.parameter import Parameter

    from taem_sim.ros.parameters import change_validator, declare_parameters, parameter_values

    def settings_from(values):
        problems = parameter_problems(SPECS, values)
        if problems:
            raise ValueError("; ".join(problems))
        return values

    node = rclpy.create_node("parameters_test", context=rclpy_context,
                             parameter_overrides=[Parameter("period_s", value=30), Parameter("scale", value=2)])
    try:
        declare_parameters(node, SPECS)
        node.add_on_set_parameters_callback(change_validator(node, SPECS, settings_from))
        values = parameter_values(node, SPECS)
        assert (values["period_s"], values["scale"], values["count"]) == (30, 2, 17)
        assert settings_from(values) is values

        accepted, text, unset, angle = (node.set_parameters([change])[0] for change in (
            Parameter("scale", value=3), Parameter("scale", value="big"), Parameter("period_s"),
            Parameter("angle_rad", value=0.1)))
        assert accepted.successful and node.get_parameter("scale").value == 3
        assert not text.successful and text.reason == "scale must be a number, got 'big'"
        assert not unset.successful and unset.reason == "period_s must be a number, got None"
        assert not angle.successful and "read-only" in angle.reason
        assert parameter_values(node, SPECS, [Parameter("count", value=20)])["count"] == 20
    finally:
        node.destroy_node()
