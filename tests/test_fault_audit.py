"""Tests of bench/fault_audit: set-points traced to sent commands, speeds and rest from samples."""

from __future__ import annotations

import math

import pytest

from hrm_msgs_py.mil1553 import bc_segment
from hrm_msgs_py.protocol.joint_bus import JointCommand, joint_command_word
from hrm_msgs_py.protocol.states import JointMode
from hrm_msgs_py.protocol.udp import JointCommandSet
from hrm_msgs_py.udp_link import encode_datagram


@pytest.fixture(scope='module')
def audit(bench_module):
    return bench_module('fault_audit')


def _sent(audit, stamp_s: float, q4_rad: float, v4_rad_s: float):
    positions = [0.0] * 7
    velocities = [0.0] * 7
    positions[3], velocities[3] = q4_rad, v4_rad_s
    return audit.SentCommand(stamp_s, tuple(positions), tuple(velocities))


def test_setpoints_on_a_sent_command_or_its_extrapolation_pass(audit):
    """p, p + v * e (e within the extrapolation time) are explained; beyond it, or a value no
    command sent, or a command too old, are foreign."""
    sent = [_sent(audit, 1.0, 0.5, 0.02), _sent(audit, 1.05, 0.501, 0.02)]
    points = [
        audit.SetPoint(1.05, 4, 0.501),
        audit.SetPoint(1.1, 4, 0.501 + 0.002),
        audit.SetPoint(1.1, 4, 0.5 + 0.02 * 0.1),
    ]
    result = audit.audit_setpoints(points, sent, max_age_s=0.75, extrapolation_s=0.1)
    assert (result.checked, result.foreign) == (3, 0)
    bad = [
        audit.SetPoint(1.1, 4, 0.501 + 0.0021),
        audit.SetPoint(1.1, 3, 0.01),
        audit.SetPoint(2.0, 4, 0.501),
        audit.SetPoint(0.99, 4, 0.5),
    ]
    result = audit.audit_setpoints(bad, sent, max_age_s=0.75, extrapolation_s=0.1)
    assert result.foreign == 4 and result.first_foreign == bad[0]


def test_setpoints_and_commands_are_read_from_the_wire(audit):
    """A TRACK command on the bus and a JointCommandSet datagram decode to what they carry;
    HOLD commands and undecodable datagrams are not set-points or commands."""
    track = bc_segment(joint_command_word(4), JointCommand(JointMode.TRACK, 0.25, 0.01).to_words())
    hold = bc_segment(joint_command_word(5), JointCommand(JointMode.HOLD, 0.5, 0.0).to_words())
    points = audit.track_setpoints([(2_000_000_000, [track, hold])])
    assert len(points) == 1 and points[0].joint == 4 and points[0].stamp_s == 2.0
    assert math.isclose(points[0].position_rad, 0.25, abs_tol=2.0**-28)
    datagram = encode_datagram(
        JointCommandSet(1.5, (0.1,) * 7, (0.0,) * 7),
        sender_id=7,
        sequence=1,
        stamp_ns=1_500_000_000,
    )
    sent = audit.sent_commands([(1_500_000_000, datagram), (1_600_000_000, datagram[:-1])])
    assert [(c.stamp_s, c.positions_rad) for c in sent] == [(1.5, (0.1,) * 7)]


def test_motion_gives_the_fastest_joint_and_when_the_arm_came_to_rest(audit):
    """Joint 2 at 0.02 rad/s until t = 1 s, then still: top speed 0.02 on joint 2, rest from
    1.0 s; a run still moving at its end never rests."""
    t = [0.05 * i for i in range(41)]
    q = [[0.0, 0.02 * min(ti, 1.0), 0.0, 0.0, 0.0, 0.0, 0.0] for ti in t]
    motion = audit.joint_motion(t, q, rest_speed_rad_s=1e-4, after_s=0.5)
    assert math.isclose(motion.max_speed_rad_s, 0.02) and motion.fastest_joint == 2
    assert math.isclose(motion.rest_from_s, 1.0)
    moving = audit.joint_motion(t[:15], q[:15], rest_speed_rad_s=1e-4, after_s=0.5)
    assert moving.rest_from_s is None
