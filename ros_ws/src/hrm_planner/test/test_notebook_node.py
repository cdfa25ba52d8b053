"""Tests of hrm_planner.notebook_node: the node composed with the operator console node and an
ideal rig on the UDP link (joints integrate the commanded velocity), on one executor."""

from __future__ import annotations

import os
import secrets
import threading
import time
from pathlib import Path

import numpy as np
import pytest
import rclpy
import yaml
from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Path as PathMsg
from rclpy.context import Context
from rclpy.executors import MultiThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from std_msgs.msg import Float64, String, UInt8MultiArray
from trajectory_msgs.msg import JointTrajectory
from visualization_msgs.msg import MarkerArray

from hrm_console.console_node import OperatorConsoleNode
from hrm_msgs_py.conversions import datagram_from_msg, datagram_to_msg, topic_qos
from hrm_msgs_py.protocol.states import RigState, TaskState
from hrm_msgs_py.protocol.udp import Ack, JointCommandSet, JointTelemetrySet, Start
from hrm_msgs_py.topics import (
    DIAGNOSTICS_TOPIC,
    MIN_DISTANCE_TOPIC,
    PLANNER_MARKERS_TOPIC,
    PLANNER_TOOL_PATH_TOPIC,
    PLANNER_TRAJECTORY_TOPIC,
    ROBOT_DESCRIPTION_TOPIC,
    UDP_CONSOLE_TO_NOTEBOOK,
    UDP_INSPECTION_TO_NOTEBOOK,
    UDP_NOTEBOOK_TO_CONSOLE,
    UDP_NOTEBOOK_TO_INSPECTION,
)
from hrm_msgs_py.udp_link import DatagramWriter, decode_datagram, split_task_text
from hrm_planner.notebook_node import PLANNER_NICENESS, NotebookPlannerNode

SCENARIO = {
    'name': 'node_test',
    'max_joint_speed_deg_s': 20.0,
    'locked_joints_deg': {1: 0.0, 2: -180.0, 6: 0.0, 7: 90.0},
    'q_initial_deg': [0, -180, -136.93, -74.31, 24.57, 0, 90],
    'q_target_deg': [0, -180, -130.0, -40.0, 30.0, 0, 90],
    'obstacles': [{'shape': 'sphere', 'radius_m': 0.1, 'position_m': [3.0, 3.0, 3.0]}],
}
PERIOD_S = 0.05


class IdealRig(Node):
    """The ground inspection's UDP side with ideal joints: integrates the commanded velocity
    and reports the joints every control period."""

    def __init__(self, context: Context) -> None:
        super().__init__('ideal_rig', context=context)
        self.q_rad = np.radians(SCENARIO['q_initial_deg'])
        self.velocity = np.zeros(7)
        self.commands = 0
        self._writer = DatagramWriter()
        self._pub = self.create_publisher(
            UInt8MultiArray, UDP_INSPECTION_TO_NOTEBOOK, topic_qos(UDP_INSPECTION_TO_NOTEBOOK)
        )
        self.create_subscription(
            UInt8MultiArray,
            UDP_NOTEBOOK_TO_INSPECTION,
            self._on_command,
            topic_qos(UDP_NOTEBOOK_TO_INSPECTION),
        )
        self.create_timer(PERIOD_S, self._on_tick)

    def _on_command(self, msg: UInt8MultiArray) -> None:
        payload = decode_datagram(datagram_from_msg(msg), verify_tag=False).payload
        if isinstance(payload, JointCommandSet):
            self.velocity = np.array(payload.velocities_rad_s)
            self.commands += 1

    def _on_tick(self) -> None:
        self.q_rad = self.q_rad + self.velocity * PERIOD_S
        now_s = self.get_clock().now().nanoseconds * 1e-9
        payload = JointTelemetrySet(
            now_s, tuple(self.q_rad), tuple(self.velocity), (0,) * 7, RigState.RUN
        )
        self._pub.publish(datagram_to_msg(self._writer.encode(payload, round(now_s * 1e9))))


def _wait(predicate, timeout_s: float, what: str) -> None:
    deadline = time.monotonic() + timeout_s
    while not predicate():
        if time.monotonic() > deadline:
            raise AssertionError(f'timed out waiting for {what}')
        time.sleep(0.02)


@pytest.fixture
def key_file(tmp_path: Path) -> Path:
    path = tmp_path / 'operator.key'
    path.write_text(secrets.token_hex(32) + '\n')
    path.chmod(0o600)
    return path


