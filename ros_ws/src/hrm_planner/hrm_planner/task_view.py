"""The loaded task as the notebook shows it on /hrm/planner/task, and the vision baseline's
estimate of its target state on /hrm/vision/target: JSON text, one codec each, both ways.

The VR nodes (end camera, overlay, viewer) draw the world of the task the notebook has loaded:
its arm, obstacles and target module (the resolved scenario), the simulated instant it was
loaded and, once the arm was started, the instant its clock reads 0, from which moving obstacles
are placed (position + velocity * t). The vision node answers a loaded task with the target
state it estimated from the first camera frame after the load (mark points, PnP, IK).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from typing import Any

from hrm_planner.errors import ScenarioError
from hrm_planner.robot import N_JOINTS
from hrm_planner.scenario import Scenario, parse_scenario, resolve_scenario


@dataclass(frozen=True, eq=False)
class TaskView:
    """A loaded task: its id, its scenario and the simulated instant of its START (None before)."""

    task_id: int
    scenario: Scenario
    loaded_sim_s: float
    start_sim_s: float | None = None

    def task_time_s(self, sim_s: float) -> float:
        """The scenario's clock at a simulated instant (0 until the task starts)."""
        return 0.0 if self.start_sim_s is None else max(0.0, sim_s - self.start_sim_s)

    def to_json(self) -> str:
        return json.dumps(
            {
                'task_id': self.task_id,
                'loaded_sim_s': self.loaded_sim_s,
                'start_sim_s': self.start_sim_s,
                'scenario': resolve_scenario(self.scenario),
            },
            separators=(',', ':'),
        )


def task_view_from_json(text: str) -> TaskView:
    """Parse a /hrm/planner/task message; ScenarioError names what is wrong."""
    data = _json_object(text, 'task', ('task_id', 'loaded_sim_s', 'start_sim_s', 'scenario'))
    start = data['start_sim_s']
    return TaskView(
        _integer(data, 'task', 'task_id'),
        parse_scenario(data['scenario']),
        _finite(data, 'task', 'loaded_sim_s'),
        None if start is None else _finite(data, 'task', 'start_sim_s'),
    )


@dataclass(frozen=True, eq=False)
class TargetEstimate:
    """The vision baseline's answer to a loaded task: the target state it estimated from the
    camera frame stamped `frame_stamp_s`, or None with the `reason` it could not."""

    task_id: int
    frame_stamp_s: float
    q_target_rad: tuple[float, ...] | None
    reason: str = ''
    compute_wall_s: float = 0.0

    def to_json(self) -> str:
        return json.dumps(
            {
                'task_id': self.task_id,
                'frame_stamp_s': self.frame_stamp_s,
                'q_target_rad': self.q_target_rad,
                'reason': self.reason,
                'compute_wall_s': self.compute_wall_s,
            },
            separators=(',', ':'),
        )


def target_estimate_from_json(text: str) -> TargetEstimate:
    """Parse a /hrm/vision/target message; ScenarioError names what is wrong."""
    where = 'target estimate'
    data = _json_object(
        text, where, ('task_id', 'frame_stamp_s', 'q_target_rad', 'reason', 'compute_wall_s')
    )
    q = data['q_target_rad']
    if q is not None:
        if (
            not isinstance(q, list)
            or len(q) != N_JOINTS
            or not all(
                isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
                for v in q
            )
        ):
            raise ScenarioError(
                f'{where}.q_target_rad', f'must be {N_JOINTS} finite numbers or null, got {q!r}'
            )
        q = tuple(float(v) for v in q)
    reason = data['reason']
    if not isinstance(reason, str) or (q is None) != bool(reason):
        raise ScenarioError(f'{where}.reason', 'a reason, exactly when there is no estimate')
    return TargetEstimate(
        _integer(data, where, 'task_id'),
        _finite(data, where, 'frame_stamp_s'),
        q,
        reason,
        _finite(data, where, 'compute_wall_s'),
    )


def _json_object(text: str, where: str, keys: tuple[str, ...]) -> dict[str, Any]:
    try:
        data: Any = json.loads(text)
    except ValueError as error:
        raise ScenarioError(where, f'not JSON: {error}') from None
    if not isinstance(data, dict) or set(data) != set(keys):
        raise ScenarioError(where, f'needs exactly the keys {", ".join(keys)}')
    return data


def _integer(data: dict[str, Any], where: str, key: str) -> int:
    value = data[key]
    if isinstance(value, bool) or not isinstance(value, int):
        raise ScenarioError(f'{where}.{key}', f'must be an integer, got {value!r}')
    return value


def _finite(data: dict[str, Any], where: str, key: str) -> float:
    value = data[key]
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ScenarioError(f'{where}.{key}', f'must be a finite number, got {value!r}')
    return float(value)
