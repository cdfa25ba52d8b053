"""Feasibility witnesses for benchmark scenes: a sampling planner that is not the one under test.

Imported by bench/hard_scenes.py (no command line of its own). A scene counts as feasible only
when this planner finds a trajectory that the independent checker
(`hrm_planner.trajectory_check.check_trajectory`) accepts; whether any planner under test solves
the scene never enters. The planner:
- plans in the space of the free joints only (locked joints keep their exact value);
- checks configurations with its own numpy forward kinematics and distances (closed form to
  spheres; to capsules and boxes a golden-section search along the arm segment, the distance to
  a convex set being convex along a line), asking for a clearance of `margin_m` (a fraction of
  the safety threshold) at every checked configuration; along an edge the checks are so dense
  that no point of the arm (and no obstacle) moves more than `margin_m` between two of them, so
  the whole edge keeps at least half the margin (a point moves at most sum_j |dq_j| lever_j,
  lever_j being the arm length beyond joint j);
- static scenes with at most 3 free joints (the air-bearing table): a breadth-first search on a
  lattice over the free joints, spaced so that one lattice step moves the arm LATTICE_STEP_M at
  most; a node is free when its clearance leaves the margin after half a step. It is complete at
  that resolution (RRT-Connect spends most of its budget in the table's narrow, bounded C-space
  without finding routes the lattice finds); then string pulling and shortcutting;
- other static scenes: RRT-Connect, then shortcutting; both timed at the joint speed limit;
- moving obstacles: a forward RRT over (q, t), whose edges run at the speed limit or slower and
  may wait in place, every check made at the time the arm is there; shortcuts keep the times of
  their two ends, so the rest of the plan stays valid.
A clearance query costs about the same for one configuration as for a hundred (numpy call
overhead), so the searches check several edges per query: a batch of extensions at once, a
connection or a goal edge as far as it is clear, a batch of shortcut candidates.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import breadth_first_order

from hrm_planner.obstacles import rotation_from_rpy
from hrm_planner.scenario import Scenario, resolve_scenario
from hrm_planner.trajectory_check import CheckReport, check_trajectory

SAMPLE_PERIOD_S = 0.05  # the witness is sampled like a control loop
SPEED_FRACTION = 0.995  # of the speed limit, so finite differences stay under it
FIRST_CHUNK = 48  # configurations of the first query along one edge; each next one doubles
MAX_QUERY = 1024  # configurations per clearance query
LATTICE_STEP_M = 0.05  # largest arm motion of one lattice step (per joint: 0.05 m / lever)
LATTICE_MAX_JOINTS = 3
GOLDEN = (math.sqrt(5.0) - 1.0) / 2.0
GOLDEN_ITERATIONS = 14  # the bracket shrinks to 0.618^14 ~ 1.2e-3 of the segment (1 mm)


@dataclass(frozen=True)
class WitnessSettings:
    """Search budget and step sizes; angles in radians, the budget in tree extensions."""

    margin_fraction: float = 0.5  # clearance asked at checked configurations / safety threshold
    step_rad: float = 0.15  # longest extension (L-infinity over the free joints)
    max_extensions: int = 3000  # budget: extensions tried (not wall time: deterministic)
    batch: int = 6  # extensions tried per query
    shortcut_rounds: int = 25  # queries of `shortcut_batch` candidates, the best clear one taken
    shortcut_batch: int = 8
    goal_bias: float = 0.15  # moving scenes: share of samples that are the target
    wait_probability: float = 0.1  # moving scenes: share of extensions that wait in place
    slow_probability: float = 0.3  # moving scenes: share of extensions below full speed


@dataclass(frozen=True)
class Witness:
    """A certified trajectory: samples and what the checker said; `draws` counts the drafts of
    the scene (this one included), `discarded` the complete scenes before it that got no
    witness within the budget (or, for a narrow scene, one that went around the wall)."""

    t_s: list[float]
    q_rad: list[list[float]]
    report: CheckReport
    draws: int = 1
    discarded: int = 0


def _box_distance_m(p: np.ndarray, half_m: np.ndarray) -> np.ndarray:
    """Distance from points p (P, 3) to the boxes [-half_m, half_m] (P, 3) of their own frame."""
    outside = np.maximum(np.abs(p) - half_m, 0.0)
    return np.sqrt(np.einsum('pi,pi->p', outside, outside))


def _segment_box_distance_m(a: np.ndarray, b: np.ndarray, half_m: np.ndarray) -> np.ndarray:
    """Distance from segments [a, b] to boxes [-half_m, half_m], all (P, 3), by golden-section
    search over the segment: the distance to a convex set is convex along a line."""
    ab = b - a
    lo, hi = np.zeros(len(a)), np.ones(len(a))
    x1, x2 = hi - GOLDEN * hi, lo + GOLDEN * hi
    f1 = _box_distance_m(a + x1[:, None] * ab, half_m)
    f2 = _box_distance_m(a + x2[:, None] * ab, half_m)
    for _ in range(GOLDEN_ITERATIONS):
        left = f1 < f2  # the minimum lies in [lo, x2]
        hi, lo = np.where(left, x2, hi), np.where(left, lo, x1)
        new = np.where(left, hi - GOLDEN * (hi - lo), lo + GOLDEN * (hi - lo))
        f_new = _box_distance_m(a + new[:, None] * ab, half_m)
        x2, f2, x1, f1 = (
            np.where(left, x1, new),
            np.where(left, f1, f_new),
            np.where(left, new, x2),
            np.where(left, f_new, f2),
        )
    return np.minimum.reduce([f1, f2, _box_distance_m(a, half_m), _box_distance_m(b, half_m)])


class SceneGeometry:
    """The arm and the obstacles of one scenario: batch forward kinematics and clearances."""

    def __init__(self, scenario: Scenario, margin_m: float) -> None:
        robot = scenario.robot
        self.scenario = scenario
        self.margin_m = margin_m
        self.free = np.array([j + 1 not in scenario.locked_joints_rad for j in range(7)])
        self.limits_rad = np.array(scenario.joint_limits_rad)  # (7, 2)
        self.speed_rad_s = SPEED_FRACTION * scenario.max_joint_speed_rad_s
        self._rows = [
            (math.cos(r.alpha_rad), math.sin(r.alpha_rad), r.a_m, r.d_m, r.theta_offset_rad)
            for r in robot.dh_rows
        ]
        self._tool_m = np.array(robot.tool_offset_m, dtype=float)
        self.radii_m = np.array(robot.segment_radius_m[1:], dtype=float)  # moving segments (7,)
        obstacles = scenario.obstacles
        n = len(obstacles)
        self.positions_m = np.array([o.position_m for o in obstacles], dtype=float).reshape(n, 3)
        self.velocities_m_s = np.array([o.velocity_m_s for o in obstacles], dtype=float).reshape(
            n, 3
        )
        self.max_obstacle_speed_m_s = float(
            np.max(np.linalg.norm(self.velocities_m_s, axis=1), initial=0.0)
        )
        # Every obstacle is a box [-half, half] in its own frame inflated by a radius: a box
        # (radius 0), a capsule (half = (0, 0, length / 2)) or a sphere (half = 0).
        self._inflation_m = np.array([o.radius_m or 0.0 for o in obstacles])  # sphere, capsule
        self._rotations = np.array([rotation_from_rpy(*o.rpy_rad) for o in obstacles]).reshape(
            n, 3, 3
        )  # world_R_obstacle
        self._half_m = np.array(
            [
                (0.5 * np.array(o.size_m))
                if o.size_m
                else np.array([0.0, 0.0, 0.5 * (o.length_m or 0.0)])
                for o in obstacles
            ]
        ).reshape(n, 3)
        lengths_m = np.linalg.norm(
            np.diff(self.frame_points_m(np.zeros((1, 7)))[0], axis=0), axis=1
        )  # (8,) segment k = frame k -> k + 1, constant
        self.levers_m = np.array([lengths_m[j + 1 :].sum() for j in range(7)])  # joint j + 1

    def frame_points_m(self, q_rad: np.ndarray) -> np.ndarray:
        """Origins of frames 0..7 and the tool point for configurations (m, 7): (m, 9, 3)."""
        q = np.atleast_2d(q_rad)
        m = q.shape[0]
        rotation = np.broadcast_to(np.eye(3), (m, 3, 3))
        position = np.zeros((m, 3))
        points = np.zeros((m, 9, 3))
        for i, (ca, sa, a_m, d_m, offset) in enumerate(self._rows):
            rotation = rotation @ np.array([[1.0, 0.0, 0.0], [0.0, ca, -sa], [0.0, sa, ca]])
            position = position + rotation @ np.array([a_m, 0.0, d_m])  # TransZ after RotZ
            theta = q[:, i] + offset
            ct, st = np.cos(theta)[:, None], np.sin(theta)[:, None]
            x_axis, y_axis = rotation[:, :, 0], rotation[:, :, 1]  # times RotZ(theta):
            rotation = np.stack(
                [x_axis * ct + y_axis * st, y_axis * ct - x_axis * st, rotation[:, :, 2]], axis=2
            )
            points[:, i + 1] = position
        points[:, 8] = position + rotation @ self._tool_m
        return points

    def capsule_clearance_m(
        self,
        p_a: np.ndarray,
        p_b: np.ndarray,
        radii_m: np.ndarray,
        t_s: np.ndarray,
        cap_m: float = math.inf,
    ) -> np.ndarray:
        """Smallest clearance of capsules [p_a, p_b] (m, k, 3) with radii (k,) to every obstacle
        at times t_s (m,): shape (m,). Pairs that surely stay above `cap_m` are skipped, so values
        above `cap_m` read as `cap_m`; an arm axis inside an obstacle's core reads as minus the
        radii (the sign is exact, the depth is not)."""
        m = p_a.shape[0]
        out = np.full(m, cap_m)
        if not len(self._half_m):
            return out
        centers = self.positions_m[None] + self.velocities_m_s[None] * t_s[:, None, None]
        mid, half = 0.5 * (p_a + p_b), 0.5 * np.linalg.norm(p_b - p_a, axis=-1)  # (m, k, 3/1)
        # lower bound: every point of a segment is within `half` of its middle
        mid_local = np.einsum(
            'nji,mknj->mkni', self._rotations, mid[:, :, None] - centers[:, None], optimize=True
        )
        outside = np.maximum(np.abs(mid_local) - self._half_m, 0.0)  # (m, k, n, 3)
        bound = (
            np.sqrt(np.sum(outside * outside, axis=-1))
            - (half + radii_m[None])[:, :, None]
            - self._inflation_m[None, None]
        )
        i, k, j = np.nonzero(bound < cap_m)  # (P,) each: configuration, segment, obstacle
        rotation, c = self._rotations[j], centers[i, j]  # the segments in the obstacle frames:
        a = np.einsum('pji,pj->pi', rotation, p_a[i, k] - c)
        b = np.einsum('pji,pj->pi', rotation, p_b[i, k] - c)
        distance = _segment_box_distance_m(a, b, self._half_m[j])
        np.minimum.at(out, i, distance - self._inflation_m[j] - radii_m[k])
        return out

    def clearance_m(
        self, q_rad: np.ndarray, t_s: np.ndarray, cap_m: float = math.inf
    ) -> np.ndarray:
        """Smallest clearance of the moving segments 1..7 per configuration (m, 7): (m,)."""
        points = self.frame_points_m(q_rad)
        return self.capsule_clearance_m(
            points[:, 1:8], points[:, 2:9], self.radii_m, np.asarray(t_s, dtype=float), cap_m
        )

    def _edge_checks(
        self, q_a: np.ndarray, q_b: np.ndarray, t_a_s: np.ndarray, t_b_s: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Check points of edges (E, 7) -> (E, 7) with times (E,): (edge index, fraction), both
        (C,), ordered by edge then fraction; no point of the arm and no obstacle moves more than
        `margin_m` between two (the start of an edge is taken as checked)."""
        motion_m = np.abs(q_b - q_a) @ self.levers_m + self.max_obstacle_speed_m_s * np.abs(
            t_b_s - t_a_s
        )
        counts = np.maximum(1, np.ceil(motion_m / self.margin_m).astype(int))
        edge = np.repeat(np.arange(len(counts)), counts)
        first = np.cumsum(counts) - counts  # index of each edge's first check
        fraction = (np.arange(edge.size) - first[edge] + 1) / counts[edge]
        return edge, fraction

    def _clear_at(
        self,
        q_a: np.ndarray,
        q_b: np.ndarray,
        t_a_s: np.ndarray,
        t_b_s: np.ndarray,
        edge: np.ndarray,
        fraction: np.ndarray,
    ) -> np.ndarray:
        """Whether each check point (C,) keeps the margin."""
        q = q_a[edge] + fraction[:, None] * (q_b - q_a)[edge]
        t = t_a_s[edge] + fraction * (t_b_s - t_a_s)[edge]
        return np.concatenate(
            [
                self.clearance_m(q[i : i + MAX_QUERY], t[i : i + MAX_QUERY], self.margin_m)
                >= self.margin_m
                for i in range(0, len(q), MAX_QUERY)
            ]
        )

    def edges_clear(
        self,
        q_a: np.ndarray,
        q_b: np.ndarray,
        t_a_s: np.ndarray | None = None,
        t_b_s: np.ndarray | None = None,
    ) -> np.ndarray:
        """Whether each straight edge (q_a, t_a) -> (q_b, t_b), (E, 7) and (E,), keeps the
        margin at all its check points: (E,) bool."""
        t_a = np.zeros(len(q_a)) if t_a_s is None else np.asarray(t_a_s, dtype=float)
        t_b = np.zeros(len(q_a)) if t_b_s is None else np.asarray(t_b_s, dtype=float)
        edge, fraction = self._edge_checks(q_a, q_b, t_a, t_b)
        blocked = ~self._clear_at(q_a, q_b, t_a, t_b, edge, fraction)
        return np.bincount(edge[blocked], minlength=len(q_a)) == 0

    def clear_fraction(
        self, q_a: np.ndarray, q_b: np.ndarray, t_a_s: float = 0.0, t_b_s: float = 0.0
    ) -> float:
        """How far (0..1) the edge (q_a, t_a) -> (q_b, t_b) is clear from its start: the last
        check point before the first one that misses the margin (1.0: all of it)."""
        q_a2, q_b2, t_a, t_b = q_a[None], q_b[None], np.array([t_a_s]), np.array([t_b_s])
        edge, fraction = self._edge_checks(q_a2, q_b2, t_a, t_b)
        start, chunk = 0, FIRST_CHUNK
        while start < fraction.size:
            part = slice(start, start + chunk)
            clear = self._clear_at(q_a2, q_b2, t_a, t_b, edge[part], fraction[part])
            if not clear.all():
                index = start + int(np.argmin(clear))
                return float(fraction[index - 1]) if index > 0 else 0.0
            start, chunk = start + chunk, 2 * chunk
        return 1.0

    def is_clear(self, q_rad: np.ndarray, t_s: float = 0.0) -> bool:
        """Whether one configuration keeps `margin_m`."""
        return bool(
            self.clearance_m(q_rad[None], np.array([t_s]), self.margin_m)[0] >= self.margin_m
        )


