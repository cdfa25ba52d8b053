"""The end camera as a device: which measured joint states it films, and what it sees then.

Pure Python (no rclpy). Frames are taken on a grid of simulated time (every `frame_period_s`,
from the first joint state at or after each grid instant), so a run gives the same frames
whatever the host's speed; each frame is rendered from that measured state and stamped with it.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from hrm_planner.robot import RobotSpec, default_robot_spec
from hrm_planner.task_view import TaskView
from hrm_vr.camera import CameraModel, CameraRig
from hrm_vr.render import Renderer
from hrm_vr.scene import Primitive, arm_primitives, module_pose, world_primitives

_GRID_EPSILON_S = 1e-9


@dataclass(frozen=True)
class Frame:
    """One rendered frame: the image, its simulated stamp and what it cost (wall seconds)."""

    rgb: np.ndarray
    stamp_s: float
    render_wall_s: float


class EndCamera:
    """Renders the task's world from the measured joint states on a simulated-time grid."""

    def __init__(self, frame_period_s: float, camera: CameraModel | None = None) -> None:
        if not (math.isfinite(frame_period_s) and 0.01 <= frame_period_s <= 1.0):
            raise ValueError(f'frame period {frame_period_s} s: expected 0.01 .. 1 s')
        self.frame_period_s = frame_period_s
        self.camera = camera or CameraModel()
        self.renderer = Renderer(self.camera)
        self.task: TaskView | None = None
        self._robot: RobotSpec = default_robot_spec()
        self._rig = CameraRig(self._robot)
        self._module_pose: np.ndarray | None = None
        self._next_frame_s = -math.inf

    def set_task(self, task: TaskView) -> None:
        """The world of a newly loaded (or started) task."""
        self.task = task
        if task.scenario.robot != self._robot:
            self._robot = task.scenario.robot
            self._rig = CameraRig(self._robot)
        self._module_pose = module_pose(task.scenario, self._rig)

    def due(self, stamp_s: float) -> bool:
        """Whether the joint state stamped `stamp_s` is the next one to film."""
        return stamp_s >= self._next_frame_s - _GRID_EPSILON_S

    def film(self, q_rad: np.ndarray, stamp_s: float) -> Frame:
        """Render what the camera sees at this measured state; the next frame is due at the
        next grid instant after `stamp_s`."""
        started = time.perf_counter()
        rgb, _depth = self.renderer.render(
            self.primitives(q_rad, stamp_s), self._rig.camera_pose(q_rad)
        )
        period = self.frame_period_s
        self._next_frame_s = (math.floor(stamp_s / period + _GRID_EPSILON_S) + 1) * period
        return Frame(rgb, stamp_s, time.perf_counter() - started)

    def primitives(self, q_rad: np.ndarray, stamp_s: float) -> list[Primitive]:
        """The world at this state: the task's (obstacles, module, arm) or the bare arm."""
        if self.task is None:
            return arm_primitives(self._rig, q_rad)
        return world_primitives(
            self.task.scenario, q_rad, self.task.task_time_s(stamp_s), self._rig, self._module_pose
        )
