"""Tests of protocol.buses: every bus message round-trips through its data words, and a transfer
is dispatched to its message class by bus, direction and subaddress."""

import pytest
from hrm_msgs_py_strategies import faults, health, joint_mask, seven_faults, u16
from hypothesis import given
from hypothesis import strategies as st

from hrm_msgs_py.errors import UnknownTypeError, WordCountMismatch
from hrm_msgs_py.mil1553 import MAX_DATA_WORDS, CommandWord
from hrm_msgs_py.protocol import buses, ground_bus, joint_bus, states
from hrm_msgs_py.protocol.buses import bus_messages
from hrm_msgs_py.protocol.joint_codec import ANGLE_LSB_RAD, VELOCITY_LSB_RAD_S

angles = st.floats(-4.8, 4.8)
velocities = st.floats(-10.0, 10.0)

BUS_MESSAGES = {
    joint_bus.JointCommand: st.builds(
        joint_bus.JointCommand, st.sampled_from(list(states.JointMode)), angles, velocities
    ),
    joint_bus.JointTelemetry: st.builds(joint_bus.JointTelemetry, angles, velocities, faults, u16),
    ground_bus.GroundJointCommands: st.builds(
        ground_bus.GroundJointCommands,
        u16,
        st.tuples(*[angles] * 7),
        st.tuples(*[velocities] * 7),
        joint_mask,
    ),
    ground_bus.RigCommandMessage: st.builds(
        ground_bus.RigCommandMessage, st.sampled_from(list(states.RigCommand)), u16
    ),
    ground_bus.GroundJointState: st.builds(
        ground_bus.GroundJointState,
        u16,
        u16,
        st.tuples(*[angles] * 7),
        st.tuples(*[velocities] * 7),
    ),
    ground_bus.GroundHealth: st.builds(
        ground_bus.GroundHealth,
        st.sampled_from(list(states.RigState)),
        seven_faults,
        st.integers(0, 127),
        health,
        health,
    ),
}
WORD_COUNTS = {
    joint_bus.JointCommand: joint_bus.JOINT_COMMAND_WORDS,
    joint_bus.JointTelemetry: joint_bus.JOINT_TELEMETRY_WORDS,
    ground_bus.GroundJointCommands: ground_bus.GROUND_JOINT_COMMANDS_WORDS,
    ground_bus.RigCommandMessage: ground_bus.RIG_COMMAND_WORDS,
    ground_bus.GroundJointState: ground_bus.GROUND_JOINT_STATE_WORDS,
    ground_bus.GroundHealth: ground_bus.GROUND_HEALTH_WORDS,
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
        (False, joint_bus.SA_JOINT_COMMAND): joint_bus.JointCommand,
        (True, joint_bus.SA_JOINT_TELEMETRY): joint_bus.JointTelemetry,
    }
    assert dict(bus_messages('ground')) == {
        (False, ground_bus.SA_GROUND_JOINT_COMMANDS): ground_bus.GroundJointCommands,
        (False, ground_bus.SA_RIG_COMMAND): ground_bus.RigCommandMessage,
        (True, ground_bus.SA_GROUND_JOINT_STATE): ground_bus.GroundJointState,
        (True, ground_bus.SA_GROUND_HEALTH): ground_bus.GroundHealth,
    }
    assert set(BUS_MESSAGES) == {*bus_messages('joint').values(), *bus_messages('ground').values()}


def test_decode_bus_message_dispatch():
    """Known subaddresses decode to their dataclass; unknown ones and mode codes give None."""
    words = joint_bus.JointCommand(states.JointMode.HOLD, 0.0, 0.0).to_words()
    decoded = buses.decode_bus_message('joint', joint_bus.joint_command_word(1), words)
    assert decoded == joint_bus.JointCommand(states.JointMode.HOLD, 0.0, 0.0)
    assert (
        buses.decode_bus_message('joint', CommandWord.data_transfer(1, False, 9, 5), words) is None
    )
    assert buses.decode_bus_message('ground', CommandWord.mode(1, 2), ()) is None
    with pytest.raises(UnknownTypeError):
        buses.decode_bus_message('air', joint_bus.joint_command_word(1), words)
