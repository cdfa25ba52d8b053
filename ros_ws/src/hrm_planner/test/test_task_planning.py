"""Planning in the notebook's worker: the prefix then the rest, the selection without a prefix,
refusals as data."""

from __future__ import annotations

import dataclasses

import numpy as np

from hrm_planner.planner_config import PlannerConfig
from hrm_planner.scenario import parse_scenario
from hrm_planner.task_planning import LoadRequest, plan_rest, plan_task

SHORT = parse_scenario(
    {
        'name': 'short',
        'locked_joints_deg': {1: 0.0, 2: -180.0, 6: 0.0, 7: 90.0},
        'q_initial_deg': [0, -180, -136.93, -74.31, 24.57, 0, 90],
        'q_target_deg': [0, -180, -130.0, -40.0, 30.0, 0, 90],
        'joint_limits_deg': {3: [-165, -90], 4: [-120, 120], 5: [20, 165]},
        'max_joint_speed_deg_s': 20.0,
    }
)


def test_prefix_first_then_the_rest_from_where_it_ends() -> None:
    """With the staged start the first plan is the prefix (no selection yet); the rest is
    planned on the continuation's clock, from the prefix's end configuration."""
    config = PlannerConfig()
    plan = plan_task(LoadRequest(3, SHORT), config)
    assert plan.prefix is not None and plan.refusal is None and plan.outcomes == ()
    assert plan.reference is plan.prefix.reference
    rest = plan_rest(plan, config)
    assert rest.task_id == 3 and rest.commit_s == plan.prefix.commit_s == config.commit_s
    assert rest.reference is not None and rest.refusal is None and rest.outcomes
    np.testing.assert_array_equal(rest.scenario.q_initial_rad, plan.prefix.q_commit_rad)


def test_without_a_prefix_the_selection_answers() -> None:
    """commit_s = 0: the reference chosen by closed-loop simulation (one that reached the
    target), with the outcomes of the candidates simulated, and no prefix."""
    plan = plan_task(LoadRequest(4, SHORT), PlannerConfig(commit_s=0.0))
    assert plan.prefix is None and plan.refusal is None
    reached = {o.label for o in plan.outcomes if o.success}
    assert plan.reference is not None and plan.reference.label in reached


def test_a_refusal_is_a_result() -> None:
    """A target outside the joint limits: no reference, the refusal, no outcomes, with or
    without the staged start."""
    outside = dataclasses.replace(SHORT, q_target_rad=np.radians([0, -180, -170, -40, 30, 0, 90]))
    for config in (PlannerConfig(), PlannerConfig(commit_s=0.0)):
        plan = plan_task(LoadRequest(5, outside), config)
        assert plan.reference is None and plan.prefix is None and plan.outcomes == ()
        assert plan.refusal.startswith('refused: target configuration outside the joint limits')
