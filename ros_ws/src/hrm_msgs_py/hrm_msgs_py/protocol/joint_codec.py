"""Engineering-unit codecs: joint angle and joint velocity in 1553B data words.

Both quantities are 32-bit two's complement integers sent as two data words, high word first.

- Angle: LSB = 2**-28 rad (3.73e-9 rad, 2.13e-7 deg), range [-8, 8) rad = about +-458 deg, which
  covers the +-270 deg joint limits with room for overshoot. Rounding is to the nearest LSB, so
  the error per joint is at most LSB/2 = 1.86e-9 rad. Worst case at the tool of the default arm
  (reach about 2.3 m, 7 joints, each lever arm at most the reach): 7 * 1.86e-9 rad * 2.3 m
  = 3.0e-8 m, six orders of magnitude below the 10 mm end accuracy. A single 16-bit word over
  +-270 deg (LSB 0.0082 deg) would already give about 1.2 mm in the same worst case; two words
  keep the link out of the error budget entirely at a cost of 1 extra word per value.
- Velocity: LSB = 2**-24 rad/s (5.96e-8 rad/s, 3.4e-6 deg/s), range [-128, 128) rad/s; at the
  2 deg/s speed limit that is a relative resolution of 1.7e-6.

Out-of-range, NaN or infinite values raise EncodeRangeError; decode(encode(x)) is within LSB/2.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from hrm_msgs_py.errors import EncodeRangeError, WordCountMismatch, WordFormatError

ANGLE_LSB_RAD = 2.0**-28
VELOCITY_LSB_RAD_S = 2.0**-24
WORDS_PER_VALUE = 2
_INT32_MIN = -(2**31)
_INT32_MAX = 2**31 - 1
ANGLE_MIN_RAD = _INT32_MIN * ANGLE_LSB_RAD
ANGLE_MAX_RAD = _INT32_MAX * ANGLE_LSB_RAD
VELOCITY_MIN_RAD_S = _INT32_MIN * VELOCITY_LSB_RAD_S
VELOCITY_MAX_RAD_S = _INT32_MAX * VELOCITY_LSB_RAD_S


def encode_int32(value: int) -> tuple[int, int]:
    """(high word, low word) of a signed 32-bit integer in two's complement."""
    if (
        isinstance(value, bool)
        or not isinstance(value, int)
        or not (_INT32_MIN <= value <= _INT32_MAX)
    ):
        raise EncodeRangeError('int32', value, _INT32_MIN, _INT32_MAX)
    unsigned = value & 0xFFFFFFFF
    return unsigned >> 16, unsigned & 0xFFFF


def decode_int32(words: Sequence[int]) -> int:
    """Signed 32-bit integer from (high word, low word)."""
    if len(words) != WORDS_PER_VALUE:
        raise WordCountMismatch(WORDS_PER_VALUE, len(words), 'int32 value')
    for word in words:
        if isinstance(word, bool) or not isinstance(word, int) or not 0 <= word <= 0xFFFF:
            raise WordFormatError(word, 'data word value must be 0..0xFFFF')
    unsigned = (words[0] << 16) | words[1]
    return unsigned - (1 << 32) if unsigned & 0x80000000 else unsigned


def _encode_scaled(name: str, value: float, lsb: float) -> tuple[int, int]:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise EncodeRangeError(name, value, _INT32_MIN * lsb, _INT32_MAX * lsb)
    counts = round(value / lsb)
    if not _INT32_MIN <= counts <= _INT32_MAX:
        raise EncodeRangeError(name, value, _INT32_MIN * lsb, _INT32_MAX * lsb)
    return encode_int32(counts)


def encode_angle_rad(angle_rad: float) -> tuple[int, int]:
    """Two data words of a joint angle (LSB 2**-28 rad)."""
    return _encode_scaled('angle_rad', angle_rad, ANGLE_LSB_RAD)


def decode_angle_rad(words: Sequence[int]) -> float:
    """Joint angle in rad from its two data words."""
    return decode_int32(words) * ANGLE_LSB_RAD


def encode_velocity_rad_s(velocity_rad_s: float) -> tuple[int, int]:
    """Two data words of a joint velocity (LSB 2**-24 rad/s)."""
    return _encode_scaled('velocity_rad_s', velocity_rad_s, VELOCITY_LSB_RAD_S)


def decode_velocity_rad_s(words: Sequence[int]) -> float:
    """Joint velocity in rad/s from its two data words."""
    return decode_int32(words) * VELOCITY_LSB_RAD_S


def worst_case_tool_error_m(reach_m: float, joint_count: int) -> float:
    """Upper bound of the tool position error from angle quantization alone (LSB/2 per joint)."""
    return joint_count * (ANGLE_LSB_RAD / 2.0) * reach_m
