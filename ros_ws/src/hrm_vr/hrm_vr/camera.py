"""The end camera: a pinhole model of the paper's Point Grey FL2-03S2C and its pose on the arm.

The camera frame is the tool frame in OpenCV's convention (x right, y down, z forward along the
tool's z axis), origin at the tool point, unless a `mount` transform says otherwise. The 32 deg
field of view is the horizontal one; pixel centres sit at integer coordinates (as in OpenCV and
sensor_msgs/CameraInfo), so the principal point of a centred 640 x 480 sensor is (319.5, 239.5)
and the image spans x in [-0.5, 639.5]. No distortion.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from hrm_planner.kinematics import TOOL_FRAME, build_model
from hrm_planner.robot import N_JOINTS, RobotSpec

NEAR_PLANE_M = 0.01  # nothing closer than this to the camera (along z) is drawn or projected


@dataclass(frozen=True)
class CameraModel:
    """Pinhole intrinsics from the sensor size and the horizontal field of view (square pixels)."""

    width_px: int = 640
    height_px: int = 480
    fov_x_deg: float = 32.0

    def __post_init__(self) -> None:
        if self.width_px < 1 or self.height_px < 1:
            raise ValueError(
                f'image size must be positive, got {self.width_px} x {self.height_px}'
            )
        if not 0.0 < self.fov_x_deg < 180.0:
            raise ValueError(f'fov_x_deg must be in (0, 180), got {self.fov_x_deg}')

    @property
    def fx_px(self) -> float:
        """Focal length in pixels: half the width over tan(half the horizontal FOV)."""
        return 0.5 * self.width_px / math.tan(math.radians(0.5 * self.fov_x_deg))

    @property
    def fy_px(self) -> float:
        """Square pixels: the same focal length vertically."""
        return self.fx_px

    @property
    def cx_px(self) -> float:
        """Principal point x: the image centre with pixel centres at integers."""
        return 0.5 * (self.width_px - 1)

    @property
    def cy_px(self) -> float:
        """Principal point y: the image centre with pixel centres at integers."""
        return 0.5 * (self.height_px - 1)

    @property
    def intrinsics(self) -> np.ndarray:
        """The 3x3 camera matrix K."""
        return np.array(
            [[self.fx_px, 0.0, self.cx_px], [0.0, self.fy_px, self.cy_px], [0.0, 0.0, 1.0]]
        )

    def project(self, points_cam_m: np.ndarray) -> np.ndarray:
        """Pixels (N, 2) of points (N, 3) in the camera frame; NaN for points not in front
        (z <= 0), which have no image."""
        points = np.asarray(points_cam_m, dtype=float).reshape(-1, 3)
        z = points[:, 2]
        with np.errstate(divide='ignore', invalid='ignore'):
            inv_z = np.where(z > 0.0, 1.0 / z, np.nan)
        out = np.empty((points.shape[0], 2))
        out[:, 0] = self.fx_px * points[:, 0] * inv_z + self.cx_px
        out[:, 1] = self.fy_px * points[:, 1] * inv_z + self.cy_px
        return out

    def camera_pose(self, T_world_tool: np.ndarray, mount: np.ndarray | None = None) -> np.ndarray:
        """T_world_cam (4x4) of a camera fixed on the tool by `mount` = T_tool_cam (identity:
        the camera frame is the tool frame)."""
        T = np.asarray(T_world_tool, dtype=float)
        return T.copy() if mount is None else T @ np.asarray(mount, dtype=float)

    def world_to_pixels(
        self, T_world_cam: np.ndarray, points_world_m: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Pixels (N, 2) and depths along the optical axis (N,) [m] of world points (N, 3);
        NaN pixels for points not in front of the camera."""
        points_cam = world_to_camera(T_world_cam, points_world_m)
        return self.project(points_cam), points_cam[:, 2].copy()

    def pixel_rays(self) -> np.ndarray:
        """Ray direction of every pixel centre in the camera frame, scaled to z = 1, shape
        (H, W, 3): a ray parameter is then the depth along the optical axis."""
        u = (np.arange(self.width_px) - self.cx_px) / self.fx_px
        v = (np.arange(self.height_px) - self.cy_px) / self.fy_px
        rays = np.empty((self.height_px, self.width_px, 3))
        rays[:, :, 0] = u[None, :]
        rays[:, :, 1] = v[:, None]
        rays[:, :, 2] = 1.0
        return rays

    def camera_info_fields(self) -> dict[str, Any]:
        """The sensor_msgs/CameraInfo fields as plain data (no ROS import here)."""
        fx, fy, cx, cy = self.fx_px, self.fy_px, self.cx_px, self.cy_px
        return {
            'width': int(self.width_px),
            'height': int(self.height_px),
            'distortion_model': 'plumb_bob',
            'd': [0.0] * 5,
            'k': [fx, 0.0, cx, 0.0, fy, cy, 0.0, 0.0, 1.0],
            'r': [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
            'p': [fx, 0.0, cx, 0.0, 0.0, fy, cy, 0.0, 0.0, 0.0, 1.0, 0.0],
        }


def world_to_camera(T_world_cam: np.ndarray, points_world_m: np.ndarray) -> np.ndarray:
    """Points (N, 3) of the world expressed in the camera frame."""
    T = np.asarray(T_world_cam, dtype=float)
    points = np.asarray(points_world_m, dtype=float).reshape(-1, 3)
    return (points - T[:3, 3]) @ T[:3, :3]


def look_at(
    eye_m: np.ndarray, target_m: np.ndarray, up: np.ndarray = (0.0, 0.0, 1.0)
) -> np.ndarray:
    """T_world_cam (4x4, OpenCV axes) of a camera at `eye_m` looking at `target_m`, image up
    as near `up` as possible: for views from outside the arm (tests, the viewer)."""
    eye, target = np.asarray(eye_m, dtype=float), np.asarray(target_m, dtype=float)
    z = target - eye
    if not np.linalg.norm(z) > 0.0:
        raise ValueError('eye and target coincide')
    z /= np.linalg.norm(z)
    x = np.cross(z, np.asarray(up, dtype=float))
    if not np.linalg.norm(x) > 1e-12:
        raise ValueError('up is parallel to the viewing direction')
    x /= np.linalg.norm(x)
    T = np.eye(4)
    T[:3, :3] = np.column_stack((x, np.cross(z, x), z))
    T[:3, 3] = eye
    return T


def tool_pose(
    model: pin.Model, data: pin.Data, q_rad: np.ndarray, frame_id: int | None = None
) -> np.ndarray:
    """T_world_tool (4x4) at q by Pinocchio's frame forward kinematics (fills `data`)."""
    if frame_id is None:
        frame_id = model.getFrameId(TOOL_FRAME)
    pin.framesForwardKinematics(model, data, np.asarray(q_rad, dtype=float))
    return data.oMf[frame_id].homogeneous.copy()


class CameraRig:
    """The arm with the end camera: FK of the tool (camera) pose and of the segment origins.

    Holds its own Pinocchio model and data, so it never disturbs the planner's ArmKinematics.
    """

    def __init__(
        self, robot: RobotSpec, camera: CameraModel | None = None, mount: np.ndarray | None = None
    ) -> None:
        self.robot = robot
        self.camera = camera if camera is not None else CameraModel()
        self.mount = np.eye(4) if mount is None else np.array(mount, dtype=float)
        if self.mount.shape != (4, 4):
            raise ValueError(f'mount must be 4x4, got shape {self.mount.shape}')
        self.model = build_model(robot)
        self.data = self.model.createData()
        self.tool_frame_id = self.model.getFrameId(TOOL_FRAME)

    def forward(self, q_rad: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(origins of frames 0..7 and the tool point (9, 3) [m], T_world_tool (4x4)) at q."""
        q = np.asarray(q_rad, dtype=float)
        if q.shape != (N_JOINTS,) or not np.all(np.isfinite(q)):
            raise ValueError(f'q_rad must be {N_JOINTS} finite angles, got {q!r}')
        T_world_tool = tool_pose(self.model, self.data, q, self.tool_frame_id)
        origins = np.zeros((N_JOINTS + 2, 3))
        for joint_id in range(1, N_JOINTS + 1):
            origins[joint_id] = self.data.oMi[joint_id].translation
        origins[N_JOINTS + 1] = T_world_tool[:3, 3]
        return origins, T_world_tool

    def tool_pose(self, q_rad: np.ndarray) -> np.ndarray:
        """T_world_tool (4x4) at q."""
        return self.forward(q_rad)[1]

    def camera_pose(self, q_rad: np.ndarray) -> np.ndarray:
        """T_world_cam (4x4) at q."""
        return self.camera.camera_pose(self.tool_pose(q_rad), self.mount)
