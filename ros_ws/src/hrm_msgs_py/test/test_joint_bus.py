"""Tests of protocol.joint_bus: known words, command words and the 16-bit sample time."""

import math

import pytest

from hrm_msgs_py.errors import EncodeRangeError, WordFormatError
from hrm_msgs_py.mil1553 import CommandWord
from hrm_msgs_py.protocol import joint_bus, states


def test_joint_command_known_words():
    """TRACK, 1 rad, 1 rad/s: mode 1, angle 2**28 counts, velocity 2**24 counts."""
    words = joint_bus.JointCommand(states.JointMode.TRACK, 1.0, 1.0).to_words()
    assert words == [1, 0x1000, 0x0000, 0x0100, 0x0000]


def test_bad_mode_word_refused():
    """An undefined mode is a WordFormatError."""
    with pytest.raises(WordFormatError):
        joint_bus.JointCommand.from_words([7, 0, 0, 0, 0])


def test_joint_command_construction_checks():
    """A non-finite or out-of-range angle or velocity is refused when a command is built."""
    with pytest.raises(EncodeRangeError):
        joint_bus.JointCommand(states.JointMode.TRACK, math.nan, 0.0)
    with pytest.raises(EncodeRangeError):
        joint_bus.JointCommand(states.JointMode.TRACK, 0.0, 200.0)


def test_joint_command_words():
    """Joint command words have the subaddresses and counts of the protocol."""
    assert joint_bus.joint_command_word(3) == CommandWord.data_transfer(3, False, 1, 5)
    assert joint_bus.joint_telemetry_word(3) == CommandWord.data_transfer(3, True, 2, 6)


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
        word = joint_bus.sample_time_word(sample_s)
        assert 0 <= word <= 0xFFFF
        assert joint_bus.unwrap_sample_time_s(word, reader_s) == pytest.approx(sample_s, abs=1e-9)
