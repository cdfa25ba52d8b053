"""Tests of hrm_bringup.graph: the rig's node list and the command lines that start it."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import pytest

from hrm_bringup.graph import PAPER_INITIAL_DEG, GraphOptions, graph_children, node_names
from hrm_bringup.process_group import BringupError

EXPECTED = [
    '/sim_clock',
    *(f'/joint_controller_{i}' for i in range(1, 8)),
    '/central_controller',
    '/ground_inspection',
    '/bus_monitor',
    '/notebook_planner',
]


def _share(tmp_path: Path):
    (tmp_path / 'hrm_joint_sim' / 'config').mkdir(parents=True, exist_ok=True)
    (tmp_path / 'hrm_joint_sim' / 'config' / 'joint_controller.yaml').write_text('/**: {}\n')
    return lambda package: tmp_path / package


def test_module_does_not_import_rclpy():
    """The graph description is pure: importing it loads no rclpy."""
    code = 'import sys, hrm_bringup.graph; assert "rclpy" not in sys.modules'
    subprocess.run([sys.executable, '-c', code], check=True)


def test_every_node_in_order(tmp_path):
    """Clock first, notebook last, the monitor optional; names as the graph contract says."""
    children = graph_children(GraphOptions(), _share(tmp_path))
    assert node_names(children) == EXPECTED
    without = graph_children(GraphOptions(monitor=False), _share(tmp_path))
    assert '/bus_monitor' not in node_names(without) and len(without) == 11


def test_the_vr_nodes_listen_and_are_never_waited_for(tmp_path):
    """With the VR the end camera and the overlay start after the notebook, and the clock does
    not expect them (they are no lockstep participants); the vision baseline needs the camera,
    adds its node and tells the notebook; the viewer only when asked."""
    vr = {c.name: c.argv for c in graph_children(GraphOptions(vr=True), _share(tmp_path))}
    assert list(vr)[-2:] == ['end_camera', 'vr_overlay']
    assert vr['end_camera'][:4] == ('ros2', 'run', 'hrm_vr', 'end_camera')
    clock = ' '.join(vr['sim_clock'])
    assert 'end_camera' not in clock and 'vr_overlay' not in clock
    vision = {
        c.name: c.argv
        for c in graph_children(
            GraphOptions(vr=True, target_source='vision', viewer=True), _share(tmp_path)
        )
    }
    assert list(vision)[-2:] == ['vision_target', 'vr_viewer']
    assert 'target_source:=vision' in vision['notebook_planner']
    assert 'target_source:=vision' not in vr['notebook_planner']
    with pytest.raises(BringupError, match='needs the VR'):
        GraphOptions(target_source='vision')
    with pytest.raises(BringupError, match='target source'):
        GraphOptions(vr=True, target_source='camera')


def test_command_lines(tmp_path):
    """`ros2 run pkg exe --ros-args`, sim time except for the clock, the shipped parameter file
    when there is one, the joint index and initial angle per joint, the factor for the clock."""
    options = GraphOptions(real_time_factor=4.0, bag_path='/tmp/b')
    children = {c.name: c.argv for c in graph_children(options, _share(tmp_path))}
    clock = children['sim_clock']
    assert clock[:5] == ('ros2', 'run', 'hrm_bringup', 'sim_clock', '--ros-args')
    assert 'use_sim_time:=true' not in clock and 'real_time_factor:=4.0' in clock
    expected = [name for name in children if name != 'sim_clock']
    assert f'expected_participants:=[{",".join(expected)}]' in clock
    with_console = {
        c.name: c.argv
        for c in graph_children(
            GraphOptions(extra_participants=('operator_console',)), _share(tmp_path)
        )
    }
    assert ',operator_console]' in ' '.join(with_console['sim_clock'])
    joint3 = children['joint_controller_3']
    assert joint3[:4] == ('ros2', 'run', 'hrm_joint_sim', 'joint_controller')
    assert 'use_sim_time:=true' in joint3 and 'joint_index:=3' in joint3
    assert f'initial_position_rad:={math.radians(PAPER_INITIAL_DEG[2])!r}' in joint3
    config = str(tmp_path / 'hrm_joint_sim' / 'config' / 'joint_controller.yaml')
    assert joint3[joint3.index('--params-file') + 1] == config
    assert '--params-file' not in children['notebook_planner']
    assert 'bag_path:=/tmp/b' in children['ground_inspection']
    assert "bag_path:=''" in graph_children(GraphOptions(), _share(tmp_path))[9].argv
    assert (
        'real_time_factor:=0.0'
        in graph_children(GraphOptions(real_time_factor=0.0), _share(tmp_path))[0].argv
    )  # max


@pytest.mark.parametrize(
    'kwargs',
    [
        {'real_time_factor': -1.0},
        {'real_time_factor': math.inf},
        {'real_time_factor': 0.001},
        {'initial_positions_rad': (0.0,) * 6},
        {'initial_positions_rad': (math.nan,) * 7},
        {'grace_s': 0.0},
    ],
)
def test_bad_options(kwargs):
    """Out-of-range options raise BringupError."""
    with pytest.raises(BringupError):
        GraphOptions(**kwargs)


def test_free_running_graph_has_no_clock_and_no_sim_time(tmp_path: Path):
    """Without lockstep every node runs on the wall clock and nothing waits for a sim clock."""
    children = graph_children(GraphOptions(lockstep=False), _share(tmp_path))
    assert node_names(children) == [name for name in EXPECTED if name != '/sim_clock']
    assert not any('use_sim_time:=true' in child.argv for child in children)
