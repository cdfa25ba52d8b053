"""Tests of conversions: telemetry JointState, message classes, specs."""

import pytest
from hypothesis import given
from hypothesis import strategies as st
from sensor_msgs.msg import JointState

from hrm_ground_inspection.conversions import (
    JOINT_NAMES,
    message_class,
    recorded_topic,
    telemetry_to_joint_state,
    time_msg,
)
from hrm_ground_inspection.errors import MessageDefinitionError
from hrm_ground_inspection.relay import GroundTelemetry
from hrm_msgs_py.protocol.ground_bus import BusHealth, GroundHealth, GroundJointState
from hrm_msgs_py.protocol.states import RigState
from hrm_msgs_py.topics import JOINT_STATES_TOPIC, STATE_QOS, UnknownTopicError


@given(st.integers(0, 10**15))
def test_time_msg_splits_nanoseconds_exactly(total_ns):
    """sec * 1e9 + nanosec reproduces the time in ns."""
    msg = time_msg(total_ns / 1e9)
    assert msg.sec * 10**9 + msg.nanosec == round(total_ns / 1e9 * 1e9)
    assert 0 <= msg.nanosec < 10**9


def test_telemetry_becomes_a_joint_state():
    """Names joint1..joint7, positions and velocities as decoded, stamp = poll time."""
    state = GroundJointState(
        3, 9, tuple(0.1 * i for i in range(7)), tuple(-0.01 * i for i in range(7))
    )
    health = GroundHealth(RigState.RUN, (0,) * 7, 0x7F, BusHealth(), BusHealth())
    msg = telemetry_to_joint_state(GroundTelemetry(12.25, state, health))
    assert isinstance(msg, JointState) and list(msg.name) == list(JOINT_NAMES)
    assert list(msg.position) == list(state.positions_rad)
    assert list(msg.velocity) == list(state.velocities_rad_s)
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (12, 250_000_000)


def test_message_class_and_recorded_topic():
    """Types resolve to their generated class; topics take type and QoS from topics.py."""
    assert message_class('sensor_msgs/msg/JointState') is JointState
    with pytest.raises(MessageDefinitionError):
        message_class('sensor_msgs/msg/Nope')
    spec = recorded_topic(JOINT_STATES_TOPIC)
    assert (spec.type_name, spec.qos) == ('sensor_msgs/msg/JointState', STATE_QOS)
    with pytest.raises(UnknownTopicError):
        recorded_topic('/nope')