class _Tree:
    """Nodes (configurations, and times for the state-time search) with parent links."""

    def __init__(self, root_rad: np.ndarray, free: np.ndarray) -> None:
        self.free = free
        self.q_rad = np.zeros((256, 7))
        self.t_s = np.zeros(256)
        self.parent = np.full(256, -1)
        self.q_rad[0] = root_rad
        self.size = 1

    def nearest(self, q_rad: np.ndarray) -> int:
        """Index of the node closest to q (L-infinity over the free joints)."""
        gaps = np.abs(self.q_rad[: self.size][:, self.free] - q_rad[self.free])
        return int(np.argmin(gaps.max(axis=1)))

    def add(self, q_rad: np.ndarray, parent: int, t_s: float = 0.0) -> int:
        """Append a node; returns its index."""
        if self.size == len(self.t_s):
            self.q_rad = np.concatenate([self.q_rad, np.zeros_like(self.q_rad)])
            self.t_s = np.concatenate([self.t_s, np.zeros_like(self.t_s)])
            self.parent = np.concatenate([self.parent, np.full_like(self.parent, -1)])
        self.q_rad[self.size], self.parent[self.size], self.t_s[self.size] = q_rad, parent, t_s
        self.size += 1
        return self.size - 1

    def branch(self, index: int) -> list[int]:
        """Indices from the root to `index`."""
        out = [index]
        while self.parent[out[-1]] >= 0:
            out.append(int(self.parent[out[-1]]))
        return out[::-1]


