"""Tests of hrm_planner.checker_scenario, the checker's own scenario reader: agreement with the
planner's parse_scenario (the one place both are imported), the conventions worked by hand,
malformed input, the differences it reports and that it imports nothing of the planner."""

from __future__ import annotations

import copy
import json
import math
import subprocess
import sys
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st
from scenarios_dir import SCENARIOS_DIR

from hrm_planner.checker_scenario import (
    DEFAULT_ROBOT,
    ScenarioReadError,
    ScenarioReading,
    load_scenario_file,
    read_scenario,
    rotation_from_rpy,
    scenario_differences,
)
from hrm_planner.obstacles import rotation_from_rpy as planner_rotation_from_rpy
from hrm_planner.scenario import Scenario, parse_scenario, resolve_scenario

SHIPPED = sorted(SCENARIOS_DIR.glob('*.yaml'))
FULL: dict[str, Any] = {
    'name': 'every_key',
    'description': 'all keys given',
    'robot': {
        'dh_modified': [
            {'theta_offset_deg': 10.0 * i, 'd_m': 0.1 * i, 'a_m': 0.05 * i, 'alpha_deg': -30.0 * i}
            for i in range(7)
        ],
        'segment_radius_m': [0.01 * k for k in range(8)],
        'tool_offset_m': [0.01, 0.02, 0.3],
    },
    'locked_joints_deg': {1: 0.0, '6': 12.5},
    'q_initial_deg': [0, -180, -136.93, -74.31, 24.57, 12.5, 90],
    'q_target_deg': [0, -180, -139.92, 40.68, 20.57, 12.5, 90],
    'joint_limits_deg': {3: [-165, -90], '4': [-120, 120]},
    'max_joint_speed_deg_s': 3.5,
    'goal_tolerance_m': 0.02,
    'goal_joint_tolerance_deg': 0.25,
    'safety_threshold_m': 0.07,
    'time_limit_s': 99,
    'obstacles': [
        {'shape': 'sphere', 'radius_m': 0.1, 'position_m': [1.0, 0.0, 0.5]},
        {
            'shape': 'box',
            'size_m': [0.2, 0.3, 0.4],
            'position_m': [0, 1, 0],
            'rpy_deg': [10, 20, 30],
            'velocity_m_s': [0.01, 0, 0],
        },
        {
            'shape': 'capsule',
            'radius_m': 0.05,
            'length_m': 0.4,
            'position_m': [0, 0, 2],
            'rpy_deg': [-40, 75, 170],
        },
    ],
    'joint_failures': [{'joint': 4, 't_s': 20.0}, {'joint': '2', 't_s': 0}],
}


def full() -> dict[str, Any]:
    return copy.deepcopy(FULL)


def assert_agree(reading: ScenarioReading, s: Scenario) -> None:
    """Every field of the checker's reading equals the planner's parse, bit for bit."""
    assert (reading.name, reading.description) == (s.name, s.description)
    for mine, theirs in zip(reading.robot.dh_rows, s.robot.dh_rows, strict=True):
        assert (mine.alpha_rad, mine.a_m, mine.theta_offset_rad, mine.d_m) == (
            theirs.alpha_rad,
            theirs.a_m,
            theirs.theta_offset_rad,
            theirs.d_m,
        )
    assert reading.robot.segment_radius_m == tuple(s.robot.segment_radius_m)
    assert reading.robot.tool_offset_m == tuple(s.robot.tool_offset_m)
    assert reading.locked_joints_rad == s.locked_joints_rad
    assert reading.q_initial_rad == tuple(s.q_initial_rad.tolist())
    assert reading.q_target_rad == tuple(s.q_target_rad.tolist())
    assert [list(row) for row in reading.joint_limits_rad] == s.joint_limits_rad.tolist()
    assert (
        reading.max_joint_speed_rad_s,
        reading.goal_tolerance_m,
        reading.goal_joint_tolerance_rad,
        reading.safety_threshold_m,
        reading.time_limit_s,
    ) == (
        s.max_joint_speed_rad_s,
        s.goal_tolerance_m,
        s.goal_joint_tolerance_rad,
        s.safety_threshold_m,
        s.time_limit_s,
    )
    assert len(reading.obstacles) == len(s.obstacles)
    for mine, theirs in zip(reading.obstacles, s.obstacles, strict=True):
        assert (
            mine.shape,
            mine.position_m,
            mine.velocity_m_s,
            mine.rpy_rad,
            mine.radius_m,
            mine.size_m,
            mine.length_m,
        ) == (
            theirs.shape,
            theirs.position_m,
            theirs.velocity_m_s,
            theirs.rpy_rad,
            theirs.radius_m,
            theirs.size_m,
            theirs.length_m,
        )
        np.testing.assert_allclose(
            mine.rotation, planner_rotation_from_rpy(*theirs.rpy_rad), rtol=0.0, atol=1e-15
        )
    assert [(f.joint, f.t_s) for f in reading.joint_failures] == [
        (f.joint, f.t_s) for f in s.joint_failures
    ]


