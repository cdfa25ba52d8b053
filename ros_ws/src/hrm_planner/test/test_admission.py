"""Pre-motion admission: each unsafe task refused with its reason, the paper task accepted, the
lower bound on the duration."""

from __future__ import annotations

import copy

import pytest
from scenarios_dir import shipped

from hrm_planner.admission import lower_bound_s, refusal
from hrm_planner.scenario import Scenario, parse_scenario


def _scenario(changes: dict | None = None) -> Scenario:
    data = copy.deepcopy(shipped('paper_fig4'))
    data.update(changes or {})
    return parse_scenario(data)


@pytest.mark.parametrize(
    ('changes', 'expected'),
    [
        (
            {'q_initial_deg': [0, -180, -170, -74.31, 24.57, 0, 90]},
            'refused: start configuration outside the joint limits (joints [3])',
        ),
        (
            {'q_target_deg': [0, -180, -139.92, 40.68, 10.0, 0, 90]},
            'refused: target configuration outside the joint limits (joints [5])',
        ),
        (
            {'q_target_deg': [5, -180, -139.92, 40.68, 20.57, 0, 90]},
            'refused: target configuration moves locked joints [1]',
        ),
        ({'time_limit_s': 30.0}, 'refused: target unreachable within time_limit_s=30'),
        (
            {
                'obstacles': [
                    {'shape': 'sphere', 'radius_m': 0.2, 'position_m': [0.3, -0.88, 1.03]}
                ]
            },
            'refused: start configuration in collision',
        ),
        (
            {
                'obstacles': [
                    {'shape': 'sphere', 'radius_m': 0.2, 'position_m': [0.3, -0.84, 1.07]}
                ]
            },
            'refused: start configuration in collision',
        ),
        (
            {
                'obstacles': [
                    {'shape': 'sphere', 'radius_m': 0.1, 'position_m': [0.4, -1.83, 1.23]}
                ]
            },
            'refused: target configuration in collision',
        ),
    ],
)
def test_refusals_name_the_reason(changes: dict, expected: str) -> None:
    """Each unsafe task is refused before any motion, with the reason spelled out."""
    assert refusal(_scenario(changes)).startswith(expected)


def test_paper_task_is_accepted() -> None:
    """The shipped paper task passes every pre-motion check."""
    assert refusal(_scenario()) is None


def test_lower_bound_is_the_largest_joint_travel_at_the_speed_limit() -> None:
    """paper_fig4: joint 4 travels from -74.31 to 40.68 deg at 2 deg/s; with a locked joint
    given a different target angle, its travel does not count (it cannot move)."""
    assert lower_bound_s(_scenario()) == pytest.approx((40.68 + 74.31) / 2.0)
    moved = _scenario({'q_target_deg': [90, -180, -139.92, 40.68, 20.57, 0, 90]})
    assert refusal(moved).startswith('refused: target configuration moves locked joints [1]')
    assert lower_bound_s(moved) == lower_bound_s(_scenario())
