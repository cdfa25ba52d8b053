"""Tests of end_camera_node in-process: under simulated time it films a joint state that was
sent before it started (the lockstep graph's /joint_states writer is transient local)."""

from __future__ import annotations

import math
import time

import rclpy
from rclpy.context import Context
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import Image, JointState

from hrm_msgs_py.conversions import header_stamp_s, topic_qos
from hrm_msgs_py.node_main import make_executor
from hrm_msgs_py.node_time import tracked_qos
from hrm_msgs_py.topics import CAMERA_IMAGE_TOPIC, JOINT_STATES_TOPIC
from hrm_vr.end_camera_node import EndCameraNode

Q_PAPER_DEG = (0.0, -180.0, -140.0, 40.0, 20.0, 0.0, 90.0)


def test_a_state_sent_before_the_camera_started_is_filmed():
    """The rig's state at t = 0 goes out at bring-up; a camera started after it, with
    use_sim_time, still films it (a volatile reader lost it when it matched late)."""
    context = Context()
    rclpy.init(context=context)
    executor = make_executor(context)
    rig = Node('end_camera_test_rig', context=context)
    nodes = [rig]
    try:
        states = rig.create_publisher(
            JointState, JOINT_STATES_TOPIC, tracked_qos(JOINT_STATES_TOPIC)
        )
        states.publish(JointState(position=[math.radians(v) for v in Q_PAPER_DEG]))
        camera = EndCameraNode(
            context=context, parameter_overrides=[Parameter('use_sim_time', value=True)]
        )
        nodes.append(camera)
        stamps: list[float] = []
        rig.create_subscription(
            Image,
            CAMERA_IMAGE_TOPIC,
            lambda msg: stamps.append(header_stamp_s(msg)),
            topic_qos(CAMERA_IMAGE_TOPIC),
        )
        for node in nodes:
            executor.add_node(node)
        deadline = time.monotonic() + 20.0
        while not stamps and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        assert stamps == [0.0] and camera.frames == 1
    finally:
        executor.shutdown(timeout_sec=5.0)
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown(context=context)
