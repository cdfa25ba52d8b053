"""The trajectory checker's own reading of a scenario (SCENARIO_FORMAT.md), sharing nothing with
the planner's `scenario` / `robot` modules.

A checker that parsed scenarios with the planner's code would pass a units or rpy bug in that
code twice; so this module reads the format again from its text, with numpy, yaml and the
standard library only, and imports nothing of hrm_planner. It gives:

- `read_scenario(data)`: a raw YAML mapping or a result's `scenario_resolved` (whose integer
  joint keys JSON turned into strings) -> `ScenarioReading`, angles in radians, 1-based joint
  indices kept, every default applied, `rpy_deg` turned into R = Rz(yaw) Ry(pitch) Rx(roll);
- `load_scenario_file(path)`: the same from a YAML file;
- `scenario_differences(expected, actual)`: what two readings disagree on, one line per key, to
  catch a planner whose `scenario_resolved` is not the scenario it was given.

Malformed input raises `ScenarioReadError` (a `ValueError`) whose `key` is the field path, e.g.
`obstacles[1].rpy_deg`. Unknown keys are refused too: a key the checker does not understand is
a key whose meaning it cannot check.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

N_JOINTS = 7
N_SEGMENTS = N_JOINTS + 1
SHAPES = ('sphere', 'box', 'capsule')
DEFAULT_JOINT_LIMIT_DEG = (-270.0, 270.0)
DEFAULT_MAX_JOINT_SPEED_DEG_S = 2.0
DEFAULT_GOAL_TOLERANCE_M = 0.01
DEFAULT_GOAL_JOINT_TOLERANCE_DEG = 0.5
DEFAULT_SAFETY_THRESHOLD_M = 0.05
DEFAULT_TIME_LIMIT_S = 300.0

# The checker's own copy of the default 7-DOF arm, as data in the format's units. The planner
# reads the same numbers from hrm_planner/data/default_robot.yaml; the duplication is deliberate:
# a checker keeps its own copy of the spec, so an edit of the planner's file (or of how it is
# read) shows up as a disagreement instead of passing silently.
DEFAULT_ROBOT: dict[str, Any] = {
    'dh_modified': [
        {'theta_offset_deg': 0.0, 'd_m': 0.30, 'a_m': 0.0, 'alpha_deg': 0.0},
        {'theta_offset_deg': 90.0, 'd_m': 0.20, 'a_m': 0.0, 'alpha_deg': 90.0},
        {'theta_offset_deg': 0.0, 'd_m': 0.20, 'a_m': 0.0, 'alpha_deg': -90.0},
        {'theta_offset_deg': 0.0, 'd_m': 0.10, 'a_m': 1.0, 'alpha_deg': 0.0},
        {'theta_offset_deg': 0.0, 'd_m': 0.10, 'a_m': 1.0, 'alpha_deg': 0.0},
        {'theta_offset_deg': -90.0, 'd_m': 0.20, 'a_m': 0.0, 'alpha_deg': 90.0},
        {'theta_offset_deg': 0.0, 'd_m': 0.20, 'a_m': 0.0, 'alpha_deg': -90.0},
    ],
    'segment_radius_m': [0.08, 0.08, 0.08, 0.06, 0.06, 0.08, 0.08, 0.06],
    'tool_offset_m': [0.0, 0.0, 0.15],
}

_TOP_KEYS = (
    'name',
    'description',
    'robot',
    'locked_joints_deg',
    'q_initial_deg',
    'q_target_deg',
    'joint_limits_deg',
    'max_joint_speed_deg_s',
    'goal_tolerance_m',
    'goal_joint_tolerance_deg',
    'safety_threshold_m',
    'time_limit_s',
    'obstacles',
    'joint_failures',
    'target_object',  # extension, visual only (the end camera's module): nothing to check
)
_REQUIRED_KEYS = ('name', 'q_initial_deg', 'q_target_deg')
_ROBOT_KEYS = ('dh_modified', 'segment_radius_m', 'tool_offset_m')
_DH_KEYS = ('theta_offset_deg', 'd_m', 'a_m', 'alpha_deg')
_OBSTACLE_KEYS = {
    'sphere': ('radius_m',),
    'box': ('size_m',),
    'capsule': ('radius_m', 'length_m'),
}
_OBSTACLE_COMMON_KEYS = ('shape', 'position_m', 'velocity_m_s', 'rpy_deg')
_FAILURE_KEYS = ('joint', 't_s')
_MATCH_ABS = 1e-9  # [m], [rad], [s]: far below any real unit or convention slip
_MATCH_REL = 1e-12

Vec3 = tuple[float, float, float]


class ScenarioReadError(ValueError):
    """A scenario mapping the checker cannot read; `key` is the path of the bad field."""

    def __init__(self, key: str, problem: str) -> None:
        super().__init__(f'scenario key {key}: {problem}')
        self.key = key
        self.problem = problem


@dataclass(frozen=True)
class DHRow:
    """One modified D-H row: alpha_{i-1} [rad], a_{i-1} [m], theta_i offset [rad], d_i [m]."""

    alpha_rad: float
    a_m: float
    theta_offset_rad: float
    d_m: float


@dataclass(frozen=True)
class RobotReading:
    """The arm: 7 D-H rows, 8 segment radii (segment k joins frames k and k+1), tool in frame 7."""

    dh_rows: tuple[DHRow, ...]
    segment_radius_m: tuple[float, ...]
    tool_offset_m: Vec3


@dataclass(frozen=True)
class ObstacleReading:
    """One obstacle, angles in radians; only the size fields of its shape are set.

    `size_m` holds full box edge lengths; `length_m` is a capsule's axis (local z) without caps.
    """

    shape: str
    position_m: Vec3  # at t = 0
    velocity_m_s: Vec3
    rpy_rad: Vec3
    radius_m: float | None = None
    size_m: Vec3 | None = None
    length_m: float | None = None

    @property
    def rotation(self) -> np.ndarray:
        """world_R_obstacle = Rz(yaw) Ry(pitch) Rx(roll), (3, 3)."""
        return rotation_from_rpy(*self.rpy_rad)

    @property
    def bounding_radius_m(self) -> float:
        """Radius of a sphere about `position_m` that holds the whole shape."""
        if self.shape == 'box':
            assert self.size_m is not None
            return 0.5 * math.sqrt(sum(v * v for v in self.size_m))
        assert self.radius_m is not None
        return self.radius_m + 0.5 * (self.length_m or 0.0)


@dataclass(frozen=True)
class JointFailureReading:
    """Extension `joint_failures`: joint `joint` (1-based) is held at its angle from `t_s` on."""

    joint: int
    t_s: float


@dataclass(frozen=True)
class ScenarioReading:
    """A scenario as the checker reads it, every default applied; angles in radians.

    Joint indices in `locked_joints_rad` and `joint_failures` are 1-based; tuples indexed by
    joint hold joint j at position j - 1.
    """

    name: str
    description: str
    robot: RobotReading
    locked_joints_rad: dict[int, float]
    q_initial_rad: tuple[float, ...]
    q_target_rad: tuple[float, ...]
    joint_limits_rad: tuple[tuple[float, float], ...]  # (lo, hi) per joint
    max_joint_speed_rad_s: float
    goal_tolerance_m: float
    goal_joint_tolerance_rad: float
    safety_threshold_m: float
    time_limit_s: float
    obstacles: tuple[ObstacleReading, ...]
    joint_failures: tuple[JointFailureReading, ...]


def rotation_from_rpy(roll_rad: float, pitch_rad: float, yaw_rad: float) -> np.ndarray:
    """Rz(yaw) @ Ry(pitch) @ Rx(roll), built from the three elementary rotations, (3, 3)."""
    cr, sr = math.cos(roll_rad), math.sin(roll_rad)
    cp, sp = math.cos(pitch_rad), math.sin(pitch_rad)
    cy, sy = math.cos(yaw_rad), math.sin(yaw_rad)
    rx = np.array([[1.0, 0.0, 0.0], [0.0, cr, -sr], [0.0, sr, cr]])
    ry = np.array([[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]])
    rz = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
    return rz @ ry @ rx


def load_scenario_file(path: str | Path) -> ScenarioReading:
    """Read a scenario YAML file; ScenarioReadError (key = the path) if it is not YAML."""
    try:
        data = yaml.safe_load(Path(path).read_text())
    except (yaml.YAMLError, ValueError, LookupError, AttributeError, RecursionError) as exc:
        raise ScenarioReadError(str(path), f'not valid YAML: {exc}') from exc
    return read_scenario(data)


def read_scenario(data: Any) -> ScenarioReading:
    """Read a scenario mapping (YAML or JSON shaped) with every default applied."""
    if not isinstance(data, Mapping):
        raise ScenarioReadError('<scenario>', f'must be a mapping, got {type(data).__name__}')
    _only_keys(data, _TOP_KEYS, '')
    for key in _REQUIRED_KEYS:
        if key not in data:
            raise ScenarioReadError(key, 'missing (required)')
    name, description = data['name'], data.get('description', '')
    if not isinstance(name, str) or not name:
        raise ScenarioReadError('name', f'must be a non-empty string, got {name!r}')
    if not isinstance(description, str):
        raise ScenarioReadError('description', f'must be a string, got {description!r}')
    limits_deg = [DEFAULT_JOINT_LIMIT_DEG] * N_JOINTS
    for joint, value in _joint_map(data.get('joint_limits_deg', {}), 'joint_limits_deg'):
        key = f'joint_limits_deg.{joint}'
        lo, hi = _numbers(value, key, 2)
        if lo > hi:
            raise ScenarioReadError(key, f'lower limit {lo} deg is above upper limit {hi} deg')
        limits_deg[joint - 1] = (lo, hi)
    robot = (
        _read_robot(data['robot'], 'robot')
        if 'robot' in data
        else _read_robot(DEFAULT_ROBOT, 'checker default robot')
    )
    return ScenarioReading(
        name=name,
        description=description,
        robot=robot,
        locked_joints_rad={
            joint: math.radians(_number(value, f'locked_joints_deg.{joint}'))
            for joint, value in _joint_map(data.get('locked_joints_deg', {}), 'locked_joints_deg')
        },
        q_initial_rad=tuple(
            map(math.radians, _numbers(data['q_initial_deg'], 'q_initial_deg', N_JOINTS))
        ),
        q_target_rad=tuple(
            map(math.radians, _numbers(data['q_target_deg'], 'q_target_deg', N_JOINTS))
        ),
        joint_limits_rad=tuple((math.radians(lo), math.radians(hi)) for lo, hi in limits_deg),
        max_joint_speed_rad_s=math.radians(
            _optional(data, 'max_joint_speed_deg_s', DEFAULT_MAX_JOINT_SPEED_DEG_S, positive=True)
        ),
        goal_tolerance_m=_optional(data, 'goal_tolerance_m', DEFAULT_GOAL_TOLERANCE_M),
        goal_joint_tolerance_rad=math.radians(
            _optional(data, 'goal_joint_tolerance_deg', DEFAULT_GOAL_JOINT_TOLERANCE_DEG)
        ),
        safety_threshold_m=_optional(data, 'safety_threshold_m', DEFAULT_SAFETY_THRESHOLD_M),
        time_limit_s=_optional(data, 'time_limit_s', DEFAULT_TIME_LIMIT_S, positive=True),
        obstacles=tuple(
            _read_obstacle(block, f'obstacles[{i}]')
            for i, block in enumerate(_list(data.get('obstacles', []), 'obstacles'))
        ),
        joint_failures=_read_failures(data.get('joint_failures', [])),
    )


def scenario_differences(expected: ScenarioReading, actual: ScenarioReading) -> list[str]:
    """One line per key on which `actual` disagrees with `expected`, in the format's units.

    Values match within 1e-9 (m, rad, s) or a relative 1e-12: coarse enough for the float noise
    of a degree -> radian -> degree round trip, far finer than any slip of units or convention.
    Obstacle orientation is compared as the rotation matrix (a sphere's is irrelevant), so two
    rpy triples naming the same orientation agree. The free-text description is not compared.
    """
    out: list[str] = []

    def compare(
        key: str, want: Sequence[float], got: Sequence[float], unit: str, scale: float = 1.0
    ) -> None:
        if len(want) != len(got) or not all(
            math.isclose(w, g, rel_tol=_MATCH_REL, abs_tol=_MATCH_ABS)
            for w, g in zip(want, got, strict=False)
        ):
            shown_want = [round(v * scale, 9) for v in want]
            shown_got = [round(v * scale, 9) for v in got]
            out.append(f'{key}: {shown_got} {unit}, the original reads {shown_want} {unit}')

    deg = math.degrees(1.0)
    if expected.name != actual.name:
        out.append(f'name: {actual.name!r}, the original reads {expected.name!r}')
    for i, (want, got) in enumerate(
        zip(expected.robot.dh_rows, actual.robot.dh_rows, strict=True)
    ):
        compare(
            f'robot.dh_modified[{i}] (alpha, theta_offset)',
            (want.alpha_rad, want.theta_offset_rad),
            (got.alpha_rad, got.theta_offset_rad),
            'deg',
            deg,
        )
        compare(f'robot.dh_modified[{i}] (a, d)', (want.a_m, want.d_m), (got.a_m, got.d_m), 'm')
    compare(
        'robot.segment_radius_m',
        expected.robot.segment_radius_m,
        actual.robot.segment_radius_m,
        'm',
    )
    compare('robot.tool_offset_m', expected.robot.tool_offset_m, actual.robot.tool_offset_m, 'm')
    if set(expected.locked_joints_rad) != set(actual.locked_joints_rad):
        out.append(
            f'locked_joints_deg: joints {sorted(actual.locked_joints_rad)}, the original '
            f'locks {sorted(expected.locked_joints_rad)}'
        )
    for joint, value in expected.locked_joints_rad.items():
        if joint in actual.locked_joints_rad:
            compare(
                f'locked_joints_deg.{joint}',
                (value,),
                (actual.locked_joints_rad[joint],),
                'deg',
                deg,
            )
    compare('q_initial_deg', expected.q_initial_rad, actual.q_initial_rad, 'deg', deg)
    compare('q_target_deg', expected.q_target_rad, actual.q_target_rad, 'deg', deg)
    for joint, (want, got) in enumerate(
        zip(expected.joint_limits_rad, actual.joint_limits_rad, strict=True), start=1
    ):
        compare(f'joint_limits_deg.{joint}', want, got, 'deg', deg)
    compare(
        'max_joint_speed_deg_s',
        (expected.max_joint_speed_rad_s,),
        (actual.max_joint_speed_rad_s,),
        'deg/s',
        deg,
    )
    compare('goal_tolerance_m', (expected.goal_tolerance_m,), (actual.goal_tolerance_m,), 'm')
    compare(
        'goal_joint_tolerance_deg',
        (expected.goal_joint_tolerance_rad,),
        (actual.goal_joint_tolerance_rad,),
        'deg',
        deg,
    )
    compare(
        'safety_threshold_m', (expected.safety_threshold_m,), (actual.safety_threshold_m,), 'm'
    )
    compare('time_limit_s', (expected.time_limit_s,), (actual.time_limit_s,), 's')
    if len(expected.obstacles) != len(actual.obstacles):
        out.append(
            f'obstacles: {len(actual.obstacles)} obstacles, the original has '
            f'{len(expected.obstacles)}'
        )
    for i, (want, got) in enumerate(zip(expected.obstacles, actual.obstacles, strict=False)):
        key = f'obstacles[{i}]'
        if want.shape != got.shape:
            out.append(f'{key}.shape: {got.shape!r}, the original reads {want.shape!r}')
            continue
        for field in _OBSTACLE_KEYS[want.shape]:
            compare(
                f'{key}.{field}',
                _as_tuple(getattr(want, field)),
                _as_tuple(getattr(got, field)),
                'm',
            )
        compare(f'{key}.position_m', want.position_m, got.position_m, 'm')
        compare(f'{key}.velocity_m_s', want.velocity_m_s, got.velocity_m_s, 'm/s')
        if want.shape != 'sphere' and not np.allclose(
            want.rotation, got.rotation, rtol=0.0, atol=_MATCH_ABS
        ):
            out.append(
                f'{key}.rpy_deg: {[round(math.degrees(v), 9) for v in got.rpy_rad]} deg '
                f'is another orientation than the original '
                f'{[round(math.degrees(v), 9) for v in want.rpy_rad]} deg'
            )
    failures_want = sorted((f.joint, f.t_s) for f in expected.joint_failures)
    failures_got = sorted((f.joint, f.t_s) for f in actual.joint_failures)
    if [j for j, _ in failures_want] != [j for j, _ in failures_got] or not all(
        math.isclose(w, g, abs_tol=_MATCH_ABS)
        for (_, w), (_, g) in zip(failures_want, failures_got, strict=True)
    ):
        out.append(
            f'joint_failures: {failures_got} (joint, t_s), the original reads {failures_want}'
        )
    return out


def _as_tuple(value: float | Vec3 | None) -> tuple[float, ...]:
    if value is None:
        return ()
    return value if isinstance(value, tuple) else (value,)


def _read_robot(block: Any, where: str) -> RobotReading:
    _exact_mapping(block, _ROBOT_KEYS, where)
    rows_in = _list(block['dh_modified'], f'{where}.dh_modified')
    if len(rows_in) != N_JOINTS:
        raise ScenarioReadError(
            f'{where}.dh_modified', f'needs {N_JOINTS} rows, got {len(rows_in)}'
        )
    rows = []
    for i, row in enumerate(rows_in):
        key = f'{where}.dh_modified[{i}]'
        _exact_mapping(row, _DH_KEYS, key)
        rows.append(
            DHRow(
                alpha_rad=math.radians(_number(row['alpha_deg'], f'{key}.alpha_deg')),
                a_m=_number(row['a_m'], f'{key}.a_m'),
                theta_offset_rad=math.radians(
                    _number(row['theta_offset_deg'], f'{key}.theta_offset_deg')
                ),
                d_m=_number(row['d_m'], f'{key}.d_m'),
            )
        )
    radii = _numbers(block['segment_radius_m'], f'{where}.segment_radius_m', N_SEGMENTS)
    for k, radius in enumerate(radii):
        _non_negative(radius, f'{where}.segment_radius_m[{k}]')
    return RobotReading(
        tuple(rows), tuple(radii), _vec3(block['tool_offset_m'], f'{where}.tool_offset_m')
    )


def _read_obstacle(block: Any, where: str) -> ObstacleReading:
    if not isinstance(block, Mapping):
        raise ScenarioReadError(where, f'must be a mapping, got {block!r}')
    shape = block.get('shape')
    if shape not in SHAPES:
        raise ScenarioReadError(f'{where}.shape', f'{shape!r} is not one of {list(SHAPES)}')
    size_keys = _OBSTACLE_KEYS[shape]
    _only_keys(block, _OBSTACLE_COMMON_KEYS + size_keys, f'{where}.')
    for key in ('position_m', *size_keys):
        if key not in block:
            raise ScenarioReadError(f'{where}.{key}', f'missing (required for a {shape})')
    radius = length = size = None
    if 'radius_m' in size_keys:
        radius = _non_negative(
            _number(block['radius_m'], f'{where}.radius_m'), f'{where}.radius_m'
        )
    if 'length_m' in size_keys:
        length = _non_negative(
            _number(block['length_m'], f'{where}.length_m'), f'{where}.length_m'
        )
    if 'size_m' in size_keys:
        size = _vec3(block['size_m'], f'{where}.size_m')
        for i, edge in enumerate(size):
            _non_negative(edge, f'{where}.size_m[{i}]')
    roll, pitch, yaw = _vec3(block.get('rpy_deg', [0.0, 0.0, 0.0]), f'{where}.rpy_deg')
    return ObstacleReading(
        shape=shape,
        position_m=_vec3(block['position_m'], f'{where}.position_m'),
        velocity_m_s=_vec3(block.get('velocity_m_s', [0.0, 0.0, 0.0]), f'{where}.velocity_m_s'),
        rpy_rad=(math.radians(roll), math.radians(pitch), math.radians(yaw)),
        radius_m=radius,
        size_m=size,
        length_m=length,
    )


def _read_failures(value: Any) -> tuple[JointFailureReading, ...]:
    failures: list[JointFailureReading] = []
    for i, block in enumerate(_list(value, 'joint_failures')):
        where = f'joint_failures[{i}]'
        _exact_mapping(block, _FAILURE_KEYS, where)
        joint = _joint_index(block['joint'], f'{where}.joint')
        if any(f.joint == joint for f in failures):
            raise ScenarioReadError(f'{where}.joint', f'joint {joint} fails twice')
        t_s = _non_negative(_number(block['t_s'], f'{where}.t_s'), f'{where}.t_s')
        failures.append(JointFailureReading(joint, t_s))
    return tuple(failures)


def _exact_mapping(block: Any, keys: tuple[str, ...], where: str) -> None:
    """`block` must be a mapping with exactly these keys (each named in the error)."""
    if not isinstance(block, Mapping):
        raise ScenarioReadError(where, f'must be a mapping with keys {list(keys)}')
    _only_keys(block, keys, f'{where}.')
    for key in keys:
        if key not in block:
            raise ScenarioReadError(f'{where}.{key}', 'missing (required)')


def _only_keys(block: Mapping[Any, Any], valid: tuple[str, ...], where: str) -> None:
    for key in block:
        if key not in valid:
            raise ScenarioReadError(f'{where}{key}', f'unknown key; valid keys: {list(valid)}')


def _list(value: Any, key: str) -> list[Any]:
    if not isinstance(value, list):
        raise ScenarioReadError(key, f'must be a list, got {value!r}')
    return value


def _joint_map(value: Any, key: str) -> list[tuple[int, Any]]:
    """Entries of a joint-indexed mapping (int keys or their decimal strings), sorted by joint."""
    if not isinstance(value, Mapping):
        raise ScenarioReadError(key, f'must be a mapping joint -> value, got {value!r}')
    entries: dict[int, Any] = {}
    for raw, item in value.items():
        joint = _joint_index(raw, f'{key}.{raw}')
        if joint in entries:
            raise ScenarioReadError(f'{key}.{raw}', f'joint {joint} listed twice')
        entries[joint] = item
    return sorted(entries.items())


def _joint_index(value: Any, key: str) -> int:
    """A 1-based joint index; JSON's '3' is read as 3 (ASCII digits only)."""
    if isinstance(value, str) and value.isascii() and value.strip().isdigit():
        value = int(value)
    if isinstance(value, bool) or not isinstance(value, int):
        raise ScenarioReadError(
            key, f'joint index must be an integer 1..{N_JOINTS}, got {value!r}'
        )
    if not 1 <= value <= N_JOINTS:
        raise ScenarioReadError(key, f'joint index {value} outside 1..{N_JOINTS}')
    return value


def _number(value: Any, key: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        hint = ' (YAML 1.1 reads 1e-3 as a string: write 1.0e-3)' if isinstance(value, str) else ''
        raise ScenarioReadError(key, f'must be a number, got {value!r}{hint}')
    if isinstance(value, int) and abs(value) > sys.float_info.max:
        raise ScenarioReadError(key, 'must be finite, got an integer beyond +-1.8e308')
    number = float(value)
    if not math.isfinite(number):
        raise ScenarioReadError(key, f'must be finite, got {value!r}')
    return number


def _numbers(value: Any, key: str, length: int) -> list[float]:
    if not isinstance(value, (list, tuple)) or len(value) != length:
        raise ScenarioReadError(key, f'must be a list of {length} numbers, got {value!r}')
    return [_number(v, f'{key}[{i}]') for i, v in enumerate(value)]


def _vec3(value: Any, key: str) -> Vec3:
    x, y, z = _numbers(value, key, 3)
    return (x, y, z)


def _non_negative(value: float, key: str) -> float:
    if value < 0.0:
        raise ScenarioReadError(key, f'must be >= 0, got {value}')
    return value


def _optional(data: Mapping[str, Any], key: str, default: float, positive: bool = False) -> float:
    value = _number(data[key], key) if key in data else default
    if positive and not value > 0.0:
        raise ScenarioReadError(key, f'must be > 0, got {value}')
    return _non_negative(value, key)