def test_node_runs_a_task_and_publishes_its_views(key_file: Path):
    """Through the UDP topics the task loads, runs closed loop to SUCCEEDED; /robot_description
    is latched, the tool path and trajectory are published on load, /min_distance, markers and
    /diagnostics while running (the notebook's and the console's with their link counts)."""
    context = Context()
    rclpy.init(context=context)
    executor = MultiThreadedExecutor(num_threads=3, context=context)
    nodes: list[Node] = []
    got: dict[str, list] = {
        name: []
        for name in ('description', 'path', 'trajectory', 'distance', 'markers', 'diagnostics')
    }
    stop = threading.Event()

    def spin() -> None:  # stops between waits, so shutdown never pulls a wait set away
        while not stop.is_set():
            executor.spin_once(timeout_sec=0.05)

    spinner = threading.Thread(target=spin, daemon=True)
    try:
        notebook = NotebookPlannerNode(
            context=context, parameter_overrides=[Parameter('key_file', value=str(key_file))]
        )
        console = OperatorConsoleNode(bytes.fromhex(key_file.read_text()), context=context)
        rig = IdealRig(context)
        viewer = Node('viewer', context=context)
        for topic, kind, name in (
            (ROBOT_DESCRIPTION_TOPIC, String, 'description'),
            (PLANNER_TOOL_PATH_TOPIC, PathMsg, 'path'),
            (PLANNER_TRAJECTORY_TOPIC, JointTrajectory, 'trajectory'),
            (MIN_DISTANCE_TOPIC, Float64, 'distance'),
            (PLANNER_MARKERS_TOPIC, MarkerArray, 'markers'),
            (DIAGNOSTICS_TOPIC, DiagnosticArray, 'diagnostics'),
        ):
            viewer.create_subscription(kind, topic, got[name].append, topic_qos(topic))
        nodes += [notebook, console, rig, viewer]
        for node in nodes:
            executor.add_node(node)
        spinner.start()
        _wait(lambda: got['description'], 20.0, 'the latched /robot_description')
        assert '<robot name="hrm_7dof">' in got['description'][0].data
        _wait(console.link_ready, 20.0, 'the console link')
        _wait(lambda: notebook.session.telemetry is not None, 20.0, 'telemetry')
        for chunk in split_task_text(9, yaml.safe_dump(SCENARIO)):
            sequence = console.send(chunk)
            _wait(lambda s=sequence: s in console.replies, 10.0, 'ACK')
        _wait(lambda: notebook.session.state is TaskState.READY, 60.0, 'READY')
        _wait(lambda: got['path'] and got['trajectory'], 10.0, 'the planned path')
        sequence = console.send(Start(9))
        _wait(lambda: sequence in console.replies, 10.0, 'ACK of START')
        assert isinstance(console.replies[sequence], Ack)
        _wait(lambda: notebook.session.state is not TaskState.RUNNING, 60.0, 'the end')
        assert notebook.session.state is TaskState.SUCCEEDED, notebook.session.fault
        assert console.status is not None
        # Wall-clock waits (no lockstep here) long enough for a host loaded by other graphs.
        _wait(lambda: console.status.state is TaskState.SUCCEEDED, 30.0, 'the final STATUS')
        _wait(
            lambda: any(
                s.values and any(kv.key == 'state' and kv.value == 'SUCCEEDED' for kv in s.values)
                for d in got['diagnostics']
                for s in d.status
            ),
            30.0,
            'diagnostics',
        )
    finally:
        stop.set()
        if spinner.is_alive():
            spinner.join(timeout=30.0)
        executor.shutdown(timeout_sec=5.0)
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown(context=context)
    assert rig.commands > 10 and len(got['trajectory'][0].points) == 200
    link_keys = {s.name: {kv.key for kv in s.values} for d in got['diagnostics'] for s in d.status}
    assert {
        f'link_faults {UDP_CONSOLE_TO_NOTEBOOK}',
        f'link_faults {UDP_INSPECTION_TO_NOTEBOOK}',
        'duplicate_telemetry',
    } <= link_keys['notebook_planner: task session']
    assert {f'link_faults {UDP_NOTEBOOK_TO_CONSOLE}', 'duplicate_replies'} <= link_keys[
        'operator_console: UDP link from notebook'
    ]
    assert got['distance'] and all(2.0 < d.data < 10.0 for d in got['distance'])
    assert got['markers'] and any(m.ns == 'obstacles' for m in got['markers'][-1].markers)
    goal = notebook.session.planner.goal_tool_m
    tool = notebook.session.planner.kinematics.tool_position_at(rig.q_rad)
    assert np.linalg.norm(tool - goal) < 0.01


def test_planning_worker_runs_at_lower_cpu_priority(key_file: Path):
    """The planning worker's nice value is the node's plus PLANNER_NICENESS: planning has no
    deadline, the rig's bus frames do."""
    context = Context()
    rclpy.init(context=context)
    try:
        notebook = NotebookPlannerNode(
            context=context, parameter_overrides=[Parameter('key_file', value=str(key_file))]
        )
        try:
            worker_nice = notebook._pool.submit(os.nice, 0).result(timeout=60)
            assert worker_nice == min(os.nice(0) + PLANNER_NICENESS, 19)
        finally:
            notebook.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)
