"""The independent trajectory checker: recompute everything a result claims from t_s, q_rad and
the scenario, with its own scenario reader, its own forward kinematics and its own coal geometry.

On purpose this module shares no code with the planner: it reads scenarios with
`checker_scenario` (its own reader and its own copy of the default arm), writes the modified D-H
chain out here and calls coal directly; of hrm_planner it imports `checker_scenario` only. So a
units or rpy slip in the planner's parsing, or a `scenario_resolved` that is not the scenario the
planner was given (`check_result`), is caught instead of being passed twice.

What it checks (SCENARIO_FORMAT.md):
- t_s strictly increasing from 0.0; q_rad[0] == q_initial (1e-9 rad);
- clearance of every moving segment 1..7 to every obstacle at each sample and between samples
  (below); a collision is a clearance < 0; min_clearance_m is the exact minimum over the checked
  configurations (pairs are culled only with a sound lower bound);
- joint limits (1e-9 rad tolerance), joint speeds by finite difference (1e-6 relative);
- locked joints stay at their locked value; a failed joint (extension `joint_failures`) stays at
  its angle of the first sample at or after its failure time;
- final tool position error vs FK(q_target), final joint error, duration, tool path length.
`ok` = no collision, no violation, final errors within the tolerances. After a joint failure the
joint target can no longer be met, so then only the position tolerance applies.

Between samples. Each sample interval is first cut into check points so that no joint moves more
than 0.1 deg and no obstacle more than 2 mm between two (where min_clearance_m is measured).
Between two consecutive check points (t_a, q_a), (t_b, q_b) the motion is q(s) = q_a + s dq,
dq = q_b - q_a, with the obstacles at t_a + s dt, s in [0, 1]. For moving segment k (1..7) and
obstacle j with clearance d(s) the checker uses

    min over s in [0, 1] of d(s) >= (d(0) + d(1) - L_kj) / 2,
    L_kj = sum_{i=1..k} |dq_i| R_ik + |v_j| dt,     R_ik = sum_{l=i..k} len_l,

len_l being the (constant) length of segment l, from the origin of frame l to that of frame l+1
(frame 8 = the tool point). Why it is sound:
- a capsule's clearance is the clearance of its axis segment minus its radius, so only the axis
  has to be followed (the radius adds nothing to the bound);
- a point p of segment k's axis is fixed in frame k, so dp/ds = sum_{i<=k} dq_i z_i x (p - o_i);
  |z_i x (p - o_i)| is p's distance from joint axis i, at most |p - o_i| <= R_ik in any
  configuration (o_i lies on axis i; the chain o_i .. o_k, p has links len_i .. len_k); so every
  axis point moves at most sum |dq_i| R_ik |ds|, and the (translating) obstacle |v_j| dt |ds|;
- the signed distance of two convex sets changes by at most the sum of how far their points
  move: sd(A, B) = max over unit n of -(h_A(n) + h_B(-n)) (the gap, or minus the penetration
  depth, along the best direction; h the support functions), and moving every point of a set by
  at most e changes its h by at most e. So d is L_kj-Lipschitz in s, and a Lipschitz function
  with end values d(0), d(1) dips at most to (d(0) + d(1) - L_kj) / 2. With d(0) = d(1) this is
  "clearance >= point speed x half the interval" at both ends.
A pair is clear on a sub-interval when d(0) + d(1) >= L_kj (tried first with a cheap lower bound
of d: the distance from the obstacle's bounding sphere to the segment's capsule, then with coal).
Where that fails the sub-interval is bisected (L_kj halves with it) until every pair is shown
clear, a check point has clearance < 0 (a collision at that time), or L_kj <= 10 um with the
bound still unmet: a dip below zero of at most 5 um cannot then be excluded, and it is reported
as a collision (the checker errs on the side of failing). Bisection points count in `checks` and
in min_clearance_m. coal 3's Python bindings have no continuous collision (FCL's
`continuousCollide` was not carried over), and that interpolates rigid poses, not a chain moving
linearly in joint space, so the bound is the checker's own.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import coal
import numpy as np

from hrm_planner.checker_scenario import (
    N_JOINTS,
    DHRow,
    ObstacleReading,
    RobotReading,
    ScenarioReadError,
    ScenarioReading,
    load_scenario_file,
    read_scenario,
    scenario_differences,
)

MAX_CHECK_STEP_RAD = math.radians(0.1)
MAX_OBSTACLE_STEP_M = 0.002
BISECTION_FLOOR_M = 1e-5  # motion bound of a sub-interval below which bisection stops
LIMIT_TOLERANCE_RAD = 1e-9
SPEED_TOLERANCE_REL = 1e-6
JOINT_MATCH_TOLERANCE_RAD = 1e-9

Pair = tuple[int, int]  # (moving segment 0..6 = segments 1..7, obstacle)
# (t_a, q_a, t_b, q_b, {pair: (clearance at t_a, clearance at t_b, motion bound L)})
Interval = tuple[float, np.ndarray, float, np.ndarray, dict[Pair, tuple[float, float, float]]]


@dataclass(frozen=True)
class CheckReport:
    """What the checker found; `violations` holds one human-readable line per problem kind."""

    ok: bool
    violations: tuple[str, ...]
    collision: bool
    first_collision_t_s: float | None  # first clearance < 0, or first sub-interval not shown
    # clear down to the bisection floor
    min_clearance_m: float  # over every checked configuration (inf without obstacles)
    min_clearance_t_s: float | None
    joint_limit_violations: int  # (sample, joint) entries outside the limits
    max_joint_speed_rad_s: float  # finite-difference maximum over all moving intervals
    speed_violations: int  # (interval, joint) entries above the speed limit
    locked_joint_violations: int  # (sample, joint) entries off their locked / failed value
    final_position_error_m: float
    final_joint_error_rad: float  # max over the joints
    joint_goal_required: bool  # False after a joint failure: only the position must be met
    duration_s: float
    tool_path_length_m: float  # along the fixed (0.1 deg / 2 mm) check configurations
    samples: int
    checks: int  # configurations checked for collision, bisection points included
    narrowphase_calls: int


def dh_transforms(dh_rows: Sequence[DHRow], q_rad: np.ndarray) -> np.ndarray:
    """T_{i-1,i} = RotX(alpha) TransX(a) RotZ(q + offset) TransZ(d) for a batch (m, 7) of
    configurations: shape (m, 7, 4, 4)."""
    q = np.atleast_2d(np.asarray(q_rad, dtype=float))
    m = q.shape[0]
    out = np.zeros((m, len(dh_rows), 4, 4))
    for i, row in enumerate(dh_rows):
        theta = q[:, i] + row.theta_offset_rad
        ct, st = np.cos(theta), np.sin(theta)
        ca, sa = math.cos(row.alpha_rad), math.sin(row.alpha_rad)
        T = out[:, i]
        T[:, 0, 0], T[:, 0, 1], T[:, 0, 3] = ct, -st, row.a_m
        T[:, 1, 0], T[:, 1, 1], T[:, 1, 2], T[:, 1, 3] = st * ca, ct * ca, -sa, -sa * row.d_m
        T[:, 2, 0], T[:, 2, 1], T[:, 2, 2], T[:, 2, 3] = st * sa, ct * sa, ca, ca * row.d_m
        T[:, 3, 3] = 1.0
    return out


def fk_points_batch(
    dh_rows: Sequence[DHRow], tool_offset_m: Sequence[float], q_rad: np.ndarray
) -> np.ndarray:
    """Origins of frames 0..7 and the tool point for a batch of configurations: (m, 9, 3)."""
    transforms = dh_transforms(dh_rows, q_rad)
    m = transforms.shape[0]
    points = np.zeros((m, len(dh_rows) + 2, 3))
    world_T = np.broadcast_to(np.eye(4), (m, 4, 4))
    for i in range(len(dh_rows)):
        world_T = world_T @ transforms[:, i]
        points[:, i + 1] = world_T[:, :3, 3]
    points[:, -1] = world_T[:, :3, :3] @ np.asarray(tool_offset_m, dtype=float) + world_T[:, :3, 3]
    return points


def fk_points(
    dh_rows: Sequence[DHRow], tool_offset_m: Sequence[float], q_rad: Sequence[float]
) -> np.ndarray:
    """Origins of frames 0..7 and the tool point (9, 3), modified D-H, plain numpy."""
    return fk_points_batch(dh_rows, tool_offset_m, np.asarray(q_rad, dtype=float)[None, :])[0]


def lever_arms_m(robot: RobotReading) -> np.ndarray:
    """R (7, 7): R[i - 1, k - 1] bounds the distance from joint i's axis to any point of segment
    k's axis in any configuration (sum of the segment lengths i..k; 0 for i > k)."""
    points = fk_points(robot.dh_rows, robot.tool_offset_m, np.zeros(N_JOINTS))
    cumulative = np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1)[1:])  # (7,) 1..k
    before = np.concatenate(([0.0], cumulative[:-1]))  # (7,) segments 1..i-1
    return np.triu(cumulative[None, :] - before[:, None])


