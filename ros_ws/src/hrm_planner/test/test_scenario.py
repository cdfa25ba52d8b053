"""Tests of hrm_planner.scenario: strict parsing, defaults, the resolve round trip, predicates."""

from __future__ import annotations

import copy
import json
import math
import subprocess
import sys
from typing import Any

import numpy as np
import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

from hrm_planner.errors import PlannerError, ScenarioError
from hrm_planner.robot import default_robot_spec
from hrm_planner.scenario import (
    DEFAULT_GOAL_JOINT_TOLERANCE_DEG,
    DEFAULT_JOINT_LIMIT_DEG,
    DEFAULT_MAX_JOINT_SPEED_DEG_S,
    JointFailure,
    ObstacleSpec,
    Scenario,
    joints_outside_limits,
    load_scenario,
    locked_joint_mismatches,
    parse_scenario,
    resolve_scenario,
    scenario_from_yaml,
)

PAPER: dict[str, Any] = {
    'name': 'paper_fig4_planar',
    'description': 'air-bearing task',
    'locked_joints_deg': {1: 0.0, 2: -180.0, 6: 0.0, 7: 90.0},
    'q_initial_deg': [0, -180, -136.93, -74.31, 24.57, 0, 90],
    'q_target_deg': [0, -180, -139.92, 40.68, 20.57, 0, 90],
    'joint_limits_deg': {3: [-165, -90], 4: [-120, 120], 5: [20, 165]},
    'max_joint_speed_deg_s': 2.0,
    'goal_tolerance_m': 0.010,
    'obstacles': [
        {'shape': 'sphere', 'radius_m': 0.10, 'position_m': [1.0, 0.0, 0.5]},
        {
            'shape': 'box',
            'size_m': [0.2, 0.3, 0.4],
            'position_m': [0, 1, 0],
            'rpy_deg': [10, 20, 30],
            'velocity_m_s': [0.01, 0, 0],
        },
        {'shape': 'capsule', 'radius_m': 0.05, 'length_m': 0.4, 'position_m': [0, 0, 2]},
    ],
    'joint_failures': [{'joint': 4, 't_s': 20.0}],
}


def paper() -> dict[str, Any]:
    return copy.deepcopy(PAPER)


def test_parse_converts_units_and_keeps_values() -> None:
    """Every given value lands in its field, degrees converted with math.radians."""
    s = parse_scenario(paper())
    assert s.name == 'paper_fig4_planar' and s.description == 'air-bearing task'
    assert s.q_initial_rad.tolist() == [math.radians(v) for v in PAPER['q_initial_deg']]
    assert s.q_target_rad.tolist() == [math.radians(v) for v in PAPER['q_target_deg']]
    assert s.locked_joints_rad == {1: 0.0, 2: math.radians(-180.0), 6: 0.0, 7: math.radians(90.0)}
    assert s.joint_limits_rad[2].tolist() == [math.radians(-165), math.radians(-90)]
    assert s.joint_limits_rad[0].tolist() == [math.radians(-270), math.radians(270)]
    assert s.max_joint_speed_rad_s == math.radians(2.0)
    assert s.goal_tolerance_m == 0.010
    assert s.obstacles[0] == ObstacleSpec('sphere', (1.0, 0.0, 0.5), radius_m=0.10)
    assert s.obstacles[1].rpy_rad == (math.radians(10), math.radians(20), math.radians(30))
    assert s.obstacles[1].velocity_m_s == (0.01, 0.0, 0.0)
    assert s.obstacles[2] == ObstacleSpec('capsule', (0.0, 0.0, 2.0), radius_m=0.05, length_m=0.4)
    assert s.joint_failures == (JointFailure(4, 20.0),)
    assert s.moving_joints == (3, 4, 5)


