"""Tests of hrm_bringup.bringup: the graph watcher, waiting for nodes, the command line."""

from __future__ import annotations

import sys
import time

import pytest
import rclpy
from rclpy.context import Context
from rclpy.node import Node
from std_msgs.msg import String

from hrm_bringup.bringup import GraphWatcher, build_parser, wait_until_up
from hrm_bringup.process_group import BringupError, ChildSpec, ProcessGroup


def test_watcher_sees_a_node_and_wait_returns():
    """A node in another context becomes visible; wait_until_up returns None once it is."""
    context = Context()
    rclpy.init(context=context)
    node = Node('bringup_test_target', context=context)
    watcher = GraphWatcher('bringup_test_watcher')
    try:
        with ProcessGroup() as group:
            assert wait_until_up(group, watcher, ['/bringup_test_target'], 20.0) is None
        assert '/bringup_test_target' in watcher.visible()
    finally:
        watcher.close()
        node.destroy_node()
        rclpy.try_shutdown(context=context)


def test_a_late_reader_waits_until_it_matched_every_publisher():
    """A subscription made on the watcher after a publisher appeared: wait_until_matched
    returns True once it has matched it (then a message sent gets there); without any
    publisher on the topic it is False after the timeout."""
    context = Context()
    rclpy.init(context=context)
    talker = Node('bringup_test_talker', context=context)
    publisher = talker.create_publisher(String, '/bringup_test_topic', 10)
    watcher = GraphWatcher('bringup_test_watcher3')
    try:
        deadline = time.monotonic() + 20.0
        while watcher.node.count_publishers('/bringup_test_topic') == 0:
            assert time.monotonic() < deadline, 'the watcher never saw the publisher'
            time.sleep(0.02)
        heard: list[str] = []
        late = watcher.node.create_subscription(
            String, '/bringup_test_topic', lambda m: heard.append(m.data), 10
        )
        assert watcher.wait_until_matched([late], 20.0)
        assert late.get_publisher_count() == 1
        publisher.publish(String(data='first'))
        watcher.spin_in_background()
        deadline = time.monotonic() + 10.0
        while not heard and time.monotonic() < deadline:
            time.sleep(0.02)
        assert heard == ['first']
        lonely = watcher.node.create_subscription(String, '/bringup_nobody', lambda m: None, 10)
        assert not watcher.wait_until_matched([lonely], 0.3)
    finally:
        watcher.close()
        talker.destroy_node()
        rclpy.try_shutdown(context=context)


def test_wait_reports_a_dead_child_and_a_timeout():
    """A child that dies before its node appears is returned; a missing node times out by name."""
    watcher = GraphWatcher('bringup_test_watcher2')
    try:
        with ProcessGroup() as group:
            group.start(ChildSpec('short', (sys.executable, '-c', 'raise SystemExit(4)')))
            died = wait_until_up(group, watcher, ['/never_there'], 20.0)
            assert died is not None and died.name == 'short' and died.returncode == 4
            with pytest.raises(BringupError, match='/never_there'):
                wait_until_up(group, watcher, ['/never_there'], 0.3)
    finally:
        watcher.close()


def test_parser_defaults_and_ros_args():
    """Defaults: factor 1, no bag, monitor on, the paper's initial angles."""
    args = build_parser().parse_args([])
    assert args.real_time_factor == 1.0 and args.bag == '' and not args.no_monitor
    assert args.initial_deg[3] == -74.31 and args.scenario is None
    args = build_parser().parse_args(['--real-time-factor', '4', '--no-monitor'])
    assert args.real_time_factor == 4.0 and args.no_monitor
    args = build_parser().parse_args(['--real-time-factor', 'max', '--expect', 'operator_console'])
    assert args.real_time_factor == 0.0 and args.expect == ['operator_console']
    with pytest.raises(SystemExit):
        build_parser().parse_args(['--real-time-factor', 'fast'])
