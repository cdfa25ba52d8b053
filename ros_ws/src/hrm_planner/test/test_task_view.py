"""The /hrm/planner/task and /hrm/vision/target codecs: round trips and refused input."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from hrm_planner.errors import ScenarioError
from hrm_planner.scenario import load_scenario
from hrm_planner.task_view import (
    TargetEstimate,
    TaskView,
    target_estimate_from_json,
    task_view_from_json,
)

SCENARIOS = Path(__file__).resolve().parents[4] / 'scenarios'
SCENARIO = load_scenario(SCENARIOS / 'moving_obstacle.yaml')


def test_task_view_round_trips_and_places_the_scenario_clock() -> None:
    view = TaskView(7, SCENARIO, loaded_sim_s=1.25, start_sim_s=2.5)
    back = task_view_from_json(view.to_json())
    assert (back.task_id, back.loaded_sim_s, back.start_sim_s) == (7, 1.25, 2.5)
    assert back.scenario == SCENARIO
    assert back.task_time_s(2.0) == 0.0  # before START the scenario clock stands at 0
    assert back.task_time_s(4.0) == 1.5
    loaded = task_view_from_json(TaskView(8, SCENARIO, 0.5).to_json())
    assert loaded.start_sim_s is None and loaded.task_time_s(100.0) == 0.0


@pytest.mark.parametrize(
    ('change', 'field'),
    [
        ({'task_id': 1.5}, 'task.task_id'),
        ({'task_id': True}, 'task.task_id'),
        ({'loaded_sim_s': math.nan}, 'task.loaded_sim_s'),
        ({'start_sim_s': 'soon'}, 'task.start_sim_s'),
        ({'extra': 1}, 'task'),
        ({'scenario': {'name': 'x'}}, 'q_initial_deg'),
    ],
)
def test_bad_task_messages_name_their_field(change: dict, field: str) -> None:
    data = json.loads(TaskView(7, SCENARIO, 1.0).to_json())
    data.update(change)
    with pytest.raises(ScenarioError) as caught:
        task_view_from_json(json.dumps(data))
    assert caught.value.field == field


def test_not_json_is_refused() -> None:
    with pytest.raises(ScenarioError, match='not JSON'):
        task_view_from_json('{task')


def test_target_estimate_round_trips_both_kinds() -> None:
    good = TargetEstimate(3, 1.6, (0.0, -3.14, -2.4, 0.7, 0.36, 0.0, 1.57), '', 0.004)
    back = target_estimate_from_json(good.to_json())
    assert back.q_target_rad == good.q_target_rad and back.compute_wall_s == 0.004
    none = target_estimate_from_json(TargetEstimate(3, 1.6, None, 'marks not seen').to_json())
    assert none.q_target_rad is None and none.reason == 'marks not seen'


@pytest.mark.parametrize(
    ('change', 'field'),
    [
        ({'q_target_rad': [0.0] * 6}, 'target estimate.q_target_rad'),
        ({'q_target_rad': [0.0] * 6 + [None]}, 'target estimate.q_target_rad'),
        ({'reason': 'why'}, 'target estimate.reason'),  # a reason beside an estimate
        ({'q_target_rad': None}, 'target estimate.reason'),  # no estimate and no reason
        ({'frame_stamp_s': None}, 'target estimate.frame_stamp_s'),
    ],
)
def test_bad_estimates_name_their_field(change: dict, field: str) -> None:
    data = json.loads(TargetEstimate(3, 1.6, (0.0,) * 7).to_json())
    data.update(change)
    with pytest.raises(ScenarioError) as caught:
        target_estimate_from_json(json.dumps(data))
    assert caught.value.field == field