def motion_bounds_m(
    lever_m: np.ndarray, dq_rad: np.ndarray, dt_s: np.ndarray, obstacle_speed_m_s: np.ndarray
) -> np.ndarray:
    """L (m, 7, n): how far any point of moving segment k may move relative to obstacle j over
    each of m linear steps dq_rad (m, 7) lasting dt_s (m,) [s], for obstacle speeds (n,) [m/s]
    (|dt| so that a step back in time, itself a violation, cannot shrink the bound)."""
    arm_m = np.abs(np.atleast_2d(dq_rad)) @ lever_m  # (m, 7)
    return arm_m[:, :, None] + np.abs(np.atleast_1d(dt_s))[:, None, None] * obstacle_speed_m_s


def _coal_shape(o: ObstacleReading) -> coal.ShapeBase:
    if o.shape == 'sphere':
        assert o.radius_m is not None
        return coal.Sphere(o.radius_m)
    if o.shape == 'box':
        assert o.size_m is not None
        return coal.Box(*o.size_m)
    assert o.radius_m is not None and o.length_m is not None
    return coal.Capsule(o.radius_m, o.length_m)


def _z_to_batch(axis: np.ndarray) -> np.ndarray:
    """Rotations (..., 3, 3) taking e_z onto the directions of `axis` (..., 3) (Rodrigues);
    the identity for a zero axis."""
    length = np.linalg.norm(axis, axis=-1, keepdims=True)
    u = np.where(length > 0.0, axis / np.where(length > 0.0, length, 1.0), [0.0, 0.0, 1.0])
    v = np.stack([-u[..., 1], u[..., 0], np.zeros(u.shape[:-1])], axis=-1)  # e_z x u
    c = u[..., 2]
    vx = np.zeros((*u.shape[:-1], 3, 3))
    vx[..., 0, 1], vx[..., 0, 2], vx[..., 1, 2] = -v[..., 2], v[..., 1], -v[..., 0]
    vx[..., 1, 0], vx[..., 2, 0], vx[..., 2, 1] = v[..., 2], -v[..., 1], v[..., 0]
    flipped = c < -1.0 + 1e-12
    scale = np.where(flipped, 0.0, 1.0 / np.where(flipped, 1.0, 1.0 + c))
    out = np.eye(3) + vx + (vx @ vx) * scale[..., None, None]
    out[flipped] = np.diag([1.0, -1.0, -1.0])
    return out


