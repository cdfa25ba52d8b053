"""Tests of hrm_planner.trajectory_check: its own FK, collisions at and between samples (the
bound between check points against a dense brute force), limits, speeds, held joints, goal
errors, malformed input, the check against the original scenario and its independence."""

from __future__ import annotations

import ast
import json
import math
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st
from scenarios_dir import SCENARIOS_DIR, shipped

from hrm_planner import checker_scenario, trajectory_check
from hrm_planner.checker_scenario import DHRow, read_scenario
from hrm_planner.distance_index import BruteForceDistanceIndex
from hrm_planner.scenario import parse_scenario, resolve_scenario
from hrm_planner.trajectory_check import (
    BISECTION_FLOOR_M,
    MAX_CHECK_STEP_RAD,
    check_result,
    check_trajectory,
    fk_points,
    fk_points_batch,
    lever_arms_m,
    motion_bounds_m,
)

ROBOT = read_scenario({'name': 'default', 'q_initial_deg': [0] * 7, 'q_target_deg': [0] * 7}).robot
Q0_DEG = [10.0, -30.0, -120.0, -60.0, 40.0, 20.0, 90.0]
Q1_DEG = [40.0, -20.0, -110.0, -30.0, 30.0, 10.0, 80.0]
SPEED_RAD_S = math.radians(2.0)


def scenario(**overrides: Any) -> dict[str, Any]:
    """A resolved scenario moving Q0 -> Q1 with a far sphere; keys overridable."""
    data: dict[str, Any] = {
        'name': 'check',
        'q_initial_deg': Q0_DEG,
        'q_target_deg': Q1_DEG,
        'obstacles': [{'shape': 'sphere', 'radius_m': 0.1, 'position_m': [5.0, 5.0, 5.0]}],
    }
    data.update(overrides)
    return resolve_scenario(parse_scenario(data))


def straight(
    q0_deg: list[float], q1_deg: list[float], duration_s: float, samples: int
) -> tuple[list[float], list[list[float]]]:
    """Linear joint motion sampled at `samples` instants over `duration_s`."""
    t = np.linspace(0.0, duration_s, samples)
    q0, q1 = np.radians(q0_deg), np.radians(q1_deg)
    q = q0 + (t / duration_s)[:, None] * (q1 - q0)
    return t.tolist(), q.tolist()


def minimum_duration_s(q0_deg: list[float], q1_deg: list[float]) -> float:
    return float(np.max(np.abs(np.radians(q1_deg) - np.radians(q0_deg)))) / SPEED_RAD_S


def test_fk_hand_worked_planar_chain() -> None:
    """Unit links along x, joint 1 at 90 deg: frame k sits at (0, k - 1, 0), the tool at y = 7."""
    rows = [DHRow(0.0, 0.0, 0.0, 0.0)] + [DHRow(0.0, 1.0, 0.0, 0.0)] * 6
    q = [math.pi / 2] + [0.0] * 6
    expected = [[0, 0, 0], [0, 0, 0]] + [[0, k - 1, 0] for k in range(2, 8)] + [[0, 7, 0]]
    np.testing.assert_allclose(fk_points(rows, (1.0, 0.0, 0.0), q), expected, atol=1e-15)


def test_fk_hand_worked_twist_and_offset() -> None:
    """d1 = 1, then alpha1 = 90 deg with d2 = 1: frame 2 at (0, -1, 1), its z is world -y so the
    tool 0.5 along it is at (0, -1.5, 1); a theta offset of 90 deg acts like the joint angle."""
    rows = [DHRow(0.0, 0.0, 0.0, 1.0), DHRow(math.pi / 2, 0.0, 0.0, 1.0)] + [
        DHRow(0.0, 0.0, 0.0, 0.0)
    ] * 5
    points = fk_points(rows, (0.0, 0.0, 0.5), [0.0] * 7)
    np.testing.assert_allclose(points[1], [0, 0, 1], atol=1e-15)
    np.testing.assert_allclose(points[2:8], [[0, -1, 1]] * 6, atol=1e-15)
    np.testing.assert_allclose(points[8], [0, -1.5, 1], atol=1e-15)
    offset_rows = [DHRow(0.0, 0.0, math.pi / 2, 0.0)] + [DHRow(0.0, 1.0, 0.0, 0.0)] * 6
    np.testing.assert_allclose(
        fk_points(offset_rows, (1.0, 0.0, 0.0), [0.0] * 7)[8], [0, 7, 0], atol=1e-15
    )