def test_defaults_of_a_minimal_scenario() -> None:
    """Only the required keys given: every documented default is applied."""
    s = parse_scenario({'name': 'm', 'q_initial_deg': [0] * 7, 'q_target_deg': [1] * 7})
    assert s.description == '' and s.locked_joints_rad == {} and s.obstacles == ()
    assert s.robot == default_robot_spec()
    assert np.array_equal(s.joint_limits_rad, np.radians([DEFAULT_JOINT_LIMIT_DEG] * 7))
    assert s.max_joint_speed_rad_s == math.radians(DEFAULT_MAX_JOINT_SPEED_DEG_S)
    assert s.goal_tolerance_m == 0.01 and s.safety_threshold_m == 0.05
    assert s.goal_joint_tolerance_rad == math.radians(DEFAULT_GOAL_JOINT_TOLERANCE_DEG)
    assert s.time_limit_s == 300.0 and s.joint_failures == ()
    assert s.moving_joints == (1, 2, 3, 4, 5, 6, 7)


def test_arrays_are_read_only_copies() -> None:
    """The scenario's arrays cannot be written and do not alias the caller's data."""
    s = parse_scenario(paper())
    for array in (s.q_initial_rad, s.q_target_rad, s.joint_limits_rad):
        with pytest.raises(ValueError):
            array[0] = 1.0
    q = np.zeros(7)
    direct = Scenario(
        'd', '', default_robot_spec(), {}, q, q, np.zeros((7, 2)), 1.0, 0.01, 0.01, 0.05, 10.0
    )
    q[0] = 5.0
    assert direct.q_initial_rad[0] == 0.0


def _mutated(path: tuple[Any, ...], value: Any, delete: bool = False) -> dict[str, Any]:
    data = paper()
    target = data
    for key in path[:-1]:
        target = target[key]
    if delete:
        del target[path[-1]]
    else:
        target[path[-1]] = value
    return data


BAD_CASES = [
    (('colour',), 'red', False, 'colour'),
    (('name',), None, True, 'name'),
    (('q_initial_deg',), None, True, 'q_initial_deg'),
    (('q_target_deg',), None, True, 'q_target_deg'),
    (('name',), '', False, 'name'),
    (('name',), 3, False, 'name'),
    (('description',), 5, False, 'description'),
    (('q_initial_deg',), [0] * 6, False, 'q_initial_deg'),
    (('q_initial_deg', 2), float('nan'), False, 'q_initial_deg[2]'),
    (('q_target_deg', 6), float('inf'), False, 'q_target_deg[6]'),
    (('q_target_deg', 0), '1e-3', False, 'q_target_deg[0]'),
    (('q_target_deg', 0), True, False, 'q_target_deg[0]'),
    (('q_initial_deg', 2), 10**400, False, 'q_initial_deg[2]'),
    (('time_limit_s',), -(10**400), False, 'time_limit_s'),
    (('q_target_deg',), 'abc', False, 'q_target_deg'),
    (('locked_joints_deg', 8), 0.0, False, 'locked_joints_deg.8'),
    (('locked_joints_deg', 0), 0.0, False, 'locked_joints_deg.0'),
    (('locked_joints_deg', 'x'), 0.0, False, 'locked_joints_deg.x'),
    (('locked_joints_deg', 1), None, False, 'locked_joints_deg.1'),
    (('locked_joints_deg',), [0.0], False, 'locked_joints_deg'),
    (('joint_limits_deg', 4), [10, -10], False, 'joint_limits_deg.4'),
    (('joint_limits_deg', 4), [10], False, 'joint_limits_deg.4'),
    (('joint_limits_deg', 4, 1), float('nan'), False, 'joint_limits_deg.4[1]'),
    (('max_joint_speed_deg_s',), -1.0, False, 'max_joint_speed_deg_s'),
    (('max_joint_speed_deg_s',), 0.0, False, 'max_joint_speed_deg_s'),
    (('goal_tolerance_m',), -0.1, False, 'goal_tolerance_m'),
    (('goal_joint_tolerance_deg',), -0.1, False, 'goal_joint_tolerance_deg'),
    (('safety_threshold_m',), -0.01, False, 'safety_threshold_m'),
    (('time_limit_s',), 0, False, 'time_limit_s'),
    (('time_limit_s',), float('inf'), False, 'time_limit_s'),
    (('obstacles',), {}, False, 'obstacles'),
    (('obstacles', 0), 'ball', False, 'obstacles[0]'),
    (('obstacles', 0, 'shape'), 'cone', False, 'obstacles[0].shape'),
    (('obstacles', 0, 'shape'), None, True, 'obstacles[0].shape'),
    (('obstacles', 0, 'radius_m'), -0.1, False, 'obstacles[0].radius_m'),
    (('obstacles', 0, 'radius_m'), None, True, 'obstacles[0].radius_m'),
    (('obstacles', 0, 'size_m'), [1, 1, 1], False, 'obstacles[0].size_m'),
    (('obstacles', 0, 'position_m'), None, True, 'obstacles[0].position_m'),
    (('obstacles', 0, 'position_m'), [1, 2], False, 'obstacles[0].position_m'),
    (('obstacles', 1, 'size_m', 2), -0.4, False, 'obstacles[1].size_m[2]'),
    (('obstacles', 1, 'rpy_deg', 0), float('nan'), False, 'obstacles[1].rpy_deg[0]'),
    (('obstacles', 1, 'velocity_m_s'), [0, 0], False, 'obstacles[1].velocity_m_s'),
    (('obstacles', 1, 'radius_m'), 0.1, False, 'obstacles[1].radius_m'),
    (('obstacles', 2, 'length_m'), -1.0, False, 'obstacles[2].length_m'),
    (('obstacles', 2, 'length_m'), None, True, 'obstacles[2].length_m'),
    (('obstacles', 2, 'mass_kg'), 1.0, False, 'obstacles[2].mass_kg'),
    (('joint_failures',), {'joint': 4}, False, 'joint_failures'),
    (('joint_failures', 0, 'joint'), 9, False, 'joint_failures[0].joint'),
    (('joint_failures', 0, 'joint'), 2.0, False, 'joint_failures[0].joint'),
    (('joint_failures', 0, 't_s'), -1.0, False, 'joint_failures[0].t_s'),
    (('joint_failures', 0, 't_s'), None, True, 'joint_failures[0].t_s'),
    (('joint_failures', 0, 'when'), 1.0, False, 'joint_failures[0].when'),
    (('robot',), {'dh_modified': []}, False, 'robot.segment_radius_m'),
]


