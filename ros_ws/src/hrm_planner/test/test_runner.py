"""The planner end to end on the shipped scenarios, judged by the independent checker."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scenarios_dir import shipped_scenario

from hrm_planner.kinematics import ArmKinematics
from hrm_planner.planner_config import PlannerConfig
from hrm_planner.reference import joint_polyline_reference
from hrm_planner.runner import _shortfall, run_scenario, simulate
from hrm_planner.scenario import parse_scenario
from hrm_planner.trajectory_check import check_trajectory


def _check(record):
    result = record.to_result()
    return result, check_trajectory(result['scenario_resolved'], result['t_s'], result['q_rad'])


@pytest.fixture(scope='module')
def paper_run():
    return run_scenario(shipped_scenario('paper_fig4'))


def test_paper_fig4_meets_every_bound(paper_run) -> None:
    """paper_fig4: reached, no collision at or between samples, limits, speeds, final errors."""
    result, report = _check(paper_run)
    assert result['success'] and result['reason'] == 'reached'
    assert report.ok, report.violations
    assert report.min_clearance_m > 0.0
    assert report.final_position_error_m <= 0.010
    assert report.max_joint_speed_rad_s <= math.radians(2.0) * (1 + 1e-6)


def test_paper_fig4_within_115_percent_of_lower_bound(paper_run) -> None:
    """Duration <= 1.15 x (largest joint travel / speed limit) = 1.15 x 57.495 s."""
    lower_bound_s = (40.68 + 74.31) / 2.0
    assert paper_run.lower_bound_s == pytest.approx(lower_bound_s)
    assert paper_run.t_s[-1] <= 1.15 * lower_bound_s


def test_paper_fig4_without_escape_collides() -> None:
    """The same task with the escape term (and all avoidance) switched off hits the obstacle."""
    record = run_scenario(shipped_scenario('paper_fig4'), PlannerConfig(avoid_obstacles=False))
    _, report = _check(record)
    assert report.collision and report.min_clearance_m < 0.0


def test_joint_velocity_continuous_across_threshold() -> None:
    """Where the clearance crosses the threshold, theta_dot changes no more than elsewhere
    (a 7-DOF scene that dips under it: the paper task's path now keeps out of the threshold)."""
    run = run_scenario(shipped_scenario('free_7dof_three_obstacles'))
    q = np.array(run.q_rad)
    qdot = np.diff(q, axis=0) / 0.05
    jumps = np.abs(np.diff(qdot, axis=0)).max(axis=1)  # per-step change [rad/s]
    d = np.array(run.min_clearance_m)
    crossings = np.flatnonzero(np.diff(np.sign(d - run.scenario.safety_threshold_m)) != 0)
    assert len(crossings) >= 2  # the run goes below the threshold and out again
    limit_rad_s = run.scenario.max_joint_speed_rad_s
    for k in crossings:
        window = jumps[max(k - 2, 0) : k + 2]
        assert window.max() < 0.05 * limit_rad_s


@pytest.mark.parametrize(
    'name', ['moving_obstacle', 'free_7dof_three_obstacles', 'free_7dof_six_obstacles']
)
def test_shipped_scenarios_pass_the_checker(name: str) -> None:
    """Moving obstacle and full 7-DOF scenes: reached and clean by the independent checker."""
    result, report = _check(run_scenario(shipped_scenario(name)))
    assert result['success'], result['reason']
    assert report.ok, report.violations


def test_moving_obstacle_hits_the_plain_tracker() -> None:
    """The moving obstacle is really in the way: without avoidance the arm is hit."""
    blind = PlannerConfig(avoid_obstacles=False)
    assert _check(run_scenario(shipped_scenario('moving_obstacle'), blind))[1].collision


def test_joint_failure_finishes_with_six_joints() -> None:
    """Joint 2 fails at 4 s: it stays where it was and the others reach the tool target."""
    scenario = shipped_scenario('joint_failure')
    record = run_scenario(scenario)
    result, report = _check(record)
    assert result['success'], result['reason']
    assert report.ok, report.violations
    q = np.array(record.q_rad)
    t = np.array(record.t_s)
    after = q[t >= 4.0, 1]
    assert np.ptp(after) == 0.0


def test_infeasible_target_is_refused_without_motion() -> None:
    """Target inside a box: refusal result, one sample at q_initial."""
    scenario = shipped_scenario('infeasible_target')
    result = run_scenario(scenario).to_result()
    assert not result['success'] and result['reason'].startswith('refused: target')
    assert result['t_s'] == [0.0]
    assert result['q_rad'] == [list(scenario.q_initial_rad)]


def test_result_reports_planning_and_execution_cpu(paper_run) -> None:
    """planning_s is the whole selection, which simulated the executed motion too, so it is at
    least the executed steps' CPU (execution_s); both are process CPU, one value per step."""
    result = paper_run.to_result()
    assert len(paper_run.step_cpu_s) == len(paper_run.t_s)
    assert result['execution_s'] == pytest.approx(sum(paper_run.step_cpu_s))
    assert 0.0 < result['execution_s'] <= result['planning_s']


def test_a_run_the_deadline_ends_is_cut_short_and_scored_in_tolerances() -> None:
    """A run still going at its deadline is cut short (it may finish in the time left); one
    that meets the scenario's own time limit is not. Its shortfall is in tolerances: the tool
    error / goal_tolerance_m or the largest joint error / goal_joint_tolerance, the larger."""
    scenario = shipped_scenario('paper_fig4')
    config = PlannerConfig()
    ends = np.array([scenario.q_initial_rad, scenario.q_target_rad])
    line = joint_polyline_reference(ArmKinematics(scenario.robot), scenario, config, ends, 'line')
    record = simulate(scenario, config, line, deadline_s=5.0)
    assert record.cut_short and not record.success and record.t_s[-1] == 5.0
    joint_error_deg = np.max(
        np.abs(np.degrees(np.array(record.q_rad[-1]) - scenario.q_target_rad))
    )
    expected = max(record.final_position_error_m / 0.010, joint_error_deg / 0.5)
    assert _shortfall(record) == pytest.approx(expected, rel=1e-12)
    assert expected > 100.0  # 5 s into a 60 s task: far from the goal
    short_limit = dataclasses.replace(scenario, time_limit_s=5.0)
    assert not simulate(short_limit, config, line).cut_short


GOAL_NEXT_TO_A_CAPSULE = {
    'name': 'goal_next_to_a_capsule',
    'q_initial_deg': [77.431, 129.298, 72.526, -118.773, 89.354, -146.899, -105.221],
    'q_target_deg': [62.415, 175.885, 70.315, -160.347, 98.814, -85.983, -91.786],
    'max_joint_speed_deg_s': 5.0,
    'time_limit_s': 150.0,
    'obstacles': [
        {
            'shape': 'capsule',
            'radius_m': 0.039,
            'length_m': 0.36,
            'position_m': [0.4451, 0.0528, 0.4787],
            'rpy_deg': [-9.3, -180.0, 77.9],
        }
    ],
}


def test_a_target_inside_the_threshold_is_reached_in_joints_too() -> None:
    """The target configuration is 31 mm from a capsule (threshold 50 mm), and the straight
    joint line is clear all the way. With the full threshold at the end, the escape rows held
    the arm with the tool on the target and joints 1 and 2 about a degree off: 'stalled' after
    20 s, final joint error 1.1 deg > 0.5. At the end of the reference, escape now starts below
    0.8 x the target's own clearance."""
    record = run_scenario(parse_scenario(GOAL_NEXT_TO_A_CAPSULE))
    result, report = _check(record)
    assert result['success'], result['reason']
    assert report.ok, report.violations
    final_error_deg = np.degrees(np.abs(np.array(record.q_rad[-1]) - record.scenario.q_target_rad))
    assert final_error_deg.max() <= record.scenario.goal_joint_tolerance_rad * 180 / math.pi
    assert 0.0 < report.min_clearance_m < record.scenario.safety_threshold_m


A_DETOUR_SIX_TIMES_THE_LINE = {
    'name': 'table_detour',
    'locked_joints_deg': {1: 0.0, 2: -180.0, 6: 0.0, 7: 90.0},
    'q_initial_deg': [0, -180, -152.355, 6.343, 58.882, 0, 90],
    'q_target_deg': [0, -180, -128.067, 12.45, 37.77, 0, 90],
    'time_limit_s': 300,
    'obstacles': [
        {'shape': 'sphere', 'radius_m': r, 'position_m': p}
        for r, p in (
            (0.112, [0.4141, -1.7835, 1.9824]),
            (0.092, [0.4169, -1.6156, 1.8654]),
            (0.064, [0.3955, -1.7637, 1.9072]),
            (0.112, [0.3774, -1.8345, 1.9323]),
        )
    ],
}


def test_a_detour_six_times_the_straight_line_is_run_to_the_end() -> None:
    """On the table, four spheres block every straight motion (lower bound 12 s); the
    searched way around takes about 90 s. Candidates were cut at 2.2 x the lower bound + 20 s
    (45 s), the searched ones too, and the run went on with a blocked one: 'stalled' 0.88 m
    from the target. A candidate now runs to twice its own time law + 20 s."""
    record = run_scenario(parse_scenario(A_DETOUR_SIX_TIMES_THE_LINE))
    result, report = _check(record)
    assert result['success'], result['reason']
    assert report.ok, report.violations
    assert record.t_s[-1] > 5 * record.lower_bound_s


def test_every_joint_locked_at_the_target_is_reached_at_once() -> None:
    """Seven locked joints, the target where they are: done without motion (the task
    dimension is 0; it raised IndexError from an empty Jacobian)."""
    q_deg = [91.323, -15.646, -31.395, 85.618, -40.254, 22.988, -91.295]
    record = run_scenario(
        parse_scenario(
            {
                'name': 'all_locked',
                'locked_joints_deg': {j + 1: v for j, v in enumerate(q_deg)},
                'q_initial_deg': q_deg,
                'q_target_deg': q_deg,
            }
        )
    )
    result, report = _check(record)
    assert result['success'] and result['reason'] == 'reached'
    assert report.ok, report.violations
    assert np.ptp(np.array(record.q_rad), axis=0).max() == 0.0


def test_a_time_limit_of_1_1_lower_bounds_is_met() -> None:
    """No acceleration bound in the contract: with a time limit of 1.1 x the speed-limit lower
    bound (8 s) the time law's ramps shrink to fit. With 1 s ramps the run ended at the limit
    69 mm short."""
    scenario = parse_scenario(
        {
            'name': 'tight_time_limit',
            'q_initial_deg': [10.0, 40.0, -20.0, 30.0, 15.0, -10.0, 5.0],
            'q_target_deg': [50.0, 70.0, 20.0, -10.0, 45.0, 30.0, -25.0],
            'max_joint_speed_deg_s': 5.0,
            'time_limit_s': 8.8,
        }
    )
    record = run_scenario(scenario)
    result, report = _check(record)
    assert record.lower_bound_s == pytest.approx(8.0)
    assert result['success'], result['reason']
    assert report.ok, report.violations
    assert record.t_s[-1] <= 8.8