@settings(max_examples=30, deadline=None, derandomize=True)
@given(st.lists(st.lists(st.floats(-4.7, 4.7), min_size=7, max_size=7), min_size=1, max_size=5))
def test_fk_batch_equals_single(qs: list[list[float]]) -> None:
    """The batched FK gives each configuration's single FK, and link lengths stay fixed."""
    batch = fk_points_batch(ROBOT.dh_rows, ROBOT.tool_offset_m, np.array(qs))
    for q, points in zip(qs, batch, strict=True):
        np.testing.assert_allclose(
            points, fk_points(ROBOT.dh_rows, ROBOT.tool_offset_m, q), atol=1e-14
        )
    lengths = np.linalg.norm(np.diff(batch, axis=1), axis=2)
    np.testing.assert_allclose(lengths, np.broadcast_to(lengths[0], lengths.shape), atol=1e-12)


def test_clean_trajectory_passes() -> None:
    """A straight motion within speed and limits, far from the obstacle, ends on the target: ok."""
    duration = minimum_duration_s(Q0_DEG, Q1_DEG) * 1.01
    t, q = straight(Q0_DEG, Q1_DEG, duration, 200)
    report = check_trajectory(scenario(), t, q)
    assert report.ok and report.violations == () and not report.collision
    assert report.final_position_error_m < 1e-12 and report.final_joint_error_rad < 1e-12
    assert report.max_joint_speed_rad_s == pytest.approx(SPEED_RAD_S / 1.01, rel=1e-9)
    assert report.duration_s == pytest.approx(duration) and report.samples == 200
    assert report.checks >= 300  # 30 deg of travel in checks of at most 0.1 deg
    assert 0.0 < report.min_clearance_m < 10.0
    tool = fk_points_batch(ROBOT.dh_rows, ROBOT.tool_offset_m, np.array(q))[:, -1]
    chord = np.sum(np.linalg.norm(np.diff(tool, axis=0), axis=1))
    assert chord <= report.tool_path_length_m <= chord * 1.001


def _sweep_obstacle() -> tuple[dict[str, Any], float]:
    """A thin box around the forearm at the middle of a 60 deg sweep of joint 1."""
    q_mid = np.radians([0.0, -30.0, -120.0, -60.0, 40.0, 20.0, 90.0])
    points = fk_points(ROBOT.dh_rows, ROBOT.tool_offset_m, q_mid)
    center = 0.5 * (points[4] + points[5])
    yaw = math.atan2(center[1], center[0])
    box = {
        'shape': 'box',
        'size_m': [0.2, 0.01, 0.2],
        'position_m': center.tolist(),
        'rpy_deg': [0.0, 0.0, math.degrees(yaw)],
    }
    return box, float(np.linalg.norm(center[:2]))


def test_collision_between_samples_is_found() -> None:
    """A sweep whose two samples are clear but passes through a thin box is a collision."""
    box, _ = _sweep_obstacle()
    q0 = [-30.0, -30.0, -120.0, -60.0, 40.0, 20.0, 90.0]
    q1 = [30.0, -30.0, -120.0, -60.0, 40.0, 20.0, 90.0]
    resolved = scenario(obstacles=[box], q_initial_deg=q0, q_target_deg=q1)
    duration = minimum_duration_s(q0, q1)
    t, q = straight(q0, q1, duration, 2)
    report = check_trajectory(resolved, t, q)
    assert report.collision and not report.ok and report.min_clearance_m < 0.0
    assert 0.0 < report.first_collision_t_s < duration
    assert any(v.startswith('collision:') for v in report.violations)
    for sample in q:  # neither sample alone is in collision
        alone = check_trajectory(resolved, [0.0], [sample])
        assert not alone.collision and alone.min_clearance_m > 0.3


