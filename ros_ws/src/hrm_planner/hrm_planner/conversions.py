"""Conversions between the planner core's values and ROS messages (the notebook node's only
message-building code).

Frames: every pose is in the arm's base frame `urdf.BASE_LINK` (the world frame of the planner).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from builtin_interfaces.msg import Duration, Time
from geometry_msgs.msg import Point, Pose, PoseStamped, Quaternion, Vector3
from nav_msgs.msg import Path
from std_msgs.msg import ColorRGBA, Float64, Header, String
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
from visualization_msgs.msg import Marker, MarkerArray

from hrm_planner.distance_index import DistanceReport
from hrm_planner.kinematics import ArmKinematics
from hrm_planner.obstacles import Obstacle
from hrm_planner.reference import Reference
from hrm_planner.robot import N_JOINTS
from hrm_planner.urdf import BASE_LINK

JOINT_NAMES: tuple[str, ...] = tuple(f'joint{i}' for i in range(1, N_JOINTS + 1))
ARM_COLOR = ColorRGBA(r=0.6, g=0.6, b=0.65, a=0.9)
OBSTACLE_COLOR = ColorRGBA(r=0.9, g=0.3, b=0.2, a=0.6)
CLOSEST_COLOR = ColorRGBA(r=1.0, g=0.9, b=0.0, a=1.0)


def _header(stamp: Time) -> Header:
    return Header(stamp=stamp, frame_id=BASE_LINK)


def _point(p_m: np.ndarray) -> Point:
    return Point(x=float(p_m[0]), y=float(p_m[1]), z=float(p_m[2]))


def _quaternion(rotation: np.ndarray) -> Quaternion:
    """Unit quaternion of a rotation matrix (3, 3), Shepperd's method."""
    m = np.asarray(rotation, dtype=float)
    trace = m[0, 0] + m[1, 1] + m[2, 2]
    if trace > 0.0:
        s = 2.0 * math.sqrt(trace + 1.0)
        w, x, y, z = (
            0.25 * s,
            (m[2, 1] - m[1, 2]) / s,
            (m[0, 2] - m[2, 0]) / s,
            (m[1, 0] - m[0, 1]) / s,
        )
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = 2.0 * math.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2])
        w, x, y, z = (
            (m[2, 1] - m[1, 2]) / s,
            0.25 * s,
            (m[0, 1] + m[1, 0]) / s,
            (m[0, 2] + m[2, 0]) / s,
        )
    elif m[1, 1] > m[2, 2]:
        s = 2.0 * math.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2])
        w, x, y, z = (
            (m[0, 2] - m[2, 0]) / s,
            (m[0, 1] + m[1, 0]) / s,
            0.25 * s,
            (m[1, 2] + m[2, 1]) / s,
        )
    else:
        s = 2.0 * math.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1])
        w, x, y, z = (
            (m[1, 0] - m[0, 1]) / s,
            (m[0, 2] + m[2, 0]) / s,
            (m[1, 2] + m[2, 1]) / s,
            0.25 * s,
        )
    return Quaternion(x=x, y=y, z=z, w=w)


def z_axis_rotation(direction: np.ndarray) -> np.ndarray:
    """A rotation (3, 3) whose z axis is `direction` (identity for a zero vector)."""
    length = float(np.linalg.norm(direction))
    if length < 1e-12:
        return np.eye(3)
    z = np.asarray(direction, dtype=float) / length
    helper = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z])


def robot_description_msg(urdf_text: str) -> String:
    """/robot_description of a URDF text."""
    return String(data=urdf_text)


def min_distance_msg(clearance_m: float) -> Float64:
    """/min_distance of a clearance [m] (inf when no obstacle is near or none exists)."""
    return Float64(data=float(clearance_m))


def tool_path_msg(points_m: np.ndarray, stamp: Time) -> Path:
    """nav_msgs/Path of the planned tool points (M, 3), identity orientation."""
    path = Path(header=_header(stamp))
    path.poses = [
        PoseStamped(
            header=_header(stamp), pose=Pose(position=_point(p), orientation=Quaternion(w=1.0))
        )
        for p in np.asarray(points_m, dtype=float)
    ]
    return path


def _duration(t_s: float) -> Duration:
    sec = math.floor(t_s)
    return Duration(sec=int(sec), nanosec=min(round((t_s - sec) * 1e9), 999_999_999))


def trajectory_msg(reference: Reference, stamp: Time, samples: int = 200) -> JointTrajectory:
    """JointTrajectory of the reference joint path, `samples` points evenly spaced in time
    along its timing, velocities dq/dsigma * dsigma/dt."""
    timing = reference.timing
    trajectory = JointTrajectory(header=_header(stamp), joint_names=list(JOINT_NAMES))
    for t_s in np.linspace(0.0, timing.duration_s, max(2, samples)):
        sigma, rate = timing.at(float(t_s))
        q_rad, dq_dsigma = reference.joint_path.at(sigma)
        trajectory.points.append(
            JointTrajectoryPoint(
                positions=[float(v) for v in q_rad],
                velocities=[float(v) for v in dq_dsigma * rate],
                time_from_start=_duration(float(t_s)),
            )
        )
    return trajectory


