"""The camera as a device, the VR overlay and the vision baseline, end to end without ROS:
frames on the simulated-time grid, the mark error against an independent projection, and the
target state estimated from a frame against the truth."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from hrm_planner.scenario import load_scenario
from hrm_planner.task_view import TaskView
from hrm_vr.camera import CameraRig
from hrm_vr.end_camera import EndCamera
from hrm_vr.scene import mark_points_world
from hrm_vr.vision_baseline import VisionBaseline
from hrm_vr.vr_overlay import VirtualModel

PAPER = load_scenario(Path(__file__).resolve().parents[4] / 'scenarios' / 'paper_fig4.yaml')
TASK = TaskView(5, PAPER, loaded_sim_s=1.0, start_sim_s=None)
NEAR_DEG = np.array([0.0, 0.0, 0.3, -0.2, 0.2, 0.0, 0.0])  # a start with every mark in view


def _near(scale: float = 1.0) -> np.ndarray:
    return PAPER.q_target_rad + np.radians(NEAR_DEG * scale)


def test_frames_follow_the_simulated_time_grid_and_repeat_exactly() -> None:
    camera = EndCamera(0.1)
    assert camera.due(0.0)
    first = camera.film(PAPER.q_initial_rad, 0.0)
    assert not camera.due(0.05) and camera.due(0.1)
    camera.film(PAPER.q_initial_rad, 0.1)
    assert camera.due(0.35)  # a late state films the next grid instant it covers ...
    camera.film(PAPER.q_initial_rad, 0.35)
    assert not camera.due(0.399) and camera.due(0.4)  # ... and the grid goes on from there
    again = EndCamera(0.1).film(PAPER.q_initial_rad, 0.0)
    assert np.array_equal(first.rgb, again.rgb)
    with pytest.raises(ValueError, match='frame period'):
        EndCamera(0.0)


def test_the_camera_sees_the_module_only_once_a_task_places_it() -> None:
    camera = EndCamera(0.1)
    assert not any(p.name == 'module' for p in camera.primitives(_near(), 0.0))
    bare = camera.film(_near(), 0.0).rgb
    camera.set_task(TASK)
    assert any(p.name == 'module' for p in camera.primitives(_near(), 0.0))
    assert not np.array_equal(bare, camera.film(_near(), 0.1).rgb)


def _independent_error_px(q_rad: np.ndarray) -> float:
    """Largest distance between the marks projected from q and from q_target, by hand."""
    rig = CameraRig(PAPER.robot)
    marks = mark_points_world(PAPER, rig)
    pixels = []
    for q in (q_rad, PAPER.q_target_rad):
        T = np.linalg.inv(rig.camera_pose(q))
        cam = marks @ T[:3, :3].T + T[:3, 3]
        fx = 320.0 / np.tan(np.radians(16.0))
        pixels.append(
            np.column_stack(
                (319.5 + fx * cam[:, 0] / cam[:, 2], 239.5 + fx * cam[:, 1] / cam[:, 2])
            )
        )
    return float(np.max(np.linalg.norm(pixels[0] - pixels[1], axis=1)))


@pytest.mark.parametrize('scale', [0.0, 0.05, 0.3, 1.0])
def test_mark_error_agrees_with_an_independent_projection(scale: float) -> None:
    camera, model = EndCamera(0.1), VirtualModel()
    camera.set_task(TASK)
    model.set_task(TASK)
    frame = camera.film(_near(scale), 2.0)
    before = frame.rgb.copy()
    overlay = model.compose(frame.rgb, 2.0)
    assert np.array_equal(frame.rgb, before)  # the camera image is not drawn on
    assert overlay.marks_seen == overlay.marks_total == 4 and overlay.error_px is not None
    assert overlay.error_px == pytest.approx(_independent_error_px(_near(scale)), abs=0.1)
    if scale == 0.0:
        assert overlay.error_px < 0.1
    assert not np.array_equal(overlay.rgb, frame.rgb)  # the wireframe is drawn


def test_marks_out_of_view_give_no_error_and_say_why() -> None:
    camera, model = EndCamera(0.1), VirtualModel()
    camera.set_task(TASK)
    model.set_task(TASK)
    overlay = model.compose(camera.film(PAPER.q_initial_rad, 0.0).rgb, 0.0)
    assert overlay.error_px is None and overlay.marks_seen == 0
    assert 'not in the image' in overlay.reason
    assert VirtualModel().compose(np.zeros((480, 640, 3), np.uint8), 0.0).reason == (
        'no task loaded'
    )


def test_vision_estimates_the_target_from_the_first_frame_after_the_load() -> None:
    camera, vision = EndCamera(0.1), VisionBaseline()
    camera.set_task(TASK)
    vision.set_task(TASK)
    start = _near()
    assert vision.on_frame(camera.film(start, 1.0).rgb, 1.0) is None  # not after the load
    frame = camera.film(start, 1.1)
    assert vision.on_frame(frame.rgb, 1.1) is None  # waits for the state it was filmed from
    estimate = vision.on_joint_state(1.1, start)
    assert estimate is not None and estimate.task_id == 5 and estimate.frame_stamp_s == 1.1
    assert estimate.reason == '' and estimate.q_target_rad is not None
    # Single-frame PnP of four coplanar marks seen almost face on: the module's tilt (the arm's
    # in-plane angle among it) is the weak part; the 0.4 m standoff turns it into a fraction of
    # a millimetre at the grasp point.
    rig = CameraRig(PAPER.robot)
    grasp_error_m = np.linalg.norm(
        rig.tool_pose(np.array(estimate.q_target_rad))[:3, 3]
        - rig.tool_pose(PAPER.q_target_rad)[:3, 3]
    )
    assert grasp_error_m < 0.002
    np.testing.assert_allclose(estimate.q_target_rad, PAPER.q_target_rad, atol=np.radians(0.2))
    assert vision.on_frame(frame.rgb, 1.2) is None  # one answer per task
    vision.set_task(TASK)
    assert vision.pending is None


def test_a_task_that_comes_after_its_frame_is_answered_from_the_kept_frame() -> None:
    """The task message can reach the vision node after the first frame filmed after the load
    (a repaired datagram, a busy host); the notebook then holds simulated time at that frame,
    so no later frame comes. The kept frame answers, and the same estimate as in order."""
    camera, vision = EndCamera(0.1), VisionBaseline()
    camera.set_task(TASK)
    start = _near()
    frames = {stamp_s: camera.film(start, stamp_s).rgb for stamp_s in (0.9, 1.0, 1.1)}
    for stamp_s, rgb in frames.items():
        assert vision.on_joint_state(stamp_s, start) is None
        assert vision.on_frame(rgb, stamp_s) is None  # no task yet
    late = vision.set_task(TASK)
    in_order = VisionBaseline()
    in_order.set_task(TASK)
    in_order.on_joint_state(1.1, start)
    expected = in_order.on_frame(frames[1.1], 1.1)
    assert late is not None and expected is not None
    assert late.frame_stamp_s == 1.1  # the first frame after the load at 1.0 s
    assert late.q_target_rad == expected.q_target_rad
    assert vision.on_frame(frames[1.1], 1.2) is None  # one answer per task


def test_vision_says_why_when_the_marks_are_not_seen() -> None:
    camera, vision = EndCamera(0.1), VisionBaseline()
    camera.set_task(TASK)
    vision.set_task(TASK)
    vision.on_joint_state(1.5, PAPER.q_initial_rad)
    estimate = vision.on_frame(camera.film(PAPER.q_initial_rad, 1.5).rgb, 1.5)
    assert estimate is not None and estimate.q_target_rad is None
    assert 'not all seen' in estimate.reason


def test_core_modules_do_not_import_rclpy() -> None:
    """Camera, renderer, overlay, marks, vision and viewer cores are pure: no rclpy loaded."""
    modules = (
        'camera',
        'scene',
        'render',
        'overlay',
        'marks',
        'vision_target',
        'vision_baseline',
        'end_camera',
        'vr_overlay',
        'viewer',
        'stats',
    )
    code = (
        'import sys; '
        + '; '.join(f'import hrm_vr.{m}' for m in modules)
        + '; assert "rclpy" not in sys.modules, "rclpy imported"'
    )
    subprocess.run([sys.executable, '-c', code], check=True)