def test_moving_obstacle_is_placed_at_the_interpolated_time() -> None:
    """A box falling through the still arm between two clear samples collides (checks every
    2 mm of obstacle travel); the same box static does not."""
    box, _ = _sweep_obstacle()
    q_still = [0.0, -30.0, -120.0, -60.0, 40.0, 20.0, 90.0]
    static = dict(box)
    static['position_m'] = [*box['position_m'][:2], box['position_m'][2] + 1.0]
    moving = dict(static, velocity_m_s=[0.0, 0.0, -0.1])  # at t = 10 s it is on the forearm
    t = [0.0, 20.0]
    q = [np.radians(q_still).tolist()] * 2
    clear = check_trajectory(
        scenario(obstacles=[static], q_initial_deg=q_still, q_target_deg=q_still), t, q
    )
    hit = check_trajectory(
        scenario(obstacles=[moving], q_initial_deg=q_still, q_target_deg=q_still), t, q
    )
    assert clear.ok and clear.checks == 2
    assert hit.collision and 5.0 < hit.first_collision_t_s < 10.0
    fixed = 1 + math.ceil(0.1 * 20.0 / 0.002)  # plus a few bisections just before the hit
    assert fixed <= hit.checks <= fixed + 10


def test_min_clearance_agrees_with_brute_force() -> None:
    """At single configurations the checker's minimum equals the brute-force index's."""
    rng = np.random.default_rng(5)
    obstacles = [
        {'shape': 'sphere', 'radius_m': 0.15, 'position_m': [0.8, 0.3, 0.6]},
        {
            'shape': 'box',
            'size_m': [0.3, 0.2, 0.1],
            'position_m': [0.2, -0.9, 0.5],
            'rpy_deg': [10.0, 50.0, -30.0],
        },
        {
            'shape': 'capsule',
            'radius_m': 0.05,
            'length_m': 0.5,
            'position_m': [-0.5, 0.5, 1.0],
            'rpy_deg': [80.0, 0.0, 20.0],
            'velocity_m_s': [0.01, 0.0, 0.0],
        },
    ]
    resolved = scenario(obstacles=obstacles)
    s = parse_scenario(resolved)
    brute = BruteForceDistanceIndex(ROBOT.segment_radius_m, s.obstacles, 0.05)
    for _ in range(20):
        q = rng.uniform(-math.pi, math.pi, 7)
        points = fk_points(ROBOT.dh_rows, ROBOT.tool_offset_m, q)
        expected = brute.min_clearance_m(points[:8], points[1:], 0.0)
        resolved['q_initial_deg'] = np.degrees(q).tolist()
        report = check_trajectory(resolved, [0.0], [q.tolist()])
        assert report.min_clearance_m == pytest.approx(expected, abs=1e-9)


def test_speed_violation() -> None:
    """Moving 30 deg in half the minimum time violates the 2 deg/s limit."""
    t, q = straight(Q0_DEG, Q1_DEG, minimum_duration_s(Q0_DEG, Q1_DEG) / 2.0, 50)
    report = check_trajectory(scenario(), t, q)
    assert not report.ok and report.speed_violations > 0
    assert report.max_joint_speed_rad_s == pytest.approx(2.0 * SPEED_RAD_S, rel=1e-9)
    assert any(v.startswith('speed:') for v in report.violations)


def test_speed_at_the_limit_passes() -> None:
    """Exactly the limit speed (within float rounding) is not a violation."""
    t, q = straight(Q0_DEG, Q1_DEG, minimum_duration_s(Q0_DEG, Q1_DEG), 50)
    assert check_trajectory(scenario(), t, q).speed_violations == 0


def test_limit_violation() -> None:
    """A joint 1e-8 rad beyond its limit at one sample is reported, 1e-10 rad is tolerated."""
    resolved = scenario(joint_limits_deg={3: [-125.0, -100.0]})
    t, q = straight(Q0_DEG, Q1_DEG, minimum_duration_s(Q0_DEG, Q1_DEG) * 1.2, 20)
    lo = math.radians(-125.0)
    q[0][2] = q[1][2] = lo - 1e-10
    resolved['q_initial_deg'][2] = math.degrees(q[0][2])
    assert check_trajectory(resolved, t, q).joint_limit_violations == 0
    q[1][2] = lo - 1e-8
    report = check_trajectory(resolved, t, q)
    assert report.joint_limit_violations == 1 and not report.ok
    assert any(v.startswith('limits:') and 'joint 3' in v for v in report.violations)


