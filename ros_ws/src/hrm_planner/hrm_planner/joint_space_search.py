"""A collision-free joint-space polyline from q_initial to q_target, cheapest in time.

On the air-bearing table the null space has one dimension, so for a fixed tool path the escape
term can only avoid obstacles the motion bulges into; an obstacle inside the region the arm must
sweep calls for a different motion altogether. This search finds one over the working joints,
with the L-infinity norm as its metric (the time a segment takes at the speed limit, since every
joint has the same limit), followed by shortcutting. Moves of joints with less travel than the
largest are then nearly free in time, which is exactly the freedom an obstacle needs.
- Static scenes: RRT-Connect, a tree from each end that greedily walks towards the other's newest
  node. A narrow passage is found from both sides; a one-sided RRT with a goal bias spends its
  nodes pressing against the wall. On the narrow scenes of bench/hard_scenes.py (seeds
  1000-1009, a slit 1-3 cm wider than the arm plus twice the threshold), three attempts of 4000
  nodes of the forward RRT found a way through 3 times in 10, three of 4000 extensions of
  RRT-Connect 9 times, with a quarter of the CPU (88 against 361 s). Its attempts share one
  budget of extensions, so a hard scene gets all of it for its first path.
- A static scene where RRT-Connect found nothing gets a second round, with a share of its
  samples on the joint-limit faces: a passage along a joint limit is nearly never sampled
  otherwise (on the table, obstacles often leave a way only with joint 3 at its limit).
- Moving obstacles: a forward RRT, because a configuration is checked at the time it would be
  reached, which only a tree from the start knows.
Edges are checked in bisection order (the far end, the midpoint, the quarters, ...), so a blocked
edge is refused after a check or two instead of after every check up to the obstacle.
"""

from __future__ import annotations

import functools
import itertools
from collections.abc import Callable, Iterator
from dataclasses import dataclass

import numpy as np

ClearanceCheck = Callable[[np.ndarray, float], bool]  # (q (7,), t [s]) -> clear enough


@dataclass(frozen=True)
class SearchSettings:
    """RRT settings; angles in radians."""

    step_rad: float = 0.25  # longest extension (L-infinity) of the forward RRT
    connect_step_rad: float = 0.15  # the same for RRT-Connect, whose walks must thread gaps
    check_step_rad: float = 0.017  # edge collision checks every ~1 deg of the largest joint move
    goal_bias: float = 0.2  # forward RRT only
    # RRT-Connect: this share of its samples is drawn in the box spanned by start and goal,
    # widened by focus_pad_rad on each side (within the limits), the rest within the limits
    focus_fraction: float = 0.5
    focus_pad_rad: float = 1.0
    max_nodes: int = 1500  # forward RRT: nodes per attempt
    # forward RRT: extensions tried per attempt, refused ones included; a tree boxed in by a
    # moving obstacle otherwise tried for ever (100 000 tries, 50 CPU s per attempt, seen).
    # Successful attempts took up to 1800 edge checks on bench/hard_scenes.py and 7000 on a
    # table scene with two moving spheres (6000 tries lost it)
    max_tries: int = 15000
    # RRT-Connect: extensions of all attempts together; the first may use them all, the next
    # ones (for a quicker path) what it left
    max_extensions: int = 12000
    # RRT-Connect, a second round when the first found no path: this share of the samples has
    # one working joint (drawn at random) limit_face_inset_rad inside one of its limits. A
    # passage along a joint limit (table scenes through joint 3 half a degree from -165 deg):
    # not found in 12000 extensions without, found in 12000 with (3.5-4.5 CPU s); 60000
    # without found it too, in 13-20 CPU s
    limit_face_fraction: float = 0.3
    limit_face_inset_rad: float = 0.01
    shortcut_rounds: int = 300
    attempts: int = 3  # independent searches; every path found is returned, quickest first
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
        for i in _bisection_order(count):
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


def search_joint_paths(
    q_start_rad: np.ndarray,
    q_goal_rad: np.ndarray,
    active: np.ndarray,
    limits_rad: np.ndarray,
    speed_rad_s: float,
    clear: ClearanceCheck,
    settings: SearchSettings | None = None,
    time_varying: bool = True,
) -> list[np.ndarray]:
    """Vertices (k, 7) of the clear polylines found (at most one per attempt), quickest first;
    only the straight line when it is clear.

    `time_varying`: whether `clear` depends on its time argument (moving obstacles); when it
    does not, the search is bidirectional.
    """
    cfg = settings or SearchSettings()
    search = _Search(active, limits_rad, speed_rad_s, clear, cfg)
    if search.edge_is_clear(q_start_rad, q_goal_rad, 0.0):
        return [np.array([q_start_rad, q_goal_rad], dtype=float)]
    if time_varying:
        rngs = (np.random.default_rng(cfg.seed + attempt) for attempt in range(cfg.attempts))
        runs = (_search_once(search, q_start_rad, q_goal_rad, rng) for rng in rngs)
        paths = [path for path in runs if path is not None]
    else:
        paths = _connect_paths(search, q_start_rad, q_goal_rad)
    return sorted(paths, key=lambda path: search.path_times(list(path))[-1])


