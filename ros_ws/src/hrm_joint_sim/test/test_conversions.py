"""Tests of conversions: JointState names and values."""

from hrm_joint_sim.central_controller import JointStateSample
from hrm_joint_sim.conversions import JOINT_NAMES, joint_state_msg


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
