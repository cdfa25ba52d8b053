"""Tests of rig_protocol: bus messages (data words) and UDP payloads (bytes)."""

import math
import struct

import pytest
from hrm_msgs_py_strategies import faults, health, joint_mask, payloads, seven_faults, u16
from hypothesis import given
from hypothesis import strategies as st

from hrm_msgs_py import rig_protocol as rp
from hrm_msgs_py.errors import (
    EncodeRangeError,
    LengthError,
    PayloadError,
    UnknownTypeError,
    WordCountMismatch,
    WordFormatError,
)
from hrm_msgs_py.joint_codec import ANGLE_LSB_RAD, VELOCITY_LSB_RAD_S
from hrm_msgs_py.mil1553 import MAX_DATA_WORDS, CommandWord
from hrm_msgs_py.topics import CENTRAL_CONTROLLER_GROUND_RT_ADDRESS

angles = st.floats(-4.8, 4.8)
velocities = st.floats(-10.0, 10.0)

joint_commands = st.builds(
    rp.JointCommand, st.sampled_from(list(rp.JointMode)), angles, velocities
)
joint_telemetry = st.builds(rp.JointTelemetry, angles, velocities, faults, u16)
ground_commands = st.builds(
    rp.GroundJointCommands, u16, st.tuples(*[angles] * 7), st.tuples(*[velocities] * 7), joint_mask
)
rig_commands = st.builds(rp.RigCommandMessage, st.sampled_from(list(rp.RigCommand)), u16)
ground_states = st.builds(
    rp.GroundJointState, u16, u16, st.tuples(*[angles] * 7), st.tuples(*[velocities] * 7)
)
ground_health = st.builds(
    rp.GroundHealth,
    st.sampled_from(list(rp.RigState)),
    seven_faults,
    st.integers(0, 127),
    health,
    health,
)


BUS_CODECS = [
    (joint_commands, rp.encode_joint_command, rp.decode_joint_command, rp.JOINT_COMMAND_WORDS),
    (
        joint_telemetry,
        rp.encode_joint_telemetry,
        rp.decode_joint_telemetry,
        rp.JOINT_TELEMETRY_WORDS,
    ),
    (
        ground_commands,
        rp.encode_ground_joint_commands,
        rp.decode_ground_joint_commands,
        rp.GROUND_JOINT_COMMANDS_WORDS,
    ),
    (rig_commands, rp.encode_rig_command, rp.decode_rig_command, rp.RIG_COMMAND_WORDS),
    (
        ground_states,
        rp.encode_ground_joint_state,
        rp.decode_ground_joint_state,
        rp.GROUND_JOINT_STATE_WORDS,
    ),
    (ground_health, rp.encode_ground_health, rp.decode_ground_health, rp.GROUND_HEALTH_WORDS),
]


def _close(decoded, original):
    """Field-wise equality, angles/velocities within LSB/2."""
    for name, value in vars(original).items():
        got = getattr(decoded, name)
        if 'position' in name or 'velocit' in name:
            lsb = ANGLE_LSB_RAD if 'position' in name else VELOCITY_LSB_RAD_S
            for a, b in zip(
                got if isinstance(got, tuple) else (got,),
                value if isinstance(value, tuple) else (value,),
                strict=True,
            ):
                assert abs(a - b) <= lsb / 2
        else:
            assert got == value, name


@pytest.mark.parametrize(
    'strategy, encode, decode, count', BUS_CODECS, ids=[c[1].__name__ for c in BUS_CODECS]
)
def test_bus_message_round_trips(strategy, encode, decode, count):
    """Every bus message: count words in 0..0xFFFF, <= 32 words, decode(encode(m)) ~= m."""

    @given(strategy)
    def check(message):
        words = encode(message)
        assert len(words) == count <= MAX_DATA_WORDS
        assert all(0 <= w <= 0xFFFF for w in words)
        _close(decode(words), message)

    check()


@pytest.mark.parametrize(
    'strategy, encode, decode, count', BUS_CODECS, ids=[c[1].__name__ for c in BUS_CODECS]
)
def test_bus_message_wrong_counts_refused(strategy, encode, decode, count):
    """One word more or less is a WordCountMismatch."""
    with pytest.raises(WordCountMismatch):
        decode([0] * (count - 1))
    with pytest.raises(WordCountMismatch):
        decode([0] * (count + 1))