def test_locked_joint_moving_is_reported() -> None:
    """A locked joint that drifts counts as a locked-joint violation."""
    resolved = scenario(locked_joints_deg={7: 90.0}, q_target_deg=[*Q1_DEG[:6], 90.0])
    t, q = straight(Q0_DEG, [*Q1_DEG[:6], 90.0], minimum_duration_s(Q0_DEG, Q1_DEG) * 1.1, 30)
    assert check_trajectory(resolved, t, q).ok
    q[10][6] += 1e-6
    report = check_trajectory(resolved, t, q)
    assert report.locked_joint_violations == 1 and not report.ok


def test_failed_joint_must_hold_and_lifts_the_joint_goal() -> None:
    """After its failure time a joint must hold its angle; its target is then not required."""
    duration = minimum_duration_s(Q0_DEG, Q1_DEG) * 1.1
    t, q = straight(Q0_DEG, Q1_DEG, duration, 41)
    t_fail = t[20]
    for row in q[20:]:
        row[3] = q[20][3]  # joint 4 stops at its failure sample
    resolved = scenario(joint_failures=[{'joint': 4, 't_s': t_fail}])
    report = check_trajectory(resolved, t, q)
    assert report.locked_joint_violations == 0 and not report.joint_goal_required
    assert report.final_joint_error_rad > math.radians(10.0)
    assert not any(v.startswith('goal: final joint') for v in report.violations)
    q[30][3] += 1e-6
    assert check_trajectory(resolved, t, q).locked_joint_violations == 1


def test_start_time_and_goal_violations() -> None:
    """Wrong start configuration, t not from 0 or not increasing, and a missed goal are listed."""
    t, q = straight(Q0_DEG, Q1_DEG, minimum_duration_s(Q0_DEG, Q1_DEG) * 1.1, 30)
    short = check_trajectory(scenario(), t[:15], q[:15])
    assert short.final_position_error_m > 0.01
    assert any(v.startswith('goal: final tool') for v in short.violations)
    assert any(v.startswith('goal: final joint') for v in short.violations)
    shifted = check_trajectory(scenario(), [v + 1.0 for v in t], q)
    assert any('t_s[0]' in v for v in shifted.violations)
    repeated = check_trajectory(scenario(), [t[0], *t[:-1]], q)
    assert any('not strictly increasing' in v for v in repeated.violations)
    moved = [list(row) for row in q]
    moved[0][0] += 1e-6
    assert any(v.startswith('start:') for v in check_trajectory(scenario(), t, moved).violations)
    late = check_trajectory(scenario(time_limit_s=1.0), t, q)
    assert any(v.startswith('time: duration') for v in late.violations)


def test_malformed_trajectory_is_reported_not_raised() -> None:
    """Mismatched shapes and NaN give a failed report naming the problem."""
    t, q = straight(Q0_DEG, Q1_DEG, 30.0, 5)
    assert check_trajectory(scenario(), t[:4], q).violations[0].startswith('shape:')
    assert not check_trajectory(scenario(), [], []).ok
    q[2][1] = math.nan
    report = check_trajectory(scenario(), t, q)
    assert not report.ok and 'samples [2]' in report.violations[0]


BOOM_M = 4.0


def thin_arm(
    obstacles: list[dict[str, Any]], q0_deg: list[float], q1_deg: list[float]
) -> dict[str, Any]:
    """A scenario whose arm is one 4 m boom of radius 1 mm that joint 1 turns in the xy plane
    (frames 2..7 and the tool sit at its tip)."""
    rows = [
        {'theta_offset_deg': 0.0, 'd_m': 0.0, 'a_m': BOOM_M if i == 1 else 0.0, 'alpha_deg': 0.0}
        for i in range(7)
    ]
    return {
        'name': 'thin_arm',
        'q_initial_deg': q0_deg,
        'q_target_deg': q1_deg,
        'robot': {
            'dh_modified': rows,
            'segment_radius_m': [0.001] * 8,
            'tool_offset_m': [0.0, 0.0, 0.0],
        },
        'max_joint_speed_deg_s': 100.0,
        'obstacles': obstacles,
    }