def _span_rad(q_a: np.ndarray, q_b: np.ndarray) -> float:
    return float(np.max(np.abs(q_b - q_a)))


def _steer(q_from: np.ndarray, q_to: np.ndarray, step_rad: float) -> np.ndarray:
    span = _span_rad(q_from, q_to)
    return q_to.copy() if span <= step_rad else q_from + (q_to - q_from) * (step_rad / span)


def _random_configuration(
    geometry: SceneGeometry, like_rad: np.ndarray, rng: np.random.Generator
) -> np.ndarray:
    q = like_rad.copy()
    lo, hi = geometry.limits_rad[geometry.free].T
    q[geometry.free] = rng.uniform(lo, hi)
    return q


def rrt_connect(
    geometry: SceneGeometry,
    q_start_rad: np.ndarray,
    q_goal_rad: np.ndarray,
    rng: np.random.Generator,
    settings: WitnessSettings,
) -> list[np.ndarray] | None:
    """Vertices of a clear joint polyline for a static scene, or None within the budget."""
    if geometry.clear_fraction(q_start_rad, q_goal_rad) == 1.0:
        return [q_start_rad.copy(), q_goal_rad.copy()]
    from_start = _Tree(q_start_rad, geometry.free)
    trees = [from_start, _Tree(q_goal_rad, geometry.free)]
    for _ in range(0, settings.max_extensions, settings.batch):
        grow, other = trees
        targets = [
            _random_configuration(geometry, q_start_rad, rng) for _ in range(settings.batch)
        ]
        nears = [grow.nearest(target) for target in targets]
        news = np.array(
            [
                _steer(grow.q_rad[near], target, settings.step_rad)
                for near, target in zip(nears, targets, strict=True)
            ]
        )
        clear = geometry.edges_clear(grow.q_rad[nears], news)
        added = [
            grow.add(new, near) for near, new, ok in zip(nears, news, clear, strict=True) if ok
        ]
        if added:
            # connect: the other tree walks straight towards the last new node while clear
            new = grow.q_rad[added[-1]]
            reach = other.nearest(new)
            q_from = other.q_rad[reach].copy()
            fraction = geometry.clear_fraction(q_from, new)
            span = _span_rad(q_from, new)
            for f in np.arange(1, math.floor(fraction * span / settings.step_rad) + 1) * (
                settings.step_rad / span
            ):
                reach = other.add(q_from + f * (new - q_from), reach)
            if fraction == 1.0:
                reach = other.add(new, reach)
                ends = (added[-1], reach) if grow is from_start else (reach, added[-1])
                goal_tree = other if grow is from_start else grow
                path = [from_start.q_rad[i].copy() for i in from_start.branch(ends[0])]
                path += [goal_tree.q_rad[i].copy() for i in goal_tree.branch(ends[1])[-2::-1]]
                return _shortcut(geometry, path, rng, settings)
        trees.reverse()
    return None


