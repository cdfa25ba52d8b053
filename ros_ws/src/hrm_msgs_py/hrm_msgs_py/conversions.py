"""Conversions between the link core types and ROS messages (the only core-facing rclpy code).

Bus segments <-> std_msgs/UInt32MultiArray, datagram bytes <-> std_msgs/UInt8MultiArray,
topics.QosSpec -> rclpy QoSProfile, and a transfer line -> std_msgs/String.
"""

from __future__ import annotations

import array

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import MultiArrayDimension, String, UInt8MultiArray, UInt32MultiArray

from hrm_msgs_py.carrier import segment_from_array, segment_to_array
from hrm_msgs_py.mil1553 import BusSegment
from hrm_msgs_py.topics import QosSpec, topic_spec


def segment_to_msg(segment: BusSegment) -> UInt32MultiArray:
    """Carrier message of one bus segment (source label in layout.dim[0].label)."""
    label, data = segment_to_array(segment)
    msg = UInt32MultiArray()
    msg.layout.dim = [MultiArrayDimension(label=label, size=len(data), stride=len(data))]
    msg.data = array.array('I', data)
    return msg


def segment_from_msg(msg: UInt32MultiArray) -> BusSegment:
    """BusSegment of a carrier message; a message without a dimension label is a bad label."""
    label = msg.layout.dim[0].label if msg.layout.dim else ''
    return segment_from_array(label, msg.data)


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
        durability=(DurabilityPolicy.TRANSIENT_LOCAL if spec.transient_local
                    else DurabilityPolicy.VOLATILE),
    )


def topic_qos(name: str) -> QoSProfile:
    """rclpy QoSProfile of a topic named in topics.py."""
    return qos_profile(topic_spec(name).qos)


def line_to_msg(line: str) -> String:
    """std_msgs/String of one bus monitor line."""
    return String(data=line)
