"""Conversions between the relay/recorder core types and ROS messages (the package's rclpy side).

Bus segments and datagrams use hrm_msgs_py.conversions; this module adds the decoded telemetry
JointState, the message class of a recorded type and the recorder's
topic specs from topics.py.
"""

from __future__ import annotations

import importlib

from builtin_interfaces.msg import Time
from sensor_msgs.msg import JointState

from hrm_ground_inspection.errors import MessageDefinitionError
from hrm_ground_inspection.msg_definitions import split_type_name
from hrm_ground_inspection.recorder import RecordedTopic
from hrm_ground_inspection.relay import GroundTelemetry
from hrm_msgs_py.topics import JOINT_COUNT, topic_spec

JOINT_NAMES: tuple[str, ...] = tuple(f'joint{i}' for i in range(1, JOINT_COUNT + 1))
"""Joint names as in the URDF and /joint_states."""


def time_msg(stamp_s: float) -> Time:
    """builtin_interfaces/Time of a non-negative time in seconds (nanosecond rounding)."""
    total_ns = max(0, round(stamp_s * 1e9))
    return Time(sec=total_ns // 1_000_000_000, nanosec=total_ns % 1_000_000_000)


def telemetry_to_joint_state(telemetry: GroundTelemetry) -> JointState:
    """JointState of one frame's decoded ground telemetry, stamped with the poll's sim time."""
    msg = JointState()
    msg.header.stamp = time_msg(telemetry.stamp_s)
    msg.name = list(JOINT_NAMES)
    msg.position = [float(v) for v in telemetry.state.positions_rad]
    msg.velocity = [float(v) for v in telemetry.state.velocities_rad_s]
    return msg


def message_class(type_name: str) -> type:
    """Generated Python class of 'pkg/msg/Type' (imported from pkg.msg)."""
    package, name = split_type_name(type_name)
    try:
        return getattr(importlib.import_module(f'{package}.msg'), name)
    except (ImportError, AttributeError) as error:
        raise MessageDefinitionError(type_name, f'no Python message class: {error}') from None


def recorded_topic(name: str) -> RecordedTopic:
    """Recorder spec of a topic named in hrm_msgs_py.topics (type and QoS from there)."""
    spec = topic_spec(name)
    return RecordedTopic(spec.name, spec.type_name, spec.qos)
