"""References and their candidates: the stacked sampling table, the order of preference."""

from __future__ import annotations

import re

import numpy as np
from scenarios_dir import shipped_scenario

from hrm_planner.planner_config import PlannerConfig
from hrm_planner.reference import candidate_references


def test_blind_config_has_no_searched_candidate() -> None:
    """avoid_obstacles=False: only the geometric candidates, no joint-space search around
    obstacles (the seeing planner has it as its last candidate)."""
    scenario = shipped_scenario('paper_fig4')
    blind = candidate_references(scenario, PlannerConfig(avoid_obstacles=False))
    seeing = candidate_references(scenario, PlannerConfig())
    assert [r.label for r in blind] == [r.label for r in seeing][:3]


def test_candidates_come_in_order_of_preference() -> None:
    """The tool blends first (shortest clear polyline, then halfway to the joint line's tool
    curve), then the joint line, then the search around the obstacles."""
    candidates = candidate_references(shipped_scenario('paper_fig4'), PlannerConfig())
    labels = [r.label for r in candidates]
    assert labels[:3] == ['tool blend 1', 'tool blend 0.5', 'joint line']
    searched = labels[3:]
    assert 1 <= len(searched) <= 3  # one per attempt of the search that found a path
    for rank, label in enumerate(searched, 1):  # quickest first
        assert re.fullmatch(rf'joint search {rank} \(\d+ via points\)', label), label


def test_reference_table_samples_like_its_paths() -> None:
    """Reference.at (one stacked table) equals ToolPath.at and JointPath.at, ends included."""
    reference = next(candidate_references(shipped_scenario('paper_fig4'), PlannerConfig()))
    for sigma in [-0.1, 0.0, 1e-9, 0.123456, 0.5, 0.999999, 1.0, 1.3]:
        x, dx, q, dq = reference.at(sigma)
        expected = (*reference.tool_path.at(sigma), *reference.joint_path.at(sigma))
        for got, want in zip((x, dx, q, dq), expected, strict=True):
            np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)
