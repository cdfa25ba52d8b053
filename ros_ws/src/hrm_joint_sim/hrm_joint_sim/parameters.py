"""Parameter declaration helpers: every parameter with a descriptor (description, range)."""

from __future__ import annotations

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.node import Node


def declare_float(
    node: Node,
    name: str,
    default: float,
    description: str,
    low: float,
    high: float,
    read_only: bool = True,
) -> float:
    """Declare a float parameter with its range; returns its value."""
    descriptor = ParameterDescriptor(
        description=description,
        read_only=read_only,
        floating_point_range=[FloatingPointRange(from_value=low, to_value=high, step=0.0)],
    )
    return float(node.declare_parameter(name, float(default), descriptor).value)


def declare_int(
    node: Node,
    name: str,
    default: int,
    description: str,
    low: int,
    high: int,
    read_only: bool = True,
) -> int:
    """Declare an integer parameter with its range; returns its value."""
    descriptor = ParameterDescriptor(
        description=description,
        read_only=read_only,
        integer_range=[IntegerRange(from_value=low, to_value=high, step=1)],
    )
    return int(node.declare_parameter(name, int(default), descriptor).value)


def declare_bool(
    node: Node, name: str, default: bool, description: str, read_only: bool = True
) -> bool:
    """Declare a bool parameter; returns its value."""
    descriptor = ParameterDescriptor(description=description, read_only=read_only)
    return bool(node.declare_parameter(name, bool(default), descriptor).value)


def declare_string(
    node: Node, name: str, default: str, description: str, read_only: bool = True
) -> str:
    """Declare a string parameter; returns its value."""
    descriptor = ParameterDescriptor(description=description, read_only=read_only)
    return str(node.declare_parameter(name, default, descriptor).value)
