"""bench/hard_scenes.py: seeded hard scenes, each with the property its kind promises and a
witness trajectory the independent checker accepts."""

import math
from pathlib import Path

import coal
import numpy as np
import pytest
import yaml

from hrm_planner.obstacles import rotation_from_rpy
from hrm_planner.runner import PlanningChecker
from hrm_planner.scenario import joints_outside_limits, parse_scenario, resolve_scenario
from hrm_planner.trajectory_check import check_trajectory

SCENARIOS = Path(__file__).resolve().parents[1] / 'scenarios'
# seeds whose first drafts are certified, so the whole file runs in seconds
SEEDS = {'clutter': 1, 'narrow': 5, 'elbow_flip': 5, 'moving': 0}


@pytest.fixture(scope='module')
def scenes(bench_module):
    """{kind: (mapping, witness)} for the seeds above, generated once."""
    hard = bench_module('hard_scenes')
    return {kind: hard.hard_scene(kind, seed) for kind, seed in SEEDS.items()}


def _straight_line(mapping: dict) -> tuple[np.ndarray, np.ndarray]:
    """The straight joint motion at the speed limit, sampled every 0.05 s."""
    s = parse_scenario(mapping)
    duration_s = float(np.max(np.abs(s.q_target_rad - s.q_initial_rad))) / s.max_joint_speed_rad_s
    t = np.linspace(0.0, duration_s, math.ceil(duration_s / 0.05) + 1)
    return t, s.q_initial_rad + (t / duration_s)[:, None] * (s.q_target_rad - s.q_initial_rad)


def _line_collides(mapping: dict) -> bool:
    """Whether the checker finds a collision on the straight joint motion."""
    t, q = _straight_line(mapping)
    return check_trajectory(resolve_scenario(parse_scenario(mapping)), t, q).collision


def test_same_seed_same_scene(bench_module, scenes):
    """A (kind, seed) gives the same scene and witness every time; another seed another."""
    hard = bench_module('hard_scenes')
    for kind in ('clutter', 'moving'):
        mapping, witness = hard.hard_scene(kind, SEEDS[kind])
        assert mapping == scenes[kind][0]
        assert witness.t_s == scenes[kind][1].t_s
        assert witness.q_rad == scenes[kind][1].q_rad
    assert hard.hard_scene('moving', SEEDS['moving'] + 1)[0] != scenes['moving'][0]


def test_every_witness_passes_the_checker(scenes):
    """Each witness is accepted by check_trajectory, sampled at <= 0.05 s within the limit."""
    for kind, (mapping, witness) in scenes.items():
        s = parse_scenario(mapping)
        report = check_trajectory(resolve_scenario(s), witness.t_s, witness.q_rad)
        assert report.ok, (kind, report.violations)
        assert report.min_clearance_m > 0.0
        dt = np.diff(witness.t_s)
        assert np.all(dt > 0.0) and np.all(dt <= 0.05 + 1e-9), kind
        steps = np.max(np.abs(np.diff(np.array(witness.q_rad), axis=0)), axis=1)
        assert np.all(steps <= s.max_joint_speed_rad_s * dt * (1.0 + 1e-9)), kind


def test_start_and_target_are_clear_within_limits_and_reachable_in_time(scenes):
    """Start and target inside the limits, clear by the safety threshold, and the largest joint
    travel at the speed limit fits the time limit."""
    for kind, (mapping, _) in scenes.items():
        s = parse_scenario(mapping)
        checker = PlanningChecker(s)
        for q in (s.q_initial_rad, s.q_target_rad):
            assert joints_outside_limits(s, q) == [], kind
            assert checker.min_clearance_m(q, 0.0) >= s.safety_threshold_m, kind
        travel_rad = float(np.max(np.abs(s.q_target_rad - s.q_initial_rad)))
        assert travel_rad / s.max_joint_speed_rad_s <= s.time_limit_s, kind