@pytest.mark.parametrize(('path', 'value', 'delete', 'field'), BAD_CASES)
def test_malformed_input_names_the_field(
    path: tuple[Any, ...], value: Any, delete: bool, field: str
) -> None:
    """Each kind of malformed input raises ScenarioError naming the exact field path."""
    with pytest.raises(ScenarioError) as caught:
        parse_scenario(_mutated(path, value, delete))
    assert caught.value.field == field
    assert isinstance(caught.value, PlannerError)
    assert str(caught.value).startswith(field + ':')


ROBOT_CASES = [
    (lambda robot: robot['dh_modified'][2].pop('d_m'), 'robot.dh_modified[2].d_m', 'required'),
    (
        lambda robot: robot['dh_modified'][0].update(mass_kg=1.0),
        'robot.dh_modified[0].mass_kg',
        "valid keys: ['theta_offset_deg'",
    ),
    (
        lambda robot: robot['dh_modified'][5].update(a_m=10**400),
        'robot.dh_modified[5].a_m',
        'must be finite',
    ),
    (
        lambda robot: robot['segment_radius_m'].__setitem__(3, -0.01),
        'robot.segment_radius_m[3]',
        '>= 0',
    ),
    (lambda robot: robot.pop('tool_offset_m'), 'robot.tool_offset_m', 'required'),
]


@pytest.mark.parametrize(('change', 'field', 'rule'), ROBOT_CASES)
def test_malformed_robot_block_names_the_field_and_the_rule(change, field: str, rule: str) -> None:
    """A bad robot block raises ScenarioError naming the exact key (row key, radius index) and
    the rule it breaks."""
    data = paper()
    data['robot'] = default_robot_spec().to_dict()
    change(data['robot'])
    with pytest.raises(ScenarioError) as caught:
        parse_scenario(data)
    assert caught.value.field == field
    assert rule in caught.value.problem


