"""The arm: a modified D-H table (the paper's Table 1 form), segment radii and tool offset.

One `RobotSpec` is the single source from which the Pinocchio model, the URDF and the coal capsules
are built. Row i (1-based) holds alpha_{i-1}, a_{i-1}, the theta_i offset and d_i, and
T_{i-1,i} = RotX(alpha_{i-1}) TransX(a_{i-1}) RotZ(q_i + theta_offset_i) TransZ(d_i).
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass
from importlib import resources
from typing import Any

import numpy as np
import yaml

from hrm_msgs_py.topics import JOINT_COUNT as N_JOINTS  # the rig's joints, as the planner says
from hrm_planner.errors import ScenarioError

N_SEGMENTS = N_JOINTS + 1  # segment k joins frame k to frame k+1; frame 8 is the tool point


@dataclass(frozen=True)
class DHRow:
    """One modified D-H row: alpha_{i-1} [rad], a_{i-1} [m], theta_i offset [rad], d_i [m]."""

    alpha_rad: float
    a_m: float
    theta_offset_rad: float
    d_m: float


@dataclass(frozen=True)
class RobotSpec:
    """A 7-joint serial arm given as a modified D-H table plus its capsule geometry."""

    dh_rows: tuple[DHRow, ...]
    segment_radius_m: tuple[float, ...]
    tool_offset_m: tuple[float, float, float]

    def __post_init__(self) -> None:
        if len(self.dh_rows) != N_JOINTS:
            raise ScenarioError(
                'robot.dh_modified', f'needs {N_JOINTS} rows, got {len(self.dh_rows)}'
            )
        if len(self.segment_radius_m) != N_SEGMENTS:
            raise ScenarioError(
                'robot.segment_radius_m',
                f'needs {N_SEGMENTS} values, got {len(self.segment_radius_m)}',
            )
        for k, radius in enumerate(self.segment_radius_m):
            if not (math.isfinite(radius) and radius >= 0.0):
                raise ScenarioError(
                    f'robot.segment_radius_m[{k}]', f'must be finite and >= 0, got {radius}'
                )
        for i, row in enumerate(self.dh_rows):
            values = (row.alpha_rad, row.a_m, row.theta_offset_rad, row.d_m)
            if not all(math.isfinite(v) for v in values):
                raise ScenarioError(f'robot.dh_modified[{i}]', 'every entry must be finite')
        if len(self.tool_offset_m) != 3 or not all(math.isfinite(v) for v in self.tool_offset_m):
            raise ScenarioError('robot.tool_offset_m', 'needs 3 finite values')

    def to_dict(self) -> dict[str, Any]:
        """The `robot` block of the scenario format, in its units (deg, m)."""
        return {
            'dh_modified': [
                {
                    'theta_offset_deg': _clean(math.degrees(row.theta_offset_rad)),
                    'd_m': row.d_m,
                    'a_m': row.a_m,
                    'alpha_deg': _clean(math.degrees(row.alpha_rad)),
                }
                for row in self.dh_rows
            ],
            'segment_radius_m': list(self.segment_radius_m),
            'tool_offset_m': list(self.tool_offset_m),
        }

    @property
    def tool_offset(self) -> np.ndarray:
        """Tool point in frame 7 [m], shape (3,)."""
        return np.asarray(self.tool_offset_m, dtype=float)


_ROBOT_KEYS = ('dh_modified', 'segment_radius_m', 'tool_offset_m')
_ROW_KEYS = ('theta_offset_deg', 'd_m', 'a_m', 'alpha_deg')


def robot_from_dict(block: Any, where: str = 'robot') -> RobotSpec:
    """Parse a scenario `robot` block; raise ScenarioError naming the bad field."""
    if not isinstance(block, dict):
        raise ScenarioError(where, 'must be a mapping')
    unknown = sorted(set(block) - set(_ROBOT_KEYS), key=str)  # keys of any type
    if unknown:
        raise ScenarioError(
            f'{where}.{unknown[0]}', f'unknown key; valid keys: {list(_ROBOT_KEYS)}'
        )
    missing = [k for k in _ROBOT_KEYS if k not in block]
    if missing:
        raise ScenarioError(f'{where}.{missing[0]}', 'missing (required)')
    rows_in = block['dh_modified']
    if not isinstance(rows_in, list):
        raise ScenarioError(f'{where}.dh_modified', 'must be a list of rows')
    rows = []
    for i, row in enumerate(rows_in):
        field = f'{where}.dh_modified[{i}]'
        if not isinstance(row, dict):
            raise ScenarioError(
                field, f'must be a mapping with exactly the keys {list(_ROW_KEYS)}'
            )
        for key in row:
            if key not in _ROW_KEYS:
                raise ScenarioError(
                    f'{field}.{key}', f'unknown key; valid keys: {list(_ROW_KEYS)}'
                )
        for key in _ROW_KEYS:
            if key not in row:
                raise ScenarioError(f'{field}.{key}', 'missing (required)')
        rows.append(
            DHRow(
                alpha_rad=math.radians(finite_number(row['alpha_deg'], f'{field}.alpha_deg')),
                a_m=finite_number(row['a_m'], f'{field}.a_m'),
                theta_offset_rad=math.radians(
                    finite_number(row['theta_offset_deg'], f'{field}.theta_offset_deg')
                ),
                d_m=finite_number(row['d_m'], f'{field}.d_m'),
            )
        )
    radii = _number_list(block['segment_radius_m'], f'{where}.segment_radius_m')
    tool = _number_list(block['tool_offset_m'], f'{where}.tool_offset_m')
    if len(tool) != 3:
        raise ScenarioError(f'{where}.tool_offset_m', f'needs 3 values, got {len(tool)}')
    return RobotSpec(tuple(rows), tuple(radii), (tool[0], tool[1], tool[2]))


def default_robot_spec() -> RobotSpec:
    """The project's default arm (data/default_robot.yaml; the choice is explained there)."""
    text = resources.files('hrm_planner').joinpath('data/default_robot.yaml').read_text()
    return robot_from_dict(yaml.safe_load(text)['robot'], where='default_robot.robot')


def finite_number(value: Any, field: str) -> float:
    """A YAML number as a finite float; ScenarioError naming `field` for a bool, a non-number,
    NaN, an infinity or an integer no float holds."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ScenarioError(field, f'must be a number, got {value!r}')
    if isinstance(value, int) and not -sys.float_info.max <= value <= sys.float_info.max:
        raise ScenarioError(field, 'must be finite, got an integer beyond +-1.8e308')
    number = float(value)
    if not math.isfinite(number):
        raise ScenarioError(field, f'must be finite, got {value!r}')
    return number


def _number_list(value: Any, field: str) -> list[float]:
    if not isinstance(value, list):
        raise ScenarioError(field, f'must be a list of numbers, got {value!r}')
    return [finite_number(v, f'{field}[{i}]') for i, v in enumerate(value)]


def _clean(value_deg: float) -> float:
    """Round-trip-safe degrees: drop the 1e-14 noise of deg->rad->deg."""
    rounded = round(value_deg, 9)
    return 0.0 if rounded == 0.0 else rounded
