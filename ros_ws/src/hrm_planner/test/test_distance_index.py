"""Tests of hrm_planner.distance_index: H_dmin equals the brute-force minimum, witnesses and
normals are consistent, the marker-point baseline is within its sampling error and costs more."""

from __future__ import annotations

import math

import coal
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hrm_planner.distance_index import (
    BruteForceDistanceIndex,
    ClosestPair,
    MarkerPointDistanceIndex,
    PreselectedDistanceIndex,
    segment_frame,
)
from hrm_planner.errors import PlannerError
from hrm_planner.geometry_errors import DistanceIndexError
from hrm_planner.obstacles import rotation_from_rpy
from hrm_planner.scenario import ObstacleSpec

seeds = st.integers(0, 2**32 - 1)


def random_arm(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A chain of 8 segments (some zero length) and radii: p_a (8, 3), p_b (8, 3), radii (8,)."""
    steps = rng.normal(0.0, 0.4, (8, 3))
    steps[rng.random(8) < 0.15] = 0.0
    points = np.vstack([np.zeros(3), np.cumsum(steps, axis=0)])
    return points[:-1].copy(), points[1:].copy(), rng.uniform(0.0, 0.1, 8)


def random_obstacles(rng: np.random.Generator, p_a: np.ndarray, n: int) -> list[ObstacleSpec]:
    """Obstacles of all three shapes near the arm, half of them moving."""
    specs = []
    for _ in range(n):
        position = tuple(p_a[rng.integers(1, 8)] + rng.normal(0.0, 0.3, 3))
        velocity = tuple(rng.normal(0.0, 0.05, 3)) if rng.random() < 0.5 else (0.0, 0.0, 0.0)
        rpy = tuple(rng.uniform(-math.pi, math.pi, 3))
        shape = rng.choice(['sphere', 'box', 'capsule'])
        if shape == 'sphere':
            specs.append(
                ObstacleSpec('sphere', position, velocity, rpy, radius_m=rng.uniform(0.0, 0.2))
            )
        elif shape == 'box':
            specs.append(
                ObstacleSpec(
                    'box', position, velocity, rpy, size_m=tuple(rng.uniform(0.01, 0.4, 3))
                )
            )
        else:
            specs.append(
                ObstacleSpec(
                    'capsule',
                    position,
                    velocity,
                    rpy,
                    radius_m=rng.uniform(0.0, 0.1),
                    length_m=rng.uniform(0.0, 0.5),
                )
            )
    return specs


def _key(pair: ClosestPair) -> tuple[int, int]:
    return pair.segment_index, pair.obstacle_index


@settings(max_examples=300, deadline=None, derandomize=True)
@given(seeds, st.integers(1, 6), st.floats(0.0, 0.3), st.floats(0.0, 5.0))
def test_h_dmin_equals_brute_force(seed: int, n: int, threshold_m: float, t_s: float) -> None:
    """Below the threshold H_dmin is the all-pairs exact minimum and the pair sets agree;
    above it the report is safe."""
    rng = np.random.default_rng(seed)
    p_a, p_b, radii = random_arm(rng)
    specs = random_obstacles(rng, p_a, n)
    brute = BruteForceDistanceIndex(radii, specs, threshold_m)
    report = PreselectedDistanceIndex(radii, specs, threshold_m).query(p_a, p_b, t_s)
    true_min = brute.min_clearance_m(p_a, p_b, t_s)
    if true_min < threshold_m:
        assert abs(report.h_dmin_m - true_min) <= 1e-9
        reference = brute.query(p_a, p_b, t_s)
        assert {_key(p) for p in report.pairs} == {_key(p) for p in reference.pairs}
        by_key = {_key(p): p.clearance_m for p in reference.pairs}
        for pair in report.pairs:
            assert abs(pair.clearance_m - by_key[_key(pair)]) <= 1e-9
        assert not report.safe and report.closest == report.pairs[0]
    else:
        assert report.safe and report.pairs == () and report.h_dmin_m == math.inf
    assert report.narrowphase_calls <= report.candidates <= 7 * n
    assert [p.clearance_m for p in report.pairs] == sorted(p.clearance_m for p in report.pairs)


@settings(max_examples=150, deadline=None, derandomize=True)
@given(seeds, st.floats(0.0, 5.0))
def test_witness_points_and_normal_are_consistent(seed: int, t_s: float) -> None:
    """p_segment - p_obstacle = clearance * normal, the normal is unit and both points lie on
    their surfaces (a point of the segment capsule is at distance radius from its axis)."""
    rng = np.random.default_rng(seed)
    p_a, p_b, radii = random_arm(rng)
    specs = random_obstacles(rng, p_a, 4)
    for index in (
        PreselectedDistanceIndex(radii, specs, 10.0),
        BruteForceDistanceIndex(radii, specs, 10.0),
    ):
        for pair in index.query(p_a, p_b, t_s).pairs:
            assert abs(np.linalg.norm(pair.normal) - 1.0) < 1e-9
            np.testing.assert_allclose(
                pair.point_on_segment_m - pair.point_on_obstacle_m,
                pair.clearance_m * pair.normal,
                atol=1e-6,
            )
            s = pair.segment_index
            axis = p_b[s] - p_a[s]
            u = (
                0.0
                if not axis.any()
                else float(
                    np.clip((pair.point_on_segment_m - p_a[s]) @ axis / (axis @ axis), 0.0, 1.0)
                )
            )
            off_axis = np.linalg.norm(pair.point_on_segment_m - (p_a[s] + u * axis))
            assert abs(off_axis - radii[s]) < 1e-6


@settings(max_examples=60, deadline=None, derandomize=True)
@given(seeds)
def test_normal_is_the_direction_that_increases_clearance(seed: int) -> None:
    """Moving the segment by eps along the reported normal raises that pair's clearance by eps."""
    rng = np.random.default_rng(seed)
    p_a, p_b, radii = random_arm(rng)
    specs = random_obstacles(rng, p_a, 3)
    index = PreselectedDistanceIndex(radii, specs, 10.0)
    eps = 1e-4
    for pair in index.query(p_a, p_b, 0.0).pairs:
        moved_a, moved_b = p_a.copy(), p_b.copy()
        moved_a[pair.segment_index] += eps * pair.normal
        moved_b[pair.segment_index] += eps * pair.normal
        moved = BruteForceDistanceIndex(radii, [specs[pair.obstacle_index]], 10.0).all_pairs(
            moved_a, moved_b, 0.0
        )
        after = next(p.clearance_m for p in moved if p.segment_index == pair.segment_index)
        assert after - pair.clearance_m == pytest.approx(eps, rel=0.02)


@settings(max_examples=100, deadline=None, derandomize=True)
@given(seeds, st.integers(2, 12))
def test_marker_index_within_sampling_error_and_costlier(seed: int, markers: int) -> None:
    """Marker clearance is never below the truth (a marker sphere lies inside the capsule) and,
    for separated pairs, above it by at most half the marker spacing; it makes 7 * n * markers
    narrowphase calls, more than the pre-selected index."""
    rng = np.random.default_rng(seed)
    p_a, p_b, radii = random_arm(rng)
    specs = random_obstacles(rng, p_a, 5)
    truth = {
        _key(p): p.clearance_m
        for p in BruteForceDistanceIndex(radii, specs, 100.0).all_pairs(p_a, p_b, 1.0)
    }
    marker = MarkerPointDistanceIndex(radii, specs, 100.0, markers).query(p_a, p_b, 1.0)
    assert len(marker.pairs) == 7 * 5
    for pair in marker.pairs:
        s = pair.segment_index
        half_spacing = 0.5 * np.linalg.norm(p_b[s] - p_a[s]) / (markers - 1)
        true_m = truth[_key(pair)]
        assert pair.clearance_m >= true_m - (1e-9 if true_m >= 0.0 else 1e-6)  # EPA tolerance
        if true_m >= 0.0:
            assert pair.clearance_m <= true_m + half_spacing + 1e-9
    assert marker.narrowphase_calls == 7 * 5 * markers
    pre = PreselectedDistanceIndex(radii, specs, 0.05).query(p_a, p_b, 1.0)
    assert pre.narrowphase_calls < marker.narrowphase_calls


def test_marker_index_misses_the_minimum_between_markers() -> None:
    """A sphere between two markers: the marker index over-estimates, H_dmin is exact."""
    p_a = np.array([[0.0, 0.0, -1.0]] + [[0.0, 0.0, 0.0]] + [[1.0, 0.0, 0.0]] * 6)
    p_b = np.array([[0.0, 0.0, 0.0]] + [[1.0, 0.0, 0.0]] * 7)
    radii = [0.05] * 8
    sphere = [ObstacleSpec('sphere', (0.5, 0.2, 0.0), radius_m=0.1)]  # markers at 0 and 1 only
    exact = PreselectedDistanceIndex(radii, sphere, 1.0).query(p_a, p_b, 0.0)
    assert exact.h_dmin_m == pytest.approx(0.2 - 0.1 - 0.05, abs=1e-12)
    marker = MarkerPointDistanceIndex(radii, sphere, 1.0, markers_per_segment=2)
    assert marker.query(p_a, p_b, 0.0).h_dmin_m == pytest.approx(
        math.hypot(0.5, 0.2) - 0.15, abs=1e-12
    )


def test_zero_length_segment_is_a_sphere() -> None:
    """A segment with p_a == p_b has the clearance of a sphere of its radius."""
    p = np.array([0.3, -0.2, 0.5])
    p_a = np.tile(p, (8, 1))
    radii = [0.07] * 8
    box = ObstacleSpec('box', (1.0, 0.5, 0.0), rpy_rad=(0.3, 0.2, 0.1), size_m=(0.2, 0.3, 0.4))
    report = PreselectedDistanceIndex(radii, [box], 5.0).query(p_a, p_a.copy(), 0.0)
    request = coal.DistanceRequest()
    request.enable_signed_distance = True
    box_pose = coal.Transform3s(rotation_from_rpy(*box.rpy_rad), np.array(box.position_m))
    expected = coal.distance(
        coal.Sphere(0.07),
        coal.Transform3s(np.eye(3), p),
        coal.Box(0.2, 0.3, 0.4),
        box_pose,
        request,
        coal.DistanceResult(),
    )
    assert {p.segment_index for p in report.pairs} == set(range(1, 8))
    for pair in report.pairs:
        assert pair.clearance_m == pytest.approx(expected, abs=1e-9)


def test_penetration_is_negative_and_reported_at_zero_threshold() -> None:
    """A sphere sunk into a segment gives a negative clearance, reported even with threshold 0,
    and its normal points from the sphere toward the segment axis."""
    p_a = np.array([[0.0, 0.0, -1.0]] + [[0.0, 0.0, 0.0]] * 7)
    p_b = np.array([[0.0, 0.0, 0.0]] + [[1.0, 0.0, 0.0]] * 7)
    radii = [0.1] * 8
    sphere = [ObstacleSpec('sphere', (0.5, 0.0, -0.15), radius_m=0.1)]
    report = PreselectedDistanceIndex(radii, sphere, 0.0).query(p_a, p_b, 0.0)
    assert report.h_dmin_m == pytest.approx(0.15 - 0.2, abs=1e-12)
    np.testing.assert_allclose(report.pairs[0].normal, [0.0, 0.0, 1.0], atol=1e-12)
    assert len(report.pairs) == 7


def test_sphere_centered_on_the_axis_still_has_a_normal() -> None:
    """Zero distance between the axis and the obstacle center: the normal is a unit vector
    perpendicular to the segment."""
    p_a = np.array([[0.0, 0.0, -1.0]] + [[0.0, 0.0, 0.0]] * 7)
    p_b = np.array([[0.0, 0.0, 0.0]] + [[1.0, 0.0, 0.0]] * 7)
    sphere = [ObstacleSpec('sphere', (0.5, 0.0, 0.0), radius_m=0.1)]
    pair = PreselectedDistanceIndex([0.1] * 8, sphere, 0.0).query(p_a, p_b, 0.0).pairs[0]
    assert pair.clearance_m == pytest.approx(-0.2, abs=1e-12)
    assert abs(np.linalg.norm(pair.normal) - 1.0) < 1e-12 and abs(pair.normal[0]) < 1e-12


def test_coaxial_capsule_gets_a_fallback_normal() -> None:
    """coal returns a zero normal for a capsule lying on the segment axis; every index still
    reports a finite unit normal."""
    p_a = np.array([[0.0, 0.0, -1.0]] + [[0.0, 0.0, 0.0]] * 7)
    p_b = np.array([[0.0, 0.0, 0.0]] + [[0.0, 0.0, 1.0]] * 7)
    coaxial = [ObstacleSpec('capsule', (0.0, 0.0, 0.5), radius_m=0.1, length_m=0.4)]
    request, result = coal.DistanceRequest(), coal.DistanceResult()
    request.enable_signed_distance = True
    coal.distance(
        coal.Capsule(0.1, 1.0),
        coal.Transform3s(),
        coal.Capsule(0.1, 0.4),
        coal.Transform3s(),
        request,
        result,
    )
    assert not result.normal.any()  # the case the fallback exists for
    for cls in (PreselectedDistanceIndex, BruteForceDistanceIndex, MarkerPointDistanceIndex):
        report = cls([0.1] * 8, coaxial, 0.05).query(p_a, p_b, 0.0)
        assert len(report.pairs) == 7 and report.h_dmin_m < 0.0
        for pair in report.pairs:
            assert np.all(np.isfinite(pair.normal))
            assert abs(np.linalg.norm(pair.normal) - 1.0) < 1e-12


def test_moving_obstacle_reaches_the_arm() -> None:
    """An obstacle approaching at 0.1 m/s is safe at t = 0 and 0.02 m away at t = 10 s."""
    p_a = np.array([[0.0, 0.0, -1.0]] + [[0.0, 0.0, 0.0]] * 7)
    p_b = np.array([[0.0, 0.0, 0.0]] + [[1.0, 0.0, 0.0]] * 7)
    sphere = [ObstacleSpec('sphere', (0.5, 1.22, 0.0), (0.0, -0.1, 0.0), radius_m=0.1)]
    index = PreselectedDistanceIndex([0.1] * 8, sphere, 0.05)
    assert index.query(p_a, p_b, 0.0).safe
    assert index.query(p_a, p_b, 10.0).h_dmin_m == pytest.approx(0.02, abs=1e-12)


def test_base_segment_is_excluded() -> None:
    """An obstacle touching only segment 0 (the base column) leaves the arm safe."""
    p_a = np.array([[0.0, 0.0, -1.0]] + [[0.0, 0.0, 0.0]] * 7)
    p_b = np.array([[0.0, 0.0, 0.0]] + [[1.0, 0.0, 0.0]] * 7)
    sphere = [ObstacleSpec('sphere', (0.0, 0.0, -0.6), radius_m=0.1)]
    for cls in (PreselectedDistanceIndex, BruteForceDistanceIndex, MarkerPointDistanceIndex):
        assert cls([0.1] * 8, sphere, 0.05).query(p_a, p_b, 0.0).safe


def test_no_obstacles_is_safe() -> None:
    """Without obstacles every index reports safe with no narrowphase work."""
    p_a, p_b, radii = random_arm(np.random.default_rng(0))
    for cls in (PreselectedDistanceIndex, BruteForceDistanceIndex, MarkerPointDistanceIndex):
        report = cls(radii, [], 0.05).query(p_a, p_b, 0.0)
        assert report.safe and report.h_dmin_m == math.inf and report.closest is None
        assert report.narrowphase_calls == 0 and report.min_clearance_m == math.inf
    assert BruteForceDistanceIndex(radii, [], 0.05).min_clearance_m(p_a, p_b, 0.0) == math.inf


def test_brute_force_report_carries_the_true_minimum() -> None:
    """BruteForce's report min_clearance_m is the all-pairs minimum even when safe."""
    p_a = np.array([[0.0, 0.0, -1.0]] + [[0.0, 0.0, 0.0]] * 7)
    p_b = np.array([[0.0, 0.0, 0.0]] + [[1.0, 0.0, 0.0]] * 7)
    sphere = [ObstacleSpec('sphere', (0.5, 1.0, 0.0), radius_m=0.1)]
    report = BruteForceDistanceIndex([0.1] * 8, sphere, 0.05).query(p_a, p_b, 0.0)
    assert report.safe and report.min_clearance_m == pytest.approx(0.8, abs=1e-12)


@settings(max_examples=100, deadline=None, derandomize=True)
@given(st.lists(st.floats(-2, 2), min_size=6, max_size=6))
def test_segment_frame_is_a_rotation_with_z_along_the_axis(values: list[float]) -> None:
    """The segment frame is orthonormal, right-handed, z along p_a -> p_b, origin at the center."""
    p_a, p_b = np.array(values[:3]), np.array(values[3:])
    R, center, half_length = segment_frame(p_a, p_b)
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
    assert abs(np.linalg.det(R) - 1.0) < 1e-12
    np.testing.assert_allclose(center, 0.5 * (p_a + p_b), atol=1e-15)
    assert half_length == pytest.approx(0.5 * np.linalg.norm(p_b - p_a), abs=1e-15)
    if half_length > 1e-9:
        np.testing.assert_allclose(center + half_length * R[:, 2], p_b, atol=1e-12)


def test_bad_arguments_raise_with_the_data() -> None:
    """Wrong radii, threshold, point shapes or marker count raise DistanceIndexError."""
    with pytest.raises(DistanceIndexError, match='radii_m'):
        PreselectedDistanceIndex([0.1] * 7, [], 0.05)
    with pytest.raises(DistanceIndexError, match='radii_m'):
        BruteForceDistanceIndex([0.1] * 7 + [-0.1], [], 0.05)
    with pytest.raises(DistanceIndexError, match='threshold_m'):
        PreselectedDistanceIndex([0.1] * 8, [], -1.0)
    with pytest.raises(DistanceIndexError, match='markers_per_segment'):
        MarkerPointDistanceIndex([0.1] * 8, [], 0.05, markers_per_segment=0)
    with pytest.raises(DistanceIndexError, match=r'p_a_m/p_b_m') as caught:
        PreselectedDistanceIndex([0.1] * 8, [], 0.05).query(
            np.zeros((7, 3)), np.zeros((8, 3)), 0.0
        )
    assert isinstance(caught.value, PlannerError)


def _sphere_scene(
    rng: np.random.Generator, p_a: np.ndarray, p_b: np.ndarray, n: int
) -> list[ObstacleSpec]:
    """Spheres near the arm, some sunk into a segment, some moving."""
    specs = []
    for _ in range(n):
        s = int(rng.integers(1, 8))
        on_axis = p_a[s] + rng.uniform() * (p_b[s] - p_a[s])
        position = on_axis + rng.normal(0.0, rng.choice([0.03, 0.2]), 3)
        velocity = (0.0, 0.0, 0.0) if rng.random() < 0.6 else tuple(rng.normal(0.0, 0.05, 3))
        specs.append(
            ObstacleSpec('sphere', tuple(position), velocity, radius_m=rng.uniform(0.0, 0.2))
        )
    return specs


@settings(max_examples=200, deadline=None, derandomize=True)
@given(seeds, st.integers(1, 6), st.floats(0.0, 2.0))
def test_sphere_closed_form_equals_coal(seed: int, n: int, t_s: float) -> None:
    """Spheres skip coal: the same pairs, clearances, witness points and normals as coal gives
    them (the brute-force index's coal calls) to 1e-12, penetration and zero-length segments
    included."""
    rng = np.random.default_rng(seed)
    p_a, p_b, radii = random_arm(rng)
    specs = _sphere_scene(rng, p_a, p_b, n)
    report = PreselectedDistanceIndex(radii, specs, 10.0).query(p_a, p_b, t_s)
    reference = BruteForceDistanceIndex(radii, specs, 10.0).query(p_a, p_b, t_s)
    assert [_key(p) for p in report.pairs] == [_key(p) for p in reference.pairs]
    assert report.narrowphase_calls == len(report.pairs)
    for pair, expected in zip(report.pairs, reference.pairs, strict=True):
        assert abs(pair.clearance_m - expected.clearance_m) <= 1e-12
        for got, want in (
            (pair.point_on_segment_m, expected.point_on_segment_m),
            (pair.point_on_obstacle_m, expected.point_on_obstacle_m),
            (pair.normal, expected.normal),
        ):
            np.testing.assert_allclose(got, want, rtol=0.0, atol=1e-12)


@pytest.mark.parametrize('fraction', [0.0, 0.3, 1.0])
@pytest.mark.parametrize(
    'axis', [(1.0, 0.0, 0.0), (0.0, 0.0, 1.0), (0.3, 0.4, 0.5), (0.0, 0.0, 0.0)]
)
def test_sphere_centred_on_the_axis_gets_the_segment_frame_normal(
    fraction: float, axis: tuple[float, float, float]
) -> None:
    """A sphere centre exactly on a segment axis (any normal would do): the closed form takes
    the segment frame's x axis, as coal does there; clearance -(r + R), witness points a radius
    from the centre along it."""
    p_a = np.array([[0.0, 0.0, -1.0]] + [[0.0, 0.0, 0.0]] * 7)
    p_b = np.array([[0.0, 0.0, 0.0]] + [list(axis)] * 7)
    center = fraction * p_b[1]
    sphere = [ObstacleSpec('sphere', tuple(center), radius_m=0.1)]
    for pair in PreselectedDistanceIndex([0.05] * 8, sphere, 0.0).query(p_a, p_b, 0.0).pairs:
        normal = segment_frame(p_a[pair.segment_index], p_b[pair.segment_index])[0][:, 0]
        assert pair.clearance_m == pytest.approx(-0.15, abs=1e-12)
        np.testing.assert_allclose(pair.normal, normal, atol=1e-15)
        np.testing.assert_allclose(pair.point_on_segment_m, center - 0.05 * normal, atol=1e-15)
        np.testing.assert_allclose(pair.point_on_obstacle_m, center + 0.1 * normal, atol=1e-15)


@settings(max_examples=100, deadline=None, derandomize=True)
@given(seeds, st.floats(0.0, 0.3))
def test_mixed_shapes_keep_the_pairs_and_bounds(seed: int, threshold_m: float) -> None:
    """With spheres among boxes and capsules the pre-selected index still reports the brute
    force's pairs and clearances, and its min_clearance_m bounds the true minimum from above."""
    rng = np.random.default_rng(seed)
    p_a, p_b, radii = random_arm(rng)
    specs = random_obstacles(rng, p_a, 4) + _sphere_scene(rng, p_a, p_b, 3)
    report = PreselectedDistanceIndex(radii, specs, threshold_m).query(p_a, p_b, 0.5)
    brute = BruteForceDistanceIndex(radii, specs, threshold_m)
    reference = brute.query(p_a, p_b, 0.5)
    assert [_key(p) for p in report.pairs] == [_key(p) for p in reference.pairs]
    for pair, expected in zip(report.pairs, reference.pairs, strict=True):
        assert abs(pair.clearance_m - expected.clearance_m) <= 1e-9
    assert report.min_clearance_m >= brute.min_clearance_m(p_a, p_b, 0.5) - 1e-9
