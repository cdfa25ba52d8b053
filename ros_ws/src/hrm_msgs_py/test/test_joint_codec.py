"""Tests of joint_codec: angle and velocity words, ranges, resolution."""

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from hrm_msgs_py.errors import EncodeRangeError, WordCountMismatch, WordFormatError
from hrm_msgs_py.protocol.joint_codec import (
    ANGLE_LSB_RAD,
    ANGLE_MAX_RAD,
    ANGLE_MIN_RAD,
    VELOCITY_LSB_RAD_S,
    VELOCITY_MAX_RAD_S,
    VELOCITY_MIN_RAD_S,
    decode_angle_rad,
    decode_int32,
    decode_velocity_rad_s,
    encode_angle_rad,
    encode_int32,
    encode_velocity_rad_s,
    worst_case_tool_error_m,
)


@given(st.floats(ANGLE_MIN_RAD, ANGLE_MAX_RAD))
def test_angle_round_trip_within_half_lsb(angle_rad):
    """decode(encode(a)) is within LSB/2 of a over the whole angle range."""
    assert abs(decode_angle_rad(encode_angle_rad(angle_rad)) - angle_rad) <= ANGLE_LSB_RAD / 2


@given(st.floats(VELOCITY_MIN_RAD_S, VELOCITY_MAX_RAD_S))
def test_velocity_round_trip_within_half_lsb(velocity_rad_s):
    """decode(encode(v)) is within LSB/2 of v over the whole velocity range."""
    decoded = decode_velocity_rad_s(encode_velocity_rad_s(velocity_rad_s))
    assert abs(decoded - velocity_rad_s) <= VELOCITY_LSB_RAD_S / 2


@given(st.integers(-(2**31), 2**31 - 1))
def test_int32_round_trip(value):
    """Two's complement split into (high, low) words and back is exact."""
    words = encode_int32(value)
    assert all(0 <= w <= 0xFFFF for w in words)
    assert decode_int32(words) == value


def test_known_words():
    """-1 count is (0xFFFF, 0xFFFF); +1 rad is 2**28 counts = (0x1000, 0x0000)."""
    assert encode_angle_rad(-ANGLE_LSB_RAD) == (0xFFFF, 0xFFFF)
    assert encode_angle_rad(1.0) == (0x1000, 0x0000)
    assert encode_velocity_rad_s(1.0) == (0x0100, 0x0000)


def test_joint_limits_fit():
    """+-270 deg (and a margin beyond) is inside the angle range."""
    assert math.radians(270.0) * 1.5 < ANGLE_MAX_RAD
    assert -math.radians(270.0) * 1.5 > ANGLE_MIN_RAD


def test_resolution_far_below_end_accuracy():
    """Worst-case tool error from quantization on a 2.3 m, 7-joint arm is below 1 um << 10 mm."""
    assert worst_case_tool_error_m(2.3, 7) == pytest.approx(7 * 2.3 * 2.0**-29, rel=1e-12)
    assert worst_case_tool_error_m(2.3, 7) < 1e-6
    assert math.degrees(VELOCITY_LSB_RAD_S) < 1e-4


@pytest.mark.parametrize('value', [math.nan, math.inf, -math.inf, 8.0, -8.0 - 1e-6, True, '1'])
def test_bad_angles_refused(value):
    """NaN, infinities, out-of-range and non-numbers raise EncodeRangeError."""
    with pytest.raises(EncodeRangeError):
        encode_angle_rad(value)


def test_bad_words_refused():
    """Wrong word count and out-of-range words raise their specific errors."""
    with pytest.raises(WordCountMismatch):
        decode_angle_rad([1])
    with pytest.raises(WordFormatError):
        decode_velocity_rad_s([0x10000, 0])
    with pytest.raises(EncodeRangeError):
        encode_velocity_rad_s(VELOCITY_MAX_RAD_S + 1.0)
