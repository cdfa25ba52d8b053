"""Escape-velocity IK: Eq. 8 in its limits, continuity, damping, and the safety projection."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hrm_planner.escape_ik import (
    CriticalPoints,
    EscapeGains,
    activation,
    clearance_rate_floors,
    damped_pinv,
    escape_velocity_ik,
    limit_closing,
    project_safe,
    scale_to_speed_limit,
)

GAINS = EscapeGains(threshold_m=0.05)


def _point(rng: np.random.Generator, clearance_m: float, n: int = 7) -> CriticalPoints:
    """One critical point: n^T J of a random point Jacobian J (3, n) and unit normal n."""
    normal = rng.normal(size=3)
    row = normal / np.linalg.norm(normal) @ rng.normal(size=(3, n))
    return CriticalPoints(row[None, :], (clearance_m,), np.zeros(1))


def test_damped_pinv_is_exact_away_from_singularity() -> None:
    """Well-conditioned: equals numpy's pseudo-inverse."""
    A = np.random.default_rng(0).normal(size=(3, 7))
    np.testing.assert_allclose(damped_pinv(A, 0.05, 0.05), np.linalg.pinv(A), atol=1e-12)


def test_damped_pinv_bounded_at_singularity() -> None:
    """At a singular matrix the inverse stays bounded by 1/(2*damping)."""
    A = np.array([[1.0, 0, 0], [0, 1e-9, 0]])
    inv = damped_pinv(A, 0.05, 0.05)
    assert np.linalg.norm(inv, 2) <= 1.0 / (2 * 0.05) + 1e-9


def _svd_damped_pinv(A: np.ndarray, floor: float, damping_max: float) -> np.ndarray:
    """The textbook form V diag(s / (s^2 + lambda^2)) U^T, as an independent reference."""
    U, s, Vt = np.linalg.svd(A, full_matrices=False)
    damping_sq = (1.0 - (s[-1] / floor) ** 2) * damping_max**2 if s[-1] < floor else 0.0
    return (Vt.T * (s / (s * s + damping_sq))) @ U.T


@settings(max_examples=200, deadline=None)
@given(
    seed=st.integers(0, 10_000),
    rows=st.integers(1, 5),
    near_singular=st.booleans(),
    scale=st.floats(0.01, 5.0),
)
def test_damped_pinv_agrees_with_svd_form(
    seed: int, rows: int, near_singular: bool, scale: float
) -> None:
    """The closed-form Gram inverse (1-3 rows) and the eigvalsh path (more) equal the SVD form,
    damped or not."""
    rng = np.random.default_rng(seed)
    A = scale * rng.normal(size=(rows, 7))
    if near_singular and rows > 1:
        A[-1] = rng.uniform(-1, 1) * A[0] + 10 ** rng.uniform(-12, -1) * rng.normal(size=7)
    expected = _svd_damped_pinv(A, 0.05, 0.05)
    np.testing.assert_allclose(
        damped_pinv(A, 0.05, 0.05), expected, atol=1e-9 * max(1.0, np.abs(expected).max())
    )


def test_activation_is_c1_and_bounded() -> None:
    """a_n is 0 above the threshold, 1 at contact, monotone and with a continuous slope."""
    d = np.linspace(-0.01, 0.07, 2001)
    a = np.array([activation(x, 0.05) for x in d])
    assert a[d >= 0.05].max() == 0.0 and a[d <= 0].min() == 1.0
    assert np.all(np.diff(a) <= 1e-15)
    slope = np.diff(a) / np.diff(d)
    assert np.max(np.abs(np.diff(slope))) < 1.0  # no jump in slope anywhere


@settings(max_examples=50, deadline=None)
@given(seed=st.integers(0, 10_000))
def test_no_critical_point_is_plain_pseudo_inverse(seed: int) -> None:
    """Safe arm: theta_dot = J+ X_dot + N posture, and the task is met exactly."""
    rng = np.random.default_rng(seed)
    J, x_dot = rng.normal(size=(3, 7)), rng.normal(size=3)
    qdot = escape_velocity_ik(J, x_dot, np.zeros(7), None, GAINS)
    np.testing.assert_allclose(qdot, np.linalg.pinv(J) @ x_dot, atol=1e-9)


@settings(max_examples=50, deadline=None)
@given(seed=st.integers(0, 10_000), clearance=st.floats(0.0, 0.049))
def test_escape_term_stays_in_null_space(seed: int, clearance: float) -> None:
    """The escape term never changes the tool velocity (J qdot = X_dot) for a redundant arm."""
    rng = np.random.default_rng(seed)
    J, x_dot = rng.normal(size=(3, 7)), rng.normal(size=3)
    qdot = escape_velocity_ik(J, x_dot, rng.normal(size=7), _point(rng, clearance), GAINS)
    np.testing.assert_allclose(J @ qdot, x_dot, atol=1e-8)


def test_escape_moves_link_away_at_contact() -> None:
    """At zero clearance the link point's normal speed reaches the escape speed a_o."""
    rng = np.random.default_rng(4)
    J, x_dot = rng.normal(size=(2, 7)), rng.normal(size=2) * 0.01
    point = _point(rng, 0.0)
    qdot = escape_velocity_ik(J, x_dot, np.zeros(7), point, GAINS)
    assert point.normal_rows[0] @ qdot == pytest.approx(GAINS.escape_speed_m_s, abs=1e-6)