@pytest.mark.parametrize('path', SHIPPED, ids=[p.stem for p in SHIPPED])
def test_reader_agrees_with_the_planner_on_the_shipped_scenarios(path: Path) -> None:
    """Each shipped scenario, as written and as resolved through JSON, reads as the planner's
    parse_scenario does; the resolved form has no difference from the original."""
    data = yaml.safe_load(path.read_text())
    s = parse_scenario(data)
    original = read_scenario(data)
    assert_agree(original, s)
    resolved = read_scenario(json.loads(json.dumps(resolve_scenario(s))))
    assert_agree(resolved, s)
    assert scenario_differences(original, resolved) == []
    assert load_scenario_file(path) == original


def test_reader_agrees_on_a_scenario_with_every_key() -> None:
    """A robot block, string joint keys, every optional key and the extension read alike."""
    assert_agree(read_scenario(full()), parse_scenario(full()))


angle = st.floats(-270, 270, allow_nan=False)
finite = st.floats(-1e3, 1e3, allow_nan=False)
vec3 = st.lists(finite, min_size=3, max_size=3)


@st.composite
def obstacle_blocks(draw: st.DrawFn) -> dict[str, Any]:
    shape = draw(st.sampled_from(['sphere', 'box', 'capsule']))
    size = st.floats(0.0, 10.0, allow_nan=False)
    out: dict[str, Any] = {
        'shape': shape,
        'position_m': draw(vec3),
        'rpy_deg': draw(st.lists(angle, min_size=3, max_size=3)),
        'velocity_m_s': draw(vec3),
    }
    if shape != 'box':
        out['radius_m'] = draw(size)
    if shape == 'capsule':
        out['length_m'] = draw(size)
    if shape == 'box':
        out['size_m'] = draw(st.lists(size, min_size=3, max_size=3))
    return out


@settings(max_examples=60, deadline=None, derandomize=True)
@given(
    st.lists(obstacle_blocks(), max_size=3),
    st.dictionaries(st.integers(1, 7), st.lists(angle, min_size=2, max_size=2).map(sorted)),
    st.dictionaries(st.integers(1, 7), angle),
    st.lists(angle, min_size=7, max_size=7),
)
def test_reader_agrees_on_random_scenarios(
    obstacles: list[dict[str, Any]],
    limits: dict[int, list[float]],
    locked: dict[int, float],
    q_deg: list[float],
) -> None:
    """Random obstacles, limits, locked joints and angles read as the planner reads them."""
    data = {
        'name': 'random',
        'q_initial_deg': q_deg,
        'q_target_deg': q_deg[::-1],
        'obstacles': obstacles,
        'joint_limits_deg': limits,
        'locked_joints_deg': locked,
    }
    assert_agree(read_scenario(data), parse_scenario(data))


def test_default_robot_copy_matches_the_planner_data() -> None:
    """The checker's own copy of the default arm holds the numbers of default_robot.yaml."""
    text = resources.files('hrm_planner').joinpath('data/default_robot.yaml').read_text()
    assert yaml.safe_load(text)['robot'] == DEFAULT_ROBOT


