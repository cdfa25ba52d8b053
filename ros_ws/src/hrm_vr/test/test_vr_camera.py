"""The end-camera model against OpenCV's projection and hand-computed pixels, and the rig's FK
against the planner's ArmKinematics."""

from __future__ import annotations

import math
from pathlib import Path

import cv2
import numpy as np
import pytest

from hrm_planner.kinematics import ArmKinematics
from hrm_planner.scenario import load_scenario
from hrm_vr.camera import CameraModel, CameraRig, look_at, tool_pose, world_to_camera

SCENARIOS = Path(__file__).resolve().parents[4] / 'scenarios'
CAMERA = CameraModel()


def _random_pose(rng: np.random.Generator) -> np.ndarray:
    """A random rigid transform."""
    rotation = cv2.Rodrigues(rng.normal(size=3))[0]
    T = np.eye(4)
    T[:3, :3] = rotation
    T[:3, 3] = rng.uniform(-2.0, 2.0, 3)
    return T


def test_intrinsics_from_the_horizontal_fov() -> None:
    """fx = fy = 320 / tan(16 deg), principal point at the centre with pixel centres at
    integers."""
    fx = 320.0 / math.tan(math.radians(16.0))
    assert CAMERA.fx_px == pytest.approx(fx, rel=1e-15)
    assert CAMERA.fy_px == CAMERA.fx_px
    assert (CAMERA.cx_px, CAMERA.cy_px) == (319.5, 239.5)
    np.testing.assert_allclose(
        CAMERA.intrinsics, [[fx, 0.0, 319.5], [0.0, fx, 239.5], [0.0, 0.0, 1.0]]
    )
    vertical_fov_deg = 2.0 * math.degrees(math.atan(240.0 / fx))
    assert vertical_fov_deg == pytest.approx(24.274, abs=0.001)


def test_projection_matches_cv2_project_points() -> None:
    """Camera-frame points and world points through a pose land where cv2.projectPoints puts
    them with the same K and no distortion."""
    rng = np.random.default_rng(3)
    points_cam = np.column_stack((rng.uniform(-0.5, 0.5, (200, 2)), rng.uniform(0.2, 5.0, 200)))
    expected, _ = cv2.projectPoints(
        points_cam, np.zeros(3), np.zeros(3), CAMERA.intrinsics, np.zeros(5)
    )
    np.testing.assert_allclose(CAMERA.project(points_cam), expected.reshape(-1, 2), atol=0.01)
    for _ in range(5):
        T_world_cam = _random_pose(rng)
        points_world = points_cam @ T_world_cam[:3, :3].T + T_world_cam[:3, 3]
        T_cam_world = np.linalg.inv(T_world_cam)
        rvec = cv2.Rodrigues(T_cam_world[:3, :3])[0]
        expected, _ = cv2.projectPoints(
            points_world, rvec, T_cam_world[:3, 3], CAMERA.intrinsics, np.zeros(5)
        )
        pixels, depth_m = CAMERA.world_to_pixels(T_world_cam, points_world)
        np.testing.assert_allclose(pixels, expected.reshape(-1, 2), atol=0.01)
        np.testing.assert_allclose(depth_m, points_cam[:, 2], atol=1e-12)


def test_hand_computed_pixels() -> None:
    """The optical axis hits (319.5, 239.5); 16 deg left/right of it the image edges -0.5 and
    639.5; a point (0.1, -0.05, 1) m lands at (cx + 0.1 fx, cy - 0.05 fy)."""
    tan16 = math.tan(math.radians(16.0))
    points = np.array(
        [[0.0, 0.0, 2.0], [tan16, 0.0, 1.0], [-3.0 * tan16, 0.0, 3.0], [0.1, -0.05, 1.0]]
    )
    pixels = CAMERA.project(points)
    fx = 320.0 / tan16
    expected = [
        [319.5, 239.5],
        [639.5, 239.5],
        [-0.5, 239.5],
        [319.5 + 0.1 * fx, 239.5 - 0.05 * fx],
    ]
    np.testing.assert_allclose(pixels, expected, atol=1e-9)


