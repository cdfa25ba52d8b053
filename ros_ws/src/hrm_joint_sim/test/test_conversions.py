"""Tests of conversions: JointState names and values, diagnostic statuses."""

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticStatus

from hrm_joint_sim.central_controller import JointStateSample
from hrm_joint_sim.conversions import (
    JOINT_NAMES,
    diagnostic_array,
    diagnostic_status,
    joint_state_msg,
)


def test_joint_state_carries_joint1_to_joint7_and_the_values():
    """Names joint1..joint7, positions and velocities copied, stamped with the sample time."""
    sample = JointStateSample(
        3.000000005, tuple(0.1 * i for i in range(7)), tuple(-0.01 * i for i in range(7))
    )
    msg = joint_state_msg(sample)
    assert list(msg.name) == [f'joint{i}' for i in range(1, 8)] == list(JOINT_NAMES)
    assert list(msg.position) == list(sample.positions_rad)
    assert list(msg.velocity) == list(sample.velocities_rad_s)
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (3, 5)


def test_diagnostic_status_sorts_values_and_maps_levels():
    """Level names map to DiagnosticStatus levels; values sorted; floats to 6 digits."""
    status = diagnostic_status('n', 'hw', 'warn', 'msg', {'b': 1.23456789, 'a': 2})
    assert status.level == DiagnosticStatus.WARN
    assert [(kv.key, kv.value) for kv in status.values] == [('a', '2'), ('b', '1.23457')]
    array = diagnostic_array(Time(sec=1), [status])
    assert array.status[0].name == 'n' and array.header.stamp.sec == 1
