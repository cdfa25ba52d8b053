"""Joint paths and their time-optimal timing: bounds hold, corners are rounded, sweeps follow."""

from __future__ import annotations

import numpy as np
import pytest

from hrm_planner.kinematics import ArmKinematics
from hrm_planner.path_timing import (
    JointPath,
    smooth_corners,
    sweep_joint_path,
    time_optimal_timing,
)
from hrm_planner.robot import default_robot_spec
from hrm_planner.tool_path import ToolPath


def _line(q0: np.ndarray, q1: np.ndarray, n: int = 200) -> JointPath:
    sigma = np.linspace(0, 1, n + 1)
    return JointPath(sigma, q0 + np.outer(sigma, q1 - q0))


def test_timing_respects_speed_and_acceleration() -> None:
    """Sampled at 1 ms, no joint exceeds the speed bound and the acceleration stays bounded."""
    path = _line(np.zeros(7), np.array([1.0, -0.5, 0.2, 0, 0, 0, 0.1]))
    timing = time_optimal_timing(path, 0.1, 0.2)
    t = np.arange(0.0, timing.duration_s, 0.001)
    q = np.array([path.at(timing.at(x)[0])[0] for x in t])
    speed = np.abs(np.diff(q, axis=0)) / 0.001
    assert speed.max() <= 0.1 * (1 + 1e-3)
    accel = np.abs(np.diff(speed[:, 0])) / 0.001
    assert accel.max() <= 0.2 * 1.05
    # Trapezoid: 10 s cruise + 0.5 s for the two ramps.
    assert timing.duration_s == pytest.approx(10.5, rel=1e-3)


def test_straight_line_unchanged_by_corner_smoothing() -> None:
    """Smoothing leaves a straight joint path exactly where it was, ends included."""
    path = _line(np.zeros(7), np.ones(7))
    np.testing.assert_allclose(smooth_corners(path.q_rad, 25), path.q_rad, atol=1e-12)


def test_corner_is_rounded_and_speed_continuous() -> None:
    """A V-shaped path: the smoothed corner gives a feed-forward velocity without a jump."""
    half = np.linspace(0, 1, 101)
    v = np.concatenate([half, 1 - half[1:]])
    q = np.zeros((201, 7))
    q[:, 0] = v
    q[:, 1] = np.linspace(0, 2, 201)
    path = JointPath(np.linspace(0, 1, 201), smooth_corners(q, 15))
    timing = time_optimal_timing(path, 0.1, 0.2)
    t = np.arange(0.0, timing.duration_s, 0.005)
    velocity = np.array([path.at(s)[1] * rate for s, rate in (timing.at(x) for x in t)])
    assert np.abs(velocity).max() <= 0.1 * (1 + 1e-9)
    assert np.abs(np.diff(velocity, axis=0)).max() < 0.2 * 0.005 * 3


def test_sweep_follows_the_tool_path() -> None:
    """The swept joint path puts the tool on the tool path at every sample (planar arm)."""
    robot = default_robot_spec()
    k = ArmKinematics(robot)
    q0 = np.radians([0, -180, -136.93, -74.31, 24.57, 0, 90])
    q1 = np.radians([0, -180, -139.92, 40.68, 20.57, 0, 90])
    sigma = np.linspace(0, 1, 301)
    curve = np.array([k.tool_position_at(q0 + s * (q1 - q0)) for s in sigma])
    active = np.array([False, False, True, True, True, False, False])
    limits = np.tile(np.radians([-270.0, 270.0]), (7, 1))

    def basis(J: np.ndarray) -> np.ndarray:
        return np.linalg.svd(J)[0][:, :2]

    path = sweep_joint_path(k, ToolPath(curve), q0, q1, active, basis, limits)
    for i in range(0, 301, 30):
        np.testing.assert_allclose(k.tool_position_at(path.q_rad[i]), curve[i], atol=2e-3)
    np.testing.assert_allclose(path.q_rad[-1], q1, atol=1e-9)
