"""Tests of hrm_ros2cli.message_yaml: the YAML/CSV ros2cli prints and set_message_fields."""

import math
import subprocess
import sys

import pytest
import yaml
from builtin_interfaces.msg import Time
from geometry_msgs.msg import PoseStamped, PoseWithCovariance
from hypothesis import given, settings
from hypothesis import strategies as st
from sensor_msgs.msg import JointState
from std_msgs.msg import Header, String, UInt8MultiArray

from hrm_ros2cli.errors import FieldError
from hrm_ros2cli.message_yaml import (
    message_to_csv,
    message_to_ordereddict,
    message_to_yaml,
    set_message_fields,
)

_FINITE = st.floats(allow_nan=False, allow_infinity=False, width=64)
_NAMES = st.lists(st.text(alphabet='abcxyz_019', min_size=1, max_size=6), max_size=4)


def test_module_does_not_import_rclpy() -> None:
    """The conversion core stays pure: importing it loads no rclpy."""
    code = (
        'import sys, hrm_ros2cli.message_yaml, hrm_ros2cli.type_lookup, '
        'hrm_ros2cli.rate_stats, hrm_ros2cli.verb_run; '
        "assert 'rclpy' not in sys.modules, 'rclpy imported'"
    )
    subprocess.run([sys.executable, '-c', code], check=True)


def test_joint_state_yaml_is_ros2cli_block_style() -> None:
    """Nested fields indent by two spaces, sequences are '- item' lines, empty ones '[]'."""
    msg = JointState(name=['j1', 'j2'], position=[0.5, -1.25])
    msg.header.stamp = Time(sec=7, nanosec=0)
    assert message_to_yaml(msg) == (
        "header:\n  stamp:\n    sec: 7\n    nanosec: 0\n  frame_id: ''\n"
        'name:\n- j1\n- j2\nposition:\n- 0.5\n- -1.25\nvelocity: []\neffort: []\n'
    )


def test_no_arr_placeholders_for_sequences_and_fixed_arrays() -> None:
    """--no-arr shows '<sequence type: T, length: N>' and '<array type: T[N]>'."""
    assert (
        message_to_ordereddict(JointState(name=['a']), no_arr=True)['name']
        == '<sequence type: string, length: 1>'
    )
    covariance = message_to_ordereddict(PoseWithCovariance(), no_arr=True)['covariance']
    assert covariance == '<array type: double[36]>'
    assert "covariance: '<array type: double[36]>'" in message_to_yaml(
        PoseWithCovariance(), no_arr=True
    )


def test_truncation_of_arrays_and_strings() -> None:
    """Sequences and strings longer than truncate_length end in '...'; no_str hides strings."""
    assert message_to_ordereddict(UInt8MultiArray(data=list(range(5))), truncate_length=2)[
        'data'
    ] == [0, 1, '...']
    assert message_to_ordereddict(String(data='abcdef'), truncate_length=3) == {'data': 'abc...'}
    assert message_to_ordereddict(String(data='abcdef'), no_str=True) == {
        'data': '<string length: <6>>'
    }


def test_fixed_numpy_array_values_become_python_floats() -> None:
    """A float64[36] (numpy) converts to a list of plain floats, exactly."""
    msg = PoseWithCovariance()
    msg.covariance[3] = 0.125
    values = message_to_ordereddict(msg)['covariance']
    assert type(values) is list and all(type(v) is float for v in values)
    assert values[3] == 0.125 and sum(values) == 0.125


def test_csv_lists_every_leaf() -> None:
    """--csv prints every leaf field comma-separated in .msg order."""
    msg = JointState(name=['j1'], position=[0.5])
    msg.header.frame_id = 'base'
    assert message_to_csv(msg) == '0,0,base,j1,0.5,,'


@settings(max_examples=60, deadline=None, derandomize=True)
@given(
    names=_NAMES,
    positions=st.lists(_FINITE, max_size=5),
    sec=st.integers(0, 2**31 - 1),
    nanosec=st.integers(0, 999_999_999),
    frame=st.text(max_size=8),
)
def test_yaml_round_trip_joint_state(
    names: list[str], positions: list[float], sec: int, nanosec: int, frame: str
) -> None:
    """set_message_fields(safe_load(message_to_yaml(m))) rebuilds m exactly."""
    msg = JointState(name=names, position=positions)
    msg.header.stamp = Time(sec=sec, nanosec=nanosec)
    msg.header.frame_id = frame
    rebuilt = JointState()
    set_message_fields(rebuilt, yaml.safe_load(message_to_yaml(msg)))
    assert rebuilt == msg


@settings(max_examples=60, deadline=None, derandomize=True)
@given(xyz=st.tuples(_FINITE, _FINITE, _FINITE), w=_FINITE)
def test_yaml_round_trip_nested_pose(xyz: tuple[float, float, float], w: float) -> None:
    """Nested messages round-trip through YAML with every float bit-exact."""
    msg = PoseStamped()
    msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = xyz
    msg.pose.orientation.w = w
    rebuilt = PoseStamped()
    set_message_fields(rebuilt, yaml.safe_load(message_to_yaml(msg)))
    assert rebuilt == msg
    assert math.copysign(1.0, rebuilt.pose.orientation.w) == math.copysign(1.0, w)


def test_header_auto_and_time_now_return_setters() -> None:
    """'auto' for a Header and 'now' for a Time are left to returned stamp setters."""
    msg = PoseStamped()
    setters = set_message_fields(msg, {'header': 'auto'}, expand_header_auto=True)
    assert len(setters) == 1
    setters[0](Time(sec=3, nanosec=4))
    assert msg.header.stamp == Time(sec=3, nanosec=4)
    header = Header()
    setters = set_message_fields(header, {'stamp': 'now'}, expand_time_now=True)
    setters[0](Time(sec=9))
    assert header.stamp.sec == 9


@pytest.mark.parametrize(
    ('values', 'path'),
    [
        ({'header': {'bogus': 1}}, 'header.bogus'),
        ({'position': ['abc']}, 'position'),
        ({'header': 5}, 'header'),
        ({'name': 5}, 'name'),
        ({'header': {'stamp': {'sec': 'x'}}}, 'header.stamp.sec'),
    ],
)
def test_bad_values_name_the_field(values: dict, path: str) -> None:
    """A value that cannot populate a field raises FieldError naming its dotted path."""
    with pytest.raises(FieldError) as raised:
        set_message_fields(JointState(), values)
    assert raised.value.field_path == path
