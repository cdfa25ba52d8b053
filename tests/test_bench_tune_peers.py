"""bench/tune_peers.py ranks a grid on tuning seeds kept apart from the evaluation; NEO, as
tuned, meets obstacle-free joint goals (the stall of issue 10)."""

import functools
import inspect
import math

import numpy as np
import yaml

from hrm_planner.kinematics import ArmKinematics
from hrm_planner.scenario import parse_scenario, resolve_scenario
from hrm_planner.trajectory_check import check_trajectory

SHORT = {
    'name': 'short',
    'q_initial_deg': [10, -40, 30, 60, -20, 40, 10],
    'q_target_deg': [20, -30, 40, 50, -10, 50, 20],
    'max_joint_speed_deg_s': 10.0,
    'time_limit_s': 30.0,
    'obstacles': [],
}


def test_tiny_grid_gives_a_table_and_a_best_setting(bench_module):
    """One pink and two NEO settings on one tuning scene: ranked best first, one table per
    peer and a best-setting line that reads as a dict."""
    tune = bench_module('tune_peers')
    pink, neo = tune.PinkPeer.name, tune.NeoPeer.name
    seeds = [tune.TUNE_SEED_BASE + 3]
    ranked = tune.tune(
        {pink: {'barrier_gain': (1.0,)}, neo: {'stop_m': (0.005, 0.05)}}, seeds, workers=1
    )
    assert [len(rows) for rows in ranked.values()] == [1, 2]
    keys = [score.rank_key for _, score in ranked[neo]]
    assert keys == sorted(keys)
    assert {setting['stop_m'] for setting, _ in ranked[neo]} == {0.005, 0.05}
    out = tune.report(ranked, seeds, 1.0)
    assert out.count('| setting | success | scenes with collision |') == 2
    for name, rows in ranked.items():
        assert f'best {name}: `dict({tune._fmt_setting(rows[0][0])})`' in out


def test_rank_is_success_then_collisions_then_duration(bench_module):
    """A higher success rate beats fewer collisions, which beat a shorter duration."""
    score = bench_module('tune_peers').Score
    ordered = [
        score(0.9, 3, 50.0),
        score(0.8, 0, 10.0),
        score(0.8, 1, 5.0),
        score(0.8, 1, 6.0),
        score(0.8, 1, math.inf),
    ]
    assert sorted(reversed(ordered), key=lambda s: s.rank_key) == ordered


def test_tuning_seeds_are_disjoint_from_the_evaluation(bench_module):
    """The tuner's seeds (up to 1000 of them) never meet bench_peers's evaluation seeds (its
    default scene count, or up to 1000)."""
    tune = bench_module('tune_peers')
    bench = bench_module('bench_peers')
    default_scenes = inspect.signature(bench.run).parameters['scenes'].default
    for scenes in (default_scenes, 1000):
        evaluation = range(bench.SEED_BASE, bench.SEED_BASE + scenes)
        assert set(tune.tuning_seeds(1000)).isdisjoint(evaluation)
    assert list(tune.tuning_seeds(20)) == list(
        range(tune.TUNE_SEED_BASE, tune.TUNE_SEED_BASE + 20)
    )


def test_neo_reaches_obstacle_free_joint_goals(bench_module):
    """Tuned NEO passes the checker on paper_fig4 without its obstacle (q5's target 0.57 deg
    from its limit, inside rtb's 2.9 deg joint-damper stop that held it 2.3 deg off) and on a
    short 7-DOF task at 10 deg/s (where the old posture term chattered 0.3-0.4 deg about q5)."""
    peers = bench_module('peers')
    common = bench_module('bench_common')
    fig4 = yaml.safe_load((common.SCENARIO_DIR / 'paper_fig4.yaml').read_text())
    for data in ({**fig4, 'obstacles': []}, SHORT):
        scenario = parse_scenario(data)
        make = functools.partial(peers.NeoPeer, **peers.NEO_TUNED)
        run = peers.run_peer(make, scenario)
        report = check_trajectory(resolve_scenario(scenario), run.t_s, run.q_rad)
        assert run.reason == 'reached' and report.ok, (data['name'], run.reason, report.violations)
        error_rad = np.abs(np.array(run.q_rad[-1]) - scenario.q_target_rad)
        assert np.max(error_rad) <= peers.REACH_FRACTION * scenario.goal_joint_tolerance_rad
        assert make(scenario).limit_stop_rad < np.min(
            np.abs(scenario.q_target_rad[:, None] - scenario.joint_limits_rad)
        )


def test_pink_holds_when_its_qp_is_infeasible(bench_module):
    """Started inside a sphere at 0.1 deg/s, pink's barrier cannot be met within the velocity
    limits: the step commands no motion (as NEO's does) instead of raising in the bench."""
    peers = bench_module('peers')
    free = parse_scenario(SHORT)
    kinematics = ArmKinematics(free.robot)
    kinematics.update(free.q_initial_rad)
    inside = {
        'shape': 'sphere',
        'radius_m': 0.1,
        'position_m': [float(v) for v in kinematics.origins_m[5]],
    }
    scenario = parse_scenario({**SHORT, 'max_joint_speed_deg_s': 0.1, 'obstacles': [inside]})
    peer = peers.PinkPeer(scenario, **peers.PINK_TUNED)
    assert np.all(peer.step(0.0, scenario.q_initial_rad) == 0.0)