def lattice_path(
    geometry: SceneGeometry,
    q_start_rad: np.ndarray,
    q_goal_rad: np.ndarray,
    rng: np.random.Generator,
    settings: WitnessSettings,
) -> list[np.ndarray] | None:
    """Vertices of a clear joint polyline for a static scene with few free joints, found by
    breadth-first search on a lattice over the free joints, or None when the lattice has none.
    """
    free = np.flatnonzero(geometry.free)
    lo, hi = geometry.limits_rad[free].T
    spacing = LATTICE_STEP_M / geometry.levers_m[free]  # (f,) one step moves <= 0.05 m
    axes = [
        np.linspace(a, b, max(2, math.ceil((b - a) / d) + 1))
        for a, b, d in zip(lo, hi, spacing, strict=True)
    ]
    shape = tuple(len(a) for a in axes)
    nodes = np.tile(q_start_rad, (math.prod(shape), 1))
    nodes[:, free] = np.stack(np.meshgrid(*axes, indexing='ij'), axis=-1).reshape(-1, len(free))
    need_m = geometry.margin_m + 0.5 * LATTICE_STEP_M
    clear = np.concatenate(
        [
            geometry.clearance_m(
                nodes[i : i + MAX_QUERY], np.zeros(len(nodes[i : i + MAX_QUERY])), need_m
            )
            >= need_m
            for i in range(0, len(nodes), MAX_QUERY)
        ]
    )
    index = np.arange(len(nodes)).reshape(shape)
    rows, columns = [], []
    for axis in range(len(shape)):  # edges between neighbours along each axis, both free
        a = np.take(index, range(shape[axis] - 1), axis=axis).ravel()
        b = np.take(index, range(1, shape[axis]), axis=axis).ravel()
        keep = clear[a] & clear[b]
        rows += [a[keep], b[keep]]
        columns += [b[keep], a[keep]]
    # start and target join the lattice through the clear corners of the cell they lie in
    ends = len(nodes) + np.arange(2)
    for end, q_end in zip(ends, (q_start_rad, q_goal_rad), strict=True):
        cell = [
            np.clip(np.searchsorted(a, q_end[j]) - 1, 0, len(a) - 2)
            for a, j in zip(axes, free, strict=True)
        ]
        corners = np.array(
            [
                index[tuple(c + o for c, o in zip(cell, offset, strict=True))]
                for offset in itertools.product((0, 1), repeat=len(shape))
            ]
        )
        corners = corners[clear[corners]]
        joined = corners[geometry.edges_clear(nodes[corners], np.tile(q_end, (len(corners), 1)))]
        rows += [joined, np.full(len(joined), end)]
        columns += [np.full(len(joined), end), joined]
    graph = coo_matrix(
        (np.ones(sum(len(r) for r in rows)), (np.concatenate(rows), np.concatenate(columns))),
        shape=(len(nodes) + 2, len(nodes) + 2),
    ).tocsr()
    _, predecessors = breadth_first_order(graph, ends[0], directed=False, return_predecessors=True)
    if predecessors[ends[1]] < 0:
        return None
    chain = [int(ends[1])]
    while chain[-1] != ends[0]:
        chain.append(int(predecessors[chain[-1]]))
    path = [q_start_rad.copy(), *(nodes[i].copy() for i in chain[-2:0:-1]), q_goal_rad.copy()]
    return _shortcut(geometry, _pull_string(geometry, path), rng, settings)