def _segment_point_distance(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """Distance (m, 7, n) from points c (m, n, 3) to the segments a-b (m, 7, 3)."""
    ab = b - a  # (m, 7, 3)
    ac = c[:, None, :, :] - a[:, :, None, :]  # (m, 7, n, 3)
    length2 = np.sum(ab * ab, axis=-1)  # (m, 7)
    s = np.einsum('mkd,mknd->mkn', ab, ac) / np.where(length2 > 0.0, length2, 1.0)[..., None]
    closest = np.clip(s, 0.0, 1.0)[..., None] * ab[:, :, None, :]
    return np.linalg.norm(ac - closest, axis=-1)


@dataclass
class _Poses:
    """Segment capsules and obstacle centers at a batch of check configurations."""

    times: np.ndarray  # (m,)
    centers: np.ndarray  # (m, 7, 3) segment capsule centers
    rotations: np.ndarray  # (m, 7, 3, 3) world_R_segment, local z along the axis
    half_lengths: np.ndarray  # (m, 7)
    obstacle_centers: np.ndarray  # (m, n, 3)
    lower_bounds: np.ndarray  # (m, 7, n) sound lower bounds of the pair clearances


class _Clearances:
    """Pair clearances at check points and the bisection between them; keeps the minimum, the
    collisions found, the sub-intervals left unproven at the floor and the work done."""

    def __init__(self, s: ScenarioReading) -> None:
        self.radii = np.array(s.robot.segment_radius_m[1:], dtype=float)  # (7,) moving segments
        self.shapes = [_coal_shape(o) for o in s.obstacles]
        self.rotations = [o.rotation for o in s.obstacles]
        self.positions = np.array([o.position_m for o in s.obstacles], dtype=float).reshape(-1, 3)
        self.velocities = np.array([o.velocity_m_s for o in s.obstacles], dtype=float).reshape(
            -1, 3
        )
        self.speeds_m_s = np.linalg.norm(self.velocities, axis=1)  # (n,)
        self.bounding = np.array([o.bounding_radius_m for o in s.obstacles], dtype=float)
        self.capsules = [coal.Capsule(float(r), 0.0) for r in self.radii]
        self.request = coal.DistanceRequest()
        self.request.enable_signed_distance = True
        self.result = coal.DistanceResult()
        self.robot = s.robot
        self.best: float = math.inf
        self.best_t: float | None = None
        self.first_collision_t_s = math.inf  # earliest check point with clearance < 0
        self.unproven: list[tuple[float, float, Pair, float]] = []  # t_a, t_b, pair, bound [m]
        self.first_problem_t_s = math.inf  # earliest collision or unproven sub-interval
        self.calls = 0
        self.bisections = 0

    def poses(self, times: np.ndarray, points: np.ndarray) -> _Poses:
        """Capsule poses and the pair lower bounds for check points with FK points (m, 9, 3).

        Lower bound: the clearance to the obstacle's bounding sphere, |c - segment| - r - R,
        the signed distance to a superset of the obstacle, so never above the true one.
        """
        a, b = points[:, 1:8], points[:, 2:9]  # (m, 7, 3): segment k joins frame k to k + 1
        centers = self.positions[None] + times[:, None, None] * self.velocities[None]  # (m, n, 3)
        lower = (
            _segment_point_distance(a, b, centers)
            - self.radii[None, :, None]
            - self.bounding[None, None, :]
        )
        return _Poses(
            times,
            0.5 * (a + b),
            _z_to_batch(b - a),
            0.5 * np.linalg.norm(b - a, axis=-1),
            centers,
            lower,
        )

    def evaluate(self, p: _Poses, i: int, required: Sequence[Pair] = ()) -> dict[Pair, float]:
        """Exact clearances at check point i of the pairs that may beat the minimum so far (so
        the minimum stays exact) and of `required`."""
        candidates = np.nonzero(p.lower_bounds[i] < self.best)
        pairs = {*zip(candidates[0].tolist(), candidates[1].tolist(), strict=True), *required}
        return {pair: self.clearance(p, i, pair) for pair in sorted(pairs)}

    def clearance(self, p: _Poses, i: int, pair: Pair) -> float:
        """coal's signed distance of one pair at check point i; updates the minimum and the
        collisions."""
        k, j = pair
        capsule = self.capsules[k]
        capsule.halfLength = float(p.half_lengths[i, k])
        self.result.clear()
        self.calls += 1
        value = float(
            coal.distance(
                capsule,
                coal.Transform3s(p.rotations[i, k], p.centers[i, k]),
                self.shapes[j],
                coal.Transform3s(self.rotations[j], p.obstacle_centers[i, j]),
                self.request,
                self.result,
            )
        )
        t_s = float(p.times[i])
        if value < self.best:
            self.best, self.best_t = value, t_s
        if value < 0.0:
            self.first_collision_t_s = min(self.first_collision_t_s, t_s)
            self.first_problem_t_s = min(self.first_problem_t_s, t_s)
        return value

    def bisect(self, frontier: list[Interval]) -> None:
        """Halve every interval (t_a, q_a, t_b, q_b, {pair: (d_a, d_b, L)}) until each pair not
        yet shown clear on it is shown clear, hits, or reaches the floor (module docstring).

        Level by level, so the midpoints of a level share one batched FK; intervals from the
        first collision found on are dropped, as they cannot make the trajectory any worse.
        """
        while frontier:
            level = []
            for t_a, q_a, t_b, q_b, pairs in frontier:
                if t_a >= self.first_problem_t_s:
                    continue
                for pair, (d_a, d_b, bound_m) in list(pairs.items()):
                    if bound_m <= BISECTION_FLOOR_M:
                        self.unproven.append((t_a, t_b, pair, 0.5 * (d_a + d_b - bound_m)))
                        self.first_problem_t_s = min(self.first_problem_t_s, t_a)
                        del pairs[pair]
                if pairs:
                    level.append((t_a, q_a, t_b, q_b, pairs))
            if not level:
                return
            t_mid = np.array([0.5 * (item[0] + item[2]) for item in level])  # (l,)
            q_mid = np.array([0.5 * (item[1] + item[3]) for item in level])  # (l, 7)
            self.bisections += len(level)
            mid = self.poses(
                t_mid, fk_points_batch(self.robot.dh_rows, self.robot.tool_offset_m, q_mid)
            )
            frontier = []
            for index, (t_a, q_a, t_b, q_b, pairs) in enumerate(level):
                d_mid = self.evaluate(mid, index, list(pairs))
                t_m, q_m = float(t_mid[index]), q_mid[index]
                left: dict[Pair, tuple[float, float, float]] = {}
                right: dict[Pair, tuple[float, float, float]] = {}
                for pair, (d_a, d_b, bound_m) in pairs.items():
                    d_m = d_mid[pair]
                    if d_m < 0.0:
                        continue  # a collision at t_m, recorded by evaluate
                    if d_a + d_m < 0.5 * bound_m:
                        left[pair] = (d_a, d_m, 0.5 * bound_m)
                    if d_m + d_b < 0.5 * bound_m:
                        right[pair] = (d_m, d_b, 0.5 * bound_m)
                if left:
                    frontier.append((t_a, q_a, t_m, q_m, left))
                if right:
                    frontier.append((t_m, q_m, t_b, q_b, right))


def _check_configurations(
    t: np.ndarray, q: np.ndarray, max_obstacle_speed_m_s: float
) -> tuple[np.ndarray, np.ndarray]:
    """Samples plus in-between configurations: per step no joint moves more than 0.1 deg and no
    obstacle more than 2 mm."""
    times, configs = [t[:1]], [q[:1]]
    for i in range(len(t) - 1):
        joint_steps = float(np.max(np.abs(q[i + 1] - q[i]))) / MAX_CHECK_STEP_RAD
        obstacle_steps = max_obstacle_speed_m_s * abs(t[i + 1] - t[i]) / MAX_OBSTACLE_STEP_M
        steps = max(1, math.ceil(max(joint_steps, obstacle_steps)))
        fractions = np.arange(1, steps + 1) / steps  # (steps,) ending exactly at the sample
        times.append(t[i] + fractions * (t[i + 1] - t[i]))
        configs.append(q[i] + fractions[:, None] * (q[i + 1] - q[i]))
        times[-1][-1], configs[-1][-1] = t[i + 1], q[i + 1]
    return np.concatenate(times), np.concatenate(configs)


def _collisions(
    s: ScenarioReading, times: np.ndarray, configs: np.ndarray, points: np.ndarray
) -> _Clearances:
    """Clearances at the check points, then each interval between two shown clear by the bound
    or bisected; intervals from the first collision on are left (they cannot undo it)."""
    c = _Clearances(s)
    if not c.shapes:
        return c
    poses = c.poses(times, points)
    exact = np.full(poses.lower_bounds.shape, np.nan)  # (m, 7, n) computed clearances
    for i in range(times.size):
        for (k, j), value in c.evaluate(poses, i).items():
            exact[i, k, j] = value
    bounds = motion_bounds_m(
        lever_arms_m(s.robot), np.diff(configs, axis=0), np.diff(times), c.speeds_m_s
    )  # (m - 1, 7, n)
    lower = np.where(np.isnan(exact), poses.lower_bounds, exact)
    for i, k, j in np.argwhere(lower[:-1] + lower[1:] < bounds).tolist():
        if times[i] >= c.first_problem_t_s:
            break
        for row in (i, i + 1):  # the cheap bound was not enough: the exact ends
            if np.isnan(exact[row, k, j]):
                exact[row, k, j] = c.clearance(poses, row, (k, j))
    lower = np.where(np.isnan(exact), poses.lower_bounds, exact)
    open_ = (lower[:-1] + lower[1:] < bounds) & (lower[:-1] >= 0.0) & (lower[1:] >= 0.0)
    c.bisect(
        [
            (
                float(times[i]),
                configs[i],
                float(times[i + 1]),
                configs[i + 1],
                {
                    (k, j): (
                        float(lower[i, k, j]),
                        float(lower[i + 1, k, j]),
                        float(bounds[i, k, j]),
                    )
                    for k, j in np.argwhere(open_[i]).tolist()
                },
            )
            for i in np.flatnonzero(open_.any(axis=(1, 2))).tolist()
        ]
    )
    return c


def check_trajectory(
    scenario_resolved: Mapping[str, Any],
    t_s: Sequence[float],
    q_rad: Sequence[Sequence[float]],
    speed_tolerance_rel: float = SPEED_TOLERANCE_REL,
) -> CheckReport:
    """Check a trajectory against its resolved scenario; see the module docstring.

    The scenario is read by `checker_scenario.read_scenario` (ScenarioReadError, a ValueError,
    if malformed). `speed_tolerance_rel` stays at 1e-6 for planned trajectories; a trajectory
    measured on the rig is stamped at a finite resolution and may be given the matching one.
    """
    return _check(read_scenario(scenario_resolved), t_s, q_rad, speed_tolerance_rel)


def check_result(
    result: Mapping[str, Any],
    original_scenario: Mapping[str, Any] | Path,
    speed_tolerance_rel: float = SPEED_TOLERANCE_REL,
) -> CheckReport:
    """Check a result JSON mapping against the scenario it was run from (a mapping or a YAML
    file), not only against its own `scenario_resolved`.

    The trajectory is judged by the checker's reading of the original; every key on which the
    result's `scenario_resolved` (or its `scenario` name) disagrees with that reading is a
    violation `resolved: ...`, which catches a planner that ran another scenario than it was
    given (a resolve, units or rpy bug). A malformed original raises ScenarioReadError.
    """
    original = (
        load_scenario_file(original_scenario)
        if isinstance(original_scenario, Path)
        else read_scenario(original_scenario)
    )
    problems = []
    if result.get('scenario') != original.name:
        problems.append(
            f'resolved: result names scenario {result.get("scenario")!r}, the '
            f'original is {original.name!r}'
        )
    if result.get('scenario_resolved') is None:
        problems.append('resolved: the result has no scenario_resolved')
    else:
        try:
            resolved = read_scenario(result['scenario_resolved'])
        except ScenarioReadError as exc:
            problems.append(f'resolved: scenario_resolved is unreadable: {exc}')
        else:
            problems += [f'resolved: {d}' for d in scenario_differences(original, resolved)]
    report = _check(original, result.get('t_s', []), result.get('q_rad', []), speed_tolerance_rel)
    return replace(
        report, ok=report.ok and not problems, violations=(*problems, *report.violations)
    )


def _check(
    s: ScenarioReading,
    t_s: Sequence[float],
    q_rad: Sequence[Sequence[float]],
    speed_tolerance_rel: float,
) -> CheckReport:
    t = np.asarray(t_s, dtype=float)
    q = np.asarray(q_rad, dtype=float)
    if t.ndim != 1 or t.size == 0 or q.shape != (t.size, N_JOINTS):
        return _broken(
            f'shape: t_s {t.shape} and q_rad {q.shape} are not (N,) and (N, 7), N >= 1', t.size
        )
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(q))):
        bad = sorted(
            set(np.flatnonzero(~np.isfinite(t)).tolist())
            | set(np.flatnonzero(~np.all(np.isfinite(q), axis=1)).tolist())
        )
        return _broken(f'non-finite time or joint angle at samples {bad[:5]}', t.size)

    violations: list[str] = []
    if t[0] != 0.0:
        violations.append(f'time: t_s[0] = {t[0]!r}, must be 0.0')
    dt = np.diff(t)
    if np.any(dt <= 0.0):
        violations.append(
            f'time: not strictly increasing at samples '
            f'{(np.flatnonzero(dt <= 0.0) + 1).tolist()[:5]}'
        )
    start_error = float(np.max(np.abs(q[0] - np.array(s.q_initial_rad))))
    if start_error > JOINT_MATCH_TOLERANCE_RAD:
        violations.append(f'start: q_rad[0] differs from q_initial by {start_error:.3g} rad')

    limits = np.array(s.joint_limits_rad)  # (7, 2)
    lo, hi = limits[:, 0], limits[:, 1]
    outside = (q < lo - LIMIT_TOLERANCE_RAD) | (q > hi + LIMIT_TOLERANCE_RAD)
    if outside.any():
        i, j = (int(v) for v in np.argwhere(outside)[0])
        violations.append(
            f'limits: {int(outside.sum())} sample-joint entries outside the limits; first: '
            f'joint {j + 1} = {math.degrees(q[i, j]):.4f} deg at t = {t[i]:g} s '
            f'(limits [{math.degrees(lo[j]):g}, {math.degrees(hi[j]):g}] deg)'
        )

    increasing = dt > 0.0
    speeds = np.abs(np.diff(q, axis=0)[increasing]) / dt[increasing][:, None]
    max_speed = float(speeds.max()) if speeds.size else 0.0
    too_fast = speeds > s.max_joint_speed_rad_s * (1.0 + speed_tolerance_rel)
    if too_fast.any():
        violations.append(
            f'speed: {int(too_fast.sum())} interval-joint entries above '
            f'{math.degrees(s.max_joint_speed_rad_s):g} deg/s; max '
            f'{math.degrees(max_speed):.6g} deg/s'
        )

    held = _held_joint_violations(s, t, q)
    if held:
        violations.append('locked: ' + '; '.join(text for text, _ in held))
    locked_count = sum(count for _, count in held)

    max_obstacle_speed = max((math.hypot(*o.velocity_m_s) for o in s.obstacles), default=0.0)
    times, configs = _check_configurations(t, q, max_obstacle_speed)
    points = fk_points_batch(s.robot.dh_rows, s.robot.tool_offset_m, configs)
    clearances = _collisions(s, times, configs, points)
    violations += _collision_lines(clearances)
    first_problem = clearances.first_problem_t_s

    tool_target = fk_points(s.robot.dh_rows, s.robot.tool_offset_m, s.q_target_rad)[-1]
    final_position_error = float(np.linalg.norm(points[-1, -1] - tool_target))
    final_joint_error = float(np.max(np.abs(q[-1] - np.array(s.q_target_rad))))
    joint_goal_required = not any(f.t_s <= t[-1] for f in s.joint_failures)
    if final_position_error > s.goal_tolerance_m:
        violations.append(
            f'goal: final tool position error {final_position_error:.6g} m > '
            f'{s.goal_tolerance_m:g} m'
        )
    if joint_goal_required and final_joint_error > s.goal_joint_tolerance_rad:
        violations.append(
            f'goal: final joint error {math.degrees(final_joint_error):.6g} deg > '
            f'{math.degrees(s.goal_joint_tolerance_rad):g} deg'
        )
    duration = float(t[-1] - t[0])
    if duration > s.time_limit_s:
        violations.append(f'time: duration {duration:g} s > time limit {s.time_limit_s:g} s')

    return CheckReport(
        ok=not violations,
        violations=tuple(violations),
        collision=math.isfinite(first_problem),
        first_collision_t_s=first_problem if math.isfinite(first_problem) else None,
        min_clearance_m=clearances.best,
        min_clearance_t_s=clearances.best_t,
        joint_limit_violations=int(outside.sum()),
        max_joint_speed_rad_s=max_speed,
        speed_violations=int(too_fast.sum()),
        locked_joint_violations=locked_count,
        final_position_error_m=final_position_error,
        final_joint_error_rad=final_joint_error,
        joint_goal_required=joint_goal_required,
        duration_s=duration,
        tool_path_length_m=float(np.sum(np.linalg.norm(np.diff(points[:, -1], axis=0), axis=1))),
        samples=int(t.size),
        checks=int(times.size) + clearances.bisections,
        narrowphase_calls=clearances.calls,
    )


