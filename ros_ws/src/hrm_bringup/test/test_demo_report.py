"""Tests of hrm_bringup.demo_report: the summaries have summary.json's keys in its order, with
values computed from the live capture and the read-back; the markdown and the files."""

from __future__ import annotations

import json
import math
from dataclasses import asdict, replace
from pathlib import Path

import numpy as np
import pytest

from hrm_bringup.demo_readback import BagContents, ExecutedRun
from hrm_bringup.demo_report import (
    RunCapture,
    demo_summary,
    refused_summary,
    write_summary,
)
from hrm_bringup.diagnostics_capture import DiagnosticsRecord
from hrm_bringup.vr_capture import VrRecord
from hrm_planner.scenario import parse_scenario, resolve_scenario
from hrm_planner.trajectory_check import CheckReport, check_trajectory

SCENARIO = parse_scenario(  # joint 4 travels 10 deg at the default 2 deg/s: 5 s at least
    {'name': 'report_test', 'q_initial_deg': [0] * 7, 'q_target_deg': [0, 0, 0, 10, 0, 0, 0]}
)
RUN_FIGURE_KEYS = [
    'camera_image_rate_hz',
    'camera_image_rate_wall_hz',
    'camera_frames',
    'overlay_frames',
    'overlay_pixel_error_first_px',
    'overlay_pixel_error_final_px',
    'overlay_pixel_errors',
    'overlay_pngs',
    'joint_bus_frames',
    'frames_started',
    'frames_missed',
    'overruns',
    'no_responses',
    'lockstep',
    'network',
]
SUMMARY_KEYS = [  # summary.json of the demo before the typed summary, in its order
    'scenario',
    'success',
    'console',
    'final_position_error_m',
    'final_position_error_mm',
    'final_joint_error_rad',
    'min_clearance_m',
    'min_clearance_m_text',
    'check',
    'latency_sim_s',
    'latency_wall_s',
    'latency_sim_from_bag_s',
    'response_sim_from_bag_s',
    'response_text',
    'latency_text',
    'bus_utilization',
    'bus_utilization_text',
    'task_duration_sim_s',
    'lower_bound_s',
    'run_wall_s',
    'real_time_factor_set',
    'real_time_factor_achieved',
    'demo_wall_s',
    'bag',
    *RUN_FIGURE_KEYS,
    'cpu_s_per_sim_s',
]
REFUSED_KEYS = [
    'scenario',
    'success',
    'refused',
    'console',
    'real_time_factor_set',
    'demo_wall_s',
    'task_duration_sim_s',
    *RUN_FIGURE_KEYS,
]
# camera frames, rate sim / wall [Hz], overlay frames, first / final mark error [px], errors,
# the last frame's stamp [s], the PNGs
VR = VrRecord(
    41, 10.0, 5.0, 40, 150.0, 2.5, 40, 6.0, {'start': 'overlay_start.png (t = 2.00 s sim)'}
)
DIAGNOSTICS = DiagnosticsRecord(
    utilization={'central_controller: joint bus A': {'utilization': 0.05}},
    frames={'frames': 80, 'missed_frames': 1, 'frame_overruns': 0, 'no_responses': 2},
    lockstep={'paused': 'True'},
)
NETWORK = {'hosts': 'one', 'link_loss_percent': 0.0, 'netem': '', 'links': {}}


def _capture(console: dict) -> RunCapture:
    return RunCapture(
        console=console,
        console_exit_code=0,
        vr=VR,
        diagnostics=DIAGNOSTICS,
        network=NETWORK,
        cpu_s={'a': 2.0, 'b': 1.0},
        real_time_factor=0.0,
    )


