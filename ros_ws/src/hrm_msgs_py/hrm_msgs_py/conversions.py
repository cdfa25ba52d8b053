"""Conversions between the link core types and ROS messages (the only core-facing rclpy code).

Bus segments <-> std_msgs/UInt32MultiArray, datagram bytes <-> std_msgs/UInt8MultiArray,
topics.QosSpec -> rclpy QoSProfile, and a transfer line -> std_msgs/String.
"""

from __future__ import annotations

import array
from collections.abc import Sequence

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import MultiArrayDimension, String, UInt8MultiArray, UInt32MultiArray

from hrm_msgs_py.carrier import segment_from_array, segment_to_array
from hrm_msgs_py.errors import LengthError
from hrm_msgs_py.mil1553 import BusSegment
from hrm_msgs_py.topics import QosSpec, topic_spec

STAMP_LABEL_PREFIX = 'sim_ns='
"""Label of the last layout dimension of a stamped carrier: the simulated instant [ns]."""


def segments_to_msg(
    segments: Sequence[BusSegment], stamp_ns: int | None = None
) -> UInt32MultiArray:
    """Carrier message of one terminal's consecutive segments on a bus, in bus order.

    One layout dimension per segment (label = its source 'bc' / 'rt', size = stride = its word
    count; the data is the segments' words one after the other) and, with `stamp_ns`, a last
    dimension labelled 'sim_ns=<ns>' (size 0): the simulated instant the terminal put them on
    the bus, by which lockstep participants place the message in time. A BC's whole minor frame
    travels as one message, and each RT's answers to it as one: the 1553B timing model, not the
    message boundaries, says when each word was on the wire.
    """
    msg = UInt32MultiArray()
    dims, data = [], []
    for segment in segments:
        label, words = segment_to_array(segment)
        dims.append(MultiArrayDimension(label=label, size=len(words), stride=len(words)))
        data.extend(words)
    if stamp_ns is not None:
        dims.append(MultiArrayDimension(label=f'{STAMP_LABEL_PREFIX}{int(stamp_ns)}'))
    msg.layout.dim = dims
    msg.data = array.array('I', data)
    return msg


def segment_to_msg(segment: BusSegment, stamp_ns: int | None = None) -> UInt32MultiArray:
    """Carrier message of a single segment (see segments_to_msg)."""
    return segments_to_msg((segment,), stamp_ns)


def segments_from_msg(msg: UInt32MultiArray) -> list[BusSegment]:
    """The segments of a carrier message; WordFormatError for a bad label, LengthError when the
    dimensions do not add up to the data (a message without dimensions is a bad label)."""
    dims = [d for d in msg.layout.dim if not d.label.startswith(STAMP_LABEL_PREFIX)]
    if not dims:
        return [segment_from_array('', msg.data)]
    if sum(d.size for d in dims) != len(msg.data):
        raise LengthError(
            len(msg.data), f"the dimensions' {sum(d.size for d in dims)}", 'carrier message'
        )
    segments, start = [], 0
    for dim in dims:
        segments.append(segment_from_array(dim.label, msg.data[start : start + dim.size]))
        start += dim.size
    return segments


def segment_from_msg(msg: UInt32MultiArray) -> BusSegment:
    """The one segment of a single-segment carrier message (LengthError if it holds more)."""
    segments = segments_from_msg(msg)
    if len(segments) != 1:
        raise LengthError(len(segments), 'one segment', 'single-segment carrier message')
    return segments[0]


def segment_stamp_ns(msg: UInt32MultiArray) -> int | None:
    """The stamp of a carrier message (None when it has none or a malformed one)."""
    dims = msg.layout.dim
    if not dims or not dims[-1].label.startswith(STAMP_LABEL_PREFIX):
        return None
    text = dims[-1].label[len(STAMP_LABEL_PREFIX) :]
    return int(text) if text.isascii() and text.isdigit() else None  # not '\u00b2'


_CDR_LE_HEADER = b'\x00\x01'


def segment_source_of_cdr(raw: bytes) -> str | None:
    """The source label ('bc' / 'rt') of a serialized segment message, read straight from its
    little-endian CDR bytes (header, dim count, label length, label), or None when the bytes do
    not have that shape. Lets a remote terminal skip the other terminals' answers, which are
    most of the traffic on a bus topic, without deserializing them."""
    if len(raw) < 15 or raw[:2] != _CDR_LE_HEADER or raw[8:12] != b'\x03\x00\x00\x00':
        return None
    label = raw[12:14]
    return label.decode() if label in (b'bc', b'rt') and raw[14] == 0 else None


