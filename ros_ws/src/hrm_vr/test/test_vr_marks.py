"""The target module and the vision baseline on the paper task: mark pixels at the target state,
detection in the rendered image, PnP, the target state back from the pose, and the failure
modes (marks out of view, cut by the border, hidden, too small; black image; NaN input)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from hrm_planner.scenario import Scenario, load_scenario
from hrm_vr.camera import CameraRig
from hrm_vr.marks import (
    DEFAULT_TOLERANCE,
    MarkPoseError,
    detect_marks,
    reprojection_error_px,
    solve_module_pose,
)
from hrm_vr.render import AMBIENT, Renderer
from hrm_vr.scene import (
    ARM_RGB,
    BACKGROUND_RGB,
    MARK_COLOURS,
    MODULE_RGB,
    OBSTACLE_RGB,
    Primitive,
    mark_points_world,
    module_pose,
    module_primitives,
    translation,
    world_primitives,
)
from hrm_vr.vision_target import (
    TargetStateError,
    grasp_pose,
    module_pose_from_camera,
    target_state_from_module,
)

SCENARIOS = Path(__file__).resolve().parents[4] / 'scenarios'


@pytest.fixture(scope='module')
def paper() -> Scenario:
    """scenarios/paper_fig4.yaml."""
    return load_scenario(SCENARIOS / 'paper_fig4.yaml')


@pytest.fixture(scope='module')
def rig(paper: Scenario) -> CameraRig:
    """The end camera on the paper's arm."""
    return CameraRig(paper.robot)


@pytest.fixture(scope='module')
def renderer(rig: CameraRig) -> Renderer:
    """One ray caster for the module."""
    return Renderer(rig.camera)


@pytest.fixture(scope='module')
def target_frame(paper: Scenario, rig: CameraRig, renderer: Renderer) -> np.ndarray:
    """What the end camera sees at the target state."""
    q = paper.q_target_rad
    rgb, _ = renderer.render(world_primitives(paper, q, 0.0, rig), rig.camera_pose(q))
    return rgb


def _analytic_marks_px(paper: Scenario, rig: CameraRig) -> np.ndarray:
    """The face is at the standoff straight ahead, facing the camera: x = cx + fx x_k / s."""
    camera, target = rig.camera, paper.target_object
    return np.array(
        [
            (
                camera.cx_px + camera.fx_px * x / target.standoff_m,
                camera.cy_px + camera.fy_px * y / target.standoff_m,
            )
            for x, y in target.mark_points_m
        ]
    )


def test_module_sits_ahead_of_the_tool_at_the_target(paper: Scenario, rig: CameraRig) -> None:
    """Module frame = tool frame at q_target moved standoff along z; the grasp pose inverts it."""
    T_tool = rig.tool_pose(paper.q_target_rad)
    T_module = module_pose(paper, rig)
    np.testing.assert_allclose(T_module[:3, :3], T_tool[:3, :3], atol=1e-15)
    ahead_m = paper.target_object.standoff_m
    np.testing.assert_allclose(
        T_module[:3, 3], T_tool[:3, 3] + ahead_m * T_tool[:3, 2], atol=1e-15
    )
    np.testing.assert_allclose(grasp_pose(paper, T_module), T_tool, atol=1e-12)
    # It stays put when the arm moves: fixed by the scenario, not by the current state.
    assert any(p.name == 'module' for p in world_primitives(paper, paper.q_initial_rad, 0.0, rig))
    moved = next(
        p for p in world_primitives(paper, paper.q_initial_rad, 5.0, rig) if p.name == 'module'
    )
    centre_m = paper.target_object.size_m[2] / 2
    np.testing.assert_allclose(moved.pose, T_module @ translation(0.0, 0.0, centre_m), atol=1e-12)


def test_mark_pixels_at_the_target_state(paper: Scenario, rig: CameraRig) -> None:
    """Projected through the camera pose at q_target, the marks are the analytic pixels."""
    T = rig.camera_pose(paper.q_target_rad)
    pixels, depth = rig.camera.world_to_pixels(T, mark_points_world(paper, rig))
    np.testing.assert_allclose(pixels, _analytic_marks_px(paper, rig), atol=1e-9)
    np.testing.assert_allclose(depth, paper.target_object.standoff_m, atol=1e-12)
    assert paper.target_object.mark_points_m[0] == (-0.05, -0.05)  # the defaults, 0.4 m ahead
    np.testing.assert_allclose(
        pixels[0], [319.5 - 1115.98 * 0.125, 239.5 - 1115.98 * 0.125], atol=2e-3
    )


def test_detect_marks_at_the_target_state(
    paper: Scenario, rig: CameraRig, target_frame: np.ndarray
) -> None:
    """All four marks found within 0.1 px of their projections, in mark order."""
    detection = detect_marks(target_frame)
    assert detection.all_found and detection.reason == ''
    np.testing.assert_allclose(detection.centroids_px, _analytic_marks_px(paper, rig), atol=0.1)
    target = paper.target_object
    radius_px = rig.camera.fx_px * target.mark_radius_m / target.standoff_m
    np.testing.assert_allclose(detection.areas_px, math.pi * radius_px**2, rtol=0.01)


