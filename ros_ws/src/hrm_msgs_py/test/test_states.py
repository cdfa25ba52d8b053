"""Tests of protocol.states: the fault bits."""

from hrm_msgs_py import protocol as rp


def test_offline_is_a_joint_fault_bit_of_its_own():
    """OFFLINE (set by the central controller) is a bit no joint-controller fault uses."""
    assert rp.JointFault.OFFLINE == 0x0040
    others = rp.JointFault.NONE
    for bit in rp.JointFault:
        if bit is not rp.JointFault.OFFLINE:
            others |= bit
    assert not rp.JointFault.OFFLINE & others