def _pull_string(geometry: SceneGeometry, path: list[np.ndarray]) -> list[np.ndarray]:
    """Greedy: from each kept vertex jump to the farthest of the vertices 1, 2, 4, ... ahead
    (and the last) that a clear straight edge reaches."""
    kept = [0]
    while kept[-1] < len(path) - 1:
        i = kept[-1]
        ahead = sorted({min(i + 2**k, len(path) - 1) for k in range(12)} | {len(path) - 1})
        clear = geometry.edges_clear(
            np.array([path[i]] * len(ahead)), np.array([path[j] for j in ahead])
        )
        kept.append(max([j for j, ok in zip(ahead, clear, strict=True) if ok], default=i + 1))
    return [path[i] for i in kept]


def _vertex_times_s(path: list[np.ndarray], speed_rad_s: float) -> np.ndarray:
    """Arrival time at each vertex when every edge runs at the speed limit."""
    spans = [_span_rad(a, b) for a, b in itertools.pairwise(path)]
    return np.concatenate([[0.0], np.cumsum(spans) / speed_rad_s])


def _point_at(path: list[np.ndarray], times_s: np.ndarray, t_s: float) -> tuple[int, np.ndarray]:
    """(edge index, configuration) at time t along a timed polyline."""
    i = int(np.clip(np.searchsorted(times_s, t_s, side='right') - 1, 0, len(path) - 2))
    span = times_s[i + 1] - times_s[i]
    f = 0.0 if span <= 0.0 else (t_s - times_s[i]) / span
    return i, path[i] + f * (path[i + 1] - path[i])


