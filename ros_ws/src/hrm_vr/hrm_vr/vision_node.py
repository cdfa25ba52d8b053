"""Vision baseline node (`ros2 run hrm_vr vision_target`, node /vision_target): the traditional
machine-vision station of the paper's Fig. 5 comparison.

For each task the notebook loads (/hrm/planner/task) it takes the first end-camera frame after
the load (/hrm/camera/image_raw; the last second of frames is kept, so a task message that comes
after that frame still finds it), detects the mark points, solves PnP for the module's pose,
places it through the camera's pose at the measured state of that frame (/joint_states) and
solves the target state by IK; the answer (or why there is none) goes to /hrm/vision/target.
The notebook plans from it when started with `target_source:=vision`.
"""

from __future__ import annotations

import sys

from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import Image, JointState
from std_msgs.msg import String

from hrm_msgs_py.conversions import header_stamp_s, topic_qos
from hrm_msgs_py.node_main import RigNode, run_node
from hrm_msgs_py.topics import (
    CAMERA_IMAGE_TOPIC,
    JOINT_STATES_TOPIC,
    VISION_TARGET_TOPIC,
)
from hrm_planner.task_view import TargetEstimate, TaskView
from hrm_vr.conversions import joint_positions, rgb_from_msg, subscribe_task
from hrm_vr.vision_baseline import VisionBaseline


class VisionTargetNode(RigNode):
    """Answers each loaded task with a target estimate from the camera."""

    def __init__(self, node_name: str = 'vision_target', **node_kwargs: object) -> None:
        super().__init__(node_name, **node_kwargs)
        self.baseline = VisionBaseline()
        self._pub = self.create_publisher(
            String, VISION_TARGET_TOPIC, topic_qos(VISION_TARGET_TOPIC)
        )
        # The task first: a task and a frame both waiting are taken in that order.
        subscribe_task(self, self._on_task, self.get_logger().warning)
        self.create_subscription(
            Image, CAMERA_IMAGE_TOPIC, self._on_image, topic_qos(CAMERA_IMAGE_TOPIC)
        )
        self.create_subscription(
            JointState,
            JOINT_STATES_TOPIC,
            self._on_joint_state,
            QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE),
        )

    def _on_task(self, task: TaskView) -> None:
        self._answer(self.baseline.set_task(task))

    def _on_image(self, msg: Image) -> None:
        try:
            rgb = rgb_from_msg(msg)
        except ValueError as error:
            self.get_logger().warning(f'bad camera image: {error}')
            return
        self._answer(self.baseline.on_frame(rgb, header_stamp_s(msg)))

    def _on_joint_state(self, msg: JointState) -> None:
        try:
            q_rad = joint_positions(msg)
        except ValueError as error:
            self.get_logger().warning(f'joint state: {error}')
            return
        self._answer(self.baseline.on_joint_state(header_stamp_s(msg), q_rad))

    def _answer(self, estimate: TargetEstimate | None) -> None:
        if estimate is None:
            return
        self._pub.publish(String(data=estimate.to_json()))
        if estimate.q_target_rad is None:
            self.get_logger().warning(f'task {estimate.task_id}: no estimate: {estimate.reason}')
        else:
            self.get_logger().info(
                f'task {estimate.task_id}: target estimated from the frame at '
                f'{estimate.frame_stamp_s:.3f} s in {estimate.compute_wall_s * 1e3:.1f} ms'
            )


def main(args: list[str] | None = None) -> int:
    """`ros2 run hrm_vr vision_target [--ros-args ...]`."""
    return run_node('vision_target', VisionTargetNode, args)


if __name__ == '__main__':
    sys.exit(main())
