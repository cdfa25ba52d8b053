"""Tests of hrm_planner.obstacles: coal shapes, rotation convention, motion, AABBs, broadphase."""

from __future__ import annotations

import itertools
import math

import coal
import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from hrm_planner.obstacles import SMALL_SET, Obstacle, ObstacleSet, rotation_from_rpy
from hrm_planner.scenario import ObstacleSpec

angles = st.floats(-math.pi, math.pi, allow_nan=False)
rpys = st.tuples(angles, angles, angles)


def _rx(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def _ry(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def _rz(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


@settings(max_examples=100, deadline=None, derandomize=True)
@given(rpys)
def test_rotation_is_rz_ry_rx(rpy: tuple[float, float, float]) -> None:
    """R = Rz(yaw) Ry(pitch) Rx(roll), a proper rotation."""
    R = rotation_from_rpy(*rpy)
    np.testing.assert_allclose(R, _rz(rpy[2]) @ _ry(rpy[1]) @ _rx(rpy[0]), atol=1e-15)
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-14)
    assert abs(np.linalg.det(R) - 1.0) < 1e-14


def test_coal_geometry_follows_the_format() -> None:
    """Box from full edge lengths, capsule length without caps along z, sphere radius."""
    box = Obstacle(ObstacleSpec('box', (0, 0, 0), size_m=(0.2, 0.4, 0.6)))
    assert isinstance(box.geometry, coal.Box)
    np.testing.assert_array_equal(box.geometry.halfSide, [0.1, 0.2, 0.3])
    capsule = Obstacle(ObstacleSpec('capsule', (0, 0, 0), radius_m=0.05, length_m=0.4))
    assert isinstance(capsule.geometry, coal.Capsule)
    assert (capsule.geometry.radius, capsule.geometry.halfLength) == (0.05, 0.2)
    np.testing.assert_array_equal(capsule.aabb_half_extent_m, [0.05, 0.05, 0.25])
    sphere = Obstacle(ObstacleSpec('sphere', (0, 0, 0), radius_m=0.3))
    assert isinstance(sphere.geometry, coal.Sphere) and sphere.geometry.radius == 0.3
    np.testing.assert_array_equal(sphere.aabb_half_extent_m, [0.3, 0.3, 0.3])


def test_linear_motion_and_transform() -> None:
    """Pose at t is position + velocity * t with the constant rotation."""
    spec = ObstacleSpec(
        'box', (1.0, 2.0, 3.0), (0.1, -0.2, 0.0), (0.1, 0.2, 0.3), size_m=(1, 1, 1)
    )
    o = Obstacle(spec)
    assert o.is_moving
    np.testing.assert_array_equal(o.position_at(10.0), [1.0 + 0.1 * 10.0, 2.0 - 0.2 * 10.0, 3.0])
    tf = o.transform_at(10.0)
    np.testing.assert_array_equal(tf.getTranslation(), o.position_at(10.0))
    np.testing.assert_array_equal(tf.getRotation(), rotation_from_rpy(0.1, 0.2, 0.3))
    assert not Obstacle(ObstacleSpec('sphere', (0, 0, 0), radius_m=1.0)).is_moving


@settings(max_examples=100, deadline=None, derandomize=True)
@given(rpys, st.tuples(*[st.floats(0.0, 2.0)] * 3))
def test_box_aabb_is_the_hull_of_its_corners(
    rpy: tuple[float, float, float], size: tuple[float, float, float]
) -> None:
    """A rotated box's AABB is exactly the bounds of its 8 rotated corners."""
    o = Obstacle(ObstacleSpec('box', (0.5, -0.5, 1.0), rpy_rad=rpy, size_m=size))
    half = 0.5 * np.array(size)
    corners = np.array(
        [
            o.position_m + o.rotation @ (half * np.array(signs))
            for signs in itertools.product((-1, 1), repeat=3)
        ]
    )
    lower, upper = o.aabb_at(0.0)
    np.testing.assert_allclose(lower, corners.min(axis=0), atol=1e-12)
    np.testing.assert_allclose(upper, corners.max(axis=0), atol=1e-12)


@settings(max_examples=100, deadline=None, derandomize=True)
@given(rpys, st.floats(0.0, 1.0), st.floats(0.0, 2.0))
def test_capsule_aabb_is_exact(
    rpy: tuple[float, float, float], radius: float, length: float
) -> None:
    """A capsule's AABB is its axis end points' bounds grown by the radius."""
    o = Obstacle(
        ObstacleSpec('capsule', (0.0, 1.0, 2.0), rpy_rad=rpy, radius_m=radius, length_m=length)
    )
    axis = o.rotation[:, 2] * (0.5 * length)
    ends = np.array([o.position_m + axis, o.position_m - axis])
    lower, upper = o.aabb_at(0.0)
    np.testing.assert_allclose(lower, ends.min(axis=0) - radius, atol=1e-12)
    np.testing.assert_allclose(upper, ends.max(axis=0) + radius, atol=1e-12)


def _random_specs(rng: np.random.Generator, n: int, spread_m: float) -> list[ObstacleSpec]:
    specs = []
    for i in range(n):
        position = tuple(rng.uniform(-spread_m, spread_m, 3))
        velocity = tuple(rng.normal(0.0, 0.1, 3)) if i % 2 else (0.0, 0.0, 0.0)
        rpy = tuple(rng.uniform(-math.pi, math.pi, 3))
        shape = ('sphere', 'box', 'capsule')[i % 3]
        if shape == 'sphere':
            specs.append(
                ObstacleSpec(shape, position, velocity, rpy, radius_m=rng.uniform(0, 0.3))
            )
        elif shape == 'box':
            specs.append(
                ObstacleSpec(shape, position, velocity, rpy, size_m=tuple(rng.uniform(0, 0.5, 3)))
            )
        else:
            specs.append(
                ObstacleSpec(
                    shape,
                    position,
                    velocity,
                    rpy,
                    radius_m=rng.uniform(0, 0.2),
                    length_m=rng.uniform(0, 0.6),
                )
            )
    return specs


def test_set_arrays_match_the_obstacles() -> None:
    """The set's positions, velocities, AABBs and centers agree with each obstacle."""
    specs = _random_specs(np.random.default_rng(3), 12, 2.0)
    obstacle_set = ObstacleSet(specs)
    assert len(obstacle_set) == 12 and obstacle_set.any_moving
    lower, upper = obstacle_set.aabbs_at(2.5)
    centers = obstacle_set.centers_at(2.5)
    for j, spec in enumerate(specs):
        o = obstacle_set[j]
        assert o.spec == spec
        lo, hi = o.aabb_at(2.5)
        np.testing.assert_array_equal(lower[j], lo)
        np.testing.assert_array_equal(upper[j], hi)
        np.testing.assert_array_equal(centers[j], o.position_at(2.5))


def test_set_accepts_obstacles_and_specs() -> None:
    """Obstacle instances are kept as they are; specs are built; empty sets work."""
    obstacle = Obstacle(ObstacleSpec('sphere', (0, 0, 0), radius_m=1.0))
    mixed = ObstacleSet([obstacle, ObstacleSpec('sphere', (5, 0, 0), radius_m=1.0)])
    assert mixed[0] is obstacle and not mixed.any_moving
    rows, columns = ObstacleSet([]).candidate_pairs(np.zeros((7, 3)), np.ones((7, 3)), 0.0)
    assert rows.size == 0 and columns.size == 0


def _pairs_by_loop(
    obstacle_set: ObstacleSet, lower: np.ndarray, upper: np.ndarray, t_s: float
) -> list[tuple[int, int]]:
    out = []
    for k in range(len(lower)):
        for j, o in enumerate(obstacle_set.obstacles):
            lo, hi = o.aabb_at(t_s)
            if np.all(lower[k] <= hi) and np.all(upper[k] >= lo):
                out.append((k, j))
    return out


@settings(max_examples=40, deadline=None, derandomize=True)
@given(
    st.integers(0, 2**32 - 1),
    st.sampled_from([1, 5, SMALL_SET, SMALL_SET + 1, 200]),
    st.floats(0.0, 20.0),
)
def test_candidate_pairs_equal_the_pairwise_test(seed: int, n: int, t_s: float) -> None:
    """The vectorized broadphase finds exactly the overlapping (box, obstacle) pairs."""
    rng = np.random.default_rng(seed)
    obstacle_set = ObstacleSet(_random_specs(rng, n, 3.0))
    lower = rng.uniform(-3.0, 3.0, (7, 3))
    upper = lower + rng.uniform(0.0, 1.5, (7, 3))
    rows, columns = obstacle_set.candidate_pairs(lower, upper, t_s)
    assert list(zip(rows.tolist(), columns.tolist(), strict=True)) == _pairs_by_loop(
        obstacle_set, lower, upper, t_s
    )


def test_touching_boxes_count_as_overlapping() -> None:
    """A box whose face touches an obstacle's AABB is a candidate (no pair is lost at equality)."""
    obstacle_set = ObstacleSet([ObstacleSpec('sphere', (1.0, 0.0, 0.0), radius_m=0.5)])
    lower = np.array([[-1.0, -1.0, -1.0]])
    rows, _ = obstacle_set.candidate_pairs(lower, np.array([[0.5, 1.0, 1.0]]), 0.0)
    assert rows.tolist() == [0]
    rows, _ = obstacle_set.candidate_pairs(lower, np.array([[0.4999, 1.0, 1.0]]), 0.0)
    assert rows.tolist() == []


@settings(max_examples=60, deadline=None, derandomize=True)
@given(rpys, st.sampled_from(['sphere', 'box', 'capsule']), st.integers(0, 10_000))
def test_bounding_sphere_holds_the_shape_tightly(
    rpy: tuple[float, float, float], shape: str, seed: int
) -> None:
    """From far points in every direction, coal's distance to the shape is never below
    far - bounding radius, and it reaches it along the shape's extreme point."""
    rng = np.random.default_rng(seed)
    size = tuple(rng.uniform(0.02, 0.5, 3))
    spec = ObstacleSpec(
        shape,
        (0.3, -0.2, 0.5),
        rpy_rad=rpy,
        radius_m=None if shape == 'box' else float(size[0]),
        length_m=float(size[1]) if shape == 'capsule' else None,
        size_m=size if shape == 'box' else None,
    )
    obstacle = Obstacle(spec)
    far_m = 10.0
    point = coal.Sphere(0.0)
    request, result = coal.DistanceRequest(), coal.DistanceResult()
    tightest = math.inf
    directions = rng.normal(size=(400, 3))
    extreme = (
        obstacle.rotation
        @ {
            'sphere': np.array([0.0, 0.0, 1.0]),
            'box': 0.5 * np.array(size) / np.linalg.norm(0.5 * np.array(size)),
            'capsule': np.array([0.0, 0.0, 1.0]),
        }[shape]
    )
    for u in [*directions / np.linalg.norm(directions, axis=1)[:, None], extreme]:
        result.clear()
        pose = coal.Transform3s(np.eye(3), obstacle.position_m + far_m * u)
        d = coal.distance(
            point, pose, obstacle.geometry, obstacle.transform_at(0.0), request, result
        )
        assert d >= far_m - obstacle.bounding_radius_m - 1e-9
        tightest = min(tightest, d - (far_m - obstacle.bounding_radius_m))
    assert tightest < 1e-6