def _shortcut_candidates(
    path: list[np.ndarray], times_s: np.ndarray, rng: np.random.Generator, count: int
) -> list[tuple[int, int, float, float]]:
    """(i, j, t_a, t_b): join the point at t_a on edge i to the point at t_b on edge j > i."""
    out = []
    for t_a, t_b in np.sort(rng.uniform(0.0, times_s[-1], (count, 2)), axis=1):
        i, j = _point_at(path, times_s, t_a)[0], _point_at(path, times_s, t_b)[0]
        if j > i:
            out.append((i, j, float(t_a), float(t_b)))
    return out


def _shortcut(
    geometry: SceneGeometry,
    path: list[np.ndarray],
    rng: np.random.Generator,
    settings: WitnessSettings,
) -> list[np.ndarray]:
    """Static scenes: join two points of the path by a straight edge when it is clear (of a
    batch of random candidates, the one saving the most time)."""
    for _ in range(settings.shortcut_rounds):
        times = _vertex_times_s(path, geometry.speed_rad_s)
        candidates = _shortcut_candidates(path, times, rng, settings.shortcut_batch)
        if not candidates:
            continue
        q_a = np.array([_point_at(path, times, c[2])[1] for c in candidates])
        q_b = np.array([_point_at(path, times, c[3])[1] for c in candidates])
        saving_s = (
            np.array([c[3] - c[2] for c in candidates])
            - np.max(np.abs(q_b - q_a), axis=1) / geometry.speed_rad_s
        )
        saving_s[~geometry.edges_clear(q_a, q_b)] = -np.inf
        best = int(np.argmax(saving_s))
        if saving_s[best] > 0.0:
            i, j = candidates[best][:2]
            path = [*path[: i + 1], q_a[best], q_b[best], *path[j + 1 :]]
    return path


