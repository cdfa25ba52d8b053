"""The tool path of a reference, from FK(q_initial) to FK(q_target).

A path is sampled on a uniform grid of its parameter sigma in [0, 1], the same parameter the joint
path and the timing use. Candidates are the shortest clear polyline (the straight line, or one via
point around the obstacles) and blends of it with the tool curve of the joint-space line, which is
the one every joint can follow at the speed limit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import coal
import numpy as np


def node_slopes(points: np.ndarray) -> np.ndarray:
    """d points / d sigma at the nodes of a uniform grid on [0, 1] (central differences)."""
    return np.gradient(points, 1.0 / (len(points) - 1), axis=0)


def sample_uniform(
    points: np.ndarray, slopes: np.ndarray, sigma: float
) -> tuple[np.ndarray, np.ndarray]:
    """(value, derivative) of a curve sampled on a uniform grid of sigma in [0, 1]: the value
    interpolated linearly, the derivative interpolated between node slopes, so a velocity
    feed-forward taken from it has no steps at the grid points."""
    intervals = len(points) - 1
    s = min(max(sigma, 0.0), 1.0) * intervals
    i = min(int(s), intervals - 1)
    f = s - i
    value = points[i] + f * (points[i + 1] - points[i])
    return value, slopes[i] + f * (slopes[i + 1] - slopes[i])


@dataclass(frozen=True)
class ToolPath:
    """Tool points (M+1, 3) at sigma = 0, 1/M, ..., 1."""

    points_m: np.ndarray

    def __post_init__(self) -> None:
        object.__setattr__(self, '_slopes', node_slopes(self.points_m))

    @property
    def length_m(self) -> float:
        """Total length [m]."""
        return float(np.sum(np.linalg.norm(np.diff(self.points_m, axis=0), axis=1)))

    def at(self, sigma: float) -> tuple[np.ndarray, np.ndarray]:
        """(point (3,), d point / d sigma (3,))."""
        return sample_uniform(self.points_m, self._slopes, sigma)


def polyline_samples(vertices_m: np.ndarray, intervals: int) -> ToolPath:
    """Sample a polyline at uniform arc-length fractions."""
    pieces = np.linalg.norm(np.diff(vertices_m, axis=0), axis=1)
    cumulative = np.concatenate([[0.0], np.cumsum(pieces)])
    total = cumulative[-1]
    if total <= 0.0:
        return ToolPath(np.repeat(vertices_m[:1], intervals + 1, axis=0))
    targets = np.linspace(0.0, total, intervals + 1)
    points = np.column_stack([np.interp(targets, cumulative, vertices_m[:, c]) for c in range(3)])
    return ToolPath(points)


def _segment_is_clear(
    p_a: np.ndarray,
    p_b: np.ndarray,
    radius_m: float,
    obstacles: list[tuple[coal.CollisionGeometry, coal.Transform3s]],
) -> bool:
    length = float(np.linalg.norm(p_b - p_a))
    if length < 1e-9:
        geometry: coal.CollisionGeometry = coal.Sphere(radius_m)
        rotation = np.eye(3)
    else:
        geometry = coal.Capsule(radius_m, length)
        axis = (p_b - p_a) / length
        rotation = coal.Quaternion.FromTwoVectors(np.array([0.0, 0.0, 1.0]), axis).matrix()
    pose = coal.Transform3s(rotation, (p_a + p_b) / 2.0)
    request, result = coal.DistanceRequest(), coal.DistanceResult()
    for obstacle_geometry, obstacle_pose in obstacles:
        result.clear()
        if coal.distance(geometry, pose, obstacle_geometry, obstacle_pose, request, result) <= 0.0:
            return False
    return True


def plan_tool_path(
    start_m: np.ndarray,
    goal_m: np.ndarray,
    task_basis: np.ndarray,
    clearance_radius_m: float,
    obstacles: list[tuple[coal.CollisionGeometry, coal.Transform3s]],
    workspace_center_m: np.ndarray,
    workspace_radius_m: float,
) -> np.ndarray:
    """Vertices (k, 3) of the straight line when it is clear; otherwise of the shortest clear
    path through one via point.

    Via points are searched in the task subspace (columns of `task_basis`, (3, r)), around the
    middle of the line, inside the reachable ball. When nothing clear is found the straight line
    is kept: the escape term then has to make room on its own.
    """
    straight = np.array([start_m, goal_m])
    if _segment_is_clear(start_m, goal_m, clearance_radius_m, obstacles):
        return straight
    line = goal_m - start_m
    length = float(np.linalg.norm(line))
    direction = line / length if length > 0 else np.zeros(3)
    # Directions in the task subspace perpendicular to the line.
    perpendicular = task_basis - np.outer(direction, direction @ task_basis)
    u, s, _ = np.linalg.svd(perpendicular, full_matrices=False)
    normals = u[:, s > 1e-6]
    if normals.shape[1] == 0:
        return straight
    angles = (
        np.linspace(0.0, 2.0 * math.pi, 16, endpoint=False)
        if normals.shape[1] > 1
        else np.array([0.0, math.pi])
    )
    best: np.ndarray | None = None
    best_length = math.inf
    for along in (0.5, 0.35, 0.65):
        base = start_m + along * line
        for offset_m in (0.15, 0.3, 0.45, 0.6, 0.8, 1.0):
            for angle in angles:
                if normals.shape[1] > 1:
                    offset = math.cos(angle) * normals[:, 0] + math.sin(angle) * normals[:, 1]
                else:
                    offset = normals[:, 0] * math.cos(angle)
                via = base + offset_m * offset
                if np.linalg.norm(via - workspace_center_m) > workspace_radius_m:
                    continue
                length = float(np.linalg.norm(via - start_m) + np.linalg.norm(goal_m - via))
                if length >= best_length:
                    continue
                if _segment_is_clear(
                    start_m, via, clearance_radius_m, obstacles
                ) and _segment_is_clear(via, goal_m, clearance_radius_m, obstacles):
                    best, best_length = np.array([start_m, via, goal_m]), length
        if best is not None:
            return best
    return straight
