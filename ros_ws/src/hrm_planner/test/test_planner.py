"""The online planner: task dimension from the Jacobian, limits in every command, joint failure
and obstacle updates, the target's reach after a failure, the escape rows of Eq. 8."""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest
from scenarios_dir import shipped

from hrm_planner.distance_index import PreselectedDistanceIndex
from hrm_planner.errors import PlannerError
from hrm_planner.planner import EscapeVelocityPlanner
from hrm_planner.progress import PlanStatus
from hrm_planner.scenario import parse_scenario


def _planner(changes: dict | None = None) -> EscapeVelocityPlanner:
    data = copy.deepcopy(shipped('paper_fig4'))
    data.update(changes or {})
    return EscapeVelocityPlanner(parse_scenario(data))


def test_task_dimension_from_the_jacobian_rank() -> None:
    """Air-bearing table: 2 task coordinates; all joints free: 3; after failures: what is left."""
    assert _planner().task_dimension == 2
    free = _planner({'locked_joints_deg': {}, 'joint_limits_deg': {}})
    assert free.task_dimension == 3
    planar = _planner()
    planar.fail_joint(4)
    planar.fail_joint(5)
    assert planar.task_dimension == 1


def test_every_command_within_speed_and_position_limits() -> None:
    """Stepping the ideal arm: |theta_dot| <= limit, joints inside limits, locked joints still."""
    planner = _planner()
    s = planner.scenario
    q = s.q_initial_rad.copy()
    dt = planner.config.control_period_s
    for k in range(800):
        out = planner.step(k * dt, q)
        assert np.max(np.abs(out.qdot_rad_s)) <= s.max_joint_speed_rad_s * (1 + 1e-12)
        assert not out.qdot_rad_s[[0, 1, 5, 6]].any()
        q = q + out.qdot_rad_s * dt
        assert np.all(q >= s.joint_limits_rad[:, 0]) and np.all(q <= s.joint_limits_rad[:, 1])
        if out.status is not PlanStatus.RUNNING:
            break


def test_failed_joint_gets_no_command() -> None:
    """A failed joint is locked: its command is zero from the failure on."""
    planner = _planner()
    q = planner.scenario.q_initial_rad.copy()
    planner.fail_joint(4)
    for k in range(40):
        out = planner.step(k * 0.05, q)
        assert out.qdot_rad_s[3] == 0.0
        q = q + out.qdot_rad_s * 0.05


def test_update_obstacle_moves_it_and_rejects_bad_input() -> None:
    """An update places the obstacle at the given time; bad index or NaN raise, change nothing."""
    planner = _planner()
    planner.update_obstacle(0, np.array([1.0, 0.0, 0.0]), np.array([0.0, 0.1, 0.0]), 10.0)
    np.testing.assert_allclose(planner.obstacles[0].position_at(12.0), [1.0, 0.2, 0.0])
    with pytest.raises(PlannerError, match='out of range'):
        planner.update_obstacle(3, np.zeros(3), np.zeros(3), 0.0)
    with pytest.raises(PlannerError, match='finite'):
        planner.update_obstacle(0, np.array([math.nan, 0, 0]), np.zeros(3), 0.0)
    np.testing.assert_allclose(planner.obstacles[0].position_at(12.0), [1.0, 0.2, 0.0])


