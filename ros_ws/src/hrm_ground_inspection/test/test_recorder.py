"""Tests of recorder: a Jazzy MCAP bag of real serialized messages, read back with rosbags."""

import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from mcap.reader import make_reader
from rclpy.serialization import deserialize_message, serialize_message
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore
from sensor_msgs.msg import JointState

from hrm_ground_inspection.conversions import recorded_topic
from hrm_ground_inspection.errors import RecorderError, UnknownRecordTopicError
from hrm_ground_inspection.msg_definitions import type_hash
from hrm_ground_inspection.recorder import (
    BagRecorder,
    mcap_is_complete,
    qos_profiles,
    recover_bag,
)
from hrm_msgs_py.conversions import datagram_to_msg, segment_to_msg
from hrm_msgs_py.mil1553 import CommandWord, bc_segment
from hrm_msgs_py.topics import (
    DIAGNOSTICS_TOPIC,
    GROUND_BUS_TOPIC,
    JOINT_STATES_TOPIC,
    UDP_NOTEBOOK_TO_INSPECTION,
    Bus,
)

HERE = Path(__file__).resolve().parent
TOPICS = (
    GROUND_BUS_TOPIC[Bus.A],
    UDP_NOTEBOOK_TO_INSPECTION,
    JOINT_STATES_TOPIC,
    DIAGNOSTICS_TOPIC,
)


def sample_messages() -> list[tuple[str, object]]:
    """Real messages of four types (nested, arrays, strings), in recording order."""
    out: list[tuple[str, object]] = []
    for i in range(40):
        segment = bc_segment(CommandWord.data_transfer(10, False, 1, 3), (i, 2 * i, 0xFFFF))
        out.append((GROUND_BUS_TOPIC[Bus.A], segment_to_msg(segment)))
        out.append((UDP_NOTEBOOK_TO_INSPECTION, datagram_to_msg(bytes([i, 255, 0, 7]))))
        state = JointState(
            name=['joint1', 'joint2'], position=[0.5 * i, -1.0], velocity=[0.25, float(i)]
        )
        state.header.stamp.sec, state.header.frame_id = i, 'base'
        out.append((JOINT_STATES_TOPIC, state))
        if i % 10 == 0:
            diag = DiagnosticArray(
                status=[
                    DiagnosticStatus(
                        level=DiagnosticStatus.WARN,
                        name=f'n{i}',
                        message='m',
                        values=[KeyValue(key='k', value=str(i))],
                    )
                ]
            )
            out.append((DIAGNOSTICS_TOPIC, diag))
    return out


def write_bag(
    bag_dir: Path, messages: list[tuple[str, object]], chunk_bytes: int = 1024
) -> tuple[BagRecorder, list[bytes]]:
    """Record `messages` stamped 1 ms apart, close the bag; returns the bytes written."""
    recorder = BagRecorder(bag_dir, [recorded_topic(t) for t in TOPICS], chunk_bytes=chunk_bytes)
    written = []
    for index, (topic, msg) in enumerate(messages):
        written.append(serialize_message(msg))
        recorder.write(topic, written[-1], 1_000_000_000 + index * 1_000_000)
    recorder.close()
    return recorder, written


def read_back(bag_dir: Path) -> list[tuple[str, int, bytes]]:
    """(topic, timestamp, raw CDR bytes) of every message, read with rosbags."""
    with AnyReader([bag_dir], default_typestore=get_typestore(Stores.EMPTY)) as reader:
        return [(c.topic, t, raw) for c, t, raw in reader.messages()]


def test_bag_reads_back_with_rosbags_equal_content(tmp_path):
    """rosbags returns every message byte for byte, in order; they deserialize to the input."""
    messages = sample_messages()
    bag = tmp_path / 'bag_a'
    _recorder, written = write_bag(bag, messages)
    got = read_back(bag)
    assert [(t, raw) for (t, _m), raw in zip(messages, written, strict=True)] == [
        (t, raw) for t, _s, raw in got
    ]
    assert [
        deserialize_message(raw, type(m))
        for (_t, m), (_t2, _s, raw) in zip(messages, got, strict=True)
    ] == [m for _t, m in messages]
    assert [s for _t, s, _m in got] == [
        1_000_000_000 + i * 1_000_000 for i in range(len(messages))
    ]


def test_embedded_schemas_define_the_jazzy_types(tmp_path):
    """Types rosbags builds from the bag's schemas alone equal its built-in Jazzy types."""
    bag = tmp_path / 'bag_s'
    write_bag(bag, sample_messages())
    jazzy = get_typestore(Stores.ROS2_JAZZY)
    with AnyReader([bag], default_typestore=get_typestore(Stores.EMPTY)) as reader:
        names = {c.msgtype for c in reader.connections}
        from_bag = reader.typestore.fielddefs
    expected = {
        'std_msgs/msg/UInt32MultiArray',
        'std_msgs/msg/MultiArrayLayout',
        'std_msgs/msg/MultiArrayDimension',
        'std_msgs/msg/UInt8MultiArray',
        'sensor_msgs/msg/JointState',
        'std_msgs/msg/Header',
        'builtin_interfaces/msg/Time',
        'diagnostic_msgs/msg/DiagnosticArray',
        'diagnostic_msgs/msg/DiagnosticStatus',
        'diagnostic_msgs/msg/KeyValue',
    }
    assert names <= expected <= set(from_bag)
    assert {name: from_bag[name] for name in expected} == {
        name: jazzy.fielddefs[name] for name in expected
    }