def test_joint_command_known_words():
    """TRACK, 1 rad, 1 rad/s: mode 1, angle 2**28 counts, velocity 2**24 counts."""
    words = rp.encode_joint_command(rp.JointCommand(rp.JointMode.TRACK, 1.0, 1.0))
    assert words == [1, 0x1000, 0x0000, 0x0100, 0x0000]


def test_bad_enum_words_refused():
    """An undefined mode, rig command, rig state or online mask is a WordFormatError."""
    with pytest.raises(WordFormatError):
        rp.decode_joint_command([7, 0, 0, 0, 0])
    with pytest.raises(WordFormatError):
        rp.decode_rig_command([3, 0])
    with pytest.raises(WordFormatError):
        rp.decode_ground_health([9] + [0] * 16)
    with pytest.raises(WordFormatError):
        rp.decode_ground_health([0] * 8 + [128] + [0] * 8)
    with pytest.raises(WordFormatError):
        rp.decode_ground_joint_commands([0] * 29 + [128])


def test_command_words_of_the_rig():
    """Joint and ground command words have the subaddresses and counts of the protocol."""
    assert rp.joint_command_word(3) == CommandWord.data_transfer(3, False, 1, 5)
    assert rp.joint_telemetry_word(3) == CommandWord.data_transfer(3, True, 2, 6)
    state = rp.ground_command_word(True, rp.SA_GROUND_JOINT_STATE)
    assert state.rt_address == CENTRAL_CONTROLLER_GROUND_RT_ADDRESS and state.word_count == 30
    with pytest.raises(EncodeRangeError):
        rp.ground_command_word(True, rp.SA_RIG_COMMAND)


def test_decode_bus_message_dispatch():
    """Known subaddresses decode to their dataclass; unknown ones and mode codes give None."""
    words = rp.encode_joint_command(rp.JointCommand(rp.JointMode.HOLD, 0.0, 0.0))
    decoded = rp.decode_bus_message('joint', rp.joint_command_word(1), words)
    assert decoded == rp.JointCommand(rp.JointMode.HOLD, 0.0, 0.0)
    assert rp.decode_bus_message('joint', CommandWord.data_transfer(1, False, 9, 5), words) is None
    assert rp.decode_bus_message('ground', CommandWord.mode(1, 2), ()) is None
    with pytest.raises(UnknownTypeError):
        rp.decode_bus_message('air', rp.joint_command_word(1), words)


@given(payloads)
def test_payload_round_trips(payload):
    """Every UDP payload type: decode_payload(TYPE, to_bytes()) == payload."""
    assert rp.decode_payload(payload.TYPE, payload.to_bytes()) == payload