def test_timing_at_interpolates_the_grid() -> None:
    """PathTiming.at hits the grid values at the grid times and is 1 after the end."""
    timing = _planner().reference.timing
    for i in (0, 1, len(timing.t_s) // 2, len(timing.t_s) - 2):
        sigma, rate = timing.at(float(timing.t_s[i]) + (1e-12 if i == 0 else 0.0))
        assert sigma == pytest.approx(timing.sigma[i], abs=1e-9)
        assert rate == pytest.approx(timing.sigma_dot[i], abs=1e-9)
    assert timing.at(timing.duration_s + 1.0) == (1.0, 0.0)


def test_target_reachability_agrees_with_a_grid_search() -> None:
    """Paper task, joint 4 failed at -54.3 deg: the target is out of reach of joints 3 and 5; the
    closest error is the minimum of a 0.5 deg grid over their limits (to 0.5 mm), the closest
    configuration is within the limits with joint 4 where it failed and has that error, and
    the model's cached configuration is left as it was."""
    planner = _planner()
    s = planner.scenario
    q = s.q_initial_rad.copy()
    q[3] = math.radians(-54.3)
    planner.fail_joint(4)
    planner.kinematics.update(s.q_initial_rad)
    result = planner.target_reachability(q)
    np.testing.assert_array_equal(planner.kinematics.q_rad, s.q_initial_rad)
    grid = math.inf
    trial = q.copy()
    for q3 in np.radians(np.arange(-165.0, -90.0 + 1e-9, 0.5)):
        for q5 in np.radians(np.arange(20.0, 165.0 + 1e-9, 0.5)):
            trial[2], trial[4] = q3, q5
            grid = min(
                grid,
                float(
                    np.linalg.norm(
                        planner.kinematics.tool_position_at(trial) - planner.goal_tool_m
                    )
                ),
            )
    assert not result.reachable and result.closest_error_m > s.goal_tolerance_m
    assert result.closest_error_m == pytest.approx(grid, abs=5e-4)
    closest = result.q_closest_rad
    assert closest[3] == q[3] and np.all(closest >= s.joint_limits_rad[:, 0])
    assert np.all(closest <= s.joint_limits_rad[:, 1])
    assert np.linalg.norm(
        planner.kinematics.tool_position_at(closest) - planner.goal_tool_m
    ) == pytest.approx(result.closest_error_m)


@pytest.mark.parametrize(('joint', 'reachable'), [(2, True), (1, False)])
def test_target_reachability_of_the_free_arm_with_one_joint_failed(
    joint: int, reachable: bool
) -> None:
    """Free 7-DOF task, one joint failed at its start angle: with joint 2 locked the six others
    still reach the target (the configuration found puts the tool within the tolerance, by
    forward kinematics); with joint 1 locked they cannot (the base rotation is missing)."""
    planner = EscapeVelocityPlanner(parse_scenario(shipped('free_7dof_three_obstacles')))
    planner.fail_joint(joint)
    q = planner.q_start_rad
    result = planner.target_reachability(q)
    error = np.linalg.norm(
        planner.kinematics.tool_position_at(result.q_closest_rad) - planner.goal_tool_m
    )
    assert result.reachable is reachable
    assert error == pytest.approx(result.closest_error_m)
    assert bool(error <= planner.scenario.goal_tolerance_m) is reachable
    assert result.q_closest_rad[joint - 1] == q[joint - 1]


@pytest.mark.parametrize('name', ['paper_fig4', 'moving_obstacle', 'free_7dof_six_obstacles'])
def test_escape_rows_equal_the_point_jacobian_construction(name: str) -> None:
    """The critical points' rows are n^T J of the point Jacobian over the working joints, and
    their obstacle speeds n^T v, as a (3, 7) point Jacobian per pair would give them (1e-12)."""
    planner = EscapeVelocityPlanner(parse_scenario(shipped(name)))
    s, k = planner.scenario, planner.kinematics
    index = PreselectedDistanceIndex(s.robot.segment_radius_m, planner.obstacles, 10.0)
    rng = np.random.default_rng(5)
    for _ in range(5):
        q = s.q_initial_rad + rng.uniform(-0.3, 0.3, 7) * planner.active
        k.update(q)
        report = index.query(*k.segment_endpoints_m(), 3.0)
        pairs = report.pairs[: planner.config.max_critical_points]
        critical = planner._critical_points(report)
        expected = np.array(
            [p.normal @ k.point_jacobian(p.segment_index, p.point_on_segment_m) for p in pairs]
        )[:, planner.active]
        np.testing.assert_allclose(critical.normal_rows, expected, rtol=0.0, atol=1e-12)
        assert critical.clearances_m == tuple(p.clearance_m for p in pairs)
        speeds = [p.normal @ planner.obstacles[p.obstacle_index].velocity_m_s for p in pairs]
        np.testing.assert_allclose(critical.obstacle_normal_speeds_m_s, speeds, atol=1e-15)
