"""Tests of sim_clock_node: /clock follows the factor, run-time changes, use_sim_time refused."""

import os
import shutil
import subprocess
import sys
import time
from itertools import pairwise

import pytest
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock

from hrm_bringup.sim_clock import SimClockError
from hrm_bringup.sim_clock_node import SimClockNode


@pytest.fixture
def context():
    """A fresh rclpy context, shut down after the test."""
    ctx = Context()
    rclpy.init(context=ctx)
    yield ctx
    rclpy.shutdown(context=ctx)


def _collect(context, overrides, wall_s, change=None):
    """Run a clock node and a listener for wall_s; returns (node, [(wall, sim)])."""
    node = SimClockNode(context=context, parameter_overrides=overrides)
    listener = Node('clock_listener', context=context)
    samples = []
    listener.create_subscription(
        Clock, '/clock', lambda m: samples.append(
            (time.monotonic(), m.clock.sec + m.clock.nanosec * 1e-9)),
        QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT))
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    executor.add_node(listener)
    start = time.monotonic()
    changed = False
    try:
        while time.monotonic() - start < wall_s:
            executor.spin_once(timeout_sec=0.01)
            if change is not None and not changed and time.monotonic() - start > wall_s / 2:
                change(node)
                changed = True
    finally:
        executor.shutdown()
        listener.destroy_node()
        node.destroy_node()
    return node, samples


def test_clock_runs_at_the_real_time_factor(context):
    """Over ~1.5 s wall at factor 10, /clock advances 10 s per wall second."""
    _node, samples = _collect(context, [Parameter('real_time_factor', value=10.0),
                                        Parameter('publish_period_s', value=0.01)], 1.5)
    assert len(samples) > 20
    (w0, s0), (w1, s1) = samples[len(samples) // 4], samples[-1]
    assert (s1 - s0) / (w1 - w0) == pytest.approx(10.0, rel=0.15)
    assert all(b[1] >= a[1] for a, b in pairwise(samples))


def test_factor_change_at_run_time_bends_without_a_jump(context):
    """Setting real_time_factor mid-run changes the slope; no step in the published time."""
    _node, samples = _collect(
        context, [Parameter('real_time_factor', value=2.0),
                  Parameter('publish_period_s', value=0.01)], 2.0,
        change=lambda n: n.set_parameters([Parameter('real_time_factor', value=8.0)]))
    steps = [b[1] - a[1] for a, b in pairwise(samples)]
    walls = [b[0] - a[0] for a, b in pairwise(samples)]
    assert max(s - 8.0 * w for s, w in zip(steps, walls, strict=True)) < 0.1
    (w0, s0), (w1, s1) = samples[-20], samples[-1]
    assert (s1 - s0) / (w1 - w0) == pytest.approx(8.0, rel=0.2)


def test_paused_parameter_freezes_time(context):
    """start_paused: /clock stays at 0."""
    _node, samples = _collect(context, [Parameter('start_paused', value=True),
                                        Parameter('publish_period_s', value=0.01)], 0.5)
    assert samples and {s for _w, s in samples} == {0.0}


def test_use_sim_time_is_refused(context):
    """The clock node is the time source: use_sim_time:=true is a SimClockError."""
    with pytest.raises(SimClockError, match='use_sim_time'):
        SimClockNode(context=context, parameter_overrides=[Parameter('use_sim_time', value=True)])


def test_bad_factor_is_refused_at_run_time(context):
    """A run-time factor of 0 is rejected by the parameter callback (out of range)."""
    node = SimClockNode(context=context)
    try:
        result = node.set_parameters([Parameter('real_time_factor', value=0.0)])[0]
        assert not result.successful
        assert node.clock_core.real_time_factor == 1.0
    finally:
        node.destroy_node()


def test_process_publishes_clock_and_stops_on_sigint():
    """`ros2 run hrm_bringup sim_clock` publishes /clock and exits 0 on Ctrl-C."""
    command = (['ros2', 'run', 'hrm_bringup', 'sim_clock'] if shutil.which('ros2')
               else [sys.executable, '-m', 'hrm_bringup.sim_clock_node'])
    process = subprocess.Popen([*command, '--ros-args', '-p', 'real_time_factor:=5.0'],
                               env=os.environ.copy(), stdout=subprocess.DEVNULL,
                               stderr=subprocess.DEVNULL)
    ctx = Context()
    rclpy.init(context=ctx)
    listener = Node('clock_process_listener', context=ctx)
    got = []
    try:
        listener.create_subscription(Clock, '/clock', got.append, QoSProfile(
            depth=1, reliability=ReliabilityPolicy.BEST_EFFORT))
        executor = SingleThreadedExecutor(context=ctx)
        executor.add_node(listener)
        deadline = time.monotonic() + 30.0
        while len(got) < 5 and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.1)
        assert len(got) >= 5
    finally:
        listener.destroy_node()
        rclpy.shutdown(context=ctx)
        process.send_signal(2)
        try:
            assert process.wait(timeout=15) == 0
        finally:
            if process.poll() is None:
                process.kill()
                process.wait(timeout=10)