def test_units_indices_and_defaults_by_hand() -> None:
    """Degrees become radians, joint 3 is row 2, unlisted joints get [-270, 270] deg, and the
    scalar defaults of the format apply."""
    reading = read_scenario(
        {
            'name': 'n',
            'q_initial_deg': [90, 0, 0, 0, 0, 0, 0],
            'q_target_deg': [0] * 7,
            'joint_limits_deg': {'3': [-10, 20]},
            'locked_joints_deg': {7: 45},
        }
    )
    assert reading.q_initial_rad[0] == math.pi / 2
    assert reading.joint_limits_rad[2] == (math.radians(-10), math.radians(20))
    assert reading.joint_limits_rad[0] == (math.radians(-270), math.radians(270))
    assert reading.locked_joints_rad == {7: math.pi / 4}
    assert reading.max_joint_speed_rad_s == math.radians(2.0)
    assert (reading.goal_tolerance_m, reading.safety_threshold_m, reading.time_limit_s) == (
        0.01,
        0.05,
        300.0,
    )
    assert reading.goal_joint_tolerance_rad == math.radians(0.5)
    assert reading.robot.dh_rows[1].theta_offset_rad == math.pi / 2
    assert reading.robot.dh_rows[3].a_m == 1.0 and reading.robot.tool_offset_m == (0.0, 0.0, 0.15)
    assert reading.obstacles == () and reading.joint_failures == ()


def test_rpy_is_fixed_axis_xyz_by_hand() -> None:
    """R = Rz(yaw) Ry(pitch) Rx(roll): yaw 90 takes x to y, roll 90 takes y to z, and with
    roll 90 then yaw 90 (about the fixed axes) y goes to z and z to x."""
    h = math.pi / 2
    np.testing.assert_allclose(rotation_from_rpy(0, 0, h) @ [1, 0, 0], [0, 1, 0], atol=1e-15)
    np.testing.assert_allclose(rotation_from_rpy(h, 0, 0) @ [0, 1, 0], [0, 0, 1], atol=1e-15)
    both = rotation_from_rpy(h, 0, h)
    np.testing.assert_allclose(both @ [0, 1, 0], [0, 0, 1], atol=1e-15)
    np.testing.assert_allclose(both @ [0, 0, 1], [1, 0, 0], atol=1e-15)
    capsule = read_scenario(
        {
            **full(),
            'obstacles': [
                {
                    'shape': 'capsule',
                    'radius_m': 0.1,
                    'length_m': 0.5,
                    'position_m': [0, 0, 0],
                    'rpy_deg': [0, 90, 0],
                }
            ],
        }
    ).obstacles[0]
    np.testing.assert_allclose(capsule.rotation[:, 2], [1, 0, 0], atol=1e-15)  # axis along x
    assert capsule.bounding_radius_m == pytest.approx(0.35)


def _set(path: tuple[Any, ...], value: Any) -> dict[str, Any]:
    data = full()
    node = data
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = value
    return data


@pytest.mark.parametrize(
    ('path', 'value', 'key'),
    [
        (('q_initial_deg',), [0] * 6, 'q_initial_deg'),
        (('q_target_deg', 2), 'x', 'q_target_deg[2]'),
        (('goal_tolerance_m',), '1e-3', 'goal_tolerance_m'),
        (('goal_tolerance_m',), -0.1, 'goal_tolerance_m'),
        (('time_limit_s',), 0, 'time_limit_s'),
        (('max_joint_speed_deg_s',), math.inf, 'max_joint_speed_deg_s'),
        (('joint_limits_deg', 5), [10, -10], 'joint_limits_deg.5'),
        (('joint_limits_deg', 8), [-10, 10], 'joint_limits_deg.8'),
        (('locked_joints_deg', 'two'), 0.0, 'locked_joints_deg.two'),
        (('locked_joints_deg', 2.0), 0.0, 'locked_joints_deg.2.0'),
        (('obstacles', 1, 'shape'), 'cone', 'obstacles[1].shape'),
        (('obstacles', 1, 'radius_m'), 0.1, 'obstacles[1].radius_m'),
        (('obstacles', 2, 'length_m'), -1.0, 'obstacles[2].length_m'),
        (('obstacles', 1, 'rpy_deg'), [1, 2], 'obstacles[1].rpy_deg'),
        (('obstacles', 0, 'velocity_m_s'), [0, 0, None], 'obstacles[0].velocity_m_s[2]'),
        (('joint_failures', 1, 'joint'), 4, 'joint_failures[1].joint'),
        (('joint_failures', 0, 't_s'), -1.0, 'joint_failures[0].t_s'),
        (('robot', 'dh_modified'), [], 'robot.dh_modified'),
        (('robot', 'dh_modified', 3, 'a'), 1.0, 'robot.dh_modified[3].a'),
        (('robot', 'segment_radius_m', 7), -0.01, 'robot.segment_radius_m[7]'),
        (('robot', 'tool_offset_m'), [0, 0], 'robot.tool_offset_m'),
        (('units',), 'mm', 'units'),
    ],
)
def test_malformed_input_names_the_key(path: tuple[Any, ...], value: Any, key: str) -> None:
    """Each malformed field raises a ScenarioReadError (a ValueError) whose key is its path."""
    with pytest.raises(ValueError, match='scenario key') as info:
        read_scenario(_set(path, value))
    assert isinstance(info.value, ScenarioReadError) and info.value.key == key


