"""Tests of link_faults_node: the link_fault_* parameters on a node, run-time changes, wrapping."""

from collections.abc import Iterator

import pytest
import rclpy
from rclpy.exceptions import InvalidParameterValueException
from rclpy.node import Node
from rclpy.parameter import Parameter

from hrm_msgs_py.conversions import datagram_from_msg, datagram_to_msg
from hrm_msgs_py.errors import ConfigError
from hrm_msgs_py.link_faults_node import LinkFaultParameters
from hrm_msgs_py.node_parameters import LINK_FAULT_PARAMETERS
from hrm_msgs_py.topics import UDP_CONSOLE_TO_NOTEBOOK, UDP_INSPECTION_TO_NOTEBOOK

INCOMING = (UDP_CONSOLE_TO_NOTEBOOK, UDP_INSPECTION_TO_NOTEBOOK)


@pytest.fixture
def context() -> Iterator[rclpy.Context]:
    context = rclpy.Context()
    rclpy.init(context=context)
    yield context
    rclpy.try_shutdown(context=context)


def make(context: rclpy.Context, **overrides: object) -> tuple[Node, LinkFaultParameters]:
    """A bare node with the link fault parameters (overrides as at start-up); destroyed when
    they are refused, or it stays in the graph while the test worker lives (another test's
    `ros2 node list` in this domain listed it)."""
    node = Node(
        'link_faults_test',
        context=context,
        parameter_overrides=[Parameter(name, value=value) for name, value in overrides.items()],
    )
    try:
        return node, LinkFaultParameters(node, INCOMING)
    except Exception:
        node.destroy_node()
        raise


def deliver(faults: LinkFaultParameters, topic: str, datagrams: list[bytes]) -> list[bytes]:
    """What a wrapped callback of `topic` receives for these datagrams."""
    got: list[bytes] = []
    callback = faults.wrap(topic, lambda msg: got.append(datagram_from_msg(msg)))
    for data in datagrams:
        callback(datagram_to_msg(data))
    return got


def test_parameters_are_declared_with_ranges_and_off_by_default(context):
    """Every link_fault_* parameter exists with a description, the rates with a 0..1 range
    (reorder 0..0.5); by default nothing is injected on any link."""
    node, faults = make(context)
    try:
        for name in LINK_FAULT_PARAMETERS:
            assert node.describe_parameter(name).description.startswith('fault injection')
        assert (
            node.describe_parameter('link_fault_reorder').floating_point_range[0].to_value == 0.5
        )
        assert not faults.active
        datagrams = [bytes([i]) * 30 for i in range(50)]
        assert deliver(faults, UDP_CONSOLE_TO_NOTEBOOK, datagrams) == datagrams
    finally:
        node.destroy_node()


def test_run_time_change_applies_to_the_selected_link_only(context):
    """Set at run time, duplication hits only the link in link_fault_links; the counts are in
    diagnostics() under `link_faults <topic>`; [''] selects every incoming link again."""
    node, faults = make(context)
    try:
        results = node.set_parameters(
            [
                Parameter('link_fault_duplicate', value=1.0),
                Parameter('link_fault_links', value=[UDP_INSPECTION_TO_NOTEBOOK]),
            ]
        )
        assert all(r.successful for r in results)
        datagrams = [bytes([i]) * 30 for i in range(10)]
        assert deliver(faults, UDP_CONSOLE_TO_NOTEBOOK, datagrams) == datagrams
        doubled = deliver(faults, UDP_INSPECTION_TO_NOTEBOOK, datagrams)
        assert doubled == [d for d in datagrams for _ in range(2)]
        values = faults.diagnostics()
        assert values[f'link_faults {UDP_INSPECTION_TO_NOTEBOOK}'] == (
            'loss 0 duplicate 1 reorder 0 corrupt 0: dropped 0 duplicated 10 reordered 0 '
            'corrupted 0 held 0 of 10'
        )
        untouched = values[f'link_faults {UDP_CONSOLE_TO_NOTEBOOK}']
        assert untouched.endswith('duplicated 0 reordered 0 corrupted 0 held 0 of 10')
        assert node.set_parameters([Parameter('link_fault_links', value=[''])])[0].successful
        assert len(deliver(faults, UDP_CONSOLE_TO_NOTEBOOK, datagrams[:3])) == 6
    finally:
        node.destroy_node()


def test_bad_values_are_refused_and_the_old_config_stays(context):
    """An unknown link or an out-of-range rate is refused with a reason naming it; what was
    set before stays in force."""
    node, faults = make(context, link_fault_loss=1.0)
    try:
        [result] = node.set_parameters(
            [Parameter('link_fault_links', value=['/hrm/udp/notebook_to_console'])]
        )
        assert not result.successful and 'link_fault_links' in result.reason
        assert UDP_INSPECTION_TO_NOTEBOOK in result.reason
        [result] = node.set_parameters([Parameter('link_fault_corrupt', value=1.5)])
        assert not result.successful
        assert deliver(faults, UDP_CONSOLE_TO_NOTEBOOK, [b'x' * 30]) == []
    finally:
        node.destroy_node()


def test_bad_start_up_values_stop_the_node_naming_the_parameter(context):
    """A start-up override naming an unknown link raises ConfigError; a rate out of its range
    is refused by its descriptor."""
    with pytest.raises(ConfigError) as raised:
        make(context, link_fault_links=['/hrm/udp/nowhere'])
    assert raised.value.parameter == 'link_fault_links'
    with pytest.raises(InvalidParameterValueException):
        make(context, link_fault_reorder=0.7)