def _collision_lines(c: _Clearances) -> list[str]:
    """The `collision:` violations: a clearance < 0 at a checked point, and sub-intervals that
    the bound could not show clear down to the bisection floor."""
    lines = []
    if math.isfinite(c.first_collision_t_s):
        lines.append(
            f'collision: clearance {c.best:.6g} m (minimum at t = {c.best_t:g} s); '
            f'first collision at t = {c.first_collision_t_s:g} s'
        )
    if c.unproven:
        t_a, t_b, (k, j), bound_m = min(c.unproven)
        lines.append(
            f'collision: {len(c.unproven)} sub-intervals not shown clear down to the '
            f'{BISECTION_FLOOR_M:g} m bisection floor; first t = {t_a:.9g} .. {t_b:.9g}'
            f' s, segment {k + 1} and obstacle {j}, clearance bound {bound_m:.3g} m'
        )
    return lines


def _held_joint_violations(
    s: ScenarioReading, t: np.ndarray, q: np.ndarray
) -> list[tuple[str, int]]:
    """Locked joints off their value and failed joints moving after failing: (text, count)."""
    out = []
    for joint, value in s.locked_joints_rad.items():
        off = np.abs(q[:, joint - 1] - value) > JOINT_MATCH_TOLERANCE_RAD
        if off.any():
            i = int(np.argmax(off))
            out.append(
                (
                    f'locked joint {joint} off its {math.degrees(value):g} deg at '
                    f'{int(off.sum())} samples, first t = {t[i]:g} s',
                    int(off.sum()),
                )
            )
    for failure in s.joint_failures:
        after = np.flatnonzero(t >= failure.t_s)
        if after.size == 0:
            continue
        held_rad = q[after[0], failure.joint - 1]
        off = np.abs(q[after, failure.joint - 1] - held_rad) > JOINT_MATCH_TOLERANCE_RAD
        if off.any():
            out.append(
                (
                    f'failed joint {failure.joint} moved after its failure at '
                    f'{failure.t_s:g} s ({int(off.sum())} samples)',
                    int(off.sum()),
                )
            )
    return out


def _broken(problem: str, samples: int) -> CheckReport:
    """Report for input the checker cannot evaluate at all."""
    nan = math.nan
    return CheckReport(
        False,
        (problem,),
        False,
        None,
        nan,
        None,
        0,
        nan,
        0,
        0,
        nan,
        nan,
        True,
        nan,
        nan,
        samples,
        0,
        0,
    )
