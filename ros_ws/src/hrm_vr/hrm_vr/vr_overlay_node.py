"""VR overlay node (`ros2 run hrm_vr vr_overlay`, node /vr_overlay): the notebook's VR view.

For each end-camera image (/hrm/camera/image_raw) it draws the virtual model at the task's
target state in wireframe, with the virtual mark points (crosses) over the seen ones (circles),
and publishes it on /hrm/vr/overlay with the camera image's stamp. The largest distance between
a seen and a virtual mark point goes to /hrm/vr/mark_pixel_error (std_msgs/Float64, px) whenever
every mark is seen; /diagnostics says how many are seen and why not all (out of view, cut by
the image border, occluded). The task (target state, world) comes from /hrm/planner/task.
"""

from __future__ import annotations

import sys

from diagnostic_msgs.msg import DiagnosticArray
from sensor_msgs.msg import Image
from std_msgs.msg import Float64

from hrm_msgs_py.conversions import header_stamp_s, topic_qos
from hrm_msgs_py.diagnostics import (
    OK,
    VR_OVERLAY_STATUS,
    WARN,
    diagnostic_array,
    diagnostic_status,
    status_name,
)
from hrm_msgs_py.node_main import RigNode, run_node
from hrm_msgs_py.ros_parameters import declare
from hrm_msgs_py.topics import (
    CAMERA_IMAGE_TOPIC,
    DIAGNOSTICS_TOPIC,
    VR_MARK_ERROR_TOPIC,
    VR_OVERLAY_TOPIC,
)
from hrm_vr.conversions import image_msg, rgb_from_msg, subscribe_task
from hrm_vr.parameters import VR_OVERLAY
from hrm_vr.stats import WallCosts
from hrm_vr.vr_overlay import OverlayFrame, VirtualModel


class VrOverlayNode(RigNode):
    """Composes and publishes one overlay per camera image."""

    def __init__(self, node_name: str = 'vr_overlay', **node_kwargs: object) -> None:
        super().__init__(node_name, **node_kwargs)
        diagnostics_period = declare(self, VR_OVERLAY)['diagnostics_period_s']
        self.model = VirtualModel()
        self._overlay_pub = self.create_publisher(
            Image, VR_OVERLAY_TOPIC, topic_qos(VR_OVERLAY_TOPIC)
        )
        self._error_pub = self.create_publisher(
            Float64, VR_MARK_ERROR_TOPIC, topic_qos(VR_MARK_ERROR_TOPIC)
        )
        self._diagnostics_pub = self.create_publisher(
            DiagnosticArray, DIAGNOSTICS_TOPIC, topic_qos(DIAGNOSTICS_TOPIC)
        )
        self.create_subscription(
            Image, CAMERA_IMAGE_TOPIC, self._on_image, topic_qos(CAMERA_IMAGE_TOPIC)
        )
        subscribe_task(self, self.model.set_task, self._reject)
        self.create_timer(float(diagnostics_period), self._on_diagnostics)
        self.overlays = 0
        self.bad_inputs = 0
        self._problem = ''
        self._last: OverlayFrame | None = None
        self._costs = WallCosts()

    def _on_image(self, msg: Image) -> None:
        try:
            rgb = rgb_from_msg(msg)
        except ValueError as error:
            self._reject(f'bad camera image: {error}')
            return
        stamp_s = header_stamp_s(msg)
        frame = self.model.compose(rgb, stamp_s)
        self._overlay_pub.publish(image_msg(frame.rgb, msg.header.stamp, msg.header.frame_id))
        if frame.error_px is not None:
            self._error_pub.publish(Float64(data=float(frame.error_px)))
        self.overlays += 1
        self._last = frame
        self._costs.add(frame.compose_wall_s)

    def _reject(self, problem: str) -> None:
        self.bad_inputs += 1
        self._problem = problem
        self.get_logger().warning(problem)

    def _on_diagnostics(self) -> None:
        last = self._last
        values: dict[str, object] = {
            **self._costs.take('compose_wall'),
            'overlays': self.overlays,
            'bad_inputs': self.bad_inputs,
            'marks_seen': f'{last.marks_seen}/{last.marks_total}' if last else 'n/a',
            'mark_pixel_error_px': (
                f'{last.error_px:.3f}' if last and last.error_px is not None else 'n/a'
            ),
        }
        if self._problem:
            level, message = WARN, self._problem
        elif last is None:
            level, message = OK, 'no camera image yet'
        else:
            level = OK
            message = (
                f'mark error {last.error_px:.2f} px'
                if last.error_px is not None
                else f'marks seen {last.marks_seen}/{last.marks_total}: {last.reason}'
            )
        self._diagnostics_pub.publish(
            diagnostic_array(
                self.get_clock().now().to_msg(),
                [
                    diagnostic_status(
                        status_name(self.get_name(), VR_OVERLAY_STATUS),
                        'notebook_vr',
                        level,
                        message,
                        values,
                    )
                ],
            )
        )
        self._problem = ''


def main(args: list[str] | None = None) -> int:
    """`ros2 run hrm_vr vr_overlay [--ros-args ...]`."""
    return run_node('vr_overlay', VrOverlayNode, args)


if __name__ == '__main__':
    sys.exit(main())
