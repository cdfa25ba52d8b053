"""Tests of sim_clock_node: lockstep grants to real participant nodes, pacing, pause, refusals."""

import os
import shutil
import subprocess
import sys
import time

import pytest
import rclpy
from rclpy.context import Context
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.time import Time
from sensor_msgs.msg import JointState

from hrm_bringup.sim_clock_node import SimClockNode
from hrm_msgs_py.errors import ConfigError
from hrm_msgs_py.node_main import make_executor
from hrm_msgs_py.node_time import NodeTime
from hrm_msgs_py.topics import JOINT_STATES_TOPIC


@pytest.fixture
def context():
    """A fresh rclpy context, shut down after the test."""
    ctx = Context()
    rclpy.init(context=ctx)
    yield ctx
    rclpy.shutdown(context=ctx)


class Ticker(Node):
    """A participant with one periodic task that records the instants it ran at."""

    def __init__(self, name: str, period_s: float, phase_s: float = 0.0, **kwargs) -> None:
        super().__init__(
            name, parameter_overrides=[Parameter('use_sim_time', value=True)], **kwargs
        )
        self.node_time = NodeTime(self)
        self.instants_ns: list[int] = []
        self.node_time.every(
            period_s, lambda: self.instants_ns.append(self.node_time.now_ns()), phase_s
        )


def _spin(context, nodes, until, timeout_s: float) -> float:
    """Spin the nodes until until() or the timeout; returns the wall time it took."""
    executor = make_executor(context)
    for node in nodes:
        executor.add_node(node)
    start = time.monotonic()
    try:
        while not until() and time.monotonic() - start < timeout_s:
            executor.spin_once(timeout_sec=0.01)
    finally:
        executor.shutdown()
    return time.monotonic() - start


def _clock(context, **parameters) -> SimClockNode:
    overrides = [Parameter('start_settle_s', value=0.0)]
    overrides += [Parameter(k, value=v) for k, v in parameters.items()]
    return SimClockNode(context=context, parameter_overrides=overrides)


def test_unpaced_lockstep_grants_every_due_instant_exactly(context):
    """Two participants with 50 ms and 30 ms (+10 ms phase) tasks each run at exactly their
    instants, in order, and time jumps straight from one due instant to the next."""
    clock = _clock(context, real_time_factor=0.0, expected_participants=['ticker_a', 'ticker_b'])
    a = Ticker('ticker_a', 0.05, context=context)
    b = Ticker('ticker_b', 0.03, 0.01, context=context)
    try:
        _spin(context, [clock, a, b], lambda: len(a.instants_ns) >= 21, 30.0)
        assert a.instants_ns[:21] == [k * 50_000_000 for k in range(21)]
        assert b.instants_ns[:30] == [10_000_000 + k * 30_000_000 for k in range(30)]
        granted = sorted(set(a.instants_ns[:21]) | {t for t in b.instants_ns if t <= 1e9})
        assert clock.core.grants >= len(granted)
        assert clock.core.dropped == []
    finally:
        for node in (a, b, clock):
            node.destroy_node()


def test_paced_lockstep_follows_the_factor(context):
    """Factor 5: from the first grant on, simulated time never runs ahead of 5 x the wall time
    (1.05 s simulated takes at least 0.21 s; a loaded host may make it take longer, never
    shorter). Measured from the clock's own first grant: a pause of this test's thread between
    two spins lets the pacer catch up (within its max_lag_s), which a window measured from the
    second spin would wrongly call too fast."""
    clock = _clock(context, real_time_factor=5.0, expected_participants=['ticker_p'])
    ticker = Ticker('ticker_p', 0.05, context=context)
    try:
        _spin(context, [clock, ticker], lambda: len(ticker.instants_ns) >= 22, 30.0)
        assert ticker.instants_ns[21] - ticker.instants_ns[1] == 1_000_000_000
        assert clock.core.granted_ns >= 1_050_000_000
        assert 0.0 < clock.achieved_real_time_factor() <= 5.0 + 1e-9
    finally:
        ticker.destroy_node()
        clock.destroy_node()


def test_paused_parameter_freezes_time_and_expected_participants_hold_the_start(context):
    clock = _clock(context, real_time_factor=0.0, expected_participants=['ticker_q', 'absent'])
    ticker = Ticker('ticker_q', 0.05, context=context)
    try:
        _spin(context, [clock, ticker], lambda: False, 1.0)
        assert ticker.instants_ns == []  # 'absent' never joined: time has not started
        assert 'absent' in clock.core.expected
    finally:
        ticker.destroy_node()
        clock.destroy_node()
    clock = _clock(
        context, real_time_factor=0.0, start_paused=True, expected_participants=['ticker_r']
    )
    ticker = Ticker('ticker_r', 0.05, context=context)
    try:
        _spin(context, [clock, ticker], lambda: False, 1.0)
        assert ticker.instants_ns == []
        clock.set_parameters([Parameter('paused', value=False)])
        _spin(context, [clock, ticker], lambda: len(ticker.instants_ns) >= 3, 10.0)
        assert ticker.instants_ns[:3] == [0, 50_000_000, 100_000_000]
    finally:
        ticker.destroy_node()
        clock.destroy_node()


