"""The traditional machine-vision method the paper compares the VR with (Fig. 5): the target
state of a task is estimated from the end camera's image instead of taken from the virtual model.

Pure Python (no rclpy). For each task the notebook loads, the first camera frame stamped after
the load is used: the mark points are detected (OpenCV), the module's pose is solved by PnP and
placed in the world through the camera's pose at the measured state the frame was filmed from,
and the joint state that grasps it is solved by inverse kinematics on the moving joints.
"""

from __future__ import annotations

import time
from collections import OrderedDict

import numpy as np

from hrm_planner.task_view import TargetEstimate, TaskView
from hrm_vr.camera import CameraModel, CameraRig
from hrm_vr.marks import MarkPoseError, detect_marks, solve_module_pose
from hrm_vr.vision_target import module_pose_from_camera, target_state_from_module

STATES_KEPT = 200
"""Measured states kept by stamp (10 s at 20 Hz): a frame finds the state it was filmed from."""
FRAMES_KEPT = 10
"""Camera frames kept by stamp (1 s at 10 Hz): a task message that comes after the first frame
filmed after its load (a datagram repaired late, a busy host) still finds that frame. The
notebook holds simulated time at that frame's instant until it has the estimate, so no later
frame would come to replace it."""
STAMP_KEY_NS = 1_000_000
"""Stamps match to the millisecond (frames carry their joint state's stamp exactly)."""
RESIDUAL_LIMIT_M = 0.005
"""An estimate whose grasp pose the moving joints miss by more than this is refused."""


def _key(stamp_s: float) -> int:
    return round(stamp_s * 1e9 / STAMP_KEY_NS)


class VisionBaseline:
    """Estimates the target state of each loaded task once, from the first frame after it."""

    def __init__(self, camera: CameraModel | None = None) -> None:
        self.camera = camera or CameraModel()
        self.pending: TaskView | None = None
        self._answered: set[int] = set()
        self._rig: CameraRig | None = None
        self._states: OrderedDict[int, np.ndarray] = OrderedDict()
        self._frames: OrderedDict[int, tuple[np.ndarray, float]] = OrderedDict()

    def set_task(self, task: TaskView) -> TargetEstimate | None:
        """A task message: a task not answered yet becomes the pending one (answered at once
        when its frame and that frame's state have come already)."""
        if task.task_id in self._answered:
            return None
        if self._rig is None or self._rig.robot != task.scenario.robot:
            self._rig = CameraRig(task.scenario.robot, self.camera)
        self.pending = task
        return self._try()

    def on_joint_state(self, stamp_s: float, q_rad: np.ndarray) -> TargetEstimate | None:
        """Keep a measured state; it may complete a frame that waited for it."""
        self._states[_key(stamp_s)] = np.array(q_rad, dtype=float)
        while len(self._states) > STATES_KEPT:
            self._states.popitem(last=False)
        return self._try()

    def on_frame(self, rgb: np.ndarray, stamp_s: float) -> TargetEstimate | None:
        """A camera frame (kept): the estimate when it is the pending task's first frame."""
        self._frames[_key(stamp_s)] = (rgb, stamp_s)
        while len(self._frames) > FRAMES_KEPT:
            self._frames.popitem(last=False)
        return self._try()

    def _try(self) -> TargetEstimate | None:
        task = self.pending
        if task is None:
            return None
        after = [f for f in self._frames.values() if f[1] > task.loaded_sim_s + 1e-9]
        frame = min(after, key=lambda f: f[1], default=None)
        if frame is None:
            return None
        rgb, stamp_s = frame
        q_rad = self._states.get(_key(stamp_s))
        if q_rad is None:
            return None  # the state this frame was filmed from has not come yet
        self.pending = None
        self._answered.add(task.task_id)
        return self.estimate(task, rgb, stamp_s, q_rad)

    def estimate(
        self, task: TaskView, rgb: np.ndarray, stamp_s: float, q_rad: np.ndarray
    ) -> TargetEstimate:
        """Marks -> PnP -> module in the world -> IK: the task's target state, or why not."""
        started = time.perf_counter()
        assert self._rig is not None
        scenario = task.scenario

        def refused(reason: str) -> TargetEstimate:
            return TargetEstimate(
                task.task_id, stamp_s, None, reason, time.perf_counter() - started
            )

        detection = detect_marks(rgb, len(scenario.target_object.mark_points_m))
        if not detection.all_found:
            return refused(
                f'the mark points are not all seen in the frame at {stamp_s:.3f} s '
                f'({detection.reason})'
            )
        try:
            T_cam_module = solve_module_pose(
                self.camera, detection.centroids_px, scenario.target_object
            )
        except MarkPoseError as error:
            return refused(f'PnP: {error}')
        T_world_module = module_pose_from_camera(self._rig, q_rad, T_cam_module)
        result = target_state_from_module(self._rig, scenario, T_world_module, q_rad, strict=False)
        if result.position_error_m > RESIDUAL_LIMIT_M:
            return refused(
                f'the moving joints miss the estimated grasp pose by '
                f'{result.position_error_m * 1e3:.1f} mm'
            )
        return TargetEstimate(
            task.task_id,
            stamp_s,
            tuple(float(v) for v in result.q_rad),
            '',
            time.perf_counter() - started,
        )
