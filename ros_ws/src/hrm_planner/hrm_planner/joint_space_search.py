"""A collision-free joint-space polyline from q_initial to q_target, cheapest in time.

On the air-bearing table the null space has one dimension, so for a fixed tool path the escape
term can only avoid obstacles the motion bulges into; an obstacle inside the region the arm must
sweep calls for a different motion altogether. This search finds one: an RRT over the working
joints whose metric is the L-infinity norm (the time a segment takes at the speed limit, since
every joint has the same limit), followed by shortcutting. Moves of joints with less travel than
the largest are then nearly free in time, which is exactly the freedom an obstacle needs.
Configurations are checked at the time they would be reached, so moving obstacles are planned for.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

ClearanceCheck = Callable[[np.ndarray, float], bool]  # (q (7,), t [s]) -> clear enough


@dataclass(frozen=True)
class SearchSettings:
    """RRT settings; angles in radians."""

    step_rad: float = 0.25  # longest extension (L-infinity)
    check_step_rad: float = 0.017  # edge collision checks every ~1 deg of the largest joint move
    goal_bias: float = 0.2
    max_nodes: int = 1500
    shortcut_rounds: int = 300
    attempts: int = 3  # independent searches; the quickest path is kept
    seed: int = 0


@dataclass(frozen=True)
class _Search:
    """What every part of one search shares: the working joints, the joint limits (7, 2), the
    speed limit that turns a joint move into time, the clearance check and the settings."""

    active: np.ndarray
    limits_rad: np.ndarray
    speed_rad_s: float
    clear: ClearanceCheck
    cfg: SearchSettings

    def edge_is_clear(self, q_a: np.ndarray, q_b: np.ndarray, t_a_s: float) -> bool:
        """The straight move from q_a (reached at t_a) to q_b is clear at every check step."""
        span = float(np.max(np.abs(q_b - q_a)))
        count = max(1, int(np.ceil(span / self.cfg.check_step_rad)))
        for i in range(1, count + 1):
            f = i / count
            if not self.clear(q_a + f * (q_b - q_a), t_a_s + f * span / self.speed_rad_s):
                return False
        return True

    def path_times(self, path: list[np.ndarray]) -> list[float]:
        """When each vertex of the polyline is reached at the speed limit."""
        times = [0.0]
        for q_a, q_b in itertools.pairwise(path):
            times.append(times[-1] + float(np.max(np.abs(q_b - q_a))) / self.speed_rad_s)
        return times


def search_joint_path(
    q_start_rad: np.ndarray,
    q_goal_rad: np.ndarray,
    active: np.ndarray,
    limits_rad: np.ndarray,
    speed_rad_s: float,
    clear: ClearanceCheck,
    settings: SearchSettings | None = None,
) -> np.ndarray | None:
    """Vertices (k, 7) of the quickest clear polyline found, or None when none was found."""
    cfg = settings or SearchSettings()
    search = _Search(active, limits_rad, speed_rad_s, clear, cfg)
    if search.edge_is_clear(q_start_rad, q_goal_rad, 0.0):
        return np.array([q_start_rad, q_goal_rad], dtype=float)
    best: np.ndarray | None = None
    best_s = np.inf
    for attempt in range(cfg.attempts):
        rng = np.random.default_rng(cfg.seed + attempt)
        path = _search_once(search, q_start_rad, q_goal_rad, rng)
        if path is not None:
            duration_s = search.path_times(list(path))[-1]
            if duration_s < best_s:
                best, best_s = path, duration_s
    return best


def _search_once(
    search: _Search,
    q_start_rad: np.ndarray,
    q_goal_rad: np.ndarray,
    rng: np.random.Generator,
) -> np.ndarray | None:
    """One RRT run from start toward goal, then shortcutting."""
    cfg, active = search.cfg, search.active
    lo, hi = search.limits_rad[active, 0], search.limits_rad[active, 1]
    nodes = [np.array(q_start_rad, dtype=float)]
    parents = [-1]
    cost_s = [0.0]
    goal = np.array(q_goal_rad, dtype=float)
    found = -1
    while len(nodes) < cfg.max_nodes:
        target = goal.copy()
        if rng.uniform() >= cfg.goal_bias:
            target[active] = rng.uniform(lo, hi)
        stacked = np.array(nodes)
        distances = np.max(np.abs(stacked[:, active] - target[active]), axis=1)
        near = int(np.argmin(distances))
        step = target - nodes[near]
        span = float(np.max(np.abs(step)))
        if span < 1e-9:
            continue
        new = nodes[near] + step * min(1.0, cfg.step_rad / span)
        if not search.edge_is_clear(nodes[near], new, cost_s[near]):
            continue
        nodes.append(new)
        parents.append(near)
        cost_s.append(cost_s[near] + float(np.max(np.abs(new - nodes[near]))) / search.speed_rad_s)
        if search.edge_is_clear(new, goal, cost_s[-1]):
            nodes.append(goal)
            parents.append(len(nodes) - 2)
            found = len(nodes) - 1
            break
    if found < 0:
        return None
    path = []
    index = found
    while index >= 0:
        path.append(nodes[index])
        index = parents[index]
    path.reverse()
    return np.array(_shortcut(search, path, rng))


def _point_at(path: list[np.ndarray], times: list[float], t_s: float) -> tuple[int, np.ndarray]:
    """(index of the segment, configuration) at time t along the polyline."""
    i = int(np.clip(np.searchsorted(times, t_s, side='right') - 1, 0, len(path) - 2))
    span = times[i + 1] - times[i]
    f = 0.0 if span <= 0.0 else (t_s - times[i]) / span
    return i, path[i] + f * (path[i + 1] - path[i])


def _shortcut(
    search: _Search, path: list[np.ndarray], rng: np.random.Generator
) -> list[np.ndarray]:
    """Partial shortcutting: join two random points of the path (anywhere on its segments) by
    a straight segment where that is clear and quicker; times are recomputed each round."""
    for _ in range(search.cfg.shortcut_rounds):
        times = search.path_times(path)
        t_a, t_b = sorted(rng.uniform(0.0, times[-1], size=2))
        i, q_a = _point_at(path, times, t_a)
        j, q_b = _point_at(path, times, t_b)
        if j <= i:
            continue
        direct_s = float(np.max(np.abs(q_b - q_a))) / search.speed_rad_s
        if direct_s >= t_b - t_a - 1e-9:
            continue
        if search.edge_is_clear(q_a, q_b, t_a):
            path = [*path[: i + 1], q_a, q_b, *path[j + 1 :]]
    return _drop_collinear(path)


def _drop_collinear(path: list[np.ndarray]) -> list[np.ndarray]:
    """Remove vertices that lie on the straight segment of their neighbours."""
    kept = [path[0]]
    for k in range(1, len(path) - 1):
        a, b, c = kept[-1], path[k], path[k + 1]
        ab, ac = b - a, c - a
        length = float(np.linalg.norm(ac))
        if length > 0 and np.linalg.norm(ab - ac * (ab @ ac) / length**2) < 1e-9:
            continue
        kept.append(b)
    kept.append(path[-1])
    return kept