def _executed(bag_path: Path) -> ExecutedRun:
    """START at 2 s, the first TRACK command at 2.25 s, motion from 2.5 s, the end at 6 s."""
    v = np.zeros((4, 7))
    v[2:, 3] = 0.01
    t_s = np.array([1.0, 2.0, 2.5, 3.0])
    # topics, joint states (t, q, v), START, first TRACK, end, notebook commands, bus A segments
    topics = {'/joint_states': 4, '/udp': 2}
    bag = BagContents(topics, t_s, np.zeros((4, 7)), v, 2.0, 2.25, 6.0, 3, 7)
    check = replace(  # the checker's report of the planned motion, with chosen figures
        check_trajectory(
            resolve_scenario(SCENARIO),
            [0.0, 5.0],
            [SCENARIO.q_initial_rad.tolist(), SCENARIO.q_target_rad.tolist()],
        ),
        ok=True,
        min_clearance_m=0.03,
        max_joint_speed_rad_s=0.03,
        final_position_error_m=0.0005,
        final_joint_error_rad=0.001,
        samples=4,
    )
    deviations = {'start_deviation_rad': 1e-6, 'locked_joint_max_deviation_rad': 2e-6}
    executed_t_s = np.array([0.0, 0.5, 1.0, 4.0])
    return ExecutedRun(bag_path, bag, executed_t_s, np.zeros((4, 7)), deviations, check, [0.1] * 4)


CONSOLE = {
    'task_id': 5,
    'final_state': 'SUCCEEDED',
    'fault': '',
    'start_sent_sim_s': 2.0,
    'latency_sim_s': 0.5,
    'latency_wall_s': 0.75,
    'response_sim_s': 0.25,
    'response_wall_s': 0.5,
    'task_response_sim_s': 0.5,
    'task_response_wall_s': 1.0,
    'run_wall_s': 8.0,
    'joint_state_latency_sim_s': {'p50': 0.0, 'p99': 0.05, 'max': 0.05, 'count': 3},
}


def test_demo_summary_has_the_summary_json_keys_in_order(tmp_path: Path):
    """The fields of DemoSummary are the keys of summary.json, in order, nested ones too."""
    summary = asdict(demo_summary(SCENARIO, _capture(CONSOLE), _executed(tmp_path), 12.5))
    assert list(summary) == SUMMARY_KEYS
    assert list(summary['check']) == [
        'ok',
        'violations',
        'collision',
        'max_joint_speed_rad_s',
        'speed_violations',
        'joint_limit_violations',
        'samples',
        'start_deviation_rad',
        'locked_joint_max_deviation_rad',
        'max_reported_velocity_rad_s',
    ]
    assert list(summary['bag']) == [
        'path',
        'topics',
        'messages',
        'notebook_commands',
        'joint_bus_a_segments',
    ]
    assert list(summary['console']) == [*CONSOLE, 'process_exit_code']


def test_demo_summary_values(tmp_path: Path):
    """Each figure of a moved task, from the capture and the read-back."""
    s = demo_summary(SCENARIO, _capture(CONSOLE), _executed(tmp_path), 12.5)
    assert s.success and s.console['process_exit_code'] == 0
    assert s.final_position_error_mm == 0.5 and s.final_joint_error_rad == 0.001
    assert s.min_clearance_m == 0.03 and s.min_clearance_m_text == '0.0300 m'
    assert asdict(s.check) == {
        'ok': True,
        'violations': [],
        'collision': False,
        'max_joint_speed_rad_s': 0.03,
        'speed_violations': 0,
        'joint_limit_violations': 0,
        'samples': 4,
        'start_deviation_rad': 1e-6,
        'locked_joint_max_deviation_rad': 2e-6,
        'max_reported_velocity_rad_s': 0.01,
    }
    assert (s.latency_sim_s, s.latency_wall_s) == (0.5, 0.75)
    assert s.latency_sim_from_bag_s == 0.5 and s.response_sim_from_bag_s == 0.25
    assert s.response_text == (
        'START -> first joint command 250 ms sim, 500 ms wall; task upload -> first joint '
        'command 500 ms sim, 1000 ms wall (planning included)'
    )
    assert s.latency_text == '500 ms sim, 750 ms wall (bag: 500 ms sim)'
    assert s.bus_utilization_text == 'central_controller: joint bus A: utilization 5.00%'
    assert s.task_duration_sim_s == 4.0
    assert s.lower_bound_s == pytest.approx(5.0)
    assert s.run_wall_s == 8.0 and s.real_time_factor_achieved == 0.5
    assert s.real_time_factor_set == 'max' and s.demo_wall_s == 12.5
    assert asdict(s.bag) == {
        'path': str(tmp_path),
        'topics': {'/joint_states': 4, '/udp': 2},
        'messages': 6,
        'notebook_commands': 3,
        'joint_bus_a_segments': 7,
    }
    assert (s.frames_started, s.frames_missed, s.overruns, s.no_responses) == (80, 1, 0, 2)
    assert s.joint_bus_frames == DIAGNOSTICS.frames and s.lockstep == {'paused': 'True'}
    assert s.overlay_pngs == VR.pngs and s.camera_frames == 41 and s.network == NETWORK
    assert s.cpu_s_per_sim_s == {'a': 0.5, 'b': 0.25}


