"""The joint-space search: clear, quick paths around obstacles; none when walled in."""

from __future__ import annotations

import dataclasses
import itertools

import numpy as np
import pytest

from hrm_planner.joint_space_search import SearchSettings, _bisection_order, search_joint_paths

ACTIVE = np.array([True, True, False, False, False, False, False])
LIMITS = np.tile([-2.0, 2.0], (7, 1))


def _wall_with_gap(q: np.ndarray, _t: float) -> bool:
    """A wall at q1 = 0 blocks |q2| < 1.5 except a gap at q2 in (1.0, 1.4)."""
    return not (abs(q[0]) < 0.1 and abs(q[1]) < 1.5 and not 1.0 < q[1] < 1.4)


CHECK_STEP_RAD = 0.005


def _wall_eroded(q: np.ndarray, _t: float) -> bool:
    """The wall of `_wall_with_gap` less one check step on every face: the search checks edges
    at points at most a check step apart, so no point of a path can be deeper in the wall."""
    e = CHECK_STEP_RAD
    return not (abs(q[0]) < 0.1 - e and abs(q[1]) < 1.5 - e and not 1.0 - e < q[1] < 1.4 + e)


def _segment_clear(a: np.ndarray, b: np.ndarray, clear, step: float = 0.0005) -> bool:
    n = int(np.ceil(np.max(np.abs(b - a)) / step)) + 1
    return all(clear(a + f * (b - a), 0.0) for f in np.linspace(0, 1, n))


@pytest.mark.parametrize('time_varying', [True, False], ids=['forward RRT', 'RRT-Connect'])
def test_finds_the_gap_and_every_segment_is_clear(time_varying: bool) -> None:
    """From q1 = -1 to q1 = 1 through the gap; start and goal kept exactly."""
    start, goal = np.zeros(7), np.zeros(7)
    start[0], goal[0] = -1.0, 1.0
    settings = SearchSettings(check_step_rad=CHECK_STEP_RAD)
    paths = search_joint_paths(
        start, goal, ACTIVE, LIMITS, 1.0, _wall_with_gap, settings, time_varying
    )
    assert 1 <= len(paths) <= settings.attempts
    durations_s = [float(np.sum(np.max(np.abs(np.diff(p, axis=0)), axis=1))) for p in paths]
    assert durations_s == sorted(durations_s)  # quickest first (1 rad/s)
    for path in paths:
        np.testing.assert_array_equal(path[0], start)
        np.testing.assert_array_equal(path[-1], goal)
        assert all(_segment_clear(a, b, _wall_eroded) for a, b in itertools.pairwise(path))
        assert np.all(path[:, 2:] == 0.0)  # locked joints never move


def test_direct_line_when_nothing_in_the_way() -> None:
    """No obstacle: the two end points only."""
    paths = search_joint_paths(
        np.zeros(7), np.full(7, 0.0) + np.eye(7)[0], ACTIVE, LIMITS, 1.0, lambda q, t: True
    )
    assert len(paths) == 1 and len(paths[0]) == 2


def test_none_when_walled_in() -> None:
    """A wall with no gap inside the limits: no path."""
    start, goal = np.zeros(7), np.zeros(7)
    start[0], goal[0] = -1.0, 1.0

    def wall(q: np.ndarray, _t: float) -> bool:
        return abs(q[0]) >= 0.1

    settings = SearchSettings(max_nodes=300, max_extensions=300, attempts=1)
    assert search_joint_paths(start, goal, ACTIVE, LIMITS, 1.0, wall, settings) == []
    assert search_joint_paths(start, goal, ACTIVE, LIMITS, 1.0, wall, settings, False) == []


def test_moving_obstacle_checked_at_arrival_time() -> None:
    """A wall that exists only after t = 5 s is no obstacle for a path that passes before."""
    start, goal = np.zeros(7), np.zeros(7)
    start[0], goal[0] = -1.0, 1.0
    calls: list[float] = []

    def late_wall(q: np.ndarray, t: float) -> bool:
        calls.append(t)
        return t < 5.0 or abs(q[0]) >= 0.1

    paths = search_joint_paths(start, goal, ACTIVE, LIMITS, 1.0, late_wall)
    assert len(paths) == 1 and len(paths[0]) == 2
    assert max(calls) <= 2.0 + 1e-9  # the straight path takes 2 s at 1 rad/s


def test_edges_are_checked_far_end_first_then_by_halving() -> None:
    """Every check point of an edge once, the far end first, then the midpoint: a blocked edge
    is refused after a check or two."""
    assert _bisection_order(8) == (8, 4, 2, 6, 1, 3, 5, 7)
    for count in range(1, 60):
        assert sorted(_bisection_order(count)) == list(range(1, count + 1))

    start, goal = np.zeros(7), np.zeros(7)
    start[0], goal[0] = -1.0, 1.0
    checked: list[float] = []

    def wall(q: np.ndarray, _t: float) -> bool:
        checked.append(float(q[0]))
        return abs(q[0]) >= 0.1

    settings = SearchSettings(max_extensions=0, attempts=1)
    assert search_joint_paths(start, goal, ACTIVE, LIMITS, 1.0, wall, settings, False) == []
    assert checked == [1.0, 0.0]  # the goal, then the blocked midpoint: refused


def test_a_boxed_in_forward_search_gives_up_after_its_tries() -> None:
    """Nothing is clear after t = 0 (an obstacle that fills the space at once): every
    extension is refused, so the forward RRT stops after max_tries per attempt instead of
    trying until it has max_nodes nodes, which never comes."""
    times_s: list[float] = []

    def clear_only_at_start(_q: np.ndarray, t_s: float) -> bool:
        times_s.append(t_s)
        return t_s == 0.0

    goal = np.eye(7)[0]
    settings = SearchSettings(max_tries=300, attempts=2)
    paths = search_joint_paths(
        np.zeros(7), goal, ACTIVE, LIMITS, 1.0, clear_only_at_start, settings, True
    )
    assert paths == []
    assert 2 * 250 <= len(times_s) <= 1 + 2 * 300  # the line, then one check per try


def _wall_with_a_gap_at_the_limit(q: np.ndarray, _t: float) -> bool:
    """A wall at q1 = 0 with one gap: q2 within 0.015 rad of its upper limit (2)."""
    return not (abs(q[0]) < 0.1 and q[1] < 1.985)


def test_a_passage_along_a_joint_limit_is_found_by_the_second_round() -> None:
    """Without samples on the limit faces RRT-Connect finds no way through a gap that only
    exists at a joint limit; the second round, with them, finds one, and every segment of it
    is clear."""
    start, goal = np.zeros(7), np.zeros(7)
    start[0], goal[0] = -1.0, 1.0
    settings = SearchSettings(max_extensions=3000, check_step_rad=CHECK_STEP_RAD)
    without = dataclasses.replace(settings, limit_face_fraction=0.0)
    clear = _wall_with_a_gap_at_the_limit
    assert search_joint_paths(start, goal, ACTIVE, LIMITS, 1.0, clear, without, False) == []
    paths = search_joint_paths(start, goal, ACTIVE, LIMITS, 1.0, clear, settings, False)
    assert paths
    for path in paths:
        assert np.all(path[:, :2] <= 2.0) and np.all(path[:, :2] >= -2.0)
        assert all(_segment_clear(a, b, clear) for a, b in itertools.pairwise(path))
