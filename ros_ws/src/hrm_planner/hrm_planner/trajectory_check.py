"""The independent trajectory checker: recompute everything a result claims from t_s, q_rad and
the resolved scenario, with its own forward kinematics and its own coal geometry.

On purpose this module shares no code with the planner's kinematics (Pinocchio) or distance
index: numpy and coal only. It reads the scenario through `scenario.parse_scenario`.

What it checks (SCENARIO_FORMAT.md):
- t_s strictly increasing from 0.0; q_rad[0] == q_initial (1e-9 rad);
- clearance of every moving segment 1..7 to every obstacle at each sample and between samples:
  each interval is subdivided so that no joint moves more than 0.1 deg and no obstacle more than
  2 mm between two checks (the second so that an obstacle sweeping through a still arm is seen),
  q interpolated linearly and the obstacles placed at the interpolated time; a collision is a
  clearance < 0; min_clearance_m is exact (pairs are culled only with a sound lower bound);
- joint limits (1e-9 rad tolerance), joint speeds by finite difference (1e-6 relative);
- locked joints stay at their locked value; a failed joint (extension `joint_failures`) stays at
  its angle of the first sample at or after its failure time;
- final tool position error vs FK(q_target), final joint error, duration, tool path length.
`ok` = no collision, no violation, final errors within the tolerances. After a joint failure the
joint target can no longer be met, so then only the position tolerance applies.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import coal
import numpy as np

from hrm_planner.robot import DHRow
from hrm_planner.scenario import ObstacleSpec, Scenario, parse_scenario

MAX_CHECK_STEP_RAD = math.radians(0.1)
MAX_OBSTACLE_STEP_M = 0.002
LIMIT_TOLERANCE_RAD = 1e-9
SPEED_TOLERANCE_REL = 1e-6
JOINT_MATCH_TOLERANCE_RAD = 1e-9


@dataclass(frozen=True)
class CheckReport:
    """What the checker found; `violations` holds one human-readable line per problem kind."""

    ok: bool
    violations: tuple[str, ...]
    collision: bool
    first_collision_t_s: float | None
    min_clearance_m: float  # over every sample and in-between check (inf without obstacles)
    min_clearance_t_s: float | None
    joint_limit_violations: int  # (sample, joint) entries outside the limits
    max_joint_speed_rad_s: float  # finite-difference maximum over all moving intervals
    speed_violations: int  # (interval, joint) entries above the speed limit
    locked_joint_violations: int  # (sample, joint) entries off their locked / failed value
    final_position_error_m: float
    final_joint_error_rad: float  # max over the joints
    joint_goal_required: bool  # False after a joint failure: only the position must be met
    duration_s: float
    tool_path_length_m: float  # along the checked (subdivided) configurations
    samples: int
    checks: int  # configurations checked for collision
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


def fk_points_batch(dh_rows: Sequence[DHRow], tool_offset_m: Sequence[float],
                    q_rad: np.ndarray) -> np.ndarray:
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


def fk_points(dh_rows: Sequence[DHRow], tool_offset_m: Sequence[float],
              q_rad: Sequence[float]) -> np.ndarray:
    """Origins of frames 0..7 and the tool point (9, 3), modified D-H, plain numpy."""
    return fk_points_batch(dh_rows, tool_offset_m, np.asarray(q_rad, dtype=float)[None, :])[0]


def _rpy_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """Rz(yaw) @ Ry(pitch) @ Rx(roll) as a product of the three elementary rotations."""
    cr, sr, cp, sp = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    rx = np.array([[1.0, 0.0, 0.0], [0.0, cr, -sr], [0.0, sr, cr]])
    ry = np.array([[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]])
    rz = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
    return rz @ ry @ rx


def _z_to(direction: np.ndarray) -> np.ndarray:
    """Rotation taking e_z onto the unit vector `direction` (Rodrigues)."""
    c = float(direction[2])
    if c < -1.0 + 1e-12:
        return np.diag([1.0, -1.0, -1.0])
    v = np.array([-direction[1], direction[0], 0.0])  # e_z x direction
    vx = np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])
    return np.eye(3) + vx + vx @ vx / (1.0 + c)


def _obstacle_shape(spec: ObstacleSpec) -> tuple[coal.ShapeBase, float]:
    """coal shape and bounding-sphere radius of an obstacle."""
    if spec.shape == 'sphere':
        assert spec.radius_m is not None
        return coal.Sphere(spec.radius_m), spec.radius_m
    if spec.shape == 'box':
        assert spec.size_m is not None
        return coal.Box(*spec.size_m), 0.5 * math.sqrt(sum(v * v for v in spec.size_m))
    assert spec.radius_m is not None and spec.length_m is not None
    return coal.Capsule(spec.radius_m, spec.length_m), 0.5 * spec.length_m + spec.radius_m


def _check_configurations(t: np.ndarray, q: np.ndarray,
                          max_obstacle_speed_m_s: float) -> tuple[np.ndarray, np.ndarray]:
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


class _ClearanceChecker:
    """Exact minimum clearance over configurations, culling pairs by a bounding-sphere bound."""

    def __init__(self, s: Scenario) -> None:
        self.radii = np.array(s.robot.segment_radius_m, dtype=float)
        self.shapes = [_obstacle_shape(o) for o in s.obstacles]
        self.rotations = [_rpy_matrix(*o.rpy_rad) for o in s.obstacles]
        self.positions = np.array([o.position_m for o in s.obstacles]).reshape(-1, 3)
        self.velocities = np.array([o.velocity_m_s for o in s.obstacles]).reshape(-1, 3)
        self.bounding = np.array([r for _, r in self.shapes])
        self.capsules = [coal.Capsule(float(r), 0.0) for r in self.radii]
        self.request = coal.DistanceRequest()
        self.request.enable_signed_distance = True
        self.result = coal.DistanceResult()
        self.calls = 0

    def run(self, times: np.ndarray, points: np.ndarray) -> tuple[float, float | None,
                                                                  float | None]:
        """(min clearance, its time, first collision time) over the configurations."""
        best, best_t, first_collision = math.inf, None, None
        if not self.shapes:
            return best, best_t, first_collision
        for t_s, frame_points in zip(times.tolist(), points, strict=True):
            centers_obstacles = self.positions + self.velocities * t_s  # (n, 3)
            a = frame_points[1:8]  # (7, 3) segment k starts at frame k
            b = frame_points[2:9]  # (7, 3) and ends at frame k + 1 (frame 8 is the tool point)
            centers = 0.5 * (a + b)
            reach = 0.5 * np.linalg.norm(b - a, axis=1) + self.radii[1:]  # (7,)
            gaps = np.linalg.norm(centers[:, None, :] - centers_obstacles[None], axis=2)
            lower_bound = gaps - reach[:, None] - self.bounding[None, :]  # (7, n)
            # a pair can matter only if it may beat the minimum so far; until a collision is
            # found that minimum is >= 0, so every possibly colliding pair is computed too
            for k, j in zip(*np.nonzero(lower_bound < best), strict=True):
                clearance = self._distance(int(k) + 1, a[k], b[k], int(j), centers_obstacles[j])
                if clearance < best:
                    best, best_t = clearance, t_s
                if clearance < 0.0 and first_collision is None:
                    first_collision = t_s
        return best, best_t, first_collision

    def _distance(self, segment: int, p_a: np.ndarray, p_b: np.ndarray, j: int,
                  obstacle_center: np.ndarray) -> float:
        axis = p_b - p_a
        length = float(np.linalg.norm(axis))
        capsule = self.capsules[segment]
        capsule.halfLength = 0.5 * length
        rotation = _z_to(axis / length) if length > 0.0 else np.eye(3)
        self.result.clear()
        self.calls += 1
        return float(coal.distance(
            capsule, coal.Transform3s(rotation, 0.5 * (p_a + p_b)), self.shapes[j][0],
            coal.Transform3s(self.rotations[j], obstacle_center), self.request, self.result))


def check_trajectory(scenario_resolved: dict[str, Any], t_s: Sequence[float],
                     q_rad: Sequence[Sequence[float]],
                     speed_tolerance_rel: float = SPEED_TOLERANCE_REL) -> CheckReport:
    """Check a trajectory against its resolved scenario; see the module docstring.

    `speed_tolerance_rel` stays at 1e-6 for planned trajectories; a trajectory measured on the
    rig is stamped at a finite resolution and may be given the matching tolerance.
    """
    s = parse_scenario(scenario_resolved)
    t = np.asarray(t_s, dtype=float)
    q = np.asarray(q_rad, dtype=float)
    if t.ndim != 1 or t.size == 0 or q.shape != (t.size, 7):
        return _broken(f'shape: t_s {t.shape} and q_rad {q.shape} are not (N,) and (N, 7), N >= 1',
                       t.size)
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(q))):
        bad = sorted(set(np.flatnonzero(~np.isfinite(t)).tolist())
                     | set(np.flatnonzero(~np.all(np.isfinite(q), axis=1)).tolist()))
        return _broken(f'non-finite time or joint angle at samples {bad[:5]}', t.size)

    violations: list[str] = []
    if t[0] != 0.0:
        violations.append(f'time: t_s[0] = {t[0]!r}, must be 0.0')
    dt = np.diff(t)
    if np.any(dt <= 0.0):
        violations.append(f'time: not strictly increasing at samples '
                          f'{(np.flatnonzero(dt <= 0.0) + 1).tolist()[:5]}')
    start_error = float(np.max(np.abs(q[0] - s.q_initial_rad)))
    if start_error > JOINT_MATCH_TOLERANCE_RAD:
        violations.append(f'start: q_rad[0] differs from q_initial by {start_error:.3g} rad')

    lo, hi = s.joint_limits_rad[:, 0], s.joint_limits_rad[:, 1]
    outside = (q < lo - LIMIT_TOLERANCE_RAD) | (q > hi + LIMIT_TOLERANCE_RAD)
    if outside.any():
        i, j = (int(v) for v in np.argwhere(outside)[0])
        violations.append(
            f'limits: {int(outside.sum())} sample-joint entries outside the limits; first: '
            f'joint {j + 1} = {math.degrees(q[i, j]):.4f} deg at t = {t[i]:g} s '
            f'(limits [{math.degrees(lo[j]):g}, {math.degrees(hi[j]):g}] deg)')

    increasing = dt > 0.0
    speeds = np.abs(np.diff(q, axis=0)[increasing]) / dt[increasing][:, None]
    max_speed = float(speeds.max()) if speeds.size else 0.0
    too_fast = speeds > s.max_joint_speed_rad_s * (1.0 + speed_tolerance_rel)
    if too_fast.any():
        violations.append(
            f'speed: {int(too_fast.sum())} interval-joint entries above '
            f'{math.degrees(s.max_joint_speed_rad_s):g} deg/s; max '
            f'{math.degrees(max_speed):.6g} deg/s')

    held = _held_joint_violations(s, t, q)
    if held:
        violations.append('locked: ' + '; '.join(text for text, _ in held))
    locked_count = sum(count for _, count in held)

    max_obstacle_speed = max((math.hypot(*o.velocity_m_s) for o in s.obstacles), default=0.0)
    times, configs = _check_configurations(t, q, max_obstacle_speed)
    points = fk_points_batch(s.robot.dh_rows, s.robot.tool_offset_m, configs)
    checker = _ClearanceChecker(s)
    min_clearance, min_t, first_collision = checker.run(times, points)
    if first_collision is not None:
        violations.append(f'collision: clearance {min_clearance:.6g} m (minimum at t = '
                          f'{min_t:g} s); first collision at t = {first_collision:g} s')

    tool_target = fk_points(s.robot.dh_rows, s.robot.tool_offset_m, s.q_target_rad)[-1]
    final_position_error = float(np.linalg.norm(points[-1, -1] - tool_target))
    final_joint_error = float(np.max(np.abs(q[-1] - s.q_target_rad)))
    joint_goal_required = not any(f.t_s <= t[-1] for f in s.joint_failures)
    if final_position_error > s.goal_tolerance_m:
        violations.append(f'goal: final tool position error {final_position_error:.6g} m > '
                          f'{s.goal_tolerance_m:g} m')
    if joint_goal_required and final_joint_error > s.goal_joint_tolerance_rad:
        violations.append(f'goal: final joint error {math.degrees(final_joint_error):.6g} deg > '
                          f'{math.degrees(s.goal_joint_tolerance_rad):g} deg')
    duration = float(t[-1] - t[0])
    if duration > s.time_limit_s:
        violations.append(f'time: duration {duration:g} s > time limit {s.time_limit_s:g} s')

    return CheckReport(
        ok=not violations, violations=tuple(violations),
        collision=first_collision is not None, first_collision_t_s=first_collision,
        min_clearance_m=min_clearance, min_clearance_t_s=min_t,
        joint_limit_violations=int(outside.sum()), max_joint_speed_rad_s=max_speed,
        speed_violations=int(too_fast.sum()), locked_joint_violations=locked_count,
        final_position_error_m=final_position_error, final_joint_error_rad=final_joint_error,
        joint_goal_required=joint_goal_required, duration_s=duration,
        tool_path_length_m=float(np.sum(np.linalg.norm(np.diff(points[:, -1], axis=0), axis=1))),
        samples=int(t.size), checks=int(times.size), narrowphase_calls=checker.calls,
    )


def _held_joint_violations(s: Scenario, t: np.ndarray, q: np.ndarray) -> list[tuple[str, int]]:
    """Locked joints off their value and failed joints moving after failing: (text, count)."""
    out = []
    for joint, value in s.locked_joints_rad.items():
        off = np.abs(q[:, joint - 1] - value) > JOINT_MATCH_TOLERANCE_RAD
        if off.any():
            i = int(np.argmax(off))
            out.append((f'locked joint {joint} off its {math.degrees(value):g} deg at '
                        f'{int(off.sum())} samples, first t = {t[i]:g} s', int(off.sum())))
    for failure in s.joint_failures:
        after = np.flatnonzero(t >= failure.t_s)
        if after.size == 0:
            continue
        held_rad = q[after[0], failure.joint - 1]
        off = np.abs(q[after, failure.joint - 1] - held_rad) > JOINT_MATCH_TOLERANCE_RAD
        if off.any():
            out.append((f'failed joint {failure.joint} moved after its failure at '
                        f'{failure.t_s:g} s ({int(off.sum())} samples)', int(off.sum())))
    return out


def _broken(problem: str, samples: int) -> CheckReport:
    """Report for input the checker cannot evaluate at all."""
    nan = math.nan
    return CheckReport(False, (problem,), False, None, nan, None, 0, nan, 0, 0, nan, nan, True,
                       nan, nan, samples, 0, 0)