@pytest.mark.parametrize(
    'text',
    [
        'description: 2001-02-30\n',
        'name: !!int 9.5\n',
        'name: !!float\n',
        'name: !!bool x\n',
        'name: !!timestamp 93\n',
        '[' * 5000,
    ],
)
def test_text_the_yaml_loader_fails_on_is_a_scenario_error(text: str) -> None:
    """YAML text on which PyYAML's safe loader raises ValueError, IndexError, KeyError,
    AttributeError or RecursionError instead of a YAMLError is a ScenarioError naming the
    source (found by fuzzing: the notebook session let these escape)."""
    with pytest.raises(ScenarioError) as caught:
        scenario_from_yaml(text, 'task.yaml')
    assert caught.value.field == 'task.yaml' and 'not valid YAML' in caught.value.problem


@pytest.mark.parametrize('key', ['\u00b2', '\u0663'])
def test_joint_key_of_non_ascii_digits_rejected(key: str) -> None:
    """A joint key of digits that are not ASCII ('²' passes str.isdigit() and int() refuses it,
    '٣' int() reads as 3) raises ScenarioError naming it (found by fuzzing: ValueError)."""
    data = paper()
    data['locked_joints_deg'] = {key: 0.0}
    with pytest.raises(ScenarioError) as caught:
        parse_scenario(data)
    assert caught.value.field == f'locked_joints_deg.{key}'


def test_robot_block_with_keys_of_mixed_types_rejected() -> None:
    """An unknown int key beside the str keys of a robot block raises ScenarioError naming it
    (found by fuzzing: sorting the unknown keys raised TypeError)."""
    data = paper()
    data['robot'] = {**default_robot_spec().to_dict(), 3: 'x', 'mass': 1.0}
    with pytest.raises(ScenarioError) as caught:
        parse_scenario(data)
    assert caught.value.field == 'robot.3'


def test_joint_failing_twice_rejected() -> None:
    """Two failures of one joint are rejected, naming the second."""
    data = paper()
    data['joint_failures'].append({'joint': 4, 't_s': 1.0})
    with pytest.raises(ScenarioError) as caught:
        parse_scenario(data)
    assert caught.value.field == 'joint_failures[1].joint'


def test_unknown_key_lists_the_valid_keys() -> None:
    """An unknown key's message lists the valid keys (top level and obstacle level)."""
    with pytest.raises(ScenarioError, match=r"valid keys: \['name', 'description'"):
        parse_scenario(_mutated(('goal_tolerance',), 0.01))
    with pytest.raises(
        ScenarioError,
        match=r"valid keys: \['shape', 'position_m', 'velocity_m_s',"
        r" 'rpy_deg', 'radius_m'\]",
    ):
        parse_scenario(_mutated(('obstacles', 0, 'length_m'), 0.3))


def test_yaml_string_number_gets_a_hint() -> None:
    """PyYAML reads 1e-3 as a string; the error says how to write it."""
    with pytest.raises(ScenarioError, match=r'write 1\.0e-3'):
        parse_scenario(_mutated(('goal_tolerance_m',), '1e-3'))


def test_not_a_mapping() -> None:
    """A scenario that is not a mapping is rejected."""
    with pytest.raises(ScenarioError):
        parse_scenario([1, 2])


def test_semantic_problems_are_not_parse_errors() -> None:
    """Start outside its limits and locked joints disagreeing with q_initial still parse."""
    data = paper()
    data['q_initial_deg'][2] = -170.0
    data['locked_joints_deg'][1] = 5.0
    s = parse_scenario(data)
    assert joints_outside_limits(s, s.q_initial_rad) == [3]
    assert locked_joint_mismatches(s, s.q_initial_rad) == [1]
    assert joints_outside_limits(s, s.q_target_rad) == []
    assert locked_joint_mismatches(s, s.q_target_rad) == [1]