def test_moving_obstacle_velocity_enters_escape() -> None:
    """An obstacle approaching along the normal adds its speed to the wanted escape speed."""
    rng = np.random.default_rng(5)
    J = rng.normal(size=(2, 7))
    base = _point(rng, 0.0)
    moving = CriticalPoints(base.normal_rows, (0.0,), np.array([0.03]))
    qdot = escape_velocity_ik(J, np.zeros(2), np.zeros(7), moving, GAINS)
    assert moving.normal_rows[0] @ qdot == pytest.approx(GAINS.escape_speed_m_s + 0.03, abs=1e-6)


def test_joint_velocity_continuous_across_threshold() -> None:
    """Crossing the threshold changes theta_dot by O(step), with no jump."""
    rng = np.random.default_rng(6)
    J, x_dot = rng.normal(size=(3, 7)), rng.normal(size=3)
    base = _point(rng, 0.0)
    outputs = []
    for d in np.linspace(0.0505, 0.0495, 21):
        point = CriticalPoints(base.normal_rows, (float(d),), np.zeros(1))
        outputs.append(escape_velocity_ik(J, x_dot, np.zeros(7), point, GAINS))
    jumps = np.linalg.norm(np.diff(outputs, axis=0), axis=1)
    assert jumps.max() < 1e-4


def test_project_safe_meets_damper_and_box() -> None:
    """The projection makes every damper and the joint box hold."""
    rng = np.random.default_rng(7)
    first, second = _point(rng, 0.01), _point(rng, 0.02)
    points = CriticalPoints(
        np.vstack((first.normal_rows, second.normal_rows)), (0.01, 0.02), np.zeros(2)
    )
    qdot = rng.normal(size=7)
    lower, upper = -np.full(7, 0.5), np.full(7, 0.5)
    out = project_safe(qdot, points, GAINS, lower, upper, iterations=50)
    assert np.all(out >= lower - 1e-12) and np.all(out <= upper + 1e-12)
    for row, clearance_m in zip(points.normal_rows, points.clearances_m, strict=True):
        floor = -GAINS.damper_gain_1_s * (clearance_m - GAINS.stop_distance_m)
        assert row @ out >= floor - 1e-3


def test_a_squeezed_link_closes_no_clearance() -> None:
    """A link between two obstacles (nearly opposite normals), both near or under the stop
    distance, 40 seeded cases: the dampers cannot both be met, and the projection alone leaves
    a clearance closing in some; limit_closing scales the projected command toward zero (so it
    stays inside the box) until none closes faster than the hard damper allows, and none under
    the hard stop distance closes at all."""
    scaled = 0
    for seed in range(40):
        rng = np.random.default_rng(seed)
        normal_row = rng.normal(size=3)
        rows = np.array([normal_row, -normal_row + 0.05 * rng.normal(size=3)])
        points = CriticalPoints(rows, tuple(rng.uniform(0.0, 0.01, size=2)), np.zeros(2))
        lower, upper = -np.full(3, 0.5), np.full(3, 0.5)
        projected = project_safe(0.05 * rng.normal(size=3), points, GAINS, lower, upper)
        out, scale = limit_closing(projected, points, GAINS)
        hard_floors = clearance_rate_floors(points, GAINS, GAINS.hard_stop_distance_m)
        assert np.all(rows @ out >= np.minimum(hard_floors, 0.0) - 1e-12), (seed, rows @ out)
        assert 0.0 <= scale <= 1.0 and np.array_equal(out, scale * projected)
        scaled += scale < 1.0
    assert scaled >= 5


def test_limit_closing_leaves_a_command_that_meets_the_dampers() -> None:
    """A command that closes no clearance faster than its damper allows, or no critical point
    at all: returned as it is, scale 1."""
    rng = np.random.default_rng(3)
    point = _point(rng, 0.02)
    away = point.normal_rows[0] / np.linalg.norm(point.normal_rows[0]) * 0.01
    for critical in (point, None):
        out, scale = limit_closing(away, critical, GAINS)
        assert out is away and scale == 1.0


def test_clearance_rate_floors_are_the_per_point_damper() -> None:
    """The stacked floors equal the scalar damper bound -k (d - d_stop) / a_n(d) + v_o of each
    point, bit for bit, and come in from minus infinity at the threshold."""
    clearances = (0.0, 0.004, 0.02, 0.0499999)
    speeds = np.array([0.0, 0.01, -0.02, 0.0])
    points = CriticalPoints(np.zeros((4, 7)), clearances, speeds)
    floors = clearance_rate_floors(points, GAINS)
    for floor, d, v in zip(floors.tolist(), clearances, speeds.tolist(), strict=True):
        weight = max(activation(d, GAINS.threshold_m), 1e-12)
        assert floor == -GAINS.damper_gain_1_s * (d - GAINS.stop_distance_m) / weight + v
    assert floors[-1] < -1e3


def test_critical_points_check_their_shapes() -> None:
    """One row and one obstacle speed per clearance, else a ValueError naming the shapes."""
    assert len(CriticalPoints(np.zeros((2, 7)), (0.01, 0.02), np.zeros(2))) == 2
    with pytest.raises(ValueError, match='one row and one speed per clearance'):
        CriticalPoints(np.zeros((2, 7)), (0.01,), np.zeros(1))
    with pytest.raises(ValueError, match='speeds'):
        CriticalPoints(np.zeros((1, 7)), (0.01,), np.zeros(2))


def test_speed_scaling_preserves_direction() -> None:
    """Uniform scaling: the largest joint is at the limit, direction unchanged."""
    qdot = np.array([0.1, -0.05, 0.02])
    scaled, scale = scale_to_speed_limit(qdot, 0.035)
    assert np.max(np.abs(scaled)) == pytest.approx(0.035)
    np.testing.assert_allclose(scaled / scale, qdot)
    same, one = scale_to_speed_limit(qdot * 0.1, 0.035)
    assert one == 1.0 and np.array_equal(same, qdot * 0.1)