def test_demo_summary_without_motion_or_obstacle(tmp_path: Path):
    """No motion and no joint command seen, no obstacle: the texts say so, the clearance is
    None."""
    executed = _executed(tmp_path)
    executed = ExecutedRun(
        tmp_path,
        BagContents(**{**vars(executed.bag), 'joint_v_rad_s': np.zeros((4, 7))}),
        executed.t_s,
        executed.q_rad,
        executed.deviations,
        CheckReport(**{**vars(executed.check), 'min_clearance_m': math.inf}),
        executed.clearance_m,
    )
    console = {**CONSOLE, 'response_sim_s': None}
    s = demo_summary(SCENARIO, _capture(console), executed, 1.0)
    assert s.min_clearance_m is None and s.min_clearance_m_text == 'no obstacle (infinite)'
    assert s.latency_sim_from_bag_s is None and s.latency_text == 'no motion seen'
    assert s.response_text == 'no joint command seen'


def test_refused_summary(tmp_path: Path):
    """A task refused before motion: the refusal's keys in order, the reason, its markdown."""
    console = {'task_id': 5, 'final_state': 'FAILED', 'fault': 'refused: out of limits'}
    s = refused_summary(SCENARIO, _capture(console), 3.0)
    assert list(asdict(s)) == REFUSED_KEYS
    assert not s.success and s.refused == 'refused: out of limits'
    assert s.task_duration_sim_s == 0.0 and s.real_time_factor_set == 'max'
    write_summary(s, tmp_path)
    assert json.loads((tmp_path / 'summary.json').read_text()) == asdict(s)
    assert (tmp_path / 'summary.md').read_text() == (
        '# Demo: report_test\n\nThe rig refused the task before any motion: '
        'refused: out of limits\n'
    )


def test_write_summary_json_and_markdown(tmp_path: Path):
    """summary.json is the summary's fields as indented JSON; summary.md a table of them."""
    s = demo_summary(SCENARIO, _capture(CONSOLE), _executed(tmp_path / 'bag'), 12.5)
    write_summary(s, tmp_path)
    assert (tmp_path / 'summary.json').read_text() == json.dumps(asdict(s), indent=2) + '\n'
    markdown = (tmp_path / 'summary.md').read_text()
    for row in (
        '| success | True |',
        '| final end error | 0.50 mm |',
        '| VR: final mark pixel error | 2.500 px (overlay_start.png (t = 2.00 s sim)) |',
        '| joint bus frames since the graph started (started / missed / overruns / '
        'no-responses) | 80 / 1 / 0 / 2 |',
        '| joint status -> console latency | p50 0 ms, p99 50 ms, max 50 ms sim over 3 joint '
        'states |',
        '| real-time factor achieved (set) | 0.50 (max) |',
        "| hosts | one (this machine's network) |",
    ):
        assert row in markdown
