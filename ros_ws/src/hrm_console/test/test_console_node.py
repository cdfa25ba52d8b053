"""Tests of hrm_console.console_node in-process: its heartbeats, how it counts their NAKs, and
its response probe on the joint bus. The console as a process (a bad key file, against a
notebook process) is tests/test_console_process.py."""

from __future__ import annotations

import secrets
import time
from collections.abc import Iterator

import pytest
import rclpy
from rclpy.context import Context
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.time import Time
from sensor_msgs.msg import JointState
from std_msgs.msg import UInt8MultiArray, UInt32MultiArray

from hrm_console.console_node import OperatorConsoleNode
from hrm_console.console_session import RunLimits, RunSession
from hrm_msgs_py.conversions import datagram_from_msg, datagram_to_msg, segment_to_msg, topic_qos
from hrm_msgs_py.mil1553 import Bus, bc_segment
from hrm_msgs_py.node_main import make_executor
from hrm_msgs_py.node_time import tracked_qos
from hrm_msgs_py.protocol import joint_bus, states
from hrm_msgs_py.protocol.states import TaskState
from hrm_msgs_py.protocol.udp import Heartbeat, MessageType, Nak, Status
from hrm_msgs_py.topics import JOINT_BUS_TOPIC, UDP_CONSOLE_TO_NOTEBOOK
from hrm_msgs_py.udp_link import DatagramWriter, decode_datagram


@pytest.fixture
def console_in_process() -> Iterator[tuple]:
    """A wall-clock console node (heartbeat every 0.1 s) and a listener of its link, on one
    executor: yields (console, executor, the datagrams the listener got, the key)."""
    key = secrets.token_bytes(32)
    context = Context()
    rclpy.init(context=context)
    executor = make_executor(context)
    console = OperatorConsoleNode(
        key, context=context, parameter_overrides=[Parameter('heartbeat_period_s', value=0.1)]
    )
    listener = Node('link_listener', context=context)
    got: list[bytes] = []
    listener.create_subscription(
        UInt8MultiArray,
        UDP_CONSOLE_TO_NOTEBOOK,
        lambda msg: got.append(datagram_from_msg(msg)),
        topic_qos(UDP_CONSOLE_TO_NOTEBOOK),
    )
    for node in (console, listener):
        executor.add_node(node)
    try:
        yield console, executor, got, key
    finally:
        executor.shutdown(timeout_sec=5.0)
        for node in (console, listener):
            node.destroy_node()
        rclpy.try_shutdown(context=context)


def _spin_for(executor, seconds: float) -> None:
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        executor.spin_once(timeout_sec=0.01)


def test_heartbeats_are_sent_signed_every_period_until_stopped(console_in_process):
    """start_heartbeat: HEARTBEAT of the task, HMAC-tagged, consecutive sequences, one per
    heartbeat_period_s (0.1 s of the node clock here); none after stop_heartbeat."""
    console, executor, got, key = console_in_process
    deadline = time.monotonic() + 10.0
    while console._pub.get_subscription_count() == 0 and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.05)
    console.start_heartbeat(5)
    _spin_for(executor, 0.65)
    console.stop_heartbeat()
    _spin_for(executor, 0.3)
    datagrams = [decode_datagram(data, key=key) for data in got]
    assert 4 <= len(datagrams) == console.heartbeats_sent <= 7
    assert all(d.payload == Heartbeat(5) and d.tag_verified for d in datagrams)
    sequences = [d.sequence for d in datagrams]
    assert sequences == list(range(sequences[0], sequences[0] + len(sequences)))
    _spin_for(executor, 0.3)
    assert len(got) == len(datagrams)


def test_naks_of_heartbeats_are_counted_not_kept_as_answers(console_in_process):
    """A NAK of a HEARTBEAT is counted (heartbeat_naks) and kept nowhere; a NAK of another
    command is that command's answer."""
    console = console_in_process[0]
    notebook = DatagramWriter()
    for sequence, refused in ((3, MessageType.HEARTBEAT), (4, MessageType.START)):
        console._on_datagram(
            datagram_to_msg(
                notebook.encode(Nak(sequence, int(refused), 'refused: replayed datagram'), 0)
            )
        )
    assert console.heartbeat_naks == 1 and list(console.replies) == [4]


def test_the_probe_gets_a_command_sent_before_its_writer_matched_it():
    """The first TRACK command after START, published before the console existed (a writer
    that matches the probe late): the probe gets it from the writer's history and measures the
    response from its stamp; the hold command stamped before START is not taken for it."""
    context = Context()
    rclpy.init(context=context)
    executor = make_executor(context)
    writer = Node('bus_controller', context=context)
    topic = JOINT_BUS_TOPIC[Bus.A]
    bus = writer.create_publisher(UInt32MultiArray, topic, tracked_qos(topic))
    start_ns = time.time_ns()
    for stamp_ns, q_rad in ((start_ns - 50_000_000, 0.0), (start_ns + 20_000_000, 0.5)):
        command = joint_bus.JointCommand(states.JointMode.TRACK, q_rad, 0.0)
        segment = bc_segment(joint_bus.joint_command_word(3), command.to_words())
        bus.publish(segment_to_msg(segment, stamp_ns))
    console = OperatorConsoleNode(secrets.token_bytes(32), context=context)
    nodes = (writer, console)
    try:
        session = RunSession(7, RunLimits(60.0, 10.0, 1.0, False), False, time.monotonic(), 0.0)
        session.start(time.monotonic(), time.time(), start_ns * 1e-9, start_ns)
        console.session = session
        for node in nodes:
            executor.add_node(node)
        deadline = time.monotonic() + 10.0
        while session.awaits_first_command and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        session.on_status(Status(7, TaskState.SUCCEEDED, 1.0, 0.5, 0.001), start_ns * 1e-9 + 1.0)
        session.result(time.monotonic())
        assert session.summary.response_sim_s == pytest.approx(0.02, abs=1e-6)
    finally:
        executor.shutdown(timeout_sec=5.0)
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown(context=context)


def test_the_joint_state_of_the_final_instant_is_never_counted(console_in_process):
    """A joint state stamped at the final STATUS's instant (64.85 s) stays out of the latency
    count even when it comes before that STATUS; one stamped before it counts. The stamps are
    compared as the same float of their ns: sec + nanosec * 1e-9 is 64.85 where the STATUS's
    64_850_000_000 * 1e-9 is 64.85000000000001, and the count then depended on the order."""
    console = console_in_process[0]
    session = RunSession(7, RunLimits(60.0, 10.0, 1.0, False), False, time.monotonic(), 0.0)
    session.start(time.monotonic(), time.time(), 0.05, 50_000_000)
    console.session = session

    def joint_state(stamp_ns: int) -> JointState:
        msg = JointState(position=[0.0] * 7, velocity=[0.0] * 7)
        msg.header.stamp = Time(nanoseconds=stamp_ns).to_msg()
        return msg

    console._on_joint_state(joint_state(64_800_000_000))
    console._on_joint_state(joint_state(64_850_000_000))
    session.on_status(Status(7, TaskState.SUCCEEDED, 1.0, 0.5, 0.001), 64_850_000_000 * 1e-9)
    session.result(time.monotonic())
    assert session.summary.joint_state_latency_sim_s['count'] == 1
