"""Tests of hrm_console.console_node in-process: its heartbeats and how it counts their NAKs.
The console as a process (a bad key file, against a notebook process) is
tests/test_console_process.py."""

from __future__ import annotations

import secrets
import time
from collections.abc import Iterator

import pytest
import rclpy
from rclpy.context import Context
from rclpy.node import Node
from rclpy.parameter import Parameter
from std_msgs.msg import UInt8MultiArray

from hrm_console.console_node import OperatorConsoleNode
from hrm_msgs_py.conversions import datagram_from_msg, datagram_to_msg, topic_qos
from hrm_msgs_py.node_main import make_executor
from hrm_msgs_py.protocol.udp import Heartbeat, MessageType, Nak
from hrm_msgs_py.topics import UDP_CONSOLE_TO_NOTEBOOK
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