def test_pnp_and_target_state_from_the_image(
    paper: Scenario, rig: CameraRig, target_frame: np.ndarray
) -> None:
    """PnP on the detected marks gives the module pose within 1 mm / 1 mrad; the target state
    back from it is q_target to the accuracy the 0.02 px centroid error allows."""
    detection = detect_marks(target_frame)
    T_cam_module = solve_module_pose(rig.camera, detection.centroids_px, paper.target_object)
    T_true = np.linalg.inv(rig.camera_pose(paper.q_target_rad)) @ module_pose(paper, rig)
    np.testing.assert_allclose(
        T_true, translation(0.0, 0.0, paper.target_object.standoff_m), atol=1e-12
    )
    assert np.linalg.norm(T_cam_module[:3, 3] - T_true[:3, 3]) < 1e-3
    assert _angle_rad(T_cam_module[:3, :3], T_true[:3, :3]) < 1e-3
    assert (
        reprojection_error_px(
            rig.camera, T_cam_module, detection.centroids_px, paper.target_object
        )
        < 0.1
    )
    T_world_module = module_pose_from_camera(rig, paper.q_target_rad, T_cam_module)
    seed = paper.q_target_rad + np.radians([0.0, 0.0, 6.0, -5.0, 4.0, 0.0, 0.0])
    result = target_state_from_module(rig, paper, T_world_module, seed)
    assert result.converged
    np.testing.assert_allclose(result.q_rad, paper.q_target_rad, atol=5e-4)


def test_target_state_from_the_exact_module_pose(paper: Scenario, rig: CameraRig) -> None:
    """From the true module pose and a seed several degrees off: q_target to 1e-6 rad, locked
    joints untouched, residuals at rounding level."""
    for offset_deg in ([6.0, -5.0, 4.0], [-8.0, 7.0, -3.0]):
        seed = paper.q_target_rad.copy()
        seed[2:5] += np.radians(offset_deg)
        seed[0] += 0.3  # a locked joint off its value: reset, not solved for
        result = target_state_from_module(rig, paper, module_pose(paper, rig), seed)
        np.testing.assert_allclose(result.q_rad, paper.q_target_rad, atol=1e-6)
        assert result.q_rad[0] == paper.locked_joints_rad[1]
        assert result.position_error_m < 1e-9 and result.orientation_error_rad < 1e-9
        assert result.iterations < 30


def test_target_state_out_of_the_arm_plane(paper: Scenario, rig: CameraRig) -> None:
    """A module 1 cm off the planar arm's plane: no exact state; strict raises (with the best
    result), lenient returns the least-squares state with the 1 cm residual."""
    T_module = module_pose(paper, rig).copy()
    T_module[0, 3] += 0.01  # world x is the normal of the arm's plane here
    seed = paper.q_target_rad + np.radians([0.0, 0.0, 3.0, -3.0, 3.0, 0.0, 0.0])
    with pytest.raises(TargetStateError, match='reaches the grasp pose') as error:
        target_state_from_module(rig, paper, T_module, seed)
    assert error.value.result.position_error_m == pytest.approx(0.01, abs=1e-9)
    result = target_state_from_module(rig, paper, T_module, seed, strict=False)
    assert not result.converged
    assert result.position_error_m == pytest.approx(0.01, abs=1e-9)
    np.testing.assert_allclose(result.q_rad, paper.q_target_rad, atol=1e-6)
    with pytest.raises(ValueError, match='finite'):
        target_state_from_module(rig, paper, np.full((4, 4), np.nan), seed)
    with pytest.raises(ValueError, match='q_seed_rad'):
        target_state_from_module(rig, paper, T_module, np.full(7, np.nan))


def test_marks_out_of_view_at_the_initial_state(
    paper: Scenario, rig: CameraRig, renderer: Renderer
) -> None:
    """From q_initial the camera looks away from the module: no mark found, each with a
    reason, and PnP refuses."""
    q = paper.q_initial_rad
    rgb, _ = renderer.render(world_primitives(paper, q, 0.0, rig), rig.camera_pose(q))
    detection = detect_marks(rgb)
    assert not detection.found.any()
    assert np.isnan(detection.centroids_px).all()
    assert all('not in the image' in r for r in detection.reasons)
    assert detection.reason.count('not in the image') == 4
    with pytest.raises(MarkPoseError, match='only 0 of 4'):
        solve_module_pose(rig.camera, detection.centroids_px, paper.target_object)


def test_black_image_and_bad_input(paper: Scenario, rig: CameraRig) -> None:
    """A black frame has no marks; float images (NaN possible) and wrong shapes are refused;
    NaN centroids count as not found."""
    detection = detect_marks(np.zeros((480, 640, 3), dtype=np.uint8))
    assert not detection.found.any() and 'mark 3' in detection.reason
    with pytest.raises(ValueError, match='uint8'):
        detect_marks(np.full((480, 640, 3), np.nan))
    with pytest.raises(ValueError, match='uint8'):
        detect_marks(np.zeros((480, 640), dtype=np.uint8))
    pixels = _analytic_marks_px(paper, rig)
    pixels[2] = np.nan
    with pytest.raises(MarkPoseError, match='only 3 of 4'):
        solve_module_pose(rig.camera, pixels, paper.target_object)
    with pytest.raises(MarkPoseError, match='shape'):
        solve_module_pose(rig.camera, pixels[:3], paper.target_object)


