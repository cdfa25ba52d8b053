"""Tests of parameters: every declared parameter has a description, range and read-only flag."""

import pytest
import rclpy
from rclpy.context import Context
from rclpy.exceptions import InvalidParameterValueException
from rclpy.node import Node
from rclpy.parameter import Parameter

from hrm_joint_sim.parameters import declare_bool, declare_float, declare_int, declare_string


@pytest.fixture
def node():
    """A bare node in a fresh context."""
    context = Context()
    rclpy.init(context=context)
    node = Node(
        'parameters_test', context=context, parameter_overrides=[Parameter('too_big', value=5.0)]
    )
    yield node
    node.destroy_node()
    rclpy.shutdown(context=context)


def test_descriptors_carry_description_range_and_read_only(node):
    """Declared float/int parameters expose their range; read_only as asked."""
    assert declare_float(node, 'f', 0.5, 'a float', 0.0, 1.0) == 0.5
    assert declare_int(node, 'i', 3, 'an int', 1, 7, read_only=False) == 3
    assert declare_bool(node, 'b', True, 'a bool') is True
    assert declare_string(node, 's', 'x', 'a string') == 'x'
    f, i = node.describe_parameters(['f', 'i'])
    assert f.description == 'a float' and f.read_only
    assert (f.floating_point_range[0].from_value, f.floating_point_range[0].to_value) == (0.0, 1.0)
    assert not i.read_only and i.integer_range[0].to_value == 7


def test_out_of_range_override_is_refused_naming_the_parameter(node):
    """An override outside the range raises InvalidParameterValueException naming it."""
    with pytest.raises(InvalidParameterValueException, match='too_big'):
        declare_float(node, 'too_big', 0.5, 'bounded', 0.0, 1.0)