def _cdr_string_end(raw: bytes, offset: int) -> int | None:
    """Offset just past the CDR string at `offset` (u32 length with NUL, then padding to 4)."""
    if len(raw) < offset + 4:
        return None
    length = int.from_bytes(raw[offset : offset + 4], 'little')
    end = offset + 4 + length
    return end + (-(end - 4) % 4) if len(raw) >= end else None


def segment_stamp_of_cdr(raw: bytes) -> int | None:
    """segment_stamp_ns read from a serialized (little-endian CDR) carrier message."""
    if len(raw) < 8 or raw[:2] != _CDR_LE_HEADER:
        return None
    count = int.from_bytes(raw[4:8], 'little')
    offset, label = 8, b''
    for _ in range(count):
        end = _cdr_string_end(raw, offset)
        if end is None:
            return None
        label = raw[
            offset + 4 : offset + 4 + int.from_bytes(raw[offset : offset + 4], 'little') - 1
        ]
        offset = end + 8  # size, stride
    prefix = STAMP_LABEL_PREFIX.encode()
    digits = label[len(prefix) :]
    return int(digits) if label.startswith(prefix) and digits.isdigit() else None


DATAGRAM_STAMP_OFFSET = 15
"""Byte offset of the u64 simulated timestamp in a UDP datagram header (udp_link)."""


def datagram_stamp_ns(msg: UInt8MultiArray) -> int | None:
    """The sim timestamp in a datagram's header (None when too short to have one)."""
    data = msg.data
    if len(data) < DATAGRAM_STAMP_OFFSET + 8:
        return None
    return int.from_bytes(bytes(data[DATAGRAM_STAMP_OFFSET : DATAGRAM_STAMP_OFFSET + 8]), 'little')


def datagram_stamp_of_cdr(raw: bytes) -> int | None:
    """datagram_stamp_ns of a serialized carrier message (no layout dims: data from byte 16)."""
    start = 16 + DATAGRAM_STAMP_OFFSET
    if len(raw) < start + 8 or raw[:2] != _CDR_LE_HEADER or raw[4:8] != bytes(4):
        return None
    return int.from_bytes(raw[start : start + 8], 'little')


def header_stamp_ns(msg: object) -> int | None:
    """header.stamp of a message with a std_msgs/Header, in ns."""
    stamp = msg.header.stamp
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def header_stamp_s(msg: object) -> float:
    """header.stamp in seconds, as ns * 1e-9 like every other stamp of the rig: sec + nanosec *
    1e-9 can differ in the last bit (64.85 against 64_850_000_000 * 1e-9 = 64.85000000000001),
    and a comparison of the two then decides on the order messages came in."""
    return header_stamp_ns(msg) * 1e-9


def header_stamp_of_cdr(raw: bytes) -> int | None:
    """header.stamp of a serialized message that starts with a std_msgs/Header."""
    if len(raw) < 12 or raw[:2] != _CDR_LE_HEADER:
        return None
    sec = int.from_bytes(raw[4:8], 'little', signed=True)
    return sec * 1_000_000_000 + int.from_bytes(raw[8:12], 'little')


def datagram_to_msg(datagram: bytes) -> UInt8MultiArray:
    """Carrier message of one UDP datagram (one element per byte)."""
    msg = UInt8MultiArray()
    msg.data = array.array('B', datagram)
    return msg


def datagram_from_msg(msg: UInt8MultiArray) -> bytes:
    """Datagram bytes of a carrier message."""
    return bytes(msg.data)


def qos_profile(spec: QosSpec) -> QoSProfile:
    """rclpy QoSProfile of a QosSpec (keep-last history of `depth`)."""
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=spec.depth,
        reliability=ReliabilityPolicy.RELIABLE if spec.reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=(
            DurabilityPolicy.TRANSIENT_LOCAL if spec.transient_local else DurabilityPolicy.VOLATILE
        ),
    )


def topic_qos(name: str) -> QoSProfile:
    """rclpy QoSProfile of a topic named in topics.py."""
    return qos_profile(topic_spec(name).qos)


def backlog_qos(name: str, depth: int) -> QoSProfile:
    """The topic's QoS with a reader queue of `depth`: a keep-last reader drops its oldest
    unread message when the queue is full, so a reader whose thread can be busy for seconds
    (a capture sharing it with others) asks for room for them. Depth is no part of QoS
    matching; the writers' own history is unchanged."""
    qos = topic_qos(name)
    qos.depth = depth
    return qos


def line_to_msg(line: str) -> String:
    """std_msgs/String of one bus monitor line."""
    return String(data=line)