def _search_once(
    search: _Search,
    q_start_rad: np.ndarray,
    q_goal_rad: np.ndarray,
    rng: np.random.Generator,
) -> np.ndarray | None:
    """One RRT run from start toward goal, then shortcutting."""
    cfg, active = search.cfg, search.active
    lo, hi = search.limits_rad[active, 0], search.limits_rad[active, 1]
    tree = _Tree(np.array(q_start_rad, dtype=float))
    cost_s = [0.0]
    goal = np.array(q_goal_rad, dtype=float)
    for _ in range(cfg.max_tries):
        if len(tree.parent) >= cfg.max_nodes:
            break
        target = goal.copy()
        if rng.uniform() >= cfg.goal_bias:
            target[active] = rng.uniform(lo, hi)
        near = tree.nearest(target, active)
        q_near = tree.q_rad[near].copy()
        step = target - q_near
        span = float(np.max(np.abs(step)))
        if span < 1e-9:
            continue
        new = q_near + step * min(1.0, cfg.step_rad / span)
        if not search.edge_is_clear(q_near, new, cost_s[near]):
            continue
        index = tree.add(new, near)
        cost_s.append(cost_s[near] + float(np.max(np.abs(new - q_near))) / search.speed_rad_s)
        if search.edge_is_clear(new, goal, cost_s[-1]):
            return np.array(_shortcut(search, tree.branch(tree.add(goal, index)), rng))
    return None


class _Tree:
    """One tree of RRT-Connect: configurations (rows of a growing array) and parent links."""

    def __init__(self, root_rad: np.ndarray) -> None:
        self.q_rad = np.empty((256, root_rad.size))
        self.q_rad[0] = root_rad
        self.parent = [-1]

    def nearest(self, q_rad: np.ndarray, active: np.ndarray) -> int:
        """Index of the node closest to q in the L-infinity norm over the working joints."""
        gaps = np.abs(self.q_rad[: len(self.parent), active] - q_rad[active])
        return int(np.argmin(gaps.max(axis=1)))

    def add(self, q_rad: np.ndarray, parent: int) -> int:
        if len(self.parent) == len(self.q_rad):
            self.q_rad = np.concatenate([self.q_rad, np.empty_like(self.q_rad)])
        self.q_rad[len(self.parent)] = q_rad
        self.parent.append(parent)
        return len(self.parent) - 1

    def branch(self, index: int) -> list[np.ndarray]:
        """Configurations from the root to node `index`."""
        out = []
        while index >= 0:
            out.append(self.q_rad[index].copy())
            index = self.parent[index]
        return out[::-1]


def _connect_paths(
    search: _Search, q_start_rad: np.ndarray, q_goal_rad: np.ndarray
) -> list[np.ndarray]:
    """The paths of RRT-Connect's attempts; when none found one, of a second round's."""
    for along_limits in (False, True):
        runs = _connect_round(search, q_start_rad, q_goal_rad, along_limits)
        paths = [path for path in runs if path is not None]
        if paths:
            return paths
    return []


def _connect_round(
    search: _Search, q_start_rad: np.ndarray, q_goal_rad: np.ndarray, along_limits: bool
) -> Iterator[np.ndarray | None]:
    """The attempts of RRT-Connect, sharing the budget of extensions (`along_limits`: the
    second round, its own seeds and samples on the joint-limit faces)."""
    cfg = search.cfg
    left = cfg.max_extensions
    face_fraction = cfg.limit_face_fraction if along_limits else 0.0
    for attempt in range(cfg.attempts):
        if left <= 0:
            return
        rng = np.random.default_rng(cfg.seed + attempt + (cfg.attempts if along_limits else 0))
        path, used = _connect_once(search, q_start_rad, q_goal_rad, rng, left, face_fraction)
        left -= used
        yield path


