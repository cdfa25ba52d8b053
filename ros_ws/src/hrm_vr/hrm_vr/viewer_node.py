"""Live 3-D viewer node (`ros2 run hrm_vr vr_viewer`, node /vr_viewer): the rig in a browser.

Serves a meshcat page on http://127.0.0.1:PORT/static/ (loopback only; see hrm_vr.viewer) and
keeps it live: the arm from the MEASURED joint states (/joint_states) through the FK of the
task's robot (the default robot before a task), the task's target module and obstacles from the
notebook's latched task (/hrm/planner/task), obstacles and closest points from the notebook's
markers while they arrive (/hrm/planner/markers), and the planned tool path
(/hrm/planner/tool_path, latched). Messages only update the scene's state; a steady-clock timer
sends what changed at most `update_rate_hz` times per wall second, so an unpaced run (thousands
of joint states a second) does not flood the browser, and nothing waits for /clock. Not a
lockstep participant: it only listens, so it never holds simulated time.
"""

from __future__ import annotations

import sys

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Path
from rclpy.clock import Clock, ClockType
from sensor_msgs.msg import JointState
from visualization_msgs.msg import MarkerArray

from hrm_msgs_py.conversions import header_stamp_s, topic_qos
from hrm_msgs_py.diagnostics import (
    ERROR,
    LIVE_VIEWER_STATUS,
    OK,
    WARN,
    diagnostic_array,
    diagnostic_status,
    status_name,
)
from hrm_msgs_py.errors import ConfigError
from hrm_msgs_py.node_main import RigNode, reject_unknown_parameters, run_node
from hrm_msgs_py.ros_parameters import declare
from hrm_msgs_py.topics import (
    DIAGNOSTICS_TOPIC,
    JOINT_STATES_TOPIC,
    PLANNER_MARKERS_TOPIC,
    PLANNER_TOOL_PATH_TOPIC,
)
from hrm_vr.conversions import joint_positions, subscribe_task
from hrm_vr.parameters import VR_VIEWER
from hrm_vr.viewer import LiveScene, LiveViewer, ViewerError

DIAGNOSTICS_PERIOD_S = 1.0


class VrViewerNode(RigNode):
    """Feeds the topics into a LiveScene and flushes it on a wall-clock timer."""

    def __init__(self, node_name: str = 'vr_viewer', **node_kwargs: object) -> None:
        super().__init__(node_name, **node_kwargs)
        values = declare(self, VR_VIEWER)
        port = values['port']
        rate_hz = values['update_rate_hz']
        self.update_rate_hz = float(rate_hz)
        self.bad_inputs = 0
        self.viewer_errors = 0
        self._last_problem = ''
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_subscription(
            JointState, JOINT_STATES_TOPIC, self._on_joint_state, topic_qos(JOINT_STATES_TOPIC)
        )
        subscribe_task(self, lambda view: self.scene.set_task(view), self._reject)
        self.create_subscription(
            MarkerArray,
            PLANNER_MARKERS_TOPIC,
            lambda msg: self.scene.set_markers(msg.markers),
            topic_qos(PLANNER_MARKERS_TOPIC),
        )
        self.create_subscription(
            Path, PLANNER_TOOL_PATH_TOPIC, self._on_tool_path, topic_qos(PLANNER_TOOL_PATH_TOPIC)
        )
        self._diagnostics_pub = self.create_publisher(
            DiagnosticArray, DIAGNOSTICS_TOPIC, topic_qos(DIAGNOSTICS_TOPIC)
        )
        self.create_timer(1.0 / self.update_rate_hz, self._on_update, clock=steady)
        self.create_timer(DIAGNOSTICS_PERIOD_S, self._on_diagnostics, clock=steady)
        reject_unknown_parameters(self)  # before the server starts and its URL is printed
        try:  # last: nothing after it can fail and leave the server running
            self.viewer = LiveViewer(port=int(port))
        except ViewerError as error:
            raise ConfigError('port', port, f'a port the viewer can serve on ({error})') from None
        self.scene = LiveScene(self.viewer)
        line = f'vr_viewer: open {self.viewer.url}'
        print(line, flush=True)
        self.get_logger().info(line)

    @property
    def url(self) -> str:
        """The page to open (http://127.0.0.1:PORT/static/)."""
        return self.viewer.url

    def _on_joint_state(self, msg: JointState) -> None:
        try:
            q_rad = joint_positions(msg)
        except ValueError as error:
            self._reject(f'joint state: {error}')
            return
        self.scene.set_joint_state(q_rad, header_stamp_s(msg))

    def _on_tool_path(self, msg: Path) -> None:
        self.scene.set_tool_path(
            np.array(
                [(p.pose.position.x, p.pose.position.y, p.pose.position.z) for p in msg.poses]
            )
        )

    def _on_update(self) -> None:
        try:
            self.scene.flush()
        except ViewerError as error:
            self.viewer_errors += 1
            self._last_problem = str(error)
            self.get_logger().error(str(error), throttle_duration_sec=5.0)

    def _reject(self, problem: str) -> None:
        self.bad_inputs += 1
        self._last_problem = problem
        self.get_logger().warning(problem, throttle_duration_sec=5.0)

    def _on_diagnostics(self) -> None:
        alive = self.viewer.alive
        if not alive:
            self._last_problem = 'the meshcat server exited'
        level = OK if not self._last_problem else (WARN if alive else ERROR)
        task = self.scene.task
        values = {
            'url': self.viewer.url,
            'frames': self.scene.frames,
            'commands': self.viewer.commands,
            'bad_inputs': self.bad_inputs,
            'viewer_errors': self.viewer_errors,
            'task_id': task.task_id if task is not None else 'none',
            'update_rate_hz': self.update_rate_hz,
        }
        self._diagnostics_pub.publish(
            diagnostic_array(
                self.get_clock().now().to_msg(),
                [
                    diagnostic_status(
                        status_name(self.get_name(), LIVE_VIEWER_STATUS),
                        'vr_viewer',
                        level,
                        self._last_problem or f'serving {self.viewer.url}',
                        values,
                    )
                ],
            )
        )
        self._last_problem = ''

    def destroy_node(self) -> None:
        """Stop the meshcat server with the node (no process left behind)."""
        if hasattr(self, 'viewer'):
            self.viewer.close()
        super().destroy_node()


def main(args: list[str] | None = None) -> int:
    """`ros2 run hrm_vr vr_viewer [--ros-args -p port:=7000 -p update_rate_hz:=20.0]`."""
    return run_node('vr_viewer', VrViewerNode, args, {ConfigError: ('bad configuration', '')})


if __name__ == '__main__':
    sys.exit(main())
