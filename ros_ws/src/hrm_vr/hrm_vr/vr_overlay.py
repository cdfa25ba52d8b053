"""The VR overlay of the paper's Fig. 1: the virtual model at the target state, in wireframe,
over the end camera's image, and how far the seen mark points are from the virtual ones.

Pure Python (no rclpy). The virtual model is the world as the camera would see it from the
target state (the scenario's q_target): where the target module and its mark points must sit in
the image for the arm to grab it. The seen mark points are detected in the camera image (the
same detector as the vision baseline, hrm_vr.marks); the error is the largest distance between
a seen mark and its virtual one, in pixels, and is defined only when every mark is seen.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import cv2
import numpy as np

from hrm_planner.task_view import TaskView
from hrm_vr.camera import CameraModel, CameraRig
from hrm_vr.marks import detect_marks
from hrm_vr.overlay import draw_overlay, mark_pixel_error_px, wireframe_segments
from hrm_vr.scene import mark_points_world, module_pose, world_primitives


@dataclass(frozen=True)
class OverlayFrame:
    """One composed overlay: the image, the mark error (None unless every mark is seen), how
    many marks were seen, why not all (''), and the wall cost."""

    rgb: np.ndarray
    error_px: float | None
    marks_seen: int
    marks_total: int
    reason: str
    compose_wall_s: float


class VirtualModel:
    """Composes overlays for the loaded task."""

    def __init__(self, camera: CameraModel | None = None) -> None:
        self.camera = camera or CameraModel()
        self.task: TaskView | None = None
        self._rig: CameraRig | None = None
        self._target_pose: np.ndarray | None = None
        self._module_pose: np.ndarray | None = None
        self._virtual_marks_px: np.ndarray | None = None

    def set_task(self, task: TaskView) -> None:
        """The target state (and its camera pose and mark pixels) of a newly loaded task."""
        scenario = task.scenario
        if self._rig is None or self.task is None or self.task.scenario.robot != scenario.robot:
            self._rig = CameraRig(scenario.robot)
        self.task = task
        self._target_pose = self._rig.camera_pose(scenario.q_target_rad)
        self._module_pose = module_pose(scenario, self._rig)
        pixels, _depth = self.camera.world_to_pixels(
            self._target_pose, mark_points_world(scenario, T_world_module=self._module_pose)
        )
        self._virtual_marks_px = pixels

    @property
    def virtual_marks_px(self) -> np.ndarray | None:
        """Where the mark points are in the image at the target state, (K, 2); None: no task."""
        return self._virtual_marks_px

    def compose(self, rgb: np.ndarray, stamp_s: float) -> OverlayFrame:
        """The overlay of one camera image (the input is not modified)."""
        started = time.perf_counter()
        detection = detect_marks(rgb)
        if self.task is None:
            return OverlayFrame(
                rgb.copy(), None, 0, 0, 'no task loaded', time.perf_counter() - started
            )
        assert self._rig is not None and self._target_pose is not None
        assert self._virtual_marks_px is not None
        scenario = self.task.scenario
        virtual = world_primitives(
            scenario,
            scenario.q_target_rad,
            self.task.task_time_s(stamp_s),
            self._rig,
            self._module_pose,
        )
        segments = wireframe_segments(virtual, self.camera, self._target_pose)
        found = np.asarray(detection.found, dtype=bool)
        seen_px = detection.centroids_px[found]
        out = draw_overlay(rgb, segments, self._virtual_marks_px, seen_px)
        total = len(found)
        error = (
            mark_pixel_error_px(detection.centroids_px, self._virtual_marks_px)
            if found.all()
            else None
        )
        caption = (
            f'mark error {error:.2f} px'
            if error is not None
            else f'marks seen {int(found.sum())}/{total}'
        )
        _caption(out, f't = {stamp_s:.2f} s   {caption}   (virtual: +, seen: o)')
        return OverlayFrame(
            out, error, int(found.sum()), total, detection.reason, time.perf_counter() - started
        )


def _caption(rgb: np.ndarray, text: str) -> None:
    """A line of white text on a dark band at the image's foot (in place)."""
    height = rgb.shape[0]
    rgb[height - 22 :, :] //= 3
    cv2.putText(
        rgb, text, (8, height - 7), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (255, 255, 255), 1, cv2.LINE_AA
    )
