"""Canonical CDR (padding zeroed, content unchanged) and the message-by-message bag comparison."""

import array

from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import MultiArrayDimension, UInt8MultiArray, UInt32MultiArray

from hrm_ground_inspection.bag_compare import compare_streams, main, topic_streams
from hrm_ground_inspection.cdr_canonical import canonical_cdr
from hrm_ground_inspection.recorder import BagRecorder, RecordedTopic
from hrm_msgs_py.topics import JOINT_STATES_TOPIC, topic_spec

JOINT_STATE = 'sensor_msgs/msg/JointState'
BUS = 'std_msgs/msg/UInt32MultiArray'


def _joint_state(q: float) -> JointState:
    msg = JointState()
    msg.header.stamp.sec, msg.header.frame_id = 3, 'a'
    msg.name = ['j1', 'joint22']
    msg.position, msg.velocity = [q, 2.0], [0.5, 0.25]
    return msg


def _dirty(raw: bytes, padding_offsets: list[int]) -> bytes:
    data = bytearray(raw)
    for offset in padding_offsets:
        data[offset] = 0xAB
    return bytes(data)


def test_canonical_cdr_zeroes_exactly_the_padding():
    """JointState: frame_id 'a\\0' is followed by 2 padding bytes and the name strings by more;
    whatever they held, the canonical bytes are the same and decode to the same message."""
    raw = serialize_message(_joint_state(1.0))
    # header: sec(4) nanosec(4) frame_id len(4) 'a\0' -> bytes 18, 19 are padding
    dirty = _dirty(raw, [4 + 14, 4 + 15])
    assert dirty != raw
    assert canonical_cdr(JOINT_STATE, dirty) == canonical_cdr(JOINT_STATE, raw)
    assert deserialize_message(canonical_cdr(JOINT_STATE, dirty), JointState) == _joint_state(1.0)
    bus = UInt32MultiArray()
    bus.layout.dim = [
        MultiArrayDimension(label='bc', size=2, stride=2),
        MultiArrayDimension(label='sim_ns=50', size=0, stride=0),
    ]
    bus.data = array.array('I', [1, 2])
    raw_bus = serialize_message(bus)
    assert deserialize_message(canonical_cdr(BUS, raw_bus), UInt32MultiArray) == bus
    datagram = UInt8MultiArray()
    datagram.data = array.array('B', b'HRMG\x01')
    canonical = canonical_cdr('std_msgs/msg/UInt8MultiArray', serialize_message(datagram))
    assert deserialize_message(canonical, UInt8MultiArray) == datagram


def test_canonical_cdr_leaves_unknown_types_and_garbage_alone():
    assert canonical_cdr('std_msgs/msg/String', b'\x00\x01\x00\x00abc') == b'\x00\x01\x00\x00abc'
    assert canonical_cdr(JOINT_STATE, b'\x00\x01\x00\x00\x01') == b'\x00\x01\x00\x00\x01'


def _bag(path, messages):
    spec = topic_spec(JOINT_STATES_TOPIC)
    recorder = BagRecorder(path, [RecordedTopic(spec.name, spec.type_name, spec.qos)], 1024, {})
    for stamp_ns, msg in messages:
        # as the recorder node stores them: canonical (padding zeroed, else it is garbage)
        recorder.write(
            JOINT_STATES_TOPIC, canonical_cdr(JOINT_STATE, serialize_message(msg)), stamp_ns
        )
    recorder.close()
    return path


def test_identical_bags_compare_equal_and_each_difference_is_named(tmp_path, capsys):
    same = [(50, _joint_state(0.0)), (100, _joint_state(0.1))]
    a = _bag(tmp_path / 'a', same)
    b = _bag(tmp_path / 'b', same)
    assert compare_streams(topic_streams(a), topic_streams(b)) == []
    assert main([str(a), str(b)]) == 0 and capsys.readouterr().out.endswith('identical\n')
    stamp = _bag(tmp_path / 'c', [(50, _joint_state(0.0)), (101, _joint_state(0.1))])
    payload = _bag(tmp_path / 'd', [(50, _joint_state(0.0)), (100, _joint_state(0.2))])
    shorter = _bag(tmp_path / 'e', same[:1])
    details = [
        compare_streams(topic_streams(a), topic_streams(x))[0].detail
        for x in (stamp, payload, shorter)
    ]
    assert details[0] == 'message 1: stamp 100 ns vs 101 ns'
    assert details[1].startswith('message 1: payload differs at byte')
    assert details[2] == '2 vs 1 messages'
    assert main([str(a), str(payload)]) == 1
    assert main([str(a), str(tmp_path / 'missing')]) == 2
