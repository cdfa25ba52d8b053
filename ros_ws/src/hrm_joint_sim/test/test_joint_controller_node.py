"""Process-level tests: `ros2 run hrm_joint_sim joint_controller` answers on the bus."""

import os
import shutil
import signal
import subprocess
import sys
import time

import rclpy
from rclpy.context import Context
from rclpy.node import Node
from std_msgs.msg import UInt32MultiArray

from hrm_joint_sim.joint_controller_node import joint_index_at_start
from hrm_msgs_py.conversions import segment_from_msg, segment_to_msg, topic_qos
from hrm_msgs_py.mil1553 import Bus, StatusWord, bc_segment, decode_rt_segment
from hrm_msgs_py.protocol.joint_bus import JointTelemetry, joint_telemetry_word
from hrm_msgs_py.topics import JOINT_BUS_TOPIC


def _command(*ros_args: str) -> list[str]:
    """`ros2 run hrm_joint_sim joint_controller ...` (the module when no ros2 is on PATH)."""
    if shutil.which('ros2'):
        return ['ros2', 'run', 'hrm_joint_sim', 'joint_controller', '--ros-args', *ros_args]
    return [sys.executable, '-m', 'hrm_joint_sim.joint_controller_node', '--ros-args', *ros_args]


def _stop(process: subprocess.Popen) -> None:
    if process.poll() is None:
        process.send_signal(signal.SIGINT)
        try:
            process.wait(timeout=10)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait(timeout=10)


def test_joint_controller_process_answers_its_polls_on_bus_b_only_for_its_address():
    """RT 3 answers a telemetry poll on bus B with its initial angle; a poll of RT 4 is silent."""
    process = subprocess.Popen(
        _command('-p', 'joint_index:=3', '-p', 'initial_position_rad:=0.5'),
        env=os.environ.copy(),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    context = Context()
    rclpy.init(context=context)
    node = Node('joint_controller_probe', context=context)
    topic = JOINT_BUS_TOPIC[Bus.B]
    answers = []
    try:
        pub = node.create_publisher(UInt32MultiArray, topic, topic_qos(topic))
        node.create_subscription(
            UInt32MultiArray,
            topic,
            lambda m: answers.append(segment_from_msg(m)),
            topic_qos(topic),
        )
        executor = rclpy.executors.SingleThreadedExecutor(context=context)
        executor.add_node(node)
        deadline = time.monotonic() + 30.0
        while (
            time.monotonic() < deadline
            and min(node.count_subscribers(topic), node.count_publishers(topic)) < 2
        ):
            executor.spin_once(timeout_sec=0.1)
        # The process may match the probe's reader a little after the probe matched its
        # reader: poll both addresses until an answer comes back, then listen a while longer.
        polls_of_rt3 = 0
        while time.monotonic() < deadline and not [a for a in answers if a.source == 'rt']:
            pub.publish(segment_to_msg(bc_segment(joint_telemetry_word(4))))
            pub.publish(segment_to_msg(bc_segment(joint_telemetry_word(3))))
            polls_of_rt3 += 1
            end = time.monotonic() + 0.5
            while time.monotonic() < end and not [a for a in answers if a.source == 'rt']:
                executor.spin_once(timeout_sec=0.05)
        end = time.monotonic() + 1.0
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.1)
        rt_answers = [a for a in answers if a.source == 'rt']
        assert 1 <= len(rt_answers) <= polls_of_rt3
        assert {decode_rt_segment(a, 6, 3).status for a in rt_answers} == {StatusWord(3)}
        content = decode_rt_segment(rt_answers[0], 6, 3)
        assert abs(JointTelemetry.from_words(content.data).position_rad - 0.5) <= 2.0**-20
    finally:
        node.destroy_node()
        rclpy.shutdown(context=context)
        _stop(process)


def test_bad_joint_index_stops_the_process_naming_the_parameter():
    """joint_index:=9 exits with status 2 and a message naming joint_index."""
    result = subprocess.run(
        _command('-p', 'joint_index:=9'),
        env=os.environ.copy(),
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert result.returncode == 2
    assert 'joint_index' in result.stderr


def _index_at_start(*ros_args: str) -> int:
    """joint_index_at_start for these ROS arguments, checked against what a real rclpy node
    started with them reads (an independent reader: rcl's)."""
    argv = ['joint_controller', '--ros-args', *ros_args]
    index = joint_index_at_start(argv)
    context = Context()
    rclpy.init(context=context, args=argv)
    try:
        node = Node(
            'joint_controller',
            context=context,
            start_parameter_services=False,
            enable_rosout=False,
        )
        override = node._parameter_overrides.get('joint_index')
        node.destroy_node()
    finally:
        rclpy.shutdown(context=context)
    assert index == (1 if override is None else override.value)
    return index


def test_joint_index_is_read_from_the_start_up_parameters(tmp_path):
    """-p / --param joint_index:=N or a params file picks the node name, as rcl reads them: the
    last of them wins, nothing after `--` counts; absent means joint 1."""
    assert _index_at_start('-p', 'joint_index:=5') == 5
    assert _index_at_start('--param', 'joint_index:=2') == 2
    params = tmp_path / 'joint.yaml'
    params.write_text('/**:\n  ros__parameters:\n    joint_index: 6\n')
    assert _index_at_start('--params-file', str(params)) == 6
    named = tmp_path / 'named.yaml'
    named.write_text(
        'joint_controller:\n  ros__parameters:\n    joint_index: 4\n'
        'other_node:\n  ros__parameters:\n    joint_index: 7\n'
    )
    assert _index_at_start('--params-file', str(named)) == 4
    assert _index_at_start('-p', 'joint_index:=3', '--params-file', str(params)) == 6
    assert _index_at_start('--params-file', str(params), '-p', 'joint_index:=3') == 3
    assert _index_at_start('-p', 'joint_index:=3', '-p', 'joint_index:=7') == 7
    assert _index_at_start('-p', 'joint_index:=3', '--', '-p', 'joint_index:=5') == 3
    assert _index_at_start('-p', 'initial_position_rad:=0.5') == 1
    assert _index_at_start() == 1
