"""Carrier of one bus segment on a ROS topic, as plain Python data.

A segment travels as a `std_msgs/UInt32MultiArray`: one array element per wire word (layout in
mil1553: 16 data bits, parity, sync halves) and the source terminal in `layout.dim[0].label`
('bc' or 'rt'). This module maps a BusSegment to and from (label, data); conversions.py fills the
actual message.
"""

from __future__ import annotations

from collections.abc import Sequence

from hrm_msgs_py.errors import WordFormatError
from hrm_msgs_py.mil1553 import BusSegment


def segment_to_array(segment: BusSegment) -> tuple[str, list[int]]:
    """(label, data) of the carrier message for `segment`."""
    return segment.source, list(segment.words)


def segment_from_array(label: str, data: Sequence[int]) -> BusSegment:
    """BusSegment from a carrier message; WordFormatError for a bad label or non-u32 element,
    LengthError for an empty or over-long segment. Words themselves are checked on decode."""
    if label not in ('bc', 'rt'):
        raise WordFormatError(label, "carrier label must be 'bc' or 'rt'")
    words = tuple(int(value) for value in data)
    for value in words:
        if not 0 <= value <= 0xFFFFFFFF:
            raise WordFormatError(value, 'carrier element is not a u32')
    return BusSegment(label, words)
