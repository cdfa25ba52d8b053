"""Tests of hrm_ros2cli.type_lookup: 'pkg/msg/Type' and 'pkg/Type' to generated classes."""

import pytest
from geometry_msgs.msg import PoseStamped
from sensor_msgs.msg import JointState

from hrm_ros2cli.errors import InvalidMessageTypeError
from hrm_ros2cli.type_lookup import full_type_name, get_message_class, split_type_name


@pytest.mark.parametrize('name', ['sensor_msgs/msg/JointState', 'sensor_msgs/JointState'])
def test_long_and_short_forms_resolve(name: str) -> None:
    """Both spellings ros2cli accepts give the same generated class."""
    assert get_message_class(name) is JointState


def test_full_type_name_round_trips() -> None:
    """full_type_name gives back the 'pkg/msg/Type' the graph reports."""
    assert full_type_name(PoseStamped) == 'geometry_msgs/msg/PoseStamped'
    assert get_message_class(full_type_name(PoseStamped)) is PoseStamped


@pytest.mark.parametrize(
    ('name', 'fragment'),
    [
        ('JointState', "expected 'package/msg/Type'"),
        ('sensor_msgs/srv/JointState', "middle part must be 'msg'"),
        ('no_such_pkg/msg/X', "no interface package 'no_such_pkg'"),
        ('std_msgs/msg/Nope', "has no message 'Nope'"),
        ('a//b', "expected 'package/msg/Type'"),
    ],
)
def test_invalid_names_raise_with_reason(name: str, fragment: str) -> None:
    """Every malformed or unknown type name raises InvalidMessageTypeError saying why."""
    with pytest.raises(InvalidMessageTypeError) as raised:
        get_message_class(name)
    assert raised.value.type_name == name
    assert fragment in str(raised.value)


def test_split_type_name_parts() -> None:
    """split_type_name fills in the 'msg' kind for the short form."""
    assert split_type_name('std_msgs/String') == ('std_msgs', 'msg', 'String')
