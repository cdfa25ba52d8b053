"""End camera node (`ros2 run hrm_vr end_camera`, node /end_camera): the camera on the arm's end.

Emulates the rig's Point Grey FL2-03S2C (640 x 480, 32 deg field of view) fixed to the tool
frame: it films the task's world (the target module and its mark points, the obstacles, the
arm's own links where they enter the view) from the MEASURED joint states (/joint_states), every
`frame_period_s` of simulated time, and publishes sensor_msgs/Image (rgb8) and CameraInfo
stamped with the state it was rendered from. The world comes from the notebook's latched task
(/hrm/planner/task); before a task it sees the bare arm. /diagnostics carries the frame count and
the render cost. Not a lockstep participant: it only listens, so it never holds simulated time;
it renders every due state in order (a reliable queue of 3 s of frames), so the frames of a run
are the same whatever the host's load.
"""

from __future__ import annotations

import sys

from diagnostic_msgs.msg import DiagnosticArray
from sensor_msgs.msg import CameraInfo, Image, JointState

from hrm_msgs_py.conversions import header_stamp_s, topic_qos
from hrm_msgs_py.diagnostics import (
    END_CAMERA_STATUS,
    OK,
    WARN,
    diagnostic_array,
    diagnostic_status,
    status_name,
)
from hrm_msgs_py.errors import ConfigError
from hrm_msgs_py.node_main import RigNode, run_node
from hrm_msgs_py.node_time import graph_qos
from hrm_msgs_py.ros_parameters import declare
from hrm_msgs_py.topics import (
    CAMERA_IMAGE_TOPIC,
    CAMERA_INFO_TOPIC,
    DIAGNOSTICS_TOPIC,
    JOINT_STATES_TOPIC,
)
from hrm_vr.conversions import camera_info_msg, image_msg, joint_positions, subscribe_task
from hrm_vr.end_camera import EndCamera
from hrm_vr.parameters import END_CAMERA
from hrm_vr.stats import WallCosts

FRAME_ID = 'end_camera'
JOINT_STATE_QUEUE = 100
"""Joint states kept while a frame renders: 5 s at 20 Hz, so a slow moment drops none."""


class EndCameraNode(RigNode):
    """Renders and publishes a frame for each due measured joint state."""

    def __init__(self, node_name: str = 'end_camera', **node_kwargs: object) -> None:
        super().__init__(node_name, **node_kwargs)
        values = declare(self, END_CAMERA)
        period = values['frame_period_s']
        diagnostics_period = values['diagnostics_period_s']
        try:
            self.camera = EndCamera(float(period))
        except ValueError as error:
            raise ConfigError('frame_period_s', period, str(error)) from None
        self._image_pub = self.create_publisher(
            Image, CAMERA_IMAGE_TOPIC, topic_qos(CAMERA_IMAGE_TOPIC)
        )
        self._info_pub = self.create_publisher(
            CameraInfo, CAMERA_INFO_TOPIC, topic_qos(CAMERA_INFO_TOPIC)
        )
        self._diagnostics_pub = self.create_publisher(
            DiagnosticArray, DIAGNOSTICS_TOPIC, topic_qos(DIAGNOSTICS_TOPIC)
        )
        # The writers' QoS: in lockstep it gets the rig's state at t = 0, sent at bring-up,
        # also when it matched the writer later (a paced demo filmed 648 frames from 0.10 s,
        # another 649 from 0.00 s).
        joint_states_qos = graph_qos(
            JOINT_STATES_TOPIC, bool(self.get_parameter('use_sim_time').value)
        )
        joint_states_qos.depth = JOINT_STATE_QUEUE
        self.create_subscription(
            JointState, JOINT_STATES_TOPIC, self._on_joint_state, joint_states_qos
        )
        subscribe_task(self, self.camera.set_task, self._reject)
        self.create_timer(float(diagnostics_period), self._on_diagnostics)
        self.frames = 0
        self.bad_inputs = 0
        self._last_problem = ''
        self._costs = WallCosts()
        self.get_logger().info(
            f'end camera: {self.camera.camera.width_px} x {self.camera.camera.height_px}, '
            f'{self.camera.camera.fov_x_deg:g} deg, a frame every {period:g} s of sim time on '
            f'{CAMERA_IMAGE_TOPIC}'
        )

    def _on_joint_state(self, msg: JointState) -> None:
        stamp_s = header_stamp_s(msg)
        if not self.camera.due(stamp_s):
            return
        try:
            q_rad = joint_positions(msg)
        except ValueError as error:
            self._reject(f'joint state at {stamp_s:.3f} s: {error}')
            return
        frame = self.camera.film(q_rad, stamp_s)
        self._image_pub.publish(image_msg(frame.rgb, msg.header.stamp, FRAME_ID))
        self._info_pub.publish(camera_info_msg(self.camera.camera, msg.header.stamp, FRAME_ID))
        self.frames += 1
        self._costs.add(frame.render_wall_s)

    def _reject(self, problem: str) -> None:
        self.bad_inputs += 1
        self._last_problem = problem
        self.get_logger().warning(problem)

    def _on_diagnostics(self) -> None:
        level = WARN if self._last_problem else OK
        values = {
            **self._costs.take('render_wall'),
            'frames': self.frames,
            'bad_inputs': self.bad_inputs,
            'task_id': self.camera.task.task_id if self.camera.task else 'none',
            'frame_period_s': self.camera.frame_period_s,
        }
        self._diagnostics_pub.publish(
            diagnostic_array(
                self.get_clock().now().to_msg(),
                [
                    diagnostic_status(
                        status_name(self.get_name(), END_CAMERA_STATUS),
                        'end_camera',
                        level,
                        self._last_problem or f'{self.frames} frames',
                        values,
                    )
                ],
            )
        )
        self._last_problem = ''


def main(args: list[str] | None = None) -> int:
    """`ros2 run hrm_vr end_camera [--ros-args ...]`."""
    return run_node('end_camera', EndCameraNode, args, {ConfigError: ('bad configuration', '')})


if __name__ == '__main__':
    sys.exit(main())
