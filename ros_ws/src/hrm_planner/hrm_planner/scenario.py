"""Scenario files (see SCENARIO_FORMAT.md): strict parsing into frozen values, and the inverse.

`parse_scenario` checks the *format* only (keys, types, finiteness, lengths, signs, index ranges);
whether the start is inside the limits or clear of the obstacles is the planner's business (a
refusal result, not a parse error), helped by the predicates at the end of this module.

Defaults for optional keys (written out by `resolve_scenario`):
  description ''                 robot                 robot.default_robot_spec()
  locked_joints_deg {}           joint_limits_deg      [-270, 270] for every unlisted joint
  max_joint_speed_deg_s 2.0      goal_tolerance_m 0.01 goal_joint_tolerance_deg 0.5
  safety_threshold_m 0.05        time_limit_s 300      obstacles []
  joint_failures [] (extension)  obstacle velocity_m_s [0, 0, 0], rpy_deg [0, 0, 0]
  target_object (extension)      TargetObjectSpec(): the module the end camera looks at

Joint-indexed mappings accept integer keys and their decimal strings ("3"), because a scenario
embedded in a JSON result (`scenario_resolved`) has its integer keys turned into strings.
Degrees are converted with `math.radians`; `resolve_scenario` picks, for every angle, the degree
value that converts back to the stored radians bit for bit, so parse(resolve(s)) == s exactly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from hrm_planner.errors import ScenarioError
from hrm_planner.robot import (
    N_JOINTS,
    RobotSpec,
    default_robot_spec,
    finite_number,
    robot_from_dict,
)

SHAPES = ('sphere', 'box', 'capsule')
DEFAULT_JOINT_LIMIT_DEG = (-270.0, 270.0)
DEFAULT_MAX_JOINT_SPEED_DEG_S = 2.0
DEFAULT_GOAL_TOLERANCE_M = 0.01
DEFAULT_GOAL_JOINT_TOLERANCE_DEG = 0.5
DEFAULT_SAFETY_THRESHOLD_M = 0.05
DEFAULT_TIME_LIMIT_S = 300.0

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
    'target_object',
)
_REQUIRED_KEYS = ('name', 'q_initial_deg', 'q_target_deg')
_OBSTACLE_COMMON_KEYS = ('shape', 'position_m', 'velocity_m_s', 'rpy_deg')
_OBSTACLE_SHAPE_KEYS = {
    'sphere': ('radius_m',),
    'box': ('size_m',),
    'capsule': ('radius_m', 'length_m'),
}
_FAILURE_KEYS = ('joint', 't_s')
_TARGET_OBJECT_KEYS = ('standoff_m', 'size_m', 'mark_points_m', 'mark_radius_m')

Vec3 = tuple[float, float, float]


@dataclass(frozen=True)
class ObstacleSpec:
    """One obstacle as the format gives it, angles in radians.

    `radius_m` is set for spheres and capsules, `size_m` (full edge lengths) for boxes,
    `length_m` (axis length without the caps, along local z) for capsules; the others are None.
    """

    shape: str
    position_m: Vec3
    velocity_m_s: Vec3 = (0.0, 0.0, 0.0)
    rpy_rad: Vec3 = (0.0, 0.0, 0.0)
    radius_m: float | None = None
    size_m: Vec3 | None = None
    length_m: float | None = None

    def __post_init__(self) -> None:
        if self.shape not in SHAPES:
            raise ScenarioError('shape', f'unknown shape {self.shape!r}; valid shapes: {SHAPES}')
        needed = _OBSTACLE_SHAPE_KEYS[self.shape]
        for key in ('radius_m', 'size_m', 'length_m'):
            present = getattr(self, key) is not None
            if present != (key in needed):
                raise ScenarioError(key, f'a {self.shape} needs exactly {list(needed)}')


@dataclass(frozen=True)
class JointFailure:
    """Extension: joint `joint` (1-based) fails at `t_s` and stays locked at its angle after."""

    joint: int
    t_s: float


@dataclass(frozen=True)
class TargetObjectSpec:
    """Extension: the replaceable module to grab, with its mark points (the VR's target).

    It is placed by the target state: its face is centred on the tool's z axis at q_target,
    `standoff_m` ahead of the tool point, facing the tool. `size_m` is (width along the tool's x,
    height along its y, depth along its z). Each mark point is a disc of `mark_radius_m` on the
    face, at (x, y) from the face centre. The planner does not avoid it (it is what the arm goes
    to grab); only the end camera and the viewer draw it.
    """

    standoff_m: float = 0.4
    size_m: Vec3 = (0.16, 0.16, 0.06)
    mark_points_m: tuple[tuple[float, float], ...] = (
        (-0.05, -0.05),
        (0.05, -0.05),
        (0.05, 0.05),
        (-0.05, 0.05),
    )
    mark_radius_m: float = 0.01

    def __post_init__(self) -> None:
        if not self.standoff_m > 0.0:
            raise ScenarioError('target_object.standoff_m', f'must be > 0, got {self.standoff_m}')
        for i, edge in enumerate(self.size_m):
            if not edge > 0.0:
                raise ScenarioError(f'target_object.size_m[{i}]', f'must be > 0, got {edge}')
        if not self.mark_radius_m > 0.0:
            raise ScenarioError(
                'target_object.mark_radius_m', f'must be > 0, got {self.mark_radius_m}'
            )
        if len(self.mark_points_m) < 4:
            raise ScenarioError(
                'target_object.mark_points_m',
                f'needs at least 4 points (PnP), got {len(self.mark_points_m)}',
            )
        half_w, half_h = self.size_m[0] / 2, self.size_m[1] / 2
        for i, (x, y) in enumerate(self.mark_points_m):
            if abs(x) + self.mark_radius_m > half_w or abs(y) + self.mark_radius_m > half_h:
                raise ScenarioError(
                    f'target_object.mark_points_m[{i}]',
                    f'disc at ({x}, {y}) is not on the {2 * half_w} x {2 * half_h} m face',
                )


@dataclass(frozen=True, eq=False)
class Scenario:
    """A parsed scenario with every default applied; angles in radians, arrays read-only.

    Joint indices in `locked_joints_rad` and `JointFailure.joint` are 1-based as in the paper;
    array rows are 0-based (joint j is row j - 1).
    """

    name: str
    description: str
    robot: RobotSpec
    locked_joints_rad: dict[int, float]
    q_initial_rad: np.ndarray  # (7,)
    q_target_rad: np.ndarray  # (7,)
    joint_limits_rad: np.ndarray  # (7, 2) rows [lo, hi]
    max_joint_speed_rad_s: float
    goal_tolerance_m: float
    goal_joint_tolerance_rad: float
    safety_threshold_m: float
    time_limit_s: float
    obstacles: tuple[ObstacleSpec, ...] = ()
    joint_failures: tuple[JointFailure, ...] = ()
    target_object: TargetObjectSpec = TargetObjectSpec()

    def __post_init__(self) -> None:
        shapes = {
            'q_initial_rad': (N_JOINTS,),
            'q_target_rad': (N_JOINTS,),
            'joint_limits_rad': (N_JOINTS, 2),
        }
        for key, shape in shapes.items():
            array = np.array(getattr(self, key), dtype=float)
            if array.shape != shape:
                raise ScenarioError(key, f'needs shape {shape}, got {array.shape}')
            array.setflags(write=False)
            object.__setattr__(self, key, array)
        object.__setattr__(self, 'locked_joints_rad', dict(sorted(self.locked_joints_rad.items())))
        object.__setattr__(self, 'obstacles', tuple(self.obstacles))
        object.__setattr__(self, 'joint_failures', tuple(self.joint_failures))

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Scenario):
            return NotImplemented
        for f in fields(self):
            mine, theirs = getattr(self, f.name), getattr(other, f.name)
            if isinstance(mine, np.ndarray):
                if not np.array_equal(mine, theirs):
                    return False
            elif mine != theirs:
                return False
        return True

    __hash__ = None  # type: ignore[assignment]  # holds arrays and a dict: not hashable

    @property
    def moving_joints(self) -> tuple[int, ...]:
        """1-based indices of the joints that are not locked."""
        return tuple(j for j in range(1, N_JOINTS + 1) if j not in self.locked_joints_rad)

    @property
    def moving_mask(self) -> np.ndarray:
        """Mask (7,) of the joints that are not locked (a new array each time: the planner
        clears a failed joint's entry in its own)."""
        return np.array([j + 1 not in self.locked_joints_rad for j in range(N_JOINTS)])


def load_scenario(path: str | Path) -> Scenario:
    """Read and parse a scenario YAML file."""
    return scenario_from_yaml(Path(path).read_text(), str(path))


YAML_LOADER_ERRORS = (yaml.YAMLError, ValueError, LookupError, AttributeError, RecursionError)
"""What yaml.safe_load raises on bad text: besides YAMLError, ValueError ('2001-02-30',
'!!int 9.5'), IndexError/KeyError ('!!float' with no value, '!!bool x'), AttributeError
('!!timestamp 93') and RecursionError (a few thousand nested brackets)."""


def scenario_from_yaml(text: str, source: str = '<text>') -> Scenario:
    """Parse scenario YAML text; ScenarioError (field `source`) when it is not valid YAML."""
    try:
        data = yaml.safe_load(text)
    except YAML_LOADER_ERRORS as exc:
        raise ScenarioError(source, f'not valid YAML: {exc}') from exc
    return parse_scenario(data)


def parse_scenario(data: Any) -> Scenario:
    """Parse a scenario mapping (YAML or JSON shaped); ScenarioError names the bad field path."""
    if not isinstance(data, dict):
        raise ScenarioError('<scenario>', f'must be a mapping, got {type(data).__name__}')
    _check_keys(data, _TOP_KEYS, '')
    for key in _REQUIRED_KEYS:
        if key not in data:
            raise ScenarioError(key, 'missing (required)')
    name = data['name']
    if not isinstance(name, str) or not name:
        raise ScenarioError('name', f'must be a non-empty string, got {name!r}')
    description = data.get('description', '')
    if not isinstance(description, str):
        raise ScenarioError('description', f'must be a string, got {description!r}')
    robot = robot_from_dict(data['robot']) if 'robot' in data else default_robot_spec()

    locked = {
        joint: math.radians(_number(value, f'locked_joints_deg.{joint}'))
        for joint, value in _joint_map(data.get('locked_joints_deg', {}), 'locked_joints_deg')
    }
    limits = np.array([DEFAULT_JOINT_LIMIT_DEG] * N_JOINTS, dtype=float)
    for joint, value in _joint_map(data.get('joint_limits_deg', {}), 'joint_limits_deg'):
        field = f'joint_limits_deg.{joint}'
        lo, hi = _numbers(value, field, 2)
        if lo > hi:
            raise ScenarioError(field, f'lower limit {lo} is above upper limit {hi}')
        limits[joint - 1] = (lo, hi)

    obstacles_in = data.get('obstacles', [])
    if not isinstance(obstacles_in, list):
        raise ScenarioError('obstacles', f'must be a list, got {obstacles_in!r}')
    failures_in = data.get('joint_failures', [])
    if not isinstance(failures_in, list):
        raise ScenarioError('joint_failures', f'must be a list, got {failures_in!r}')
    failures = tuple(_parse_failure(f, f'joint_failures[{i}]') for i, f in enumerate(failures_in))
    seen: set[int] = set()
    for i, failure in enumerate(failures):
        if failure.joint in seen:
            raise ScenarioError(f'joint_failures[{i}].joint', f'joint {failure.joint} fails twice')
        seen.add(failure.joint)

    n = N_JOINTS
    return Scenario(
        name=name,
        description=description,
        robot=robot,
        locked_joints_rad=locked,
        q_initial_rad=np.array(_radians(_numbers(data['q_initial_deg'], 'q_initial_deg', n))),
        q_target_rad=np.array(_radians(_numbers(data['q_target_deg'], 'q_target_deg', n))),
        joint_limits_rad=np.array([_radians(row) for row in limits.tolist()]),
        max_joint_speed_rad_s=math.radians(
            _optional_number(
                data, 'max_joint_speed_deg_s', DEFAULT_MAX_JOINT_SPEED_DEG_S, positive=True
            )
        ),
        goal_tolerance_m=_optional_number(data, 'goal_tolerance_m', DEFAULT_GOAL_TOLERANCE_M),
        goal_joint_tolerance_rad=math.radians(
            _optional_number(data, 'goal_joint_tolerance_deg', DEFAULT_GOAL_JOINT_TOLERANCE_DEG)
        ),
        safety_threshold_m=_optional_number(
            data, 'safety_threshold_m', DEFAULT_SAFETY_THRESHOLD_M
        ),
        time_limit_s=_optional_number(data, 'time_limit_s', DEFAULT_TIME_LIMIT_S, positive=True),
        obstacles=tuple(_parse_obstacle(o, f'obstacles[{i}]') for i, o in enumerate(obstacles_in)),
        joint_failures=failures,
        target_object=_parse_target_object(data.get('target_object', {})),
    )


def resolve_scenario(s: Scenario) -> dict[str, Any]:
    """The scenario in the format's own keys and units with every default written out.

    Plain Python types only (YAML/JSON ready); integer joint keys; all 7 joint limits listed.
    """
    return {
        'name': s.name,
        'description': s.description,
        'robot': s.robot.to_dict(),
        'locked_joints_deg': {j: _deg(v) for j, v in s.locked_joints_rad.items()},
        'q_initial_deg': [_deg(v) for v in s.q_initial_rad],
        'q_target_deg': [_deg(v) for v in s.q_target_rad],
        'joint_limits_deg': {
            j + 1: [_deg(lo), _deg(hi)] for j, (lo, hi) in enumerate(s.joint_limits_rad)
        },
        'max_joint_speed_deg_s': _deg(s.max_joint_speed_rad_s),
        'goal_tolerance_m': float(s.goal_tolerance_m),
        'goal_joint_tolerance_deg': _deg(s.goal_joint_tolerance_rad),
        'safety_threshold_m': float(s.safety_threshold_m),
        'time_limit_s': float(s.time_limit_s),
        'obstacles': [_resolve_obstacle(o) for o in s.obstacles],
        'joint_failures': [{'joint': f.joint, 't_s': float(f.t_s)} for f in s.joint_failures],
        'target_object': _resolve_target_object(s.target_object),
    }


def joints_outside_limits(s: Scenario, q_rad: np.ndarray, tolerance_rad: float = 0.0) -> list[int]:
    """1-based joints of `q_rad` outside the scenario's limits (by more than the tolerance)."""
    q = np.asarray(q_rad, dtype=float)
    lo, hi = s.joint_limits_rad[:, 0], s.joint_limits_rad[:, 1]
    bad = ~((q >= lo - tolerance_rad) & (q <= hi + tolerance_rad))  # NaN counts as outside
    return [int(j) + 1 for j in np.flatnonzero(bad)]


def locked_joint_mismatches(
    s: Scenario, q_rad: np.ndarray, tolerance_rad: float = 1e-9
) -> list[int]:
    """1-based locked joints whose angle in `q_rad` differs from the locked value."""
    q = np.asarray(q_rad, dtype=float)
    return [j for j, v in s.locked_joints_rad.items() if not abs(q[j - 1] - v) <= tolerance_rad]


def _check_keys(block: dict[Any, Any], valid: tuple[str, ...], where: str) -> None:
    for key in block:
        if key not in valid:
            raise ScenarioError(f'{where}{key}', f'unknown key; valid keys: {list(valid)}')


def _joint_map(value: Any, field: str) -> list[tuple[int, Any]]:
    """Entries of a joint-indexed mapping with validated 1-based int keys, sorted by joint."""
    if not isinstance(value, dict):
        raise ScenarioError(field, f'must be a mapping joint -> value, got {value!r}')
    entries: dict[int, Any] = {}
    for key, item in value.items():
        joint = _joint_index(key, f'{field}.{key}')
        if joint in entries:
            raise ScenarioError(f'{field}.{key}', f'joint {joint} listed twice')
        entries[joint] = item
    return sorted(entries.items())


def _joint_index(value: Any, field: str) -> int:
    if isinstance(value, str) and value.strip().isascii() and value.strip().isdigit():
        value = int(value)  # str.isdigit() alone also passes '\u00b2', which int() refuses
    if isinstance(value, bool) or not isinstance(value, int):
        raise ScenarioError(field, f'joint index must be an integer, got {value!r}')
    if not 1 <= value <= N_JOINTS:
        raise ScenarioError(field, f'joint index {value} outside 1..{N_JOINTS}')
    return value


def _number(value: Any, field: str) -> float:
    if isinstance(value, str):
        hint = 'YAML 1.1 reads 1e-3 as a string: write 1.0e-3'
        raise ScenarioError(field, f'must be a number, got {value!r} ({hint})')
    return finite_number(value, field)


def _numbers(value: Any, field: str, length: int) -> list[float]:
    if not isinstance(value, (list, tuple)):
        raise ScenarioError(field, f'must be a list of {length} numbers, got {value!r}')
    if len(value) != length:
        raise ScenarioError(field, f'needs {length} values, got {len(value)}')
    return [_number(v, f'{field}[{i}]') for i, v in enumerate(value)]


def _optional_number(
    data: dict[str, Any], key: str, default: float, positive: bool = False
) -> float:
    number = _number(data[key], key) if key in data else default
    if positive and not number > 0.0:
        raise ScenarioError(key, f'must be > 0, got {number}')
    if number < 0.0:
        raise ScenarioError(key, f'must be >= 0, got {number}')
    return number


def _vec3(value: Any, field: str) -> Vec3:
    x, y, z = _numbers(value, field, 3)
    return (x, y, z)


def _non_negative(value: float, field: str) -> float:
    if value < 0.0:
        raise ScenarioError(field, f'must be >= 0, got {value}')
    return value


def _parse_obstacle(block: Any, where: str) -> ObstacleSpec:
    if not isinstance(block, dict):
        raise ScenarioError(where, f'must be a mapping, got {block!r}')
    if 'shape' not in block:
        raise ScenarioError(f'{where}.shape', f'missing (required); valid shapes: {SHAPES}')
    shape = block['shape']
    if shape not in SHAPES:
        raise ScenarioError(f'{where}.shape', f'unknown shape {shape!r}; valid shapes: {SHAPES}')
    shape_keys = _OBSTACLE_SHAPE_KEYS[shape]
    _check_keys(block, _OBSTACLE_COMMON_KEYS + shape_keys, f'{where}.')
    for key in ('position_m', *shape_keys):
        if key not in block:
            raise ScenarioError(f'{where}.{key}', f'missing (required for a {shape})')
    radius = length = size = None
    if 'radius_m' in shape_keys:
        field = f'{where}.radius_m'
        radius = _non_negative(_number(block['radius_m'], field), field)
    if 'length_m' in shape_keys:
        field = f'{where}.length_m'
        length = _non_negative(_number(block['length_m'], field), field)
    if 'size_m' in shape_keys:
        size = _vec3(block['size_m'], f'{where}.size_m')
        for i, edge in enumerate(size):
            _non_negative(edge, f'{where}.size_m[{i}]')
    rpy_deg = _vec3(block.get('rpy_deg', [0.0, 0.0, 0.0]), f'{where}.rpy_deg')
    return ObstacleSpec(
        shape=shape,
        position_m=_vec3(block['position_m'], f'{where}.position_m'),
        velocity_m_s=_vec3(block.get('velocity_m_s', [0.0, 0.0, 0.0]), f'{where}.velocity_m_s'),
        rpy_rad=(math.radians(rpy_deg[0]), math.radians(rpy_deg[1]), math.radians(rpy_deg[2])),
        radius_m=radius,
        size_m=size,
        length_m=length,
    )


def _parse_failure(block: Any, where: str) -> JointFailure:
    if not isinstance(block, dict):
        raise ScenarioError(where, f'must be a mapping with keys {list(_FAILURE_KEYS)}')
    _check_keys(block, _FAILURE_KEYS, f'{where}.')
    for key in _FAILURE_KEYS:
        if key not in block:
            raise ScenarioError(f'{where}.{key}', 'missing (required)')
    t_s = _non_negative(_number(block['t_s'], f'{where}.t_s'), f'{where}.t_s')
    return JointFailure(joint=_joint_index(block['joint'], f'{where}.joint'), t_s=t_s)


def _parse_target_object(block: Any) -> TargetObjectSpec:
    where = 'target_object'
    if not isinstance(block, dict):
        raise ScenarioError(where, f'must be a mapping with keys {list(_TARGET_OBJECT_KEYS)}')
    _check_keys(block, _TARGET_OBJECT_KEYS, f'{where}.')
    default = TargetObjectSpec()
    marks = default.mark_points_m
    if 'mark_points_m' in block:
        value = block['mark_points_m']
        if not isinstance(value, list):
            raise ScenarioError(
                f'{where}.mark_points_m', f'must be a list of [x, y] points, got {value!r}'
            )
        marks = tuple(
            tuple(_numbers(p, f'{where}.mark_points_m[{i}]', 2)) for i, p in enumerate(value)
        )

    def number(key: str) -> float:
        return _number(block[key], f'{where}.{key}') if key in block else getattr(default, key)

    return TargetObjectSpec(  # the ranges are checked by TargetObjectSpec itself
        standoff_m=number('standoff_m'),
        size_m=_vec3(block['size_m'], f'{where}.size_m') if 'size_m' in block else default.size_m,
        mark_points_m=marks,  # type: ignore[arg-type]
        mark_radius_m=number('mark_radius_m'),
    )


def _resolve_target_object(o: TargetObjectSpec) -> dict[str, Any]:
    return {
        'standoff_m': float(o.standoff_m),
        'size_m': [float(v) for v in o.size_m],
        'mark_points_m': [[float(x), float(y)] for x, y in o.mark_points_m],
        'mark_radius_m': float(o.mark_radius_m),
    }


def _resolve_obstacle(o: ObstacleSpec) -> dict[str, Any]:
    out: dict[str, Any] = {'shape': o.shape}
    if o.radius_m is not None:
        out['radius_m'] = float(o.radius_m)
    if o.length_m is not None:
        out['length_m'] = float(o.length_m)
    if o.size_m is not None:
        out['size_m'] = [float(v) for v in o.size_m]
    out['position_m'] = [float(v) for v in o.position_m]
    out['rpy_deg'] = [_deg(v) for v in o.rpy_rad]
    out['velocity_m_s'] = [float(v) for v in o.velocity_m_s]
    return out


def _radians(values_deg: list[float]) -> list[float]:
    return [math.radians(v) for v in values_deg]


def _deg(value_rad: float) -> float:
    """Degrees that `math.radians` maps back to exactly `value_rad`, the shortest to print.

    30 deg is stored as radians(30.0); degrees() of that gives 29.999999999999996, which maps
    back too: among the floats a few ulps around degrees(value_rad) take the shortest repr.
    """
    value_rad = float(value_rad)
    first = math.degrees(value_rad)
    candidates = [first]
    below = above = first
    for _ in range(8):
        below = math.nextafter(below, -math.inf)
        above = math.nextafter(above, math.inf)
        candidates += [below, above]
    exact = [c for c in candidates if math.radians(c) == value_rad]
    return min(exact, key=lambda c: (len(repr(c)), abs(c - first))) if exact else first
