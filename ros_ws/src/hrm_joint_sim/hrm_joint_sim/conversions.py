"""Conversions between the hrm_joint_sim core types and ROS messages (JointState, diagnostics)."""

from __future__ import annotations

import math
from collections.abc import Mapping

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from sensor_msgs.msg import JointState

from hrm_joint_sim.central_controller import JointStateSample

JOINT_NAMES: tuple[str, ...] = tuple(f'joint{i}' for i in range(1, 8))
"""Names on /joint_states, as in the URDF."""
LEVELS = {
    'ok': DiagnosticStatus.OK,
    'warn': DiagnosticStatus.WARN,
    'error': DiagnosticStatus.ERROR,
}


def joint_state_msg(sample: JointStateSample) -> JointState:
    """sensor_msgs/JointState of one frame's polled telemetry (names joint1..joint7), stamped
    with the simulated time the joints measured it."""
    msg = JointState()
    seconds = math.floor(sample.time_s)
    msg.header.stamp = Time(
        sec=int(seconds), nanosec=min(round((sample.time_s - seconds) * 1e9), 999_999_999)
    )
    msg.name = list(JOINT_NAMES)
    msg.position = [float(q) for q in sample.positions_rad]
    msg.velocity = [float(v) for v in sample.velocities_rad_s]
    return msg


def diagnostic_status(
    name: str, hardware_id: str, level: str, message: str, values: Mapping[str, object]
) -> DiagnosticStatus:
    """One DiagnosticStatus; `level` is 'ok', 'warn' or 'error'; values sorted by key."""
    status = DiagnosticStatus()
    status.level = LEVELS[level]
    status.name = name
    status.hardware_id = hardware_id
    status.message = message
    status.values = [
        KeyValue(key=str(key), value=_text(value)) for key, value in sorted(values.items())
    ]
    return status


def diagnostic_array(stamp: Time, statuses: list[DiagnosticStatus]) -> DiagnosticArray:
    """DiagnosticArray of statuses stamped with the node's (simulated) time."""
    array = DiagnosticArray()
    array.header.stamp = stamp
    array.status = statuses
    return array


def _text(value: object) -> str:
    if isinstance(value, float):
        return f'{value:.6g}'
    return str(value)