def test_marks_cut_by_the_border(paper: Scenario, rig: CameraRig, renderer: Renderer) -> None:
    """The camera moved 6.5 cm along its x: marks 0 and 3 straddle the left border and are
    rejected; 1 and 2 are still found."""
    q = paper.q_target_rad
    T = rig.camera_pose(q) @ translation(0.0647, 0.0, 0.0)
    rgb, _ = renderer.render(world_primitives(paper, q, 0.0, rig), T)
    detection = detect_marks(rgb)
    assert detection.found.tolist() == [False, True, True, False]
    assert detection.reasons[0] == detection.reasons[3] == 'cut by the image border'
    pixels, _ = rig.camera.world_to_pixels(T, mark_points_world(paper, rig))
    np.testing.assert_allclose(detection.centroids_px[1:3], pixels[1:3], atol=0.1)


def test_partly_hidden_and_too_small_marks(
    paper: Scenario, rig: CameraRig, renderer: Renderer
) -> None:
    """A small sphere in front of mark 1 hides a part of it: rejected as partly hidden (its
    centroid would be off). From 6 m further back (the module alone: the arm would be in the
    way) the marks are a few pixels: too small."""
    q = paper.q_target_rad
    T = rig.camera_pose(q)
    mark_cam = np.linalg.inv(T) @ np.append(mark_points_world(paper, rig)[1], 1.0)
    blocker_cam = mark_cam[:3] * 0.6 + np.array([0.012, 0.0, 0.0]) * 0.6  # off to one side
    blocker = Primitive('sphere', T @ translation(*blocker_cam), (0.003,), (190, 115, 60))
    rgb, _ = renderer.render([*world_primitives(paper, q, 0.0, rig), blocker], T)
    detection = detect_marks(rgb)
    assert detection.found.tolist() == [True, False, True, True]
    assert 'partly hidden' in detection.reasons[1]
    far = T @ translation(0.0, 0.0, -6.0)
    rgb, _ = renderer.render(module_primitives(paper.target_object, module_pose(paper, rig)), far)
    detection = detect_marks(rgb)
    assert not detection.found.any()
    assert all(r.startswith('too small') for r in detection.reasons)


def test_oblique_view_pose(paper: Scenario, rig: CameraRig, renderer: Renderer) -> None:
    """Seen 20 deg off its normal from 0.4 m, the module's pose still comes out within
    1 mm / 1 mrad (the centroid of a projected disc is nearly the projected centre)."""
    T_module = module_pose(paper, rig)
    yaw = math.radians(20.0)
    eye_module = np.array([0.4 * math.sin(yaw), 0.0, -0.4 * math.cos(yaw)])
    T_module_cam = np.eye(4)
    z = -eye_module / np.linalg.norm(eye_module)
    x = np.cross((0.0, 1.0, 0.0), z)
    x /= np.linalg.norm(x)
    T_module_cam[:3, :3] = np.column_stack((x, np.cross(z, x), z))
    T_module_cam[:3, 3] = eye_module
    T_world_cam = T_module @ T_module_cam
    rgb, _ = renderer.render(world_primitives(paper, paper.q_target_rad, 0.0, rig), T_world_cam)
    detection = detect_marks(rgb)
    assert detection.all_found, detection.reason
    T_cam_module = solve_module_pose(rig.camera, detection.centroids_px, paper.target_object)
    T_true = np.linalg.inv(T_module_cam)
    assert np.linalg.norm(T_cam_module[:3, 3] - T_true[:3, 3]) < 1e-3
    assert _angle_rad(T_cam_module[:3, :3], T_true[:3, :3]) < 1e-3


def test_palette_is_distinct() -> None:
    """Every pair of mark colours differs by more than twice the detector's tolerance in some
    channel, so no mark pixel passes another mark's threshold; no shade of a solid (ambient to
    full light) nor the background passes any mark's threshold."""
    colours = np.array(MARK_COLOURS)
    for i in range(len(colours)):
        for j in range(i + 1, len(colours)):
            assert np.max(np.abs(colours[i] - colours[j])) > 2 * DEFAULT_TOLERANCE
    shades = np.linspace(AMBIENT, 1.0, 200)
    others = [np.rint(np.outer(shades, rgb)) for rgb in (ARM_RGB, OBSTACLE_RGB, MODULE_RGB)]
    others.append(np.array([BACKGROUND_RGB]))
    for other in np.concatenate(others):
        assert np.all(np.max(np.abs(colours - other), axis=1) > DEFAULT_TOLERANCE)


def _angle_rad(R_a: np.ndarray, R_b: np.ndarray) -> float:
    cos = (np.trace(R_a.T @ R_b) - 1.0) / 2.0
    return math.acos(max(-1.0, min(1.0, cos)))