def test_missing_required_and_not_a_mapping() -> None:
    """A missing q_target_deg and a list instead of a mapping are named."""
    data = full()
    del data['q_target_deg']
    with pytest.raises(ScenarioReadError, match='q_target_deg'):
        read_scenario(data)
    with pytest.raises(ScenarioReadError, match='mapping'):
        read_scenario([1, 2])


@pytest.mark.parametrize(
    ('path', 'value', 'key'),
    [
        (
            ('obstacles', 1, 'rpy_deg'),
            [math.radians(v) for v in (10, 20, 30)],
            'obstacles[1].rpy_deg',
        ),
        (('obstacles', 1, 'rpy_deg'), [30, 20, 10], 'obstacles[1].rpy_deg'),
        (('obstacles', 0, 'position_m'), [1000.0, 0.0, 500.0], 'obstacles[0].position_m'),
        (('obstacles', 2, 'length_m'), 0.5, 'obstacles[2].length_m'),
        (('joint_limits_deg', 3), [-270, 270], 'joint_limits_deg.3'),
        (('goal_tolerance_m',), 10.0, 'goal_tolerance_m'),
        (('max_joint_speed_deg_s',), math.radians(3.5), 'max_joint_speed_deg_s'),
        (('robot', 'dh_modified', 4, 'a_m'), 0.25, 'robot.dh_modified[4] (a, d)'),
        (('locked_joints_deg', '6'), 12.0, 'locked_joints_deg.6'),
        (('joint_failures', 0, 't_s'), 21.0, 'joint_failures'),
        (('name',), 'other', 'name'),
    ],
)
def test_differences_name_the_key(path: tuple[Any, ...], value: Any, key: str) -> None:
    """A units, convention or value slip in one key is one difference line naming that key."""
    lines = scenario_differences(read_scenario(full()), read_scenario(_set(path, value)))
    assert len(lines) == 1 and lines[0].startswith(f'{key}:'), lines


def test_equivalent_orientations_and_sphere_rpy_are_no_difference() -> None:
    """rpy (180, 0, 0) and (0, 180, 180) are one orientation; a sphere's rpy does not matter."""
    a = _set(('obstacles', 1, 'rpy_deg'), [180, 0, 0])
    b = _set(('obstacles', 1, 'rpy_deg'), [0, 180, 180])
    b['obstacles'][0]['rpy_deg'] = [5, 6, 7]
    assert scenario_differences(read_scenario(a), read_scenario(b)) == []


def test_reader_imports_nothing_of_the_planner() -> None:
    """Importing the reader loads no other hrm_planner module, no coal, Pinocchio or rclpy."""
    code = (
        'import sys, hrm_planner.checker_scenario; '
        'own = {m for m in sys.modules if m.startswith("hrm_planner.")}; '
        'assert own == {"hrm_planner.checker_scenario"}, own; '
        'bad = {"coal", "pinocchio", "rclpy"} & set(sys.modules); assert not bad, bad'
    )
    subprocess.run([sys.executable, '-c', code], check=True)