def test_limit_predicate_tolerance_and_nan() -> None:
    """joints_outside_limits honours the tolerance and counts NaN as outside."""
    s = parse_scenario(paper())
    q = np.array(s.q_target_rad)
    q[3] = s.joint_limits_rad[3, 1] + 1e-10
    assert joints_outside_limits(s, q) == [4]
    assert joints_outside_limits(s, q, tolerance_rad=1e-9) == []
    q[6] = math.nan
    assert joints_outside_limits(s, q, tolerance_rad=1e-9) == [7]


def test_json_string_joint_keys_accepted() -> None:
    """Joint keys turned into strings by JSON parse to the same scenario."""
    s = parse_scenario(paper())
    assert parse_scenario(json.loads(json.dumps(resolve_scenario(s)))) == s


def test_resolved_has_every_key_and_all_limits() -> None:
    """resolve_scenario writes every key, the robot block and all seven joint limits."""
    resolved = resolve_scenario(
        parse_scenario({'name': 'm', 'q_initial_deg': [0] * 7, 'q_target_deg': [0] * 7})
    )
    assert list(resolved) == [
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
    ]
    assert resolved['robot'] == default_robot_spec().to_dict()
    assert resolved['joint_limits_deg'] == {j: [-270.0, 270.0] for j in range(1, 8)}
    assert resolved['max_joint_speed_deg_s'] == 2.0
    assert resolved['goal_joint_tolerance_deg'] == 0.5


def test_resolved_degrees_are_the_written_ones() -> None:
    """Angles come back as written (30, not 29.999999999999996)."""
    resolved = resolve_scenario(parse_scenario(paper()))
    assert resolved['obstacles'][1]['rpy_deg'] == [10.0, 20.0, 30.0]
    assert resolved['q_initial_deg'] == [0.0, -180.0, -136.93, -74.31, 24.57, 0.0, 90.0]


def test_load_scenario_reads_yaml(tmp_path) -> None:
    """load_scenario parses a YAML file; broken YAML is a ScenarioError naming the file."""
    path = tmp_path / 's.yaml'
    path.write_text(yaml.safe_dump(paper()))
    assert load_scenario(path) == parse_scenario(paper())
    path.write_text('name: [unclosed')
    with pytest.raises(ScenarioError) as caught:
        load_scenario(path)
    assert caught.value.field == str(path)


def test_equality_compares_arrays() -> None:
    """Scenarios differing in one array entry are unequal."""
    other = paper()
    other['q_target_deg'][4] = 20.5700001
    assert parse_scenario(other) != parse_scenario(paper())


finite = st.floats(-1e3, 1e3, allow_nan=False)
angle = st.floats(-270, 270, allow_nan=False)
positive = st.floats(1e-6, 1e3, allow_nan=False)
non_negative = st.floats(0.0, 1e3, allow_nan=False)
vec3 = st.lists(finite, min_size=3, max_size=3)


@st.composite
def obstacles(draw: st.DrawFn) -> dict[str, Any]:
    shape = draw(st.sampled_from(['sphere', 'box', 'capsule']))
    out: dict[str, Any] = {'shape': shape, 'position_m': draw(vec3)}
    if shape in ('sphere', 'capsule'):
        out['radius_m'] = draw(non_negative)
    if shape == 'capsule':
        out['length_m'] = draw(non_negative)
    if shape == 'box':
        out['size_m'] = draw(st.lists(non_negative, min_size=3, max_size=3))
    if draw(st.booleans()):
        out['rpy_deg'] = draw(st.lists(angle, min_size=3, max_size=3))
    if draw(st.booleans()):
        out['velocity_m_s'] = draw(vec3)
    return out


@st.composite
def robots(draw: st.DrawFn) -> dict[str, Any]:
    whole_deg = st.integers(-180, 180).map(float)  # RobotSpec.to_dict rounds degrees to 1e-9
    return {
        'dh_modified': [
            {
                'theta_offset_deg': draw(whole_deg),
                'd_m': draw(finite),
                'a_m': draw(finite),
                'alpha_deg': draw(whole_deg),
            }
            for _ in range(7)
        ],
        'segment_radius_m': draw(st.lists(non_negative, min_size=8, max_size=8)),
        'tool_offset_m': draw(vec3),
    }


