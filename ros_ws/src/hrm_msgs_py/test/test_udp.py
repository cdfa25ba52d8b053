"""Tests of protocol.udp: every payload type round-trips, known bytes, bad payloads refused."""

import math
import struct

import pytest
from hrm_msgs_py_strategies import payloads
from hypothesis import given

from hrm_msgs_py.errors import EncodeRangeError, LengthError, PayloadError, UnknownTypeError
from hrm_msgs_py.protocol import states, udp


@given(payloads)
def test_payload_round_trips(payload):
    """Every UDP payload type: decode_payload(TYPE, to_bytes()) == payload."""
    assert udp.decode_payload(payload.TYPE, payload.to_bytes()) == payload


def test_every_type_has_a_class_and_operator_set():
    """Each MessageType has a payload class; the 8 operator commands are the tagged ones."""
    assert set(udp.PAYLOAD_CLASSES) == set(udp.MessageType)
    assert {t.name for t in udp.OPERATOR_COMMAND_TYPES} == {
        'TASK_CHUNK',
        'START',
        'PAUSE',
        'RESUME',
        'STOP',
        'ESTOP',
        'OBSTACLE_UPDATE',
        'HEARTBEAT',
    }


def test_heartbeat_round_trip_and_layout():
    """HEARTBEAT of task 0x01020304 is type 13 with the '<I' task id, and decodes back."""
    heartbeat = udp.Heartbeat(0x01020304)
    assert heartbeat.TYPE == udp.MessageType.HEARTBEAT == 13
    assert heartbeat.to_bytes() == b'\x04\x03\x02\x01'
    assert udp.decode_payload(13, heartbeat.to_bytes()) == heartbeat
    with pytest.raises(LengthError):
        udp.decode_payload(udp.MessageType.HEARTBEAT, b'\x00' * 5)
    with pytest.raises(EncodeRangeError):
        udp.Heartbeat(-1)


def test_payload_formats_known_bytes():
    """START task 0x01020304 is b'\\x04\\x03\\x02\\x01' (<I); ACK 5 of type 2 is 05000000 02."""
    assert udp.Start(0x01020304).to_bytes() == b'\x04\x03\x02\x01'
    assert udp.Ack(5, 2).to_bytes() == b'\x05\x00\x00\x00\x02'
    assert udp.Nak(1, 2, 'no').to_bytes() == b'\x01\x00\x00\x00\x02\x02\x00no'
    assert len(udp.JointCommandSet(0.0, (0.0,) * 7, (0.0,) * 7).to_bytes()) == 121


def test_bad_payloads_refused():
    """Wrong lengths, bad UTF-8, undefined enums, NaN and unknown types raise specific errors."""
    with pytest.raises(LengthError):
        udp.decode_payload(udp.MessageType.START, b'\x00' * 3)
    with pytest.raises(LengthError):
        udp.decode_payload(udp.MessageType.ESTOP, b'\x00')
    with pytest.raises(LengthError):
        udp.decode_payload(udp.MessageType.NAK, udp.Nak(1, 2, 'abc').to_bytes()[:-1])
    with pytest.raises(PayloadError):
        udp.decode_payload(udp.MessageType.NAK, b'\x01\x00\x00\x00\x02\x01\x00\xff')
    status = udp.Status(1, states.TaskState.RUNNING, 0.5, 0.1, 0.0).to_bytes()
    with pytest.raises(PayloadError):
        udp.decode_payload(udp.MessageType.STATUS, status[:4] + b'\x63' + status[5:])
    bad_float = struct.pack('<d', math.nan)
    with pytest.raises(PayloadError):
        udp.decode_payload(udp.MessageType.JOINT_COMMAND, bad_float + b'\x00' * 113)
    with pytest.raises(PayloadError):
        udp.decode_payload(udp.MessageType.JOINT_COMMAND, b'\x00' * 120 + b'\x80')
    with pytest.raises(PayloadError):
        udp.decode_payload(udp.MessageType.TASK_CHUNK, struct.pack('<IHH', 1, 3, 3))
    with pytest.raises(UnknownTypeError):
        udp.decode_payload(99, b'')


def test_payload_construction_checks():
    """Out-of-range fields are refused when a payload is built."""
    with pytest.raises(EncodeRangeError):
        udp.Status(1, states.TaskState.RUNNING, 1.5, 0.1, 0.0)
    with pytest.raises(EncodeRangeError):
        udp.JointCommandSet(0.0, (0.0,) * 6, (0.0,) * 7)
    for mask in (-1, 128, True):
        with pytest.raises(EncodeRangeError):
            udp.JointCommandSet(0.0, (0.0,) * 7, (0.0,) * 7, mask)
    with pytest.raises(EncodeRangeError):
        udp.ObstacleUpdate(1, 0, (math.inf, 0.0, 0.0), (0.0, 0.0, 0.0))
