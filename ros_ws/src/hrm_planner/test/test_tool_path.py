"""Tool paths: uniform sampling, smooth derivatives, and the via-point search around obstacles."""

from __future__ import annotations

import coal
import numpy as np
import pytest

from hrm_planner.tool_path import (
    ToolPath,
    node_slopes,
    plan_tool_path,
    polyline_samples,
    sample_uniform,
)


def test_polyline_samples_are_uniform_in_arc_length() -> None:
    """An L-shaped polyline sampled at 10 intervals: equal steps, corners kept."""
    path = polyline_samples(np.array([[0.0, 0, 0], [1.0, 0, 0], [1.0, 1.0, 0]]), 10)
    steps = np.linalg.norm(np.diff(path.points_m, axis=0), axis=1)
    np.testing.assert_allclose(steps, 0.2, atol=1e-12)
    assert path.length_m == pytest.approx(2.0)
    np.testing.assert_allclose(path.at(0.5)[0], [1.0, 0.0, 0.0])


def test_derivative_matches_finite_difference_and_is_continuous() -> None:
    """d point / d sigma of a sampled circle agrees with its analytic derivative, no steps."""
    sigma = np.linspace(0, 1, 401)
    points = np.column_stack([np.cos(sigma), np.sin(sigma), sigma])
    path = ToolPath(points)
    for s in (0.1, 0.37, 0.8):
        _, slope = path.at(s)
        np.testing.assert_allclose(slope, [-np.sin(s), np.cos(s), 1.0], atol=1e-4)
    fine = [path.at(s)[1] for s in np.linspace(0.2, 0.21, 50)]
    # The curvature is 1: over 0.01/49 in sigma the slope may turn by ~2e-4, never step.
    assert np.abs(np.diff(fine, axis=0)).max() < 3e-4


def test_sample_uniform_hits_nodes_exactly() -> None:
    """At a grid node the value is the sample itself."""
    points = np.random.default_rng(0).normal(size=(11, 2))
    value, _ = sample_uniform(points, node_slopes(points), 0.3)
    np.testing.assert_allclose(value, points[3], atol=1e-12)


def _sphere(center: list[float], radius: float) -> list[tuple]:
    return [(coal.Sphere(radius), coal.Transform3s(np.eye(3), np.array(center)))]


def test_straight_line_kept_when_clear() -> None:
    """No obstacle in the way: the path is the straight segment."""
    vertices = plan_tool_path(
        np.zeros(3),
        np.array([1.0, 0, 0]),
        np.eye(3),
        0.05,
        _sphere([0.5, 1.0, 0.0], 0.1),
        np.zeros(3),
        5.0,
    )
    assert vertices.shape == (2, 3)


def test_via_point_found_around_a_sphere_in_the_task_plane() -> None:
    """A sphere on the line: one via point, in the task plane (z = 0), and the path is clear."""
    obstacles = _sphere([0.5, 0.0, 0.0], 0.1)
    basis = np.array([[1.0, 0], [0, 1.0], [0, 0]])
    vertices = plan_tool_path(
        np.zeros(3), np.array([1.0, 0, 0]), basis, 0.05, obstacles, np.zeros(3), 5.0
    )
    assert vertices.shape == (3, 3)
    assert vertices[1, 2] == pytest.approx(0.0)
    # Every point of the path keeps the tool sphere (0.05 m) off the sphere (0.1 m at x = 0.5).
    points = polyline_samples(vertices, 400).points_m
    assert np.min(np.linalg.norm(points - [0.5, 0.0, 0.0], axis=1)) > 0.15
