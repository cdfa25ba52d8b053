"""Tests of conversions: segments and datagrams through real std_msgs messages, QoS profiles."""

from types import SimpleNamespace

from rclpy.qos import DurabilityPolicy, ReliabilityPolicy
from std_msgs.msg import Header, UInt8MultiArray, UInt32MultiArray

from hrm_msgs_py.conversions import (
    datagram_from_msg,
    datagram_to_msg,
    header_stamp_s,
    line_to_msg,
    qos_profile,
    segment_from_msg,
    segment_stamp_ns,
    segment_to_msg,
    topic_qos,
)
from hrm_msgs_py.mil1553 import StatusWord, rt_segment
from hrm_msgs_py.protocol import joint_bus, udp
from hrm_msgs_py.topics import QosSpec
from hrm_msgs_py.udp_link import encode_datagram


def test_segment_message_round_trip():
    """A segment becomes a UInt32MultiArray labelled 'rt' with one element per word, and back."""
    segment = rt_segment(StatusWord(3, busy=True), (1, 0xFFFF))
    msg = segment_to_msg(segment)
    assert isinstance(msg, UInt32MultiArray)
    assert msg.layout.dim[0].label == 'rt' and list(msg.data) == list(segment.words)
    assert segment_from_msg(msg) == segment


def test_stamp_label_of_non_ascii_digits_is_no_stamp():
    """A 'sim_ns=' label of digits that are not ASCII ('²' passes str.isdigit() and int() refuses
    it) reads as no stamp (found by fuzzing: ValueError in every lockstep subscription)."""
    msg = segment_to_msg(rt_segment(StatusWord(3)), 5)
    assert segment_stamp_ns(msg) == 5
    for label in ('sim_ns=\u00b2', 'sim_ns=\u0663'):
        msg.layout.dim[-1].label = label
        assert segment_stamp_ns(msg) is None


def test_datagram_message_round_trip():
    """Datagram bytes become a UInt8MultiArray and come back identical."""
    raw = encode_datagram(udp.Stop(5), sender_id=1, sequence=2, stamp_ns=3, key=b'k' * 32)
    msg = datagram_to_msg(raw)
    assert isinstance(msg, UInt8MultiArray) and len(msg.data) == len(raw)
    assert datagram_from_msg(msg) == raw


def test_header_stamp_in_seconds_is_the_float_of_its_nanoseconds():
    """64 s + 850 ms reads as 64_850_000_000 * 1e-9, the float every ns stamp of the rig gives
    (64.85000000000001), not sec + nanosec * 1e-9 (64.85): compared with each other, those two
    decided by arrival order whether the final instant's joint state counted."""
    msg = SimpleNamespace(header=Header())
    msg.header.stamp.sec, msg.header.stamp.nanosec = 64, 850_000_000
    assert header_stamp_s(msg) == 64_850_000_000 * 1e-9 != 64 + 850_000_000 * 1e-9


def test_qos_profiles():
    """QosSpec maps to reliability, durability and depth; topic_qos looks a topic up."""
    profile = qos_profile(QosSpec(depth=3, reliable=False, transient_local=True))
    assert profile.depth == 3
    assert profile.reliability == ReliabilityPolicy.BEST_EFFORT
    assert profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
    assert topic_qos('/hrm/joint_bus/a').reliability == ReliabilityPolicy.RELIABLE
    assert line_to_msg('x').data == 'x'


def test_segment_source_read_from_cdr_bytes():
    """The label read straight from serialized bytes matches the segment's source."""
    from rclpy.serialization import serialize_message

    from hrm_msgs_py.conversions import segment_source_of_cdr, segment_to_msg
    from hrm_msgs_py.mil1553 import StatusWord, bc_segment, rt_segment

    bc = serialize_message(segment_to_msg(bc_segment(joint_bus.joint_telemetry_word(2))))
    rt = serialize_message(segment_to_msg(rt_segment(StatusWord(2))))
    assert segment_source_of_cdr(bc) == 'bc' and segment_source_of_cdr(rt) == 'rt'
    assert segment_source_of_cdr(rt[:10]) is None
    assert segment_source_of_cdr(b'\x01' + rt[1:]) is None