def _connect_once(
    search: _Search,
    q_start_rad: np.ndarray,
    q_goal_rad: np.ndarray,
    rng: np.random.Generator,
    budget: int,
    face_fraction: float = 0.0,
) -> tuple[np.ndarray | None, int]:
    """One RRT-Connect run for a static scene (times are not needed), then shortcutting:
    (the path or None, the extensions it took). `face_fraction` of the samples are put on a
    joint-limit face."""
    cfg, active = search.cfg, search.active
    lo, hi = search.limits_rad[active, 0], search.limits_rad[active, 1]
    ends = np.array([q_start_rad, q_goal_rad])[:, active]
    focus_lo = np.maximum(lo, ends.min(axis=0) - cfg.focus_pad_rad)
    focus_hi = np.minimum(hi, ends.max(axis=0) + cfg.focus_pad_rad)
    start_tree = _Tree(np.asarray(q_start_rad, dtype=float))
    goal_tree = _Tree(np.asarray(q_goal_rad, dtype=float))
    grow, other = start_tree, goal_tree
    for extension in range(1, budget + 1):
        target = grow.q_rad[0].copy()
        focused = rng.uniform() < cfg.focus_fraction
        sample = rng.uniform(focus_lo, focus_hi) if focused else rng.uniform(lo, hi)
        if face_fraction and rng.uniform() < face_fraction:
            j = int(rng.integers(sample.size))
            inset = cfg.limit_face_inset_rad
            sample[j] = lo[j] + inset if rng.uniform() < 0.5 else hi[j] - inset
        target[active] = sample
        near = grow.nearest(target, active)
        new = _toward(grow.q_rad[near], target, cfg.connect_step_rad)
        if new is not None and search.edge_is_clear(grow.q_rad[near], new, 0.0):
            added = grow.add(new, near)
            reached = _walk(search, other, new)
            if reached is not None:
                ends = (added, reached) if grow is start_tree else (reached, added)
                path = start_tree.branch(ends[0]) + goal_tree.branch(ends[1])[-2::-1]
                return np.array(_shortcut(search, path, rng)), extension
        grow, other = other, grow
    return None, budget


def _toward(q_from: np.ndarray, q_to: np.ndarray, step_rad: float) -> np.ndarray | None:
    """At most one step from q_from towards q_to; None when they coincide."""
    span = float(np.max(np.abs(q_to - q_from)))
    if span < 1e-9:
        return None
    return q_from + (q_to - q_from) * min(1.0, step_rad / span)


def _walk(search: _Search, tree: _Tree, q_to: np.ndarray) -> int | None:
    """Walk `tree` from its node nearest q_to straight towards it, a step at a time, while the
    steps are clear; the index of q_to's node when it got there, None when blocked."""
    index = tree.nearest(q_to, search.active)
    while True:
        step = _toward(tree.q_rad[index], q_to, search.cfg.connect_step_rad)
        if step is None:
            return index
        if not search.edge_is_clear(tree.q_rad[index], step, 0.0):
            return None
        index = tree.add(step, index)


@functools.cache
def _bisection_order(count: int) -> tuple[int, ...]:
    """1..count, the last first and then halving the gaps: 8 -> 8, 4, 2, 6, 1, 3, 5, 7."""
    order = [count]
    seen = {0, count}
    stride = count
    while len(order) < count:
        stride = max(1, stride // 2)
        for i in range(stride, count, stride):
            if i not in seen:
                seen.add(i)
                order.append(i)
    return tuple(order)


def _point_at(path: list[np.ndarray], times: list[float], t_s: float) -> tuple[int, np.ndarray]:
    """(index of the segment, configuration) at time t along the polyline."""
    i = int(np.clip(np.searchsorted(times, t_s, side='right') - 1, 0, len(path) - 2))
    span = times[i + 1] - times[i]
    f = 0.0 if span <= 0.0 else (t_s - times[i]) / span
    return i, path[i] + f * (path[i + 1] - path[i])


def _shortcut(
    search: _Search, path: list[np.ndarray], rng: np.random.Generator
) -> list[np.ndarray]:
    """Greedy string pulling (each kept vertex joined to the farthest later one it sees), then
    partial shortcutting: join two random points of the path (anywhere on its segments) by a
    straight segment where that is clear and quicker; times are recomputed each round."""
    path = _pull_string(search, path)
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


def _pull_string(search: _Search, path: list[np.ndarray]) -> list[np.ndarray]:
    """From the start, keep the farthest vertex joined to the last kept one by a clear edge
    (tried from the far end back; the neighbouring vertex always is)."""
    kept, kept_s, i = [path[0]], 0.0, 0
    while i < len(path) - 1:
        j = next(
            j
            for j in range(len(path) - 1, i, -1)
            if j == i + 1 or search.edge_is_clear(path[i], path[j], kept_s)
        )
        kept_s += float(np.max(np.abs(path[j] - path[i]))) / search.speed_rad_s
        kept.append(path[j])
        i = j
    return kept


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
