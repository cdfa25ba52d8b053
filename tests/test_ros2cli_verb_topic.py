"""Tests of `ros2 topic` (hrm_ros2cli.verb_topic) against talker.py running as another process.

The expected YAML is written out by hand in ros2cli's format.
"""

import importlib.util
import re
import signal
from collections.abc import Iterator
from pathlib import Path

import pytest

_SPEC = importlib.util.spec_from_file_location(
    'ros2cli_harness', Path(__file__).resolve().parent / 'ros2cli_support' / 'harness.py'
)
harness = importlib.util.module_from_spec(_SPEC)
_SPEC.loader.exec_module(harness)

JOINT_STATE_YAML = """header:
  stamp:
    sec: 7
    nanosec: 0
  frame_id: ''
name:
- j1
- j2
position:
- 0.5
- -1.25
velocity: []
effort: []
---
"""

POSE_YAML = """header:
  stamp:
    sec: 12
    nanosec: 345
  frame_id: map
pose:
  position:
    x: 1.5
    y: -2.0
    z: 0.25
  orientation:
    x: 0.0
    y: 0.0
    z: 0.0
    w: 1.0
---
"""


@pytest.fixture(scope='module')
def talker() -> Iterator[object]:
    """One talker.py process for the whole module."""
    process = harness.start_talker()
    yield process
    process.stop()


def _ok(*args: str) -> str:
    result = harness.run_ros2(*args)
    assert result.returncode == 0, result.stderr
    return result.stdout


def test_echo_once_nested_arrays(talker: object) -> None:
    """A JointState prints as ros2cli's YAML document followed by '---'."""
    assert _ok('topic', 'echo', '--once', '/joint_states') == JOINT_STATE_YAML


def test_echo_once_nested_message_with_explicit_type(talker: object) -> None:
    """A PoseStamped (explicit short type) prints its nested fields indented by two spaces."""
    assert _ok('topic', 'echo', '/pose', 'geometry_msgs/PoseStamped', '--once') == POSE_YAML


def test_echo_string(talker: object) -> None:
    """A std_msgs/String prints as 'data: ...'."""
    assert _ok('topic', 'echo', '--once', '/chatter') == 'data: hello world\n---\n'


def test_echo_transient_local_topic(talker: object) -> None:
    """The latched topic is received because echo matches the publisher's durability."""
    assert _ok('topic', 'echo', '--once', '/latched') == 'data: latched once\n---\n'


def test_echo_volatile_override_misses_latched_message(talker: object) -> None:
    """With --qos-durability volatile the message published before start never arrives."""
    assert (
        _ok(
            'topic',
            'echo',
            '/latched',
            'std_msgs/msg/String',
            '--qos-durability',
            'volatile',
            '--qos-reliability',
            'reliable',
            '--timeout',
            '1.0',
        )
        == ''
    )


def test_echo_field_message_and_leaf(talker: object) -> None:
    """--field a.b prints a sub-message as YAML and a leaf value as Python prints it."""
    assert (
        _ok('topic', 'echo', '--once', '/joint_states', '--field', 'header.stamp')
        == 'sec: 7\nnanosec: 0\n---\n'
    )
    assert _ok('topic', 'echo', '--once', '/pose', '--field', 'header.frame_id') == 'map\n---\n'


def test_echo_invalid_field_fails(talker: object) -> None:
    """An unknown --field exits 1 naming the field."""
    result = harness.run_ros2('topic', 'echo', '--once', '/pose', '--field', 'pose.nope')
    assert result.returncode == 1
    assert result.stderr.startswith("Invalid field 'pose.nope':")


def test_echo_no_arr(talker: object) -> None:
    """--no-arr replaces every sequence by ros2cli's placeholder string."""
    assert _ok('topic', 'echo', '--once', '--no-arr', '/joint_states') == (
        "header:\n  stamp:\n    sec: 7\n    nanosec: 0\n  frame_id: ''\n"
        "name: '<sequence type: string, length: 2>'\n"
        "position: '<sequence type: double, length: 2>'\n"
        "velocity: '<sequence type: double, length: 0>'\n"
        "effort: '<sequence type: double, length: 0>'\n---\n"
    )


def test_echo_uint8_array_truncated(talker: object) -> None:
    """A uint8[] prints as integers, cut after --truncate-length with '...'."""
    assert _ok('topic', 'echo', '--once', '-l', '3', '/bytes') == (
        "layout:\n  dim: []\n  data_offset: 0\ndata:\n- 0\n- 1\n- 2\n- '...'\n---\n"
    )


def test_echo_unknown_topic_and_type(talker: object) -> None:
    """No publisher: exit 1 'Could not determine the type'; a bad type names itself."""
    result = harness.run_ros2('topic', 'echo', '--once', '/nobody_publishes')
    assert result.returncode == 1
    assert result.stderr == 'Could not determine the type for the passed topic\n'
    result = harness.run_ros2('topic', 'echo', '--once', '/chatter', 'std_msgs/msg/Nope')
    assert result.returncode == 1 and "'std_msgs/msg/Nope' is invalid" in result.stderr