def state_time_rrt(
    geometry: SceneGeometry,
    q_start_rad: np.ndarray,
    q_goal_rad: np.ndarray,
    time_limit_s: float,
    rng: np.random.Generator,
    settings: WitnessSettings,
) -> tuple[list[np.ndarray], np.ndarray] | None:
    """(vertices, their times) of a clear timed polyline among moving obstacles, or None."""
    speed = geometry.speed_rad_s
    direct_s = _span_rad(q_start_rad, q_goal_rad) / speed
    if geometry.clear_fraction(q_start_rad, q_goal_rad, 0.0, direct_s) == 1.0:
        return [q_start_rad.copy(), q_goal_rad.copy()], np.array([0.0, direct_s])
    tree = _Tree(q_start_rad, geometry.free)
    for _ in range(0, settings.max_extensions, settings.batch):
        nears, news, ends_s = [], [], []
        for _ in range(settings.batch):
            if rng.uniform() < settings.wait_probability:
                near = int(rng.integers(tree.size))
                new = tree.q_rad[near].copy()
                duration_s = float(rng.uniform(1.0, 6.0))
            else:
                target = (
                    q_goal_rad
                    if rng.uniform() < settings.goal_bias
                    else _random_configuration(geometry, q_start_rad, rng)
                )
                near = tree.nearest(target)
                new = _steer(tree.q_rad[near], target, settings.step_rad)
                duration_s = _span_rad(tree.q_rad[near], new) / speed
                if rng.uniform() < settings.slow_probability:
                    duration_s *= float(rng.uniform(1.0, 3.0))
            end_s = float(tree.t_s[near]) + duration_s
            if duration_s > 0.0 and end_s + _span_rad(new, q_goal_rad) / speed <= time_limit_s:
                nears.append(near)
                news.append(new)
                ends_s.append(end_s)
        if not nears:
            continue
        clear = geometry.edges_clear(
            tree.q_rad[nears], np.array(news), tree.t_s[nears], np.array(ends_s)
        )
        added = [
            tree.add(new, near, end_s)
            for near, new, end_s, ok in zip(nears, news, ends_s, clear, strict=True)
            if ok
        ]
        if not added:
            continue
        closest = min(added, key=lambda a: _span_rad(tree.q_rad[a], q_goal_rad))
        t_new = float(tree.t_s[closest])
        arrive_s = t_new + _span_rad(tree.q_rad[closest], q_goal_rad) / speed
        if geometry.clear_fraction(tree.q_rad[closest], q_goal_rad, t_new, arrive_s) == 1.0:
            branch = tree.branch(closest)
            path = [tree.q_rad[i].copy() for i in branch] + [q_goal_rad.copy()]
            times = np.array([*tree.t_s[branch], arrive_s])
            return _shortcut_timed(geometry, path, times, rng, settings)
    return None


