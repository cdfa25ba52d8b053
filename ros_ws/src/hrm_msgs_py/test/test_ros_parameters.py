"""Tests of ros_parameters: a table's rows become declared parameters with their descriptors."""

import pytest
import rclpy
from rclpy.context import Context
from rclpy.exceptions import InvalidParameterValueException
from rclpy.node import Node
from rclpy.parameter import Parameter

from hrm_msgs_py.errors import ConfigError
from hrm_msgs_py.parameters import Param, ParameterTable
from hrm_msgs_py.ros_parameters import check_changes, current_values, declare

TABLE = ParameterTable(
    'parameters_test',
    (
        Param('f', 0.5, 'a float', 0.0, 1.0),
        Param('i', 3, 'an int', 1, 7, read_only=False),
        Param('b', True, 'a bool'),
        Param('s', 'x', 'a string', read_only=False, choices=('x', 'y')),
        Param('v', (0.0, 1.0), 'a float array'),
        Param('names', ('',), 'a string array'),
    ),
)


def _node(*overrides: Parameter) -> Node:
    context = Context()
    rclpy.init(context=context)
    return Node('parameters_test', context=context, parameter_overrides=list(overrides))


def _close(node: Node) -> None:
    context = node.context
    node.destroy_node()
    rclpy.shutdown(context=context)


def test_descriptors_carry_description_range_and_read_only():
    """Declared float/int parameters expose their range; read_only as the row says."""
    node = _node()
    try:
        values = declare(node, TABLE)
        assert values == {
            'f': 0.5,
            'i': 3,
            'b': True,
            's': 'x',
            'v': (0.0, 1.0),
            'names': ('',),
        }
        f, i, s = node.describe_parameters(['f', 'i', 's'])
        assert f.description == 'a float' and f.read_only
        assert (f.floating_point_range[0].from_value, f.floating_point_range[0].to_value) == (
            0.0,
            1.0,
        )
        assert not i.read_only and i.integer_range[0].to_value == 7 and not s.read_only
    finally:
        _close(node)


def test_out_of_range_override_is_refused_naming_the_parameter():
    """An override outside the range raises InvalidParameterValueException naming it."""
    node = _node(Parameter('f', value=5.0))
    try:
        with pytest.raises(InvalidParameterValueException, match='f'):
            declare(node, TABLE)
    finally:
        _close(node)


def test_override_outside_the_choices_is_a_config_error():
    """A string override the row does not allow stops the declaration naming the parameter."""
    node = _node(Parameter('s', value='z'))
    try:
        with pytest.raises(ConfigError, match="parameter s='z'"):
            declare(node, TABLE)
    finally:
        _close(node)


def test_run_time_defaults_replace_the_table_defaults():
    """A value or a function of the rows declared before replaces a row's default."""
    node = _node(Parameter('i', value=5))
    try:
        values = declare(node, TABLE, {'s': 'y', 'names': lambda declared: (str(declared['i']),)})
        assert values['s'] == 'y' and values['names'] == ('5',)
    finally:
        _close(node)


def test_check_changes_checks_only_the_rows_given():
    """Changes of other parameters give None; a bad new value is a ConfigError."""
    node = _node()
    try:
        declare(node, TABLE)
        current = current_values(node, ('i', 's'))
        assert check_changes(TABLE, current, [Parameter('f', value=0.1)]) is None
        assert check_changes(TABLE, current, [Parameter('i', value=4)]) == {'i': 4, 's': 'x'}
        with pytest.raises(ConfigError, match='parameter i=0'):
            check_changes(TABLE, current, [Parameter('i', value=0)])
    finally:
        _close(node)