def _marker(namespace: str, marker_id: int, kind: int, stamp: Time, color: ColorRGBA) -> Marker:
    marker = Marker(
        header=_header(stamp),
        ns=namespace,
        id=marker_id,
        type=kind,
        action=Marker.ADD,
        color=color,
    )
    marker.pose.orientation.w = 1.0
    return marker


def arm_markers(kinematics: ArmKinematics, radii_m: Sequence[float], stamp: Time) -> list[Marker]:
    """Capsule of every segment as a cylinder plus a sphere at each end (namespace 'arm')."""
    markers: list[Marker] = []
    p_a, p_b = kinematics.segment_endpoints_m()
    for k, (a, b) in enumerate(zip(p_a, p_b, strict=True)):
        radius = float(radii_m[k])
        axis = b - a
        length = float(np.linalg.norm(axis))
        if length > 1e-9:
            cylinder = _marker('arm', 3 * k, Marker.CYLINDER, stamp, ARM_COLOR)
            cylinder.pose.position = _point(0.5 * (a + b))
            cylinder.pose.orientation = _quaternion(z_axis_rotation(axis))
            cylinder.scale = Vector3(x=2 * radius, y=2 * radius, z=length)
            markers.append(cylinder)
        for end, point in enumerate((a, b)):
            sphere = _marker('arm', 3 * k + 1 + end, Marker.SPHERE, stamp, ARM_COLOR)
            sphere.pose.position = _point(point)
            sphere.scale = Vector3(x=2 * radius, y=2 * radius, z=2 * radius)
            markers.append(sphere)
    return markers


def obstacle_markers(obstacles: Sequence[Obstacle], t_s: float, stamp: Time) -> list[Marker]:
    """Each obstacle at time t: sphere, cube (box) or cylinder plus end spheres (capsule)."""
    markers: list[Marker] = []
    for i, obstacle in enumerate(obstacles):
        spec = obstacle.spec
        center = obstacle.position_at(t_s)
        orientation = _quaternion(obstacle.rotation)
        if spec.shape == 'sphere':
            assert spec.radius_m is not None
            marker = _marker('obstacles', 3 * i, Marker.SPHERE, stamp, OBSTACLE_COLOR)
            marker.scale = Vector3(x=2 * spec.radius_m, y=2 * spec.radius_m, z=2 * spec.radius_m)
        elif spec.shape == 'box':
            assert spec.size_m is not None
            marker = _marker('obstacles', 3 * i, Marker.CUBE, stamp, OBSTACLE_COLOR)
            marker.scale = Vector3(x=spec.size_m[0], y=spec.size_m[1], z=spec.size_m[2])
        else:
            assert spec.radius_m is not None and spec.length_m is not None
            marker = _marker('obstacles', 3 * i, Marker.CYLINDER, stamp, OBSTACLE_COLOR)
            marker.scale = Vector3(x=2 * spec.radius_m, y=2 * spec.radius_m, z=spec.length_m)
            half_axis = obstacle.rotation[:, 2] * (0.5 * spec.length_m)
            for end, sign in enumerate((1.0, -1.0)):
                cap = _marker('obstacles', 3 * i + 1 + end, Marker.SPHERE, stamp, OBSTACLE_COLOR)
                cap.pose.position = _point(center + sign * half_axis)
                cap.scale = Vector3(x=2 * spec.radius_m, y=2 * spec.radius_m, z=2 * spec.radius_m)
                markers.append(cap)
        marker.pose.position = _point(center)
        marker.pose.orientation = orientation
        markers.append(marker)
    return markers


def closest_point_markers(
    report: DistanceReport | None, stamp: Time, max_pairs: int = 8
) -> list[Marker]:
    """Arrow from the obstacle's closest point to the segment's for each pair under the
    threshold (namespace 'closest'); a DELETEALL first clears the arrows of the last report."""
    clear = Marker(header=_header(stamp), ns='closest', action=Marker.DELETEALL)
    markers = [clear]
    if report is None:
        return markers
    for n, pair in enumerate(report.pairs[:max_pairs]):
        arrow = _marker('closest', n, Marker.ARROW, stamp, CLOSEST_COLOR)
        arrow.points = [_point(pair.point_on_obstacle_m), _point(pair.point_on_segment_m)]
        arrow.scale = Vector3(x=0.01, y=0.02, z=0.03)
        markers.append(arrow)
    return markers


def marker_array(markers: Sequence[Marker]) -> MarkerArray:
    """MarkerArray of markers."""
    return MarkerArray(markers=list(markers))