def _shortcut_timed(
    geometry: SceneGeometry,
    path: list[np.ndarray],
    times_s: np.ndarray,
    rng: np.random.Generator,
    settings: WitnessSettings,
) -> tuple[list[np.ndarray], np.ndarray]:
    """Moving scenes: shortcuts that keep the times of their ends (and so the rest's checks);
    of a batch of random candidates, the clear one that cuts the most joint travel."""
    for _ in range(settings.shortcut_rounds):
        candidates = _shortcut_candidates(path, times_s, rng, settings.shortcut_batch)
        if not candidates:
            continue
        q_a = np.array([_point_at(path, times_s, c[2])[1] for c in candidates])
        q_b = np.array([_point_at(path, times_s, c[3])[1] for c in candidates])
        t_a, t_b = np.array([c[2] for c in candidates]), np.array([c[3] for c in candidates])
        travel = np.concatenate(
            [[0.0], np.cumsum(np.abs(np.diff(np.array(path), axis=0)).sum(axis=1))]
        )  # joint travel (L1) at the vertices
        along = np.interp(t_b, times_s, travel) - np.interp(t_a, times_s, travel)
        saving = along - np.abs(q_b - q_a).sum(axis=1)
        fast_enough = np.max(np.abs(q_b - q_a), axis=1) <= geometry.speed_rad_s * (t_b - t_a)
        saving[~fast_enough] = -np.inf
        if np.isfinite(saving).any():
            usable = np.isfinite(saving)
            clear = np.zeros(len(candidates), dtype=bool)
            clear[usable] = geometry.edges_clear(
                q_a[usable], q_b[usable], t_a[usable], t_b[usable]
            )
            saving[~clear] = -np.inf
        best = int(np.argmax(saving))
        if saving[best] > 1e-9:
            i, j = candidates[best][:2]
            path = [*path[: i + 1], q_a[best], q_b[best], *path[j + 1 :]]
            times_s = np.concatenate([times_s[: i + 1], [t_a[best], t_b[best]], times_s[j + 1 :]])
    return path, times_s


def _distinct_times(
    path: list[np.ndarray], times_s: np.ndarray
) -> tuple[list[np.ndarray], np.ndarray]:
    """Drop vertices less than 1 us after the one kept before them (a shortcut cut at a vertex
    leaves such pairs; the finite-difference speed of a tiny interval would be all rounding);
    the last vertex, the target, is always kept."""
    kept = [0]
    for i in range(1, len(path)):
        if times_s[i] - times_s[kept[-1]] > 1e-6:
            kept.append(i)
        elif i == len(path) - 1:
            kept[-1] = i
    return [path[i] for i in kept], times_s[kept]


def sample_path(
    path: list[np.ndarray], times_s: np.ndarray
) -> tuple[list[float], list[list[float]]]:
    """Samples at every vertex and in between at equal intervals of at most SAMPLE_PERIOD_S, q
    linear in time along each edge (so the checker's straight interpolation between samples is
    the planned motion itself)."""
    t = [
        np.linspace(a, b, max(1, math.ceil((b - a) / SAMPLE_PERIOD_S)) + 1)[:-1]
        for a, b in itertools.pairwise(times_s)
    ]
    t_s = np.concatenate([*t, times_s[-1:]])
    vertices = np.array(path)  # (k, 7)
    q = np.column_stack([np.interp(t_s, times_s, vertices[:, j]) for j in range(7)])
    q[0], q[-1] = vertices[0], vertices[-1]
    return t_s.tolist(), q.tolist()


def find_witness(
    scenario: Scenario, rng: np.random.Generator, settings: WitnessSettings | None = None
) -> Witness | None:
    """A certified trajectory for the scenario, or None when the search fails within its budget
    or the checker does not accept what it found."""
    cfg = settings or WitnessSettings()
    geometry = SceneGeometry(scenario, cfg.margin_fraction * scenario.safety_threshold_m)
    q_start = np.array(scenario.q_initial_rad, dtype=float)
    q_goal = np.array(scenario.q_target_rad, dtype=float)
    if not (geometry.is_clear(q_start) and geometry.is_clear(q_goal)):
        return None
    if geometry.max_obstacle_speed_m_s > 0.0:
        timed = state_time_rrt(geometry, q_start, q_goal, scenario.time_limit_s, rng, cfg)
        if timed is None:
            return None
        path, times = timed
    else:
        search = lattice_path if geometry.free.sum() <= LATTICE_MAX_JOINTS else rrt_connect
        found = search(geometry, q_start, q_goal, rng, cfg)
        if found is None:
            return None
        path, times = found, _vertex_times_s(found, geometry.speed_rad_s)
    t_s, q_rad = sample_path(*_distinct_times(path, times))
    report = check_trajectory(resolve_scenario(scenario), t_s, q_rad)
    return Witness(t_s, q_rad, report) if report.ok else None
