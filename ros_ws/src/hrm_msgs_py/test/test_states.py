"""Tests of protocol.states: the fault bits."""

from hrm_msgs_py.protocol import states


def test_offline_is_a_joint_fault_bit_of_its_own():
    """OFFLINE (set by the central controller) is a bit no joint-controller fault uses."""
    assert states.JointFault.OFFLINE == 0x0040
    others = states.JointFault.NONE
    for bit in states.JointFault:
        if bit is not states.JointFault.OFFLINE:
            others |= bit
    assert not states.JointFault.OFFLINE & others