def test_metadata_has_the_jazzy_fields(tmp_path):
    """metadata.yaml: version 9, mcap, counts per topic, QoS, hashes, files, distro."""
    messages = sample_messages()
    bag = tmp_path / 'bag_b'
    write_bag(bag, messages)
    info = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert info['version'] == 9 and info['storage_identifier'] == 'mcap'
    assert info['ros_distro'] == 'jazzy' and info['compression_format'] == ''
    assert info['relative_file_paths'] == ['bag_b_0.mcap']
    assert info['message_count'] == len(messages) == info['files'][0]['message_count']
    assert info['starting_time']['nanoseconds_since_epoch'] == 1_000_000_000
    assert info['duration']['nanoseconds'] == (len(messages) - 1) * 1_000_000
    counts = {
        e['topic_metadata']['name']: e['message_count'] for e in info['topics_with_message_count']
    }
    assert counts == {t: sum(1 for topic, _m in messages if topic == t) for t in TOPICS}
    entry = info['topics_with_message_count'][2]['topic_metadata']
    assert entry['type'] == 'sensor_msgs/msg/JointState'
    assert entry['type_description_hash'] == type_hash('sensor_msgs/msg/JointState')
    assert entry['offered_qos_profiles'] == qos_profiles(recorded_topic(JOINT_STATES_TOPIC).qos)
    assert (bag / 'metadata.yaml').stat().st_mode & 0o777 == 0o644


def test_mcap_records_follow_the_rosbag2_profile(tmp_path):
    """Profile ros2, schemas ros2msg with dependent types, channels cdr with QoS metadata."""
    bag = tmp_path / 'bag_c'
    recorder, _written = write_bag(bag, sample_messages())
    with open(recorder.mcap_path, 'rb') as handle:
        reader = make_reader(handle)
        header = reader.get_header()
        summary = reader.get_summary()
    assert header.profile == 'ros2'
    schemas = {s.name: s for s in summary.schemas.values()}
    assert {s.encoding for s in schemas.values()} == {'ros2msg'}
    text = schemas['diagnostic_msgs/msg/DiagnosticArray'].data.decode()
    assert 'MSG: diagnostic_msgs/KeyValue' in text and 'MSG: builtin_interfaces/Time' in text
    channels = list(summary.channels.values())
    assert {c.message_encoding for c in channels} == {'cdr'}
    assert all(yaml.safe_load(c.metadata['offered_qos_profiles']) for c in channels)
    assert all(c.metadata['topic_type_hash'].startswith('RIHS01_') for c in channels)
    assert summary.statistics.chunk_count == recorder.stats.chunks > 3


def test_metadata_is_listable_while_recording(tmp_path):
    """metadata.yaml exists from the start and flush() rewrites it with the counts so far."""
    bag = tmp_path / 'bag_d'
    recorder = BagRecorder(bag, [recorded_topic(JOINT_STATES_TOPIC)])
    info = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert info['message_count'] == 0
    for i in range(5):
        recorder.write(JOINT_STATES_TOPIC, serialize_message(JointState()), i)
    recorder.flush()
    info = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert info['message_count'] == 5 and recorder.stats.chunks == 1
    recorder.close()
    assert mcap_is_complete(recorder.mcap_path)


def test_killed_writer_loses_at_most_the_open_chunk(tmp_path):
    """SIGKILL after N messages: recovery yields every message of every complete chunk."""
    bag = tmp_path / 'bag_killed'
    count, chunk = 301, 2048
    process = subprocess.Popen(
        [
            sys.executable,
            str(HERE / 'write_bag_until_killed.py'),
            str(bag),
            str(count),
            str(chunk),
        ],
        env=os.environ.copy(),
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        line = process.stdout.readline()
    finally:
        process.send_signal(signal.SIGKILL)
        process.wait(timeout=20)
    assert line.startswith(f'WROTE {count}')
    open_bytes, chunks_written = int(line.split()[3]), int(line.split()[5])
    assert open_bytes > 0
    assert not mcap_is_complete(bag / 'bag_killed_0.mcap')
    assert yaml.safe_load((bag / 'metadata.yaml').read_text())
    report = recover_bag(bag)
    assert report.recovered and report.chunks == chunks_written
    got = read_back(bag)
    per_chunk = (
        chunk
        // len(
            serialize_message(
                JointState(name=[f'joint{j}' for j in range(1, 8)], position=[0.0] * 7)
            )
        )
        + 1
    )
    assert count - per_chunk <= len(got) < count
    expected = [[float(i * j) for j in range(1, 8)] for i in range(len(got))]
    assert [list(deserialize_message(raw, JointState).position) for _t, _s, raw in got] == expected
    assert [s for _t, s, _m in got] == [i * 1_000_000 for i in range(len(got))]
    info = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert info['message_count'] == len(got)
    assert recover_bag(bag).recovered is False


def test_misuse_is_refused_with_the_reason(tmp_path):
    """Unknown topic, non-empty folder, write after close and a bad chunk size are errors."""
    bag = tmp_path / 'bag_e'
    recorder = BagRecorder(bag, [recorded_topic(JOINT_STATES_TOPIC)])
    with pytest.raises(UnknownRecordTopicError, match='/joint_states'):
        recorder.write('/nope', b'', 0)
    recorder.close()
    with pytest.raises(RecorderError, match='write after close'):
        recorder.write(JOINT_STATES_TOPIC, b'', 0)
    with pytest.raises(RecorderError, match='not empty'):
        BagRecorder(bag, [recorded_topic(JOINT_STATES_TOPIC)])
    with pytest.raises(RecorderError, match='chunk_bytes'):
        BagRecorder(tmp_path / 'bag_f', [recorded_topic(JOINT_STATES_TOPIC)], chunk_bytes=10)
    with pytest.raises(RecorderError, match='no storage file'):
        recover_bag(tmp_path)
