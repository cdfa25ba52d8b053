"""Tests of msg_definitions: ros2msg text with dependent types, parsed like rosbags parses it."""

import json
from pathlib import Path

import pytest
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from hrm_ground_inspection.errors import MessageDefinitionError
from hrm_ground_inspection.msg_definitions import (
    SEPARATOR,
    field_dependencies,
    message_definition,
    msg_path,
    split_type_name,
    type_hash,
)
from hrm_msgs_py.topics import TOPICS


@pytest.mark.parametrize('type_name', sorted({spec.type_name for spec in TOPICS}))
def test_definition_of_every_topic_type_matches_the_jazzy_types(type_name):
    """Each topics.py type's text parses to the same field definitions as rosbags' Jazzy store."""
    types = get_types_from_msg(message_definition(type_name), type_name)
    jazzy = get_typestore(Stores.ROS2_JAZZY)
    assert type_name in types
    for name, (_consts, fields) in types.items():
        assert fields == list(jazzy.fielddefs[name][1]), name


def test_dependencies_are_listed_once_depth_first():
    """DiagnosticArray: Header, Time, DiagnosticStatus, KeyValue, each block once."""
    text = message_definition('diagnostic_msgs/msg/DiagnosticArray')
    headers = [block.splitlines()[0] for block in text.split(SEPARATOR + '\n')[1:]]
    assert headers == [
        'MSG: std_msgs/Header',
        'MSG: builtin_interfaces/Time',
        'MSG: diagnostic_msgs/DiagnosticStatus',
        'MSG: diagnostic_msgs/KeyValue',
    ]
    assert text.startswith(msg_path('diagnostic_msgs/msg/DiagnosticArray').read_text().rstrip())


def test_field_parser_handles_arrays_bounds_constants_and_relative_names():
    """Arrays, bounded strings, constants and same-package names resolve to pkg/Type."""
    text = (
        'uint8 FOO=1  # const\nstring<=5[3] names\nMultiArrayLayout layout\n'
        'geometry_msgs/Point[] pts\n# only a comment\nint32[<=4] xs\nLayout2 again\n'
        'MultiArrayLayout layout2\n'
    )
    assert field_dependencies('std_msgs', text) == [
        'std_msgs/MultiArrayLayout',
        'geometry_msgs/Point',
        'std_msgs/Layout2',
    ]


def test_type_hash_comes_from_the_generated_json():
    """The hash is the RIHS01 string of the type's .json."""
    path = msg_path('sensor_msgs/msg/JointState').with_suffix('.json')
    expected = json.loads(Path(path).read_text())['type_hashes'][0]['hash_string']
    assert type_hash('sensor_msgs/msg/JointState') == expected
    assert expected.startswith('RIHS01_')


def test_unknown_types_are_errors_naming_them():
    """Bad names, unknown packages and unknown types raise MessageDefinitionError."""
    assert split_type_name('std_msgs/msg/String') == ('std_msgs', 'String')
    for bad in ('String', 'no_such_pkg/msg/X', 'std_msgs/msg/NoSuchType'):
        with pytest.raises(MessageDefinitionError, match=bad.split('/')[-1]):
            message_definition(bad)