def test_points_behind_the_camera_have_no_pixel() -> None:
    """z <= 0: NaN pixels (no image), not a mirrored one."""
    pixels = CAMERA.project(np.array([[0.1, 0.1, -1.0], [0.0, 0.0, 0.0], [0.0, 0.0, 1.0]]))
    assert np.isnan(pixels[:2]).all()
    assert np.isfinite(pixels[2]).all()


def test_camera_info_fields() -> None:
    """K, P (K | 0), identity R, five zero plumb_bob coefficients, the image size."""
    info = CAMERA.camera_info_fields()
    fx = CAMERA.fx_px
    assert info['width'] == 640 and info['height'] == 480
    assert info['distortion_model'] == 'plumb_bob'
    assert info['d'] == [0.0] * 5
    assert info['k'] == [fx, 0.0, 319.5, 0.0, fx, 239.5, 0.0, 0.0, 1.0]
    assert info['r'] == [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
    assert info['p'] == [fx, 0.0, 319.5, 0.0, 0.0, fx, 239.5, 0.0, 0.0, 0.0, 1.0, 0.0]
    assert all(isinstance(v, float) for v in info['k'] + info['p'])


def test_invalid_camera_models() -> None:
    """Nonsense sizes and fields of view are refused."""
    with pytest.raises(ValueError):
        CameraModel(width_px=0)
    with pytest.raises(ValueError):
        CameraModel(fov_x_deg=180.0)


def test_rig_matches_planner_kinematics() -> None:
    """The camera rig's tool pose and frame origins are the planner's, the camera frame is the
    tool frame (identity mount), and a mount moves it."""
    scenario = load_scenario(SCENARIOS / 'paper_fig4.yaml')
    rig = CameraRig(scenario.robot)
    kinematics = ArmKinematics(scenario.robot)
    rng = np.random.default_rng(5)
    for q in [scenario.q_initial_rad, scenario.q_target_rad, *rng.uniform(-3, 3, (5, 7))]:
        kinematics.update(q)
        origins, T_world_tool = rig.forward(q)
        np.testing.assert_allclose(origins, kinematics.origins_m, atol=1e-12)
        np.testing.assert_allclose(
            T_world_tool, kinematics.data.oMf[kinematics.tool_frame_id].homogeneous, atol=1e-12
        )
        np.testing.assert_allclose(
            tool_pose(rig.model, rig.model.createData(), q), T_world_tool, atol=1e-12
        )
        np.testing.assert_allclose(rig.camera_pose(q), T_world_tool, atol=0.0)
    mount = np.eye(4)
    mount[:3, 3] = (0.0, 0.0, 0.05)
    mounted = CameraRig(scenario.robot, mount=mount)
    q = scenario.q_target_rad
    np.testing.assert_allclose(mounted.camera_pose(q), rig.tool_pose(q) @ mount, atol=1e-12)
    with pytest.raises(ValueError):
        rig.forward(np.full(7, np.nan))


def test_target_state_looks_along_the_tool_axis() -> None:
    """At q_target the optical axis is the tool's z axis from the tool point: a point ahead on
    it projects to the principal point."""
    scenario = load_scenario(SCENARIOS / 'paper_fig4.yaml')
    rig = CameraRig(scenario.robot)
    T = rig.camera_pose(scenario.q_target_rad)
    ahead = T[:3, 3] + 0.7 * T[:3, 2]
    pixels, depth = rig.camera.world_to_pixels(T, ahead[None, :])
    np.testing.assert_allclose(pixels, [[319.5, 239.5]], atol=1e-9)
    assert depth[0] == pytest.approx(0.7)


def test_look_at() -> None:
    """The target projects to the principal point, 'up' is up in the image."""
    T = look_at((2.0, 0.0, 1.0), (0.0, 0.0, 1.0))
    points = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, 1.5]])
    pixels = CAMERA.project(world_to_camera(T, points))
    np.testing.assert_allclose(pixels[0], [319.5, 239.5], atol=1e-9)
    assert pixels[1, 1] < 239.5  # higher in the world, higher in the image
    np.testing.assert_allclose(T[:3, :3] @ T[:3, :3].T, np.eye(3), atol=1e-12)
    assert np.linalg.det(T[:3, :3]) == pytest.approx(1.0)
