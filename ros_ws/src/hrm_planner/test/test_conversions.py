"""Tests of hrm_planner.conversions: message building from the planner core's values."""

from __future__ import annotations

import math

import numpy as np
from builtin_interfaces.msg import Time
from hypothesis import given, settings
from hypothesis import strategies as st
from visualization_msgs.msg import Marker

from hrm_planner.conversions import (
    _quaternion,
    arm_markers,
    closest_point_markers,
    obstacle_markers,
    tool_path_msg,
    trajectory_msg,
    z_axis_rotation,
)
from hrm_planner.kinematics import ArmKinematics
from hrm_planner.obstacles import Obstacle, rotation_from_rpy
from hrm_planner.planner import EscapeVelocityPlanner
from hrm_planner.robot import default_robot_spec
from hrm_planner.scenario import parse_scenario

STAMP = Time(sec=3, nanosec=5)
SCENARIO = parse_scenario(
    {
        'name': 'conv',
        'max_joint_speed_deg_s': 20.0,
        'locked_joints_deg': {1: 0.0, 2: -180.0, 6: 0.0, 7: 90.0},
        'q_initial_deg': [0, -180, -136.93, -74.31, 24.57, 0, 90],
        'q_target_deg': [0, -180, -130.0, -40.0, 30.0, 0, 90],
        'obstacles': [
            {'shape': 'sphere', 'radius_m': 0.1, 'position_m': [1, 1, 1]},
            {'shape': 'box', 'size_m': [0.1, 0.2, 0.3], 'position_m': [2, 0, 0]},
            {
                'shape': 'capsule',
                'radius_m': 0.05,
                'length_m': 0.4,
                'position_m': [0, 2, 0],
                'rpy_deg': [90, 0, 0],
            },
        ],
    }
)


def _matrix(q) -> np.ndarray:
    x, y, z, w = q.x, q.y, q.z, q.w
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


@settings(max_examples=200, deadline=None)
@given(st.tuples(*[st.floats(-math.pi, math.pi)] * 3))
def test_quaternion_round_trip(rpy):
    """The quaternion of any rotation matrix is unit and gives the matrix back."""
    rotation = rotation_from_rpy(*rpy)
    q = _quaternion(rotation)
    assert math.isclose(q.x**2 + q.y**2 + q.z**2 + q.w**2, 1.0, abs_tol=1e-12)
    np.testing.assert_allclose(_matrix(q), rotation, atol=1e-12)


@settings(max_examples=100, deadline=None)
@given(st.tuples(*[st.floats(-10, 10)] * 3).filter(lambda v: np.linalg.norm(v) > 1e-6))
def test_z_axis_rotation(direction):
    """z_axis_rotation is a rotation whose third column is the unit direction."""
    rotation = z_axis_rotation(np.array(direction))
    np.testing.assert_allclose(rotation.T @ rotation, np.eye(3), atol=1e-12)
    assert math.isclose(np.linalg.det(rotation), 1.0, abs_tol=1e-12)
    np.testing.assert_allclose(
        rotation[:, 2], np.array(direction) / np.linalg.norm(direction), atol=1e-12
    )


def test_trajectory_and_path():
    """The JointTrajectory spans the timing with joint names, start and end of the joint path;
    the Path holds every tool point."""
    planner = EscapeVelocityPlanner(SCENARIO)
    reference = planner.reference
    trajectory = trajectory_msg(reference, STAMP, samples=50)
    assert trajectory.joint_names == [f'joint{i}' for i in range(1, 8)]
    assert len(trajectory.points) == 50
    last = trajectory.points[-1].time_from_start
    assert math.isclose(last.sec + last.nanosec * 1e-9, reference.timing.duration_s, abs_tol=1e-9)
    np.testing.assert_allclose(trajectory.points[0].positions, SCENARIO.q_initial_rad, atol=1e-9)
    np.testing.assert_allclose(trajectory.points[-1].positions, SCENARIO.q_target_rad, atol=1e-6)
    path = tool_path_msg(reference.tool_path.points_m, STAMP)
    assert len(path.poses) == len(reference.tool_path.points_m)
    assert path.header.frame_id == 'base_link'
    assert path.poses[5].pose.position.x == reference.tool_path.points_m[5][0]


def test_markers():
    """Each segment: a cylinder between its ends (or none when zero-length) and two spheres of
    its radius; obstacles by shape; closest points as arrows after a DELETEALL."""
    kinematics = ArmKinematics(default_robot_spec())
    kinematics.update(SCENARIO.q_initial_rad)
    markers = arm_markers(kinematics, SCENARIO.robot.segment_radius_m, STAMP)
    cylinders = [m for m in markers if m.type == Marker.CYLINDER]
    p_a, p_b = kinematics.segment_endpoints_m()
    lengths = np.linalg.norm(p_b - p_a, axis=1)
    assert len(cylinders) == int(np.sum(lengths > 1e-9))
    assert sum(m.type == Marker.SPHERE for m in markers) == 16
    for marker in cylinders:
        k = marker.id // 3
        assert math.isclose(marker.scale.z, lengths[k], rel_tol=1e-12)
        assert math.isclose(marker.scale.x, 2 * SCENARIO.robot.segment_radius_m[k])
    obstacles = obstacle_markers([Obstacle(o) for o in SCENARIO.obstacles], 0.0, STAMP)
    assert [m.type for m in obstacles] == [
        Marker.SPHERE,
        Marker.CUBE,
        Marker.SPHERE,
        Marker.SPHERE,
        Marker.CYLINDER,
    ]
    caps = [m for m in obstacles if m.id in (7, 8)]
    assert sorted(round(c.pose.position.z, 9) for c in caps) == [0.0, 0.0]
    assert sorted(round(c.pose.position.y, 9) for c in caps) == [1.8, 2.2]
    planner = EscapeVelocityPlanner(SCENARIO)
    near = planner.index.query(*kinematics.segment_endpoints_m(), 0.0)
    arrows = closest_point_markers(near, STAMP)
    assert arrows[0].action == Marker.DELETEALL and len(arrows) == 1 + len(near.pairs[:8])