def test_every_type_has_a_class_and_operator_set():
    """Each MessageType has a payload class; the 8 operator commands are the tagged ones."""
    assert set(rp.PAYLOAD_CLASSES) == set(rp.MessageType)
    assert {t.name for t in rp.OPERATOR_COMMAND_TYPES} == {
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
    heartbeat = rp.Heartbeat(0x01020304)
    assert heartbeat.TYPE == rp.MessageType.HEARTBEAT == 13
    assert heartbeat.to_bytes() == b'\x04\x03\x02\x01'
    assert rp.decode_payload(13, heartbeat.to_bytes()) == heartbeat
    with pytest.raises(LengthError):
        rp.decode_payload(rp.MessageType.HEARTBEAT, b'\x00' * 5)
    with pytest.raises(EncodeRangeError):
        rp.Heartbeat(-1)


def test_payload_formats_known_bytes():
    """START task 0x01020304 is b'\\x04\\x03\\x02\\x01' (<I); ACK 5 of type 2 is 05000000 02."""
    assert rp.Start(0x01020304).to_bytes() == b'\x04\x03\x02\x01'
    assert rp.Ack(5, 2).to_bytes() == b'\x05\x00\x00\x00\x02'
    assert rp.Nak(1, 2, 'no').to_bytes() == b'\x01\x00\x00\x00\x02\x02\x00no'
    assert len(rp.JointCommandSet(0.0, (0.0,) * 7, (0.0,) * 7).to_bytes()) == 121


def test_bad_payloads_refused():
    """Wrong lengths, bad UTF-8, undefined enums, NaN and unknown types raise specific errors."""
    with pytest.raises(LengthError):
        rp.decode_payload(rp.MessageType.START, b'\x00' * 3)
    with pytest.raises(LengthError):
        rp.decode_payload(rp.MessageType.ESTOP, b'\x00')
    with pytest.raises(LengthError):
        rp.decode_payload(rp.MessageType.NAK, rp.Nak(1, 2, 'abc').to_bytes()[:-1])
    with pytest.raises(PayloadError):
        rp.decode_payload(rp.MessageType.NAK, b'\x01\x00\x00\x00\x02\x01\x00\xff')
    status = rp.Status(1, rp.TaskState.RUNNING, 0.5, 0.1, 0.0).to_bytes()
    with pytest.raises(PayloadError):
        rp.decode_payload(rp.MessageType.STATUS, status[:4] + b'\x63' + status[5:])
    bad_float = struct.pack('<d', math.nan)
    with pytest.raises(PayloadError):
        rp.decode_payload(rp.MessageType.JOINT_COMMAND, bad_float + b'\x00' * 113)
    with pytest.raises(PayloadError):
        rp.decode_payload(rp.MessageType.JOINT_COMMAND, b'\x00' * 120 + b'\x80')
    with pytest.raises(PayloadError):
        rp.decode_payload(rp.MessageType.TASK_CHUNK, struct.pack('<IHH', 1, 3, 3))
    with pytest.raises(UnknownTypeError):
        rp.decode_payload(99, b'')


def test_payload_construction_checks():
    """Out-of-range fields are refused when a payload is built."""
    with pytest.raises(EncodeRangeError):
        rp.Status(1, rp.TaskState.RUNNING, 1.5, 0.1, 0.0)
    with pytest.raises(EncodeRangeError):
        rp.JointCommandSet(0.0, (0.0,) * 6, (0.0,) * 7)
    for mask in (-1, 128, True):
        with pytest.raises(EncodeRangeError):
            rp.JointCommandSet(0.0, (0.0,) * 7, (0.0,) * 7, mask)
        with pytest.raises(EncodeRangeError):
            rp.GroundJointCommands(0, (0.0,) * 7, (0.0,) * 7, mask)
    with pytest.raises(EncodeRangeError):
        rp.ObstacleUpdate(1, 0, (math.inf, 0.0, 0.0), (0.0, 0.0, 0.0))
    with pytest.raises(EncodeRangeError):
        rp.JointCommand(rp.JointMode.TRACK, math.nan, 0.0)


def test_saturate_u16():
    """Counters clamp to 0..65535."""
    assert [rp.saturate_u16(v) for v in (-3, 7, 70000)] == [0, 7, 0xFFFF]


def test_sample_time_unwraps_to_the_nearest_time():
    """The 16-bit sample time (0.1 ms ticks) comes back as the nearest time, across the wrap
    and with the sampling clock a little ahead of or behind the reader's."""
    for sample_s, reader_s in (
        (12.345, 12.360),
        (65.530, 65.541),
        (65.540, 65.531),
        (1000.0, 999.98),
        (3.0, 3.0),
    ):
        word = rp.sample_time_word(sample_s)
        assert 0 <= word <= 0xFFFF
        assert rp.unwrap_sample_time_s(word, reader_s) == pytest.approx(sample_s, abs=1e-9)


def test_isolated_mask_is_the_last_word_and_fits_the_1553b_message():
    """The isolated mask travels as the last of 30 data words (within the 32-word limit), the
    other words unchanged, and the ground command word asks for all 30."""
    message = rp.GroundJointCommands(7, (0.1,) * 7, (0.0,) * 7, 0b0001010)
    words = rp.encode_ground_joint_commands(message)
    assert len(words) == rp.GROUND_JOINT_COMMANDS_WORDS == 30 <= MAX_DATA_WORDS
    assert words[-1] == 0b0001010
    assert (
        words[:-1]
        == rp.encode_ground_joint_commands(rp.GroundJointCommands(7, (0.1,) * 7, (0.0,) * 7))[:-1]
    )
    assert rp.ground_command_word(False, rp.SA_GROUND_JOINT_COMMANDS).word_count == 30


def test_offline_is_a_joint_fault_bit_of_its_own():
    """OFFLINE (set by the central controller) is a bit no joint-controller fault uses."""
    assert rp.JointFault.OFFLINE == 0x0040
    others = rp.JointFault.NONE
    for bit in rp.JointFault:
        if bit is not rp.JointFault.OFFLINE:
            others |= bit
    assert not rp.JointFault.OFFLINE & others
