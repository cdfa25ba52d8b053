"""Tests of protocol.buses: every bus message round-trips through its data words, and a transfer
is dispatched to its message class by bus, direction and subaddress."""

import pytest
from hrm_msgs_py_strategies import faults, health, joint_mask, seven_faults, u16
from hypothesis import given
from hypothesis import strategies as st

from hrm_msgs_py import protocol as rp
from hrm_msgs_py.errors import UnknownTypeError, WordCountMismatch
from hrm_msgs_py.mil1553 import MAX_DATA_WORDS, CommandWord
from hrm_msgs_py.protocol.buses import bus_messages
from hrm_msgs_py.protocol.joint_codec import ANGLE_LSB_RAD, VELOCITY_LSB_RAD_S

angles = st.floats(-4.8, 4.8)
velocities = st.floats(-10.0, 10.0)

BUS_MESSAGES = {
    rp.JointCommand: st.builds(
        rp.JointCommand, st.sampled_from(list(rp.JointMode)), angles, velocities
    ),
    rp.JointTelemetry: st.builds(rp.JointTelemetry, angles, velocities, faults, u16),
    rp.GroundJointCommands: st.builds(
        rp.GroundJointCommands,
        u16,
        st.tuples(*[angles] * 7),
        st.tuples(*[velocities] * 7),
        joint_mask,
    ),
    rp.RigCommandMessage: st.builds(
        rp.RigCommandMessage, st.sampled_from(list(rp.RigCommand)), u16
    ),
    rp.GroundJointState: st.builds(
        rp.GroundJointState, u16, u16, st.tuples(*[angles] * 7), st.tuples(*[velocities] * 7)
    ),
    rp.GroundHealth: st.builds(
        rp.GroundHealth,
        st.sampled_from(list(rp.RigState)),
        seven_faults,
        st.integers(0, 127),
        health,
        health,
    ),
}
WORD_COUNTS = {
    rp.JointCommand: rp.JOINT_COMMAND_WORDS,
    rp.JointTelemetry: rp.JOINT_TELEMETRY_WORDS,
    rp.GroundJointCommands: rp.GROUND_JOINT_COMMANDS_WORDS,
    rp.RigCommandMessage: rp.RIG_COMMAND_WORDS,
    rp.GroundJointState: rp.GROUND_JOINT_STATE_WORDS,
    rp.GroundHealth: rp.GROUND_HEALTH_WORDS,
}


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


@pytest.mark.parametrize('cls', list(BUS_MESSAGES), ids=lambda cls: cls.__name__)
def test_bus_message_round_trips(cls):
    """Every bus message: count words in 0..0xFFFF, <= 32 words, decode(encode(m)) ~= m."""

    @given(BUS_MESSAGES[cls])
    def check(message):
        words = message.to_words()
        assert len(words) == WORD_COUNTS[cls] == cls.WORDS <= MAX_DATA_WORDS
        assert all(0 <= w <= 0xFFFF for w in words)
        _close(cls.from_words(words), message)

    check()


@pytest.mark.parametrize('cls', list(BUS_MESSAGES), ids=lambda cls: cls.__name__)
def test_bus_message_wrong_counts_refused(cls):
    """One word more or less is a WordCountMismatch."""
    count = WORD_COUNTS[cls]
    with pytest.raises(WordCountMismatch):
        cls.from_words([0] * (count - 1))
    with pytest.raises(WordCountMismatch):
        cls.from_words([0] * (count + 1))


def test_each_bus_lists_its_messages_by_subaddress():
    """The registries hold the protocol's six messages at their subaddresses and directions."""
    assert dict(bus_messages('joint')) == {
        (False, rp.SA_JOINT_COMMAND): rp.JointCommand,
        (True, rp.SA_JOINT_TELEMETRY): rp.JointTelemetry,
    }
    assert dict(bus_messages('ground')) == {
        (False, rp.SA_GROUND_JOINT_COMMANDS): rp.GroundJointCommands,
        (False, rp.SA_RIG_COMMAND): rp.RigCommandMessage,
        (True, rp.SA_GROUND_JOINT_STATE): rp.GroundJointState,
        (True, rp.SA_GROUND_HEALTH): rp.GroundHealth,
    }
    assert set(BUS_MESSAGES) == {*bus_messages('joint').values(), *bus_messages('ground').values()}


def test_decode_bus_message_dispatch():
    """Known subaddresses decode to their dataclass; unknown ones and mode codes give None."""
    words = rp.JointCommand(rp.JointMode.HOLD, 0.0, 0.0).to_words()
    decoded = rp.decode_bus_message('joint', rp.joint_command_word(1), words)
    assert decoded == rp.JointCommand(rp.JointMode.HOLD, 0.0, 0.0)
    assert rp.decode_bus_message('joint', CommandWord.data_transfer(1, False, 9, 5), words) is None
    assert rp.decode_bus_message('ground', CommandWord.mode(1, 2), ()) is None
    with pytest.raises(UnknownTypeError):
        rp.decode_bus_message('air', rp.joint_command_word(1), words)