def test_list_with_types(talker: object) -> None:
    """topic list -t prints every topic sorted, with its type in brackets."""
    assert _ok('topic', 'list', '-t', '--spin-time', '3') == (
        '/bytes [std_msgs/msg/UInt8MultiArray]\n/chatter [std_msgs/msg/String]\n'
        '/cmd [std_msgs/msg/String]\n/joint_states [sensor_msgs/msg/JointState]\n'
        '/latched [std_msgs/msg/String]\n/parameter_events [rcl_interfaces/msg/ParameterEvent]\n'
        '/pose [geometry_msgs/msg/PoseStamped]\n/rosout [rcl_interfaces/msg/Log]\n'
    )


def test_info_and_verbose_info(talker: object) -> None:
    """topic info counts endpoints; -v adds rclpy's endpoint block with node and QoS."""
    assert _ok('topic', 'info', '/chatter') == (
        'Type: std_msgs/msg/String\nPublisher count: 1\nSubscription count: 0\n'
    )
    out = _ok('topic', 'info', '-v', '/latched')
    assert out.startswith(
        'Type: std_msgs/msg/String\n\nPublisher count: 1\n\n'
        'Node name: ros2cli_talker\nNode namespace: /rig\n'
        'Topic type: std_msgs/msg/String\nTopic type hash: RIHS01_'
    )
    assert re.search(
        r'\nEndpoint type: PUBLISHER\nGID: ([0-9a-f]{2}\.){15}[0-9a-f]{2}\n'
        r'QoS profile:\n  Reliability: RELIABLE\n',
        out,
    )
    assert '  Durability: TRANSIENT_LOCAL\n' in out
    assert out.endswith('\n\nSubscription count: 0\n\n')
    result = harness.run_ros2('topic', 'info', '/nobody')
    assert (result.returncode, result.stderr) == (1, "Unknown topic '/nobody'\n")


def test_hz_reports_published_rate(talker: object) -> None:
    """topic hz prints ros2cli's two-line report with the talker's 20 Hz; SIGINT exits 2."""
    process = harness.Background(['ros2', 'topic', 'hz', '/chatter', '--window', '20'])
    try:
        assert process.wait_for_line('\tmin: ', timeout_s=0.0) is False  # nothing before data
        for _ in range(60):
            if any(line.startswith('average rate: ') for line in process.lines):
                break
            process.wait_for_line('never printed', timeout_s=0.25)
        assert any(line.startswith('average rate: ') for line in process.lines), process.lines
        rc, out = process.interrupt(signal.SIGINT)
    finally:
        process.stop()
    reports = re.findall(
        r'average rate: (\d+\.\d{3})\n\tmin: \d+\.\d{3}s max: \d+\.\d{3}s '
        r'std dev: \d+\.\d{5}s window: (\d+)\n',
        out,
    )
    assert reports, out
    rate_hz, window = float(reports[-1][0]), int(reports[-1][1])
    assert 17.0 <= rate_hz <= 23.0
    assert 1 <= window <= 20
    assert rc == 2


def test_pub_once_reaches_another_process(talker: object) -> None:
    """pub --once waits for the subscriber, prints ros2cli's lines, and the talker receives it."""
    out = _ok('topic', 'pub', '--once', '/cmd', 'std_msgs/msg/String', '{data: ping 1}')
    waiting = 'Waiting for at least 1 matching subscription(s)...\n'
    while out.startswith(waiting):  # printed once a second while discovery is still running
        out = out[len(waiting) :]
    assert out == (
        "publisher: beginning loop\npublishing #1: std_msgs.msg.String(data='ping 1')\n\n"
    )
    assert talker.wait_for_line('received: ping 1', timeout_s=5.0)


def test_pub_times(talker: object) -> None:
    """pub -t 3 -r 20 publishes exactly three numbered messages."""
    out = _ok('topic', 'pub', '-t', '3', '-r', '20', '/cmd', 'std_msgs/String', 'data: many')
    assert out.count('publishing #') == 3 and 'publishing #3: ' in out
    assert talker.wait_for_line('received: many', timeout_s=5.0)


@pytest.mark.parametrize(
    ('values', 'message'),
    [
        ('data: [', 'The passed value is not valid YAML: '),
        ('just text', 'The passed value needs to be a dictionary in YAML format'),
        ('bogus: 1', "Failed to populate field 'bogus': "),
    ],
)
def test_pub_bad_values_fail(talker: object, values: str, message: str) -> None:
    """Bad YAML, a non-mapping or an unknown field exit 1 with a clear message."""
    result = harness.run_ros2('topic', 'pub', '--once', '/cmd', 'std_msgs/String', values)
    assert result.returncode == 1
    assert result.stderr.startswith(message)
