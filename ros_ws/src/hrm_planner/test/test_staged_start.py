"""The staged start of runner.run_scenario: a joint-line prefix committed in milliseconds, the rest
planned from where it ends (runner.plan_prefix, runner.continuation)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scenarios_dir import shipped_scenario

from hrm_planner.kinematics import ArmKinematics
from hrm_planner.planner_config import PlannerConfig
from hrm_planner.runner import Prefix, continuation, plan_prefix, run_scenario, simulate
from hrm_planner.scenario import JointFailure, ObstacleSpec
from hrm_planner.trajectory_check import check_trajectory

CONFIG = PlannerConfig()


@pytest.fixture(scope='module')
def three():
    return shipped_scenario('free_7dof_three_obstacles')


@pytest.fixture(scope='module')
def staged(three):
    return run_scenario(three)


def test_prefix_is_the_joint_line_run_and_the_rest_starts_where_it_ends(three, staged) -> None:
    """The executed samples before commit_s are the joint line's own closed-loop run; the rest
    starts at the prefix's end configuration and the whole trajectory passes the checker."""
    prefix = plan_prefix(three, CONFIG)
    assert isinstance(prefix, Prefix) and not prefix.reached
    assert prefix.commit_s == pytest.approx(CONFIG.commit_s)
    alone = simulate(three, CONFIG, prefix.reference, deadline_s=CONFIG.commit_s)
    k = prefix.steps
    assert np.array_equal(np.array(staged.q_rad[:k]), np.array(alone.q_rad[:k]))
    assert np.array_equal(np.array(staged.q_rad[k]), prefix.q_commit_rad)
    assert staged.t_s[k] == pytest.approx(prefix.commit_s)
    assert np.all(np.diff(staged.t_s) > 0)
    assert staged.candidates[0].label == 'joint line (prefix)'
    result = staged.to_result()
    report = check_trajectory(result['scenario_resolved'], result['t_s'], result['q_rad'])
    assert result['success'] and report.ok, report.violations


def test_first_command_costs_a_small_part_of_the_planning(staged) -> None:
    """The response (CPU to the first command) is the prefix alone: far below the selection."""
    result = staged.to_result()
    assert 0.0 < result['response_s'] < 0.25 * result['planning_s']


def test_staging_costs_at_most_a_ramp_of_duration(three, staged) -> None:
    """Against selecting first (commit_s = 0) the task takes at most commit_s + ramp longer."""
    unstaged = run_scenario(three, dataclasses.replace(CONFIG, commit_s=0.0))
    assert unstaged.candidates[0].label != 'joint line (prefix)'
    assert unstaged.response_cpu_s == unstaged.planning_cpu_s
    assert staged.t_s[-1] <= unstaged.t_s[-1] + CONFIG.commit_s + CONFIG.ramp_s


def test_continuation_moves_the_clock_obstacles_and_failures(three) -> None:
    """A moving obstacle is where it will be at commit_s; failures and the limit shift with it."""
    moving = dataclasses.replace(three.obstacles[0], velocity_m_s=(0.01, -0.02, 0.0))
    scenario = dataclasses.replace(
        three, obstacles=(moving, *three.obstacles[1:]), joint_failures=(JointFailure(3, 5.0),)
    )
    prefix = plan_prefix(scenario, CONFIG)
    assert isinstance(prefix, Prefix)
    rest = continuation(scenario, prefix)
    shift = prefix.commit_s
    assert np.allclose(
        rest.obstacles[0].position_m,
        np.array(moving.position_m) + shift * np.array(moving.velocity_m_s),
    )
    assert rest.obstacles[1:] == three.obstacles[1:]
    assert rest.joint_failures == (JointFailure(3, 5.0 - shift),)
    assert rest.time_limit_s == pytest.approx(three.time_limit_s - shift)
    assert np.array_equal(rest.q_initial_rad, prefix.q_commit_rad)


def test_no_prefix_near_a_collision_early_failure_or_when_disabled(three) -> None:
    """The whole selection comes first when the prefix would pass within the stop distance of
    an obstacle, when a joint fails during it, or with commit_s = 0; a refusal is a refusal."""
    kinematics = ArmKinematics(three.robot)
    kinematics.update(np.array(three.q_initial_rad))
    origins = kinematics.origins_m
    tool = kinematics.tool_position_m
    outward = (tool - origins[-2]) / np.linalg.norm(tool - origins[-2])
    radius_m = 0.03
    gap_m = 0.5 * CONFIG.stop_distance_m  # clear, but nearer than the stop distance
    center = tool + outward * (three.robot.segment_radius_m[-1] + radius_m + gap_m)
    touching = ObstacleSpec('sphere', tuple(float(v) for v in center), radius_m=radius_m)
    assert plan_prefix(dataclasses.replace(three, obstacles=(touching,)), CONFIG) is None
    early = dataclasses.replace(three, joint_failures=(JointFailure(4, 0.5),))
    assert plan_prefix(early, CONFIG) is None
    assert plan_prefix(three, dataclasses.replace(CONFIG, commit_s=0.0)) is None
    refused = plan_prefix(shipped_scenario('infeasible_target'), CONFIG)
    assert isinstance(refused, str) and refused.startswith('refused: target')
