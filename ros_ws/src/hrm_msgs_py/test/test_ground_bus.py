"""Tests of protocol.ground_bus: bad words, command words, the isolated mask and counters."""

import math

import pytest

from hrm_msgs_py.errors import EncodeRangeError, WordFormatError
from hrm_msgs_py.mil1553 import MAX_DATA_WORDS
from hrm_msgs_py.protocol import ground_bus
from hrm_msgs_py.topics import CENTRAL_CONTROLLER_GROUND_RT_ADDRESS


def test_bad_enum_and_mask_words_refused():
    """An undefined rig command, rig state or a mask beyond joint 7 is a WordFormatError."""
    with pytest.raises(WordFormatError):
        ground_bus.RigCommandMessage.from_words([3, 0])
    with pytest.raises(WordFormatError):
        ground_bus.GroundHealth.from_words([9] + [0] * 16)
    with pytest.raises(WordFormatError):
        ground_bus.GroundHealth.from_words([0] * 8 + [128] + [0] * 8)
    with pytest.raises(WordFormatError):
        ground_bus.GroundJointCommands.from_words([0] * 29 + [128])


def test_ground_command_words():
    """Ground command words go to the central controller with the protocol's counts."""
    state = ground_bus.ground_command_word(True, ground_bus.SA_GROUND_JOINT_STATE)
    assert state.rt_address == CENTRAL_CONTROLLER_GROUND_RT_ADDRESS and state.word_count == 30
    with pytest.raises(EncodeRangeError):
        ground_bus.ground_command_word(True, ground_bus.SA_RIG_COMMAND)


def test_ground_message_construction_checks():
    """Out-of-range masks and non-finite angles are refused when a message is built."""
    for mask in (-1, 128, True):
        with pytest.raises(EncodeRangeError):
            ground_bus.GroundJointCommands(0, (0.0,) * 7, (0.0,) * 7, mask)
    with pytest.raises(EncodeRangeError):
        ground_bus.GroundJointState(0, 0, (math.nan,) + (0.0,) * 6, (0.0,) * 7)


def test_saturate_u16():
    """Counters clamp to 0..65535."""
    assert [ground_bus.saturate_u16(v) for v in (-3, 7, 70000)] == [0, 7, 0xFFFF]


def test_isolated_mask_is_the_last_word_and_fits_the_1553b_message():
    """The isolated mask travels as the last of 30 data words (within the 32-word limit), the
    other words unchanged, and the ground command word asks for all 30."""
    message = ground_bus.GroundJointCommands(7, (0.1,) * 7, (0.0,) * 7, 0b0001010)
    words = message.to_words()
    assert len(words) == ground_bus.GROUND_JOINT_COMMANDS_WORDS == 30 <= MAX_DATA_WORDS
    assert words[-1] == 0b0001010
    assert words[:-1] == ground_bus.GroundJointCommands(7, (0.1,) * 7, (0.0,) * 7).to_words()[:-1]
    assert (
        ground_bus.ground_command_word(False, ground_bus.SA_GROUND_JOINT_COMMANDS).word_count == 30
    )
