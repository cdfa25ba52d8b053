"""Tests of hrm_bringup.demo_readback: reading a recorded bag back and preparing the executed
trajectory for the independent checker."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from rclpy.serialization import serialize_message
from sensor_msgs.msg import JointState

from hrm_bringup.demo_readback import (
    BagContents,
    ReadbackError,
    executed_trajectory,
    read_back,
    read_bag,
)
from hrm_ground_inspection.recorder import BagRecorder, RecordedTopic
from hrm_msgs_py.conversions import datagram_to_msg, segment_to_msg
from hrm_msgs_py.mil1553 import Bus, bc_segment
from hrm_msgs_py.protocol.joint_bus import JointCommand, joint_command_word
from hrm_msgs_py.protocol.states import JointMode, TaskState
from hrm_msgs_py.protocol.udp import JointCommandSet, Start, Status
from hrm_msgs_py.topics import (
    JOINT_BUS_TOPIC,
    JOINT_STATES_TOPIC,
    UDP_CONSOLE_TO_NOTEBOOK,
    UDP_NOTEBOOK_TO_CONSOLE,
    UDP_NOTEBOOK_TO_INSPECTION,
    topic_spec,
)
from hrm_msgs_py.udp_link import DatagramWriter
from hrm_planner.scenario import parse_scenario

SCENARIO = parse_scenario(
    {
        'name': 'demo_test',
        'locked_joints_deg': {1: 0.0, 2: -180.0, 6: 0.0, 7: 90.0},
        'q_initial_deg': [0, -180, -136.93, -74.31, 24.57, 0, 90],
        'q_target_deg': [0, -180, -139.92, 40.68, 20.57, 0, 90],
    }
)
KEY = bytes(range(32))


def _joint_state(t_s: float, q: np.ndarray, v: np.ndarray) -> bytes:
    msg = JointState(
        name=[f'joint{i}' for i in range(1, 8)], position=q.tolist(), velocity=v.tolist()
    )
    msg.header.stamp.sec = math.floor(t_s)
    msg.header.stamp.nanosec = round((t_s - math.floor(t_s)) * 1e9)
    return serialize_message(msg)


def _write_bag(bag: Path) -> np.ndarray:
    """10 s of joint states at 20 Hz, a START at 2 s, 3 commands, SUCCEEDED at 8 s; TRACK joint
    commands on bus A at 1.95 s (a hold), at 2 s written before START, and at 2.05 s."""
    names = (
        JOINT_BUS_TOPIC[Bus.A],
        JOINT_STATES_TOPIC,
        UDP_CONSOLE_TO_NOTEBOOK,
        UDP_NOTEBOOK_TO_CONSOLE,
        UDP_NOTEBOOK_TO_INSPECTION,
    )
    recorder = BagRecorder(
        bag, [RecordedTopic(n, topic_spec(n).type_name, topic_spec(n).qos) for n in names]
    )
    console, notebook = DatagramWriter(key=KEY), DatagramWriter(key=KEY)
    q0 = np.array(SCENARIO.q_initial_rad)
    qs = []
    for k in range(201):
        t = 0.05 * k
        moving = 2.0 < t <= 8.0
        v = np.where(np.arange(7) == 3, 0.01 if moving else 0.0, 0.0)
        q = q0 + np.where(np.arange(7) == 3, 0.01 * min(max(t - 2.0, 0.0), 6.0), 0.0)
        q[1] += 3e-7  # encoder quantization on a locked joint
        qs.append(q)
        recorder.write(JOINT_STATES_TOPIC, _joint_state(t, q, v), round(t * 1e9))
    for t in (1.95, 2.0, 2.05):
        words = JointCommand(JointMode.TRACK, float(q0[3]), 0.0).to_words()
        msg = segment_to_msg(bc_segment(joint_command_word(4), words), round(t * 1e9))
        recorder.write(JOINT_BUS_TOPIC[Bus.A], serialize_message(msg), round(t * 1e9))
    for t, payload, topic, writer in (
        (2.0, Start(5), UDP_CONSOLE_TO_NOTEBOOK, console),
        (2.05, JointCommandSet(2.05, tuple(q0), (0.0,) * 7), UDP_NOTEBOOK_TO_INSPECTION, notebook),
        (2.1, JointCommandSet(2.1, tuple(q0), (0.0,) * 7), UDP_NOTEBOOK_TO_INSPECTION, notebook),
        (
            8.0,
            Status(5, TaskState.SUCCEEDED, 1.0, 1000.0, 0.001),
            UDP_NOTEBOOK_TO_CONSOLE,
            notebook,
        ),
    ):
        data = serialize_message(datagram_to_msg(writer.encode(payload, round(t * 1e9))))
        recorder.write(topic, data, round(t * 1e9))
    recorder.close()
    return np.array(qs)


def test_read_bag_finds_start_end_and_joint_states(tmp_path: Path):
    """The bag's joint states come back in order; START, the final STATUS and the notebook's
    commands are found by decoding the UDP datagrams; the first TRACK command at or after
    START is the one of START's own instant, though the bag lists it before START."""
    qs = _write_bag(tmp_path / 'bag')
    bag = read_bag(tmp_path / 'bag')
    assert bag.topics[JOINT_STATES_TOPIC] == 201 and bag.notebook_commands == 2
    assert bag.start_s == pytest.approx(2.0) and bag.end_s == pytest.approx(8.0)
    assert bag.first_track_s == bag.start_s and bag.joint_bus_a_segments == 3
    np.testing.assert_allclose(bag.joint_q_rad, qs)
    np.testing.assert_allclose(bag.joint_t_s, 0.05 * np.arange(201), atol=1e-9)


def test_executed_trajectory_for_the_checker(tmp_path: Path):
    """Time from START, q_initial first, samples to the end plus the settle time, locked joints
    set to their angle with the measured deviation reported."""
    _write_bag(tmp_path / 'bag')
    t, q, deviations = executed_trajectory(read_bag(tmp_path / 'bag'), SCENARIO, settle_s=1.0)
    assert t[0] == 0.0 and np.all(np.diff(t) > 0)
    assert t[-1] == pytest.approx(7.0)
    np.testing.assert_array_equal(q[0], SCENARIO.q_initial_rad)
    assert np.all(q[:, 1] == SCENARIO.locked_joints_rad[2])
    assert deviations['locked_joint_max_deviation_rad'] == pytest.approx(3e-7)
    assert deviations['start_deviation_rad'] == pytest.approx(3e-7)
    assert q[-1, 3] == pytest.approx(SCENARIO.q_initial_rad[3] + 0.06)


def test_no_start_is_an_error():
    """A bag without the console's START cannot give an executed trajectory."""
    empty = BagContents(
        {}, np.zeros(1), np.zeros((1, 7)), np.zeros((1, 7)), None, None, None, 0, 0
    )
    with pytest.raises(ReadbackError, match='no START'):
        executed_trajectory(empty, SCENARIO)


def test_read_back_checks_the_executed_trajectory(tmp_path: Path):
    """read_back: the executed trajectory of the bag, its check and one clearance per sample
    (no obstacle: infinite)."""
    _write_bag(tmp_path / 'bag')
    executed = read_back(tmp_path / 'bag', SCENARIO)
    t, q, deviations = executed_trajectory(read_bag(tmp_path / 'bag'), SCENARIO)
    np.testing.assert_array_equal(executed.t_s, t)
    np.testing.assert_array_equal(executed.q_rad, q)
    assert executed.deviations == deviations and executed.bag_path == tmp_path / 'bag'
    assert executed.check.samples == len(t) and not executed.check.collision
    assert executed.clearance_m == [math.inf] * len(t)
