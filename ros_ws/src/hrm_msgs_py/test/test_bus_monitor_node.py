"""Tests of bus_monitor_node: the monitor process decodes segments published by another process."""

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from std_msgs.msg import String

from hrm_msgs_py.conversions import topic_qos
from hrm_msgs_py.topics import BUS_MONITOR_TOPIC, DIAGNOSTICS_TOPIC

HERE = Path(__file__).resolve().parent
MONITOR_ARGS = ['--ros-args', '-p', 'response_timeout_s:=0.3', '-p', 'diagnostics_period_s:=0.2']


def _monitor_command() -> list[str]:
    """`ros2 run hrm_msgs_py bus_monitor` when a ros2 command exists, else the module."""
    if shutil.which('ros2'):
        return ['ros2', 'run', 'hrm_msgs_py', 'bus_monitor', *MONITOR_ARGS]
    return [sys.executable, '-m', 'hrm_msgs_py.bus_monitor_node', *MONITOR_ARGS]


def _stop(process: subprocess.Popen) -> str:
    """SIGINT, then kill if needed; returns its stdout."""
    if process.poll() is None:
        process.send_signal(signal.SIGINT)
        try:
            process.wait(timeout=10)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait(timeout=10)
    return process.stdout.read() if process.stdout else ''


def test_monitor_decodes_segments_from_another_process():
    """Printed and republished lines decode another process's traffic; /diagnostics counts it."""
    env = os.environ.copy()
    monitor = subprocess.Popen(
        _monitor_command(), env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    publisher = None
    rclpy.init()
    node = Node('bus_monitor_test_listener')
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    lines: list[str] = []
    diagnostics: list[DiagnosticArray] = []
    try:
        node.create_subscription(
            String, BUS_MONITOR_TOPIC, lambda m: lines.append(m.data), topic_qos(BUS_MONITOR_TOPIC)
        )
        node.create_subscription(
            DiagnosticArray, DIAGNOSTICS_TOPIC, diagnostics.append, topic_qos(DIAGNOSTICS_TOPIC)
        )
        deadline = time.monotonic() + 30.0
        while node.count_publishers(BUS_MONITOR_TOPIC) < 1 and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        publisher = subprocess.Popen(
            [sys.executable, str(HERE / 'publish_bus_segments.py')], env=env
        )
        while len(lines) < 4 and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        seen_at = time.monotonic()
        while time.monotonic() < seen_at + 0.5:
            executor.spin_once(timeout_sec=0.05)
        assert publisher.wait(timeout=20) == 0
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
        if publisher is not None and publisher.poll() is None:
            publisher.kill()
            publisher.wait(timeout=10)
        printed = _stop(monitor)
    assert monitor.returncode == 0, monitor.stderr.read()
    assert len(lines) == 4, lines
    # The two buses are two topics: DDS keeps the order within each, not across them.
    command = [
        line
        for line in lines
        if 'BC->RT RT03 R SA01 WC5 | status RT03 ok | '
        'JointCommand(mode=TRACK position_rad=0.500000 velocity_rad_s=-0.250000)' in line
    ]
    assert len(command) == 1 and command[0].startswith('[joint A] t='), lines
    assert sum('RT->BC RT04 T SA02 WC6 | NO RESPONSE' in line for line in lines) == 1
    assert (
        sum('[ground B]' in line and 'ERROR in RT segment: ParityError' in line for line in lines)
        == 1
    )
    assert (
        sum(
            'RT->BC RT10 T SA03 WC30 | status RT10 ok | GroundJointState(frame_counter=7 '
            'applied_sequence=2' in line
            for line in lines
        )
        == 1
    )
    assert sorted(printed.splitlines()) == sorted(lines)
    final = {
        status.hardware_id: {kv.key: kv.value for kv in status.values}
        for status in diagnostics[-1].status
    }
    assert final['/hrm/joint_bus/a']['transfers'] == '2'
    assert final['/hrm/joint_bus/a']['no_responses'] == '1'
    assert final['/hrm/ground_bus/b']['error:ParityError'] == '1'
    assert final['/hrm/ground_bus/b']['transfers'] == '1'


def test_bad_parameter_stops_the_node_naming_it():
    """A response timeout outside its range stops the monitor with a message naming it."""
    command = _monitor_command()
    command[command.index('response_timeout_s:=0.3')] = 'response_timeout_s:=50.0'
    result = subprocess.run(
        command, env=os.environ.copy(), capture_output=True, text=True, timeout=60
    )
    assert result.returncode != 0
    assert 'response_timeout_s' in result.stderr