def test_thin_plate_between_fixed_check_points_is_caught() -> None:
    """A fast 2 deg jump of the 4 m boom passes through a 1 mm plate standing between two of
    the fixed 0.1 deg check points: every fixed point is clear (the fixed subdivision alone
    passed it); the bound between check points bisects and finds the hit."""
    jump_deg = 2.0
    steps = math.ceil(math.radians(jump_deg) / MAX_CHECK_STEP_RAD)  # the fixed subdivision
    plate_rad = math.radians((steps // 2 + 0.5) / steps * jump_deg)
    plate = {
        'shape': 'box',
        'size_m': [0.2, 0.001, 0.2],
        'position_m': [3.9 * math.cos(plate_rad), 3.9 * math.sin(plate_rad), 0.0],
        'rpy_deg': [0.0, 0.0, math.degrees(plate_rad)],
    }
    q0, q1 = [0.0] * 7, [jump_deg] + [0.0] * 6
    data = thin_arm([plate], q0, q1)
    for k in range(steps + 1):
        fixed_point = np.radians([jump_deg * k / steps] + [0.0] * 6).tolist()
        assert check_trajectory(data, [0.0], [fixed_point]).min_clearance_m > 0.0015
    report = check_trajectory(data, [0.0, 0.05], np.radians([q0, q1]).tolist())
    assert report.collision and not report.ok
    assert report.min_clearance_m == pytest.approx(-0.0015, abs=1e-9)  # half plate + radius
    assert report.first_collision_t_s == pytest.approx(
        0.05 * plate_rad / math.radians(jump_deg), abs=0.05 / steps
    )
    assert report.checks > steps + 1  # bisection points beyond the fixed ones


@pytest.mark.parametrize(('gap_m', 'shown_clear'), [(1e-3, True), (1e-6, False)])
def test_grazing_pass_is_bisected_down_to_the_floor(gap_m: float, shown_clear: bool) -> None:
    """A sphere just above the boom's swept plane: 1 mm above, bisection shows the pass clear;
    1 um above, below what the 10 um floor can resolve, it is reported as a possible collision
    although every checked clearance is positive."""
    sphere = {'shape': 'sphere', 'radius_m': 0.05, 'position_m': [3.0, 0.0, 0.051 + gap_m]}
    q0, q1 = [-5.0] + [0.0] * 6, [5.0] + [0.0] * 6
    report = check_trajectory(
        thin_arm([sphere], q0, q1), [0.0, 1.0], np.radians([q0, q1]).tolist()
    )
    assert report.min_clearance_m == pytest.approx(gap_m, rel=1e-3)
    assert report.checks > 101  # the fixed 0.1 deg points did not suffice
    assert report.collision is not shown_clear and report.ok is shown_clear
    if not shown_clear:
        assert 0.45 < report.first_collision_t_s < 0.55
        assert any(
            'not shown clear' in v and f'{BISECTION_FLOOR_M:g} m' in v for v in report.violations
        )


def test_lever_arms_by_hand() -> None:
    """Default arm: R[i, k] sums the segment lengths i..k (0.2, 0.2, sqrt(1.01) twice, 0.2,
    0.2 and the 0.15 m tool), zero below the diagonal."""
    lengths = [0.2, 0.2, math.sqrt(1.01), math.sqrt(1.01), 0.2, 0.2, 0.15]
    expected = np.array(
        [[sum(lengths[i : k + 1]) if i <= k else 0.0 for k in range(7)] for i in range(7)]
    )
    np.testing.assert_allclose(lever_arms_m(ROBOT), expected, atol=1e-12)


def test_motion_bound_is_sound_against_dense_sampling() -> None:
    """On random linear intervals (joints up to 20 deg, obstacles up to 0.3 m/s) the brute-force
    clearance of every pair at 201 points stays in the cone max(d0 - L s, d1 - L (1 - s)) of
    its bound L, so above (d0 + d1 - L) / 2; and the bound is not vacuous."""
    rng = np.random.default_rng(11)
    shapes = [
        {'shape': 'sphere', 'radius_m': 0.08},
        {'shape': 'box', 'size_m': [0.3, 0.05, 0.2]},
        {'shape': 'capsule', 'radius_m': 0.04, 'length_m': 0.5},
    ]
    s_grid = np.linspace(0.0, 1.0, 201)
    tightest = 0.0
    for _ in range(8):
        q_mid = rng.uniform(-math.pi, math.pi, 7)
        dq = np.radians(rng.uniform(-20.0, 20.0, 7))
        dt_s = float(rng.uniform(0.5, 2.0))
        mid_points = fk_points(ROBOT.dh_rows, ROBOT.tool_offset_m, q_mid)
        obstacles = []
        for shape in shapes:
            k = int(rng.integers(2, 9))
            near = mid_points[k - 1] + rng.uniform(0.0, 1.0) * (mid_points[k] - mid_points[k - 1])
            obstacles.append(
                {
                    **shape,
                    'position_m': (near + rng.normal(0.0, 0.15, 3)).tolist(),
                    'rpy_deg': rng.uniform(-180.0, 180.0, 3).tolist(),
                    'velocity_m_s': rng.uniform(-0.17, 0.17, 3).tolist(),
                }
            )
        s = parse_scenario(
            {
                'name': 'dense',
                'q_initial_deg': [0] * 7,
                'q_target_deg': [0] * 7,
                'obstacles': obstacles,
            }
        )
        brute = BruteForceDistanceIndex(ROBOT.segment_radius_m, s.obstacles, 0.05)
        speeds = np.linalg.norm([o['velocity_m_s'] for o in obstacles], axis=1)
        bound = motion_bounds_m(lever_arms_m(ROBOT), dq[None], np.array([dt_s]), speeds)[0]
        q_a = q_mid - 0.5 * dq
        points = fk_points_batch(ROBOT.dh_rows, ROBOT.tool_offset_m, q_a + s_grid[:, None] * dq)
        d = np.zeros((s_grid.size, 7, len(obstacles)))  # (201, segment, obstacle)
        for i, (frames, fraction) in enumerate(zip(points, s_grid, strict=True)):
            for pair in brute.all_pairs(frames[:8], frames[1:], fraction * dt_s):
                d[i, pair.segment_index - 1, pair.obstacle_index] = pair.clearance_m
        cone = np.maximum(
            d[0] - bound * s_grid[:, None, None], d[-1] - bound * (1.0 - s_grid[:, None, None])
        )
        assert np.all(d >= cone - 1e-7)
        assert np.all(d.min(axis=0) >= 0.5 * (d[0] + d[-1] - bound) - 1e-7)
        slopes = np.abs(np.diff(d, axis=0)) / (bound * (s_grid[1] - s_grid[0]))
        assert np.all(slopes <= 1.0 + 1e-5)
        tightest = max(tightest, float(slopes.max()))
    assert tightest > 0.2


def _resolved_result(original: dict[str, Any]) -> dict[str, Any]:
    """A result that stayed at q_initial, with the planner's resolve of `original`."""
    resolved = json.loads(json.dumps(resolve_scenario(parse_scenario(original))))
    return {
        'scenario': original['name'],
        'scenario_resolved': resolved,
        't_s': [0.0],
        'q_rad': [np.radians(original['q_initial_deg']).tolist()],
    }


def _rpy_in_radians(r: dict[str, Any]) -> None:
    r['obstacles'][4]['rpy_deg'] = [math.radians(v) for v in r['obstacles'][4]['rpy_deg']]


def _rpy_reversed(r: dict[str, Any]) -> None:
    r['obstacles'][4]['rpy_deg'] = r['obstacles'][4]['rpy_deg'][::-1]


def _position_in_mm(r: dict[str, Any]) -> None:
    r['obstacles'][0]['position_m'] = [1000.0 * v for v in r['obstacles'][0]['position_m']]


def _limit_widened(r: dict[str, Any]) -> None:
    r['joint_limits_deg']['3'] = [-180.0, 180.0]


def _tolerance_loosened(r: dict[str, Any]) -> None:
    r['goal_tolerance_m'] = 100.0


def _boom_lengthened(r: dict[str, Any]) -> None:
    r['robot']['dh_modified'][3]['a_m'] = 1.1


@pytest.mark.parametrize(
    ('mutate', 'key'),
    [
        (_rpy_in_radians, 'obstacles[4].rpy_deg'),
        (_rpy_reversed, 'obstacles[4].rpy_deg'),
        (_position_in_mm, 'obstacles[0].position_m'),
        (_limit_widened, 'joint_limits_deg.3'),
        (_tolerance_loosened, 'goal_tolerance_m'),
        (_boom_lengthened, 'robot.dh_modified[3]'),
    ],
)
def test_check_result_reports_a_mis_resolved_scenario(mutate: Any, key: str) -> None:
    """A scenario_resolved with a units, rpy-order, limit, tolerance or robot slip is a
    `resolved:` violation against the original; the trajectory is judged by the original."""
    original = shipped('free_7dof_six_obstacles')
    result = _resolved_result(original)
    mutate(result['scenario_resolved'])
    report = check_result(result, original)
    assert not report.ok
    assert (
        [v for v in report.violations if v.startswith('resolved:')]
        == [v for v in report.violations if v.startswith(f'resolved: {key}')]
        != []
    )
    if mutate is _tolerance_loosened:  # the original's 10 mm still applies
        assert any(v.startswith('goal: final tool') for v in report.violations)
        assert not any(
            v.startswith('goal: final tool')
            for v in check_trajectory(
                result['scenario_resolved'], result['t_s'], result['q_rad']
            ).violations
        )


def test_check_result_of_a_true_resolve_adds_nothing(tmp_path: Path) -> None:
    """The planner's own resolve of each shipped scenario (through JSON) has no `resolved:`
    violation, from the mapping or from the YAML file; a wrong name or a missing or malformed
    scenario_resolved is one."""
    for path in sorted(SCENARIOS_DIR.glob('*.yaml')):
        original = yaml.safe_load(path.read_text())
        result = _resolved_result(original)
        report = check_result(result, path)
        assert (
            report.violations
            == check_trajectory(
                result['scenario_resolved'], result['t_s'], result['q_rad']
            ).violations
        )
        assert check_result(result, original) == report
    bad = {**result, 'scenario': 'other', 'scenario_resolved': None}
    assert [v for v in check_result(bad, original).violations if v.startswith('resolved:')] == [
        "resolved: result names scenario 'other', the original is 'paper_fig4'",
        'resolved: the result has no scenario_resolved',
    ]
    unreadable = {**result, 'scenario_resolved': {**result['scenario_resolved'], 'units': 'mm'}}
    assert any(
        'unreadable' in v and 'units' in v for v in check_result(unreadable, original).violations
    )
    (tmp_path / 'broken.yaml').write_text('name: [')
    with pytest.raises(ValueError, match='not valid YAML'):
        check_result(result, tmp_path / 'broken.yaml')


def test_checker_imports_nothing_of_the_planner() -> None:
    """Of hrm_planner, importing the checker loads only itself and checker_scenario (no
    scenario, robot, kinematics or distance_index; no Pinocchio or rclpy), and its source and
    the reader's import no other hrm_planner module."""
    code = (
        'import sys, hrm_planner.trajectory_check; '
        'own = {m for m in sys.modules if m.startswith("hrm_planner.")}; '
        'assert own == {"hrm_planner.trajectory_check", "hrm_planner.checker_scenario"}, own; '
        'bad = {"pinocchio", "rclpy"} & set(sys.modules); assert not bad, bad'
    )
    subprocess.run([sys.executable, '-c', code], check=True)
    for module, allowed in (
        (trajectory_check, {'hrm_planner.checker_scenario'}),
        (checker_scenario, set()),
    ):
        tree = ast.parse(Path(module.__file__).read_text())
        imported = {
            node.module
            for node in ast.walk(tree)
            if isinstance(node, ast.ImportFrom) and node.module
        }
        imported |= {
            alias.name
            for node in ast.walk(tree)
            if isinstance(node, ast.Import)
            for alias in node.names
        }
        assert {m for m in imported if m.startswith('hrm_planner')} == allowed
