"""Conversions between the hrm_joint_sim core types and ROS messages (JointState)."""

from __future__ import annotations

import math

from builtin_interfaces.msg import Time
from sensor_msgs.msg import JointState

from hrm_joint_sim.central_controller import JointStateSample
from hrm_msgs_py.topics import JOINT_COUNT

JOINT_NAMES: tuple[str, ...] = tuple(f'joint{i}' for i in range(1, JOINT_COUNT + 1))
"""Names on /joint_states, as in the URDF."""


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
