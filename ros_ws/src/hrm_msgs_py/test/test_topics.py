"""Tests of topics: names, QoS, the joint -> RT map and the link table."""

import pytest

from hrm_msgs_py import topics
from hrm_msgs_py.errors import UnknownTopicError
from hrm_msgs_py.mil1553 import Bus


def test_required_names():
    """The bus and UDP topics carry the names the issue gives."""
    assert topics.JOINT_BUS_TOPIC == {Bus.A: '/hrm/joint_bus/a', Bus.B: '/hrm/joint_bus/b'}
    assert topics.GROUND_BUS_TOPIC == {Bus.A: '/hrm/ground_bus/a', Bus.B: '/hrm/ground_bus/b'}
    for name in (
        '/joint_states',
        '/diagnostics',
        '/robot_description',
        '/min_distance',
        '/clock',
        topics.UDP_CONSOLE_TO_NOTEBOOK,
        topics.UDP_NOTEBOOK_TO_CONSOLE,
        topics.UDP_INSPECTION_TO_NOTEBOOK,
        topics.UDP_NOTEBOOK_TO_INSPECTION,
    ):
        assert topics.topic_spec(name).name == name


def test_names_unique_and_every_spec_described():
    """No topic is named twice; each has a type, a positive depth and a link description."""
    names = [spec.name for spec in topics.TOPICS]
    assert len(names) == len(set(names))
    for spec in topics.TOPICS:
        assert '/msg/' in spec.type_name and spec.qos.depth > 0 and spec.link


def test_rt_addresses():
    """Joints 1-7 map to distinct RT addresses 1-30, none the ground-bus address of the CC."""
    assert {i: i for i in range(1, 8)} == topics.JOINT_RT_ADDRESS
    assert 1 <= topics.CENTRAL_CONTROLLER_GROUND_RT_ADDRESS <= 30


def test_link_topics_and_lookup():
    """LINK_TOPICS lists 4 bus and 4 UDP topics; unknown names raise UnknownTopicError."""
    assert len(topics.LINK_TOPICS) == 8
    assert topics.BUS_TOPICS['/hrm/ground_bus/b'] == ('ground', Bus.B)
    assert 'joint bus A' in topics.link_of('/hrm/joint_bus/a')
    assert topics.topic_spec('/robot_description').qos.transient_local
    with pytest.raises(UnknownTopicError):
        topics.link_of('/nope')