def test_clutter_has_six_to_twelve_obstacles(bench_module, scenes):
    """A clutter scene holds 6..12 obstacles, and the straight joint motion hits some."""
    mapping, _ = scenes['clutter']
    assert 6 <= len(mapping['obstacles']) <= 12
    assert _line_collides(mapping)
    hard = bench_module('hard_scenes')
    counts = [
        len(hard._clutter(np.random.default_rng([seed, 0]), 'clutter', seed)['obstacles'])
        for seed in range(3)
    ]
    assert all(6 <= n <= 12 for n in counts)


def test_narrow_gap_is_within_its_bound_and_the_witness_uses_it(bench_module, scenes):
    """The two wall boxes leave a gap 0.01..0.03 m wider than the widest passing segment's
    diameter plus twice the threshold (coal's box-box distance); the straight motion hits the
    wall; the witness's tool crosses the wall inside the slit."""
    hard = bench_module('hard_scenes')
    mapping, witness = scenes['narrow']
    boxes = mapping['obstacles'][:2]
    assert [b['shape'] for b in boxes] == ['box', 'box'] and len(mapping['obstacles']) == 2
    shapes = [
        (
            coal.Box(*b['size_m']),
            coal.Transform3s(
                rotation_from_rpy(*np.radians(b['rpy_deg'])),
                np.array(b['position_m'], dtype=float),
            ),
        )
        for b in boxes
    ]
    gap_m = coal.distance(*shapes[0], *shapes[1], coal.DistanceRequest(), coal.DistanceResult())
    s = parse_scenario(mapping)
    base_m = 2.0 * max(s.robot.segment_radius_m[4:]) + 2.0 * s.safety_threshold_m
    assert base_m + 0.01 - 1e-3 <= gap_m <= base_m + 0.03 + 1e-3
    assert _line_collides(mapping)
    assert hard.passes_gap(mapping, np.array(witness.q_rad))


def test_elbow_flip_changes_branch_on_the_table_with_blocked_straight_paths(bench_module, scenes):
    """Table joints locked and limited as in scenarios/paper_fig4.yaml; start and target on
    opposite elbow branches (sign of joint 4); the straight joint motion collides and the tool
    line is blocked."""
    hard = bench_module('hard_scenes')
    mapping, _ = scenes['elbow_flip']
    paper = yaml.safe_load((SCENARIOS / 'paper_fig4.yaml').read_text())
    assert {int(k): v for k, v in mapping['locked_joints_deg'].items()} == {
        int(k): v for k, v in paper['locked_joints_deg'].items()
    }
    assert {int(k): list(v) for k, v in mapping['joint_limits_deg'].items()} == {
        int(k): list(v) for k, v in paper['joint_limits_deg'].items()
    }
    assert np.sign(mapping['q_initial_deg'][3]) == -np.sign(mapping['q_target_deg'][3]) != 0
    assert _line_collides(mapping)
    assert hard.tool_line_clearance_m(mapping) < 0.0


def test_moving_obstacles_are_slow_and_cross_the_straight_motion(scenes):
    """Every moving obstacle is at most 0.02 m/s, and alone it collides with the straight joint
    motion timed at the speed limit (it crosses the path where the arm is then)."""
    mapping, _ = scenes['moving']
    moving = [o for o in mapping['obstacles'] if any(v != 0.0 for v in o.get('velocity_m_s', []))]
    assert 1 <= len(moving) <= 3
    for obstacle in moving:
        assert math.hypot(*obstacle['velocity_m_s']) <= 0.02
        assert _line_collides({**mapping, 'obstacles': [obstacle]})


def test_cli_prints_the_scene_yaml(run_bench, scenes):
    """`python bench/hard_scenes.py KIND SEED` prints the scene as YAML."""
    out = run_bench('hard_scenes.py', 'moving', str(SEEDS['moving']), timeout_s=60.0)
    assert yaml.safe_load(out) == scenes['moving'][0]


def test_unknown_kind_is_refused(bench_module):
    """An unknown kind is a ValueError that names the valid kinds."""
    with pytest.raises(ValueError, match='elbow_flip'):
        bench_module('hard_scenes').hard_scene('spiral', 0)
