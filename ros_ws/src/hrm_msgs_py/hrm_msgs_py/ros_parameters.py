"""The rclpy side of hrm_msgs_py.parameters: a table's rows as declared ROS parameters.

`declare(node, table)` declares every row with its ParameterDescriptor (description, range,
read-only) and returns the values, each checked by its row: a bad value stops the node with a
ConfigError naming the parameter. `check_changes` is the check of an on-set-parameters callback.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.node import Node
from rclpy.parameter import Parameter

from hrm_msgs_py.parameters import Param, ParameterTable, Value


def descriptor(param: Param) -> ParameterDescriptor:
    """The ParameterDescriptor of a row: description, read-only and its range."""
    described = ParameterDescriptor(description=param.description, read_only=param.read_only)
    if param.kind == 'float':
        described.floating_point_range = [
            FloatingPointRange(from_value=float(param.low), to_value=float(param.high), step=0.0)
        ]
    elif param.kind == 'int':
        described.integer_range = [
            IntegerRange(from_value=int(param.low), to_value=int(param.high), step=1)
        ]
    return described


RunTimeDefault = Value | Callable[[Mapping[str, Value]], Value]
"""A default known only at run time: a value, or a function of the rows declared before it."""


def declare(
    node: Node, table: ParameterTable, defaults: Mapping[str, RunTimeDefault] | None = None
) -> dict[str, Value]:
    """Declare every row of `table` on `node`, in order; returns name -> checked value.

    `defaults` replaces the table's default of a row that is only known at run time (a bag
    path with the time in it, a key file from the environment, another row's value).
    """
    defaults = defaults or {}
    values: dict[str, Value] = {}
    for param in table:
        default = defaults.get(param.name, param.default)
        default = param.check(default(values) if callable(default) else default)
        ros_default = list(default) if isinstance(default, tuple) else default
        value = node.declare_parameter(param.name, ros_default, descriptor(param)).value
        values[param.name] = param.check(value)
    return values


def current_values(node: Node, names: Iterable[str]) -> dict[str, object]:
    """Name -> the node's current value of each parameter."""
    return {name: node.get_parameter(name).value for name in names}


def check_changes(
    table: ParameterTable, current: Mapping[str, object], changes: list[Parameter]
) -> dict[str, Value] | None:
    """The checked values of the rows in `current` after `changes` (None if none of them
    changes); a ConfigError names a bad new value."""
    mine = {p.name: p.value for p in changes if p.name in current}
    if not mine:
        return None
    return table.check({**current, **mine})
