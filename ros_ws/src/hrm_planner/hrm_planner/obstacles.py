"""Obstacles as coal geometry with constant-velocity poses; a vectorized AABB set for broadphase.

Conventions (SCENARIO_FORMAT.md): box sizes are full edge lengths; a capsule's length is its axis
segment without the caps, along its local z; R = Rz(yaw) Ry(pitch) Rx(roll); the pose at time t is
position_m + velocity_m_s * t with constant orientation, so AABB half-extents never change.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import coal
import numpy as np

from hrm_planner.scenario import ObstacleSpec

SMALL_SET = 32  # obstacle count up to which the broadphase skips its first (union box) pass


def rotation_from_rpy(roll_rad: float, pitch_rad: float, yaw_rad: float) -> np.ndarray:
    """R = Rz(yaw) Ry(pitch) Rx(roll) (fixed-axis x, y, z), shape (3, 3)."""
    cr, sr = math.cos(roll_rad), math.sin(roll_rad)
    cp, sp = math.cos(pitch_rad), math.sin(pitch_rad)
    cy, sy = math.cos(yaw_rad), math.sin(yaw_rad)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


class Obstacle:
    """One obstacle: its coal shape (in its own frame), rotation and linear motion."""

    def __init__(self, spec: ObstacleSpec) -> None:
        self.spec = spec
        self.rotation = rotation_from_rpy(*spec.rpy_rad)  # world_R_obstacle (3, 3)
        self.rotation.setflags(write=False)
        self.position_m = np.array(spec.position_m, dtype=float)  # at t = 0, (3,)
        self.velocity_m_s = np.array(spec.velocity_m_s, dtype=float)  # (3,)
        self.position_m.setflags(write=False)
        self.velocity_m_s.setflags(write=False)
        self.geometry: coal.ShapeBase
        if spec.shape == 'sphere':
            assert spec.radius_m is not None
            self.geometry = coal.Sphere(spec.radius_m)
            half = np.full(3, spec.radius_m)
            bounding_radius = spec.radius_m
        elif spec.shape == 'box':
            assert spec.size_m is not None
            size = np.array(spec.size_m, dtype=float)
            self.geometry = coal.Box(*size)
            half = np.abs(self.rotation) @ (0.5 * size)
            bounding_radius = 0.5 * float(np.linalg.norm(size))
        else:
            assert spec.radius_m is not None and spec.length_m is not None
            self.geometry = coal.Capsule(spec.radius_m, spec.length_m)
            half = np.abs(self.rotation[:, 2]) * (0.5 * spec.length_m) + spec.radius_m
            bounding_radius = 0.5 * spec.length_m + spec.radius_m
        self.aabb_half_extent_m = half  # world-aligned, (3,)
        self.aabb_half_extent_m.setflags(write=False)
        self.bounding_radius_m = bounding_radius  # sphere about the frame origin holding the shape
        # whether the velocity is non-zero: read per control step, so not recomputed
        self.is_moving = bool(np.any(self.velocity_m_s != 0.0))

    def position_at(self, t_s: float) -> np.ndarray:
        """Center of the obstacle frame at time t [m], shape (3,)."""
        return self.position_m + self.velocity_m_s * t_s

    def transform_at(self, t_s: float) -> coal.Transform3s:
        """world_T_obstacle at time t."""
        return coal.Transform3s(self.rotation, self.position_at(t_s))

    def aabb_at(self, t_s: float) -> tuple[np.ndarray, np.ndarray]:
        """World axis-aligned bounding box (lower, upper) at time t [m]."""
        center = self.position_at(t_s)
        return center - self.aabb_half_extent_m, center + self.aabb_half_extent_m


class ObstacleSet:
    """All obstacles of a scenario with their AABBs as arrays, for a one-expression broadphase."""

    def __init__(self, obstacles: Sequence[ObstacleSpec | Obstacle]) -> None:
        self.obstacles = tuple(o if isinstance(o, Obstacle) else Obstacle(o) for o in obstacles)
        n = len(self.obstacles)
        self.positions_m = np.array([o.position_m for o in self.obstacles]).reshape(n, 3)
        self.velocities_m_s = np.array([o.velocity_m_s for o in self.obstacles]).reshape(n, 3)
        self.half_extents_m = np.array([o.aabb_half_extent_m for o in self.obstacles]).reshape(
            n, 3
        )
        self.bounding_radii_m = np.array([o.bounding_radius_m for o in self.obstacles])
        for array in (
            self.positions_m,
            self.velocities_m_s,
            self.half_extents_m,
            self.bounding_radii_m,
        ):
            array.setflags(write=False)
        self.any_moving = bool(np.any(self.velocities_m_s != 0.0))
        # Stacked bounds (6, n) = [lower; -upper] at t = 0: "box k overlaps obstacle j" is then the
        # single comparison bounds[:, j] <= [upper_k; -lower_k] on all six rows.
        lower0, upper0 = self.aabbs_at(0.0)
        self._bounds0 = np.concatenate((lower0.T, -upper0.T))
        self._bounds_velocity = np.concatenate((self.velocities_m_s.T, -self.velocities_m_s.T))
        self._bounds = self._bounds0.copy()
        self._centers_m = self.positions_m.copy()

    def __len__(self) -> int:
        return len(self.obstacles)

    def __getitem__(self, index: int) -> Obstacle:
        return self.obstacles[index]

    def centers_at(self, t_s: float) -> np.ndarray:
        """Obstacle centers at time t, shape (n, 3); a buffer reused by the next call."""
        if self.any_moving:
            np.multiply(self.velocities_m_s, t_s, out=self._centers_m)
            self._centers_m += self.positions_m
        return self._centers_m

    def aabbs_at(self, t_s: float) -> tuple[np.ndarray, np.ndarray]:
        """World AABBs at time t: lower and upper bounds, each (n, 3)."""
        centers = self.positions_m + self.velocities_m_s * t_s
        return centers - self.half_extents_m, centers + self.half_extents_m

    def candidate_pairs(
        self, lower_m: np.ndarray, upper_m: np.ndarray, t_s: float
    ) -> tuple[np.ndarray, np.ndarray]:
        """(rows, obstacle indices) of every box of the (k, 3) bounds [lower_m, upper_m] whose
        box overlaps (or touches) an obstacle's AABB at time t, sorted by row.

        A few numpy expressions whatever n; above SMALL_SET obstacles a first pass against the
        union box of the k boxes keeps only the obstacles near the arm.
        """
        bounds = self._bounds
        if self.any_moving:
            np.multiply(self._bounds_velocity, t_s, out=bounds)
            bounds += self._bounds0
        boxes = np.concatenate((upper_m, -lower_m), axis=1).T  # (6, k) [upper; -lower]
        if bounds.shape[1] <= SMALL_SET:
            return np.nonzero((bounds[:, None, :] <= boxes[:, :, None]).all(axis=0))
        kept = np.flatnonzero((bounds <= boxes.max(axis=1)[:, None]).all(axis=0))
        if kept.size == 0:
            return kept, kept
        rows, columns = np.nonzero((bounds[:, None, kept] <= boxes[:, :, None]).all(axis=0))
        return rows, kept[columns]
