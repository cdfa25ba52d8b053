"""The joint-space search: clear, quick paths around obstacles; none when walled in."""

from __future__ import annotations

import itertools

import numpy as np

from hrm_planner.joint_space_search import SearchSettings, search_joint_path

ACTIVE = np.array([True, True, False, False, False, False, False])
LIMITS = np.tile([-2.0, 2.0], (7, 1))


def _wall_with_gap(q: np.ndarray, _t: float) -> bool:
    """A wall at q1 = 0 blocks |q2| < 1.5 except a gap at q2 in (1.0, 1.4)."""
    return not (abs(q[0]) < 0.1 and abs(q[1]) < 1.5 and not 1.0 < q[1] < 1.4)


def _segment_clear(a: np.ndarray, b: np.ndarray, clear, step: float = 0.005) -> bool:
    n = int(np.ceil(np.max(np.abs(b - a)) / step)) + 1
    return all(clear(a + f * (b - a), 0.0) for f in np.linspace(0, 1, n))


def test_finds_the_gap_and_every_segment_is_clear() -> None:
    """From q1 = -1 to q1 = 1 through the gap; start and goal kept exactly."""
    start, goal = np.zeros(7), np.zeros(7)
    start[0], goal[0] = -1.0, 1.0
    settings = SearchSettings(check_step_rad=0.005)
    path = search_joint_path(start, goal, ACTIVE, LIMITS, 1.0, _wall_with_gap, settings)
    assert path is not None
    np.testing.assert_array_equal(path[0], start)
    np.testing.assert_array_equal(path[-1], goal)
    assert all(_segment_clear(a, b, _wall_with_gap) for a, b in itertools.pairwise(path))
    assert np.all(path[:, 2:] == 0.0)  # locked joints never move


def test_direct_line_when_nothing_in_the_way() -> None:
    """No obstacle: the two end points only."""
    path = search_joint_path(
        np.zeros(7), np.full(7, 0.0) + np.eye(7)[0], ACTIVE, LIMITS, 1.0, lambda q, t: True
    )
    assert path is not None and len(path) == 2


def test_none_when_walled_in() -> None:
    """A wall with no gap inside the limits: no path."""
    start, goal = np.zeros(7), np.zeros(7)
    start[0], goal[0] = -1.0, 1.0

    def wall(q: np.ndarray, _t: float) -> bool:
        return abs(q[0]) >= 0.1

    settings = SearchSettings(max_nodes=300, attempts=1)
    assert search_joint_path(start, goal, ACTIVE, LIMITS, 1.0, wall, settings) is None


def test_moving_obstacle_checked_at_arrival_time() -> None:
    """A wall that exists only after t = 5 s is no obstacle for a path that passes before."""
    start, goal = np.zeros(7), np.zeros(7)
    start[0], goal[0] = -1.0, 1.0
    calls: list[float] = []

    def late_wall(q: np.ndarray, t: float) -> bool:
        calls.append(t)
        return t < 5.0 or abs(q[0]) >= 0.1

    path = search_joint_path(start, goal, ACTIVE, LIMITS, 1.0, late_wall)
    assert path is not None and len(path) == 2
    assert max(calls) <= 2.0 + 1e-9  # the straight path takes 2 s at 1 rad/s