@st.composite
def scenarios(draw: st.DrawFn) -> dict[str, Any]:
    joints = st.integers(1, 7)
    data: dict[str, Any] = {
        'name': draw(st.text(min_size=1, max_size=8)),
        'q_initial_deg': draw(st.lists(angle, min_size=7, max_size=7)),
        'q_target_deg': draw(st.lists(angle, min_size=7, max_size=7)),
    }
    optional = {
        'description': st.text(max_size=8),
        'robot': robots(),
        'locked_joints_deg': st.dictionaries(joints, angle, max_size=7),
        'joint_limits_deg': st.dictionaries(
            joints, st.lists(angle, min_size=2, max_size=2).map(sorted), max_size=7
        ),
        'max_joint_speed_deg_s': positive,
        'goal_tolerance_m': non_negative,
        'goal_joint_tolerance_deg': non_negative,
        'safety_threshold_m': non_negative,
        'time_limit_s': positive,
        'obstacles': st.lists(obstacles(), max_size=4),
        'joint_failures': st.dictionaries(joints, non_negative, max_size=3).map(
            lambda d: [{'joint': j, 't_s': t} for j, t in d.items()]
        ),
    }
    for key, strategy in optional.items():
        if draw(st.booleans()):
            data[key] = draw(strategy)
    return data


@settings(max_examples=150, deadline=None, derandomize=True)
@given(scenarios())
def test_resolve_round_trip(data: dict[str, Any]) -> None:
    """parse(resolve(s)) == s exactly, also through YAML and JSON text."""
    s = parse_scenario(data)
    resolved = resolve_scenario(s)
    assert parse_scenario(resolved) == s
    assert parse_scenario(yaml.safe_load(yaml.safe_dump(resolved))) == s
    assert parse_scenario(json.loads(json.dumps(resolved))) == s
    assert resolve_scenario(parse_scenario(resolved)) == resolved


def test_core_modules_do_not_import_rclpy() -> None:
    """The geometry modules of this package load without rclpy."""
    code = (
        'import sys, hrm_planner.scenario, hrm_planner.obstacles, '
        'hrm_planner.distance_index, hrm_planner.trajectory_check, '
        'hrm_planner.trajectory_csv, hrm_planner.plotting, hrm_planner.geometry_errors; '
        'assert "rclpy" not in sys.modules'
    )
    subprocess.run([sys.executable, '-c', code], check=True)


def test_target_object_defaults_round_trip_and_bad_values_name_their_field() -> None:
    s = parse_scenario(PAPER)
    assert s.target_object.standoff_m == 0.4
    assert len(s.target_object.mark_points_m) == 4
    custom = {
        **PAPER,
        'target_object': {
            'standoff_m': 0.3,
            'size_m': [0.2, 0.1, 0.04],
            'mark_points_m': [
                [-0.05, -0.03],
                [0.05, -0.03],
                [0.05, 0.03],
                [-0.05, 0.03],
                [0.0, 0.0],
            ],
            'mark_radius_m': 0.01,
        },
    }
    parsed = parse_scenario(custom)
    assert parse_scenario(resolve_scenario(parsed)) == parsed
    assert parsed.target_object.mark_points_m[4] == (0.0, 0.0)
    bad = [
        ({'standoff_m': 0.0}, 'target_object.standoff_m'),
        ({'size_m': [0.1, -0.1, 0.1]}, 'target_object.size_m[1]'),
        ({'mark_points_m': [[0, 0]] * 3}, 'target_object.mark_points_m'),
        ({'mark_points_m': [[0.08, 0]] * 4}, 'target_object.mark_points_m[0]'),
        ({'mark_radius_m': float('nan')}, 'target_object.mark_radius_m'),
        ({'colour': 'red'}, 'target_object.colour'),
    ]
    for block, field in bad:
        with pytest.raises(ScenarioError) as caught:
            parse_scenario({**PAPER, 'target_object': block})
        assert caught.value.field == field, (block, str(caught.value))