def test_a_participant_admitted_before_the_start_waits_for_the_first_instant(context):
    """Admitted before the start, a participant is not past its joining instant until the
    first instant, which the clock grants only once every expected participant is admitted:
    what the first one sends from then on cannot reach one that is not (which drops it)."""
    clock = _clock(context, real_time_factor=0.0, expected_participants=['early', 'late'])
    early = Ticker('early', 0.05, context=context)
    nodes = [clock, early]
    try:
        _spin(context, nodes, lambda: early.node_time.admitted, 10.0)
        _spin(context, nodes, lambda: False, 0.5)
        assert early.node_time.admitted and not early.node_time.past_joining_instant()
        assert early.instants_ns == [] and 'late' not in clock.core.roster()
        late = Ticker('late', 0.05, context=context)
        nodes.append(late)
        _spin(context, nodes, early.node_time.past_joining_instant, 10.0)
        assert early.node_time.past_joining_instant() and early.instants_ns[:1] == [0]
        assert late.node_time.admitted and 'late' in clock.core.roster()
    finally:
        for node in reversed(nodes):
            node.destroy_node()


def test_message_stamped_before_the_receivers_instant_is_counted_not_waited_for(context):
    """A participant that publishes outside an instant (a command from another thread while the
    clock ran on) stamps an instant its receiver has passed: the receiver handles and counts it
    at its own instant, so the clock goes on instead of waiting for it forever."""
    clock = _clock(context, real_time_factor=0.0, expected_participants=['sender', 'receiver'])
    sender = Ticker('sender', 0.05, context=context)
    receiver = Ticker('receiver', 0.05, context=context)
    publisher = sender.node_time.publisher(JointState, JOINT_STATES_TOPIC)
    received: list[JointState] = []
    receiver.node_time.subscription(JointState, JOINT_STATES_TOPIC, received.append)
    nodes = [clock, sender, receiver]
    try:
        _spin(context, nodes, lambda: len(receiver.instants_ns) >= 10, 30.0)
        stale = JointState()
        stale.header.stamp = Time(nanoseconds=100_000_000).to_msg()
        publisher.publish(stale)  # between spins: outside any instant
        _spin(context, nodes, lambda: len(receiver.instants_ns) >= 30, 30.0)
        assert len(received) == 1 and receiver.node_time.late_messages == 1
        assert receiver.instants_ns[:30] == [k * 50_000_000 for k in range(30)]
        assert clock.core.dropped == []
    finally:
        for node in (sender, receiver, clock):
            node.destroy_node()


def test_use_sim_time_is_refused(context):
    """The clock node is the time source: use_sim_time:=true is a ConfigError."""
    with pytest.raises(ConfigError, match='use_sim_time'):
        SimClockNode(context=context, parameter_overrides=[Parameter('use_sim_time', value=True)])


def test_bad_factor_is_refused_at_run_time(context):
    """A negative run-time factor is rejected by the parameter callback; nothing changes."""
    node = SimClockNode(context=context)
    try:
        result = node.set_parameters([Parameter('real_time_factor', value=-2.0)])[0]
        assert not result.successful
        assert node.pacer.real_time_factor == 1.0
    finally:
        node.destroy_node()


def test_process_grants_a_participant_and_stops_on_sigint(context):
    """`ros2 run hrm_bringup sim_clock` grants instants to a participant and exits 0 on
    Ctrl-C."""
    command = (
        ['ros2', 'run', 'hrm_bringup', 'sim_clock']
        if shutil.which('ros2')
        else [sys.executable, '-m', 'hrm_bringup.sim_clock_node']
    )
    process = subprocess.Popen(
        [*command, '--ros-args', '-p', 'real_time_factor:=0.0'],
        env=os.environ.copy(),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    ticker = Ticker('ticker_process', 0.05, context=context)
    try:
        _spin(context, [ticker], lambda: len(ticker.instants_ns) >= 5, 30.0)
        assert ticker.instants_ns[:5] == [k * 50_000_000 for k in range(5)]
    finally:
        ticker.destroy_node()
        process.send_signal(2)
        try:
            assert process.wait(timeout=15) == 0
        finally:
            if process.poll() is None:
                process.kill()
                process.wait(timeout=10)
