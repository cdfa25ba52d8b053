"""Deterministic faults through the real multi-process graph under lockstep simulated time.

Each run brings the rig up unpaced, stops the clock at known instants (the clock's pause_at_s),
injects faults there with `ros2 param set`-style parameter calls and kills a joint process, then
resumes. Two runs must record the same links message by message and report the same sequence of
central-controller diagnostics; each silent joint is declared offline, each dead transceiver
(bus A or the standby bus B) and the drifting encoder reported, within 2 minor frames of the
injection; no no-response is counted where no fault was
injected. (A jam is seen only in motion, and this graph holds still: the stall is tested on the
same central controller, terminal and servo code frame by frame in test_central_controller.)
"""

from __future__ import annotations

import math
import os
import signal
from pathlib import Path

import pytest

from hrm_bringup.bringup import RunningGraph
from hrm_bringup.graph import GraphOptions
from hrm_bringup.rig_operator import RigOperator
from hrm_ground_inspection.bag_compare import compare_streams, topic_streams

MINOR_FRAME_S = 0.05
SILENT_AT_S = 1.0  # joint 3 stops answering, joint 4 loses bus A, joint 5 loses bus B,
# joint 7's encoder drifts
DRIFT_RAD_S = 0.05  # seen when it is 1 mrad off its motor-side encoder: after 20 ms
KILLED_AT_S = 2.0  # joint 6's process is killed
END_S = 3.0


def clock_values(operator: RigOperator) -> dict[str, str]:
    clock = operator.latest_clock()
    return clock.values if clock else {}


def central_reports(operator: RigOperator) -> dict[int, dict[str, dict[str, str]]]:
    """stamp -> central-controller status name -> its values."""
    central: dict[int, dict[str, dict[str, str]]] = {}
    for stamp, reports in operator.reports.items():
        mine = {
            name: r.values
            for name, r in reports.items()
            if name.startswith('central_controller: ')
        }
        if mine:
            central[stamp] = mine
    return central


def run_with_faults(out: Path) -> tuple[dict, dict, dict]:
    """One run: (link streams of the bag, central diagnostics by stamp, clock values)."""
    options = GraphOptions(
        real_time_factor=0.0,
        bag_path=str(out / 'bag'),
        monitor=False,
        grace_s=3.0,
        start_paused=True,
    )
    with RunningGraph(options, out / 'logs', startup_timeout_s=60.0) as graph:
        assert graph.start() is None
        operator = RigOperator('fault_operator', graph.watcher.context)
        try:
            operator.run_until_paused(SILENT_AT_S)
            operator.set('joint_controller_3', fault_no_response=True)
            operator.set('joint_controller_4', fault_dead_bus='a')
            operator.set('joint_controller_5', fault_dead_bus='b')
            operator.set('joint_controller_7', fault_drift_rad_s=DRIFT_RAD_S)
            operator.run_until_paused(KILLED_AT_S)
            os.killpg(graph.group.pids['joint_controller_6'], signal.SIGKILL)
            operator.spin_until(
                lambda: 'joint_controller_6' not in graph.group.alive(), 10.0, 'joint 6 to die'
            )
            operator.run_until_paused(END_S + 0.01)
            operator.spin_until(
                lambda: (
                    round(END_S * 1e9) in central_reports(operator)
                    and float(clock_values(operator).get('sim_time_s', 0.0)) >= END_S
                ),
                30.0,
                'the central controller and clock diagnostics at the end',
            )
        finally:
            operator.close()
    return topic_streams(out / 'bag'), central_reports(operator), clock_values(operator)


@pytest.fixture(scope='module')
def two_runs(tmp_path_factory):
    return [run_with_faults(tmp_path_factory.mktemp(f'faults_{i}')) for i in (1, 2)]


def test_faults_repeat_exactly_in_two_runs(two_runs):
    (bag_a, central_a, _), (bag_b, central_b, _) = two_runs
    assert compare_streams(bag_a, bag_b) == []
    common = sorted(central_a.keys() & central_b.keys())
    assert common and round(END_S * 1e9) in common
    assert [central_a[s] for s in common] == [central_b[s] for s in common]


def test_silent_joints_are_offline_within_two_frames_and_the_rig_holds(two_runs):
    _, central, clock = two_runs[0]
    end = central[round(END_S * 1e9)]
    rig = end['central_controller: rig']
    assert rig['rig_state'] == 'FAULT'
    latched = float(rig['fault_latched_s'])
    assert SILENT_AT_S < latched <= SILENT_AT_S + 2 * MINOR_FRAME_S + 1e-9
    joint3 = end['central_controller: joint3']
    joint6 = end['central_controller: joint6']
    assert float(joint3['offline_since_s']) - SILENT_AT_S <= 2 * MINOR_FRAME_S + 1e-3
    assert float(joint6['offline_since_s']) - KILLED_AT_S <= 2 * MINOR_FRAME_S + 1e-3
    assert 'joint_controller_6' in clock['dropped']
    joint7 = end['central_controller: joint7']
    assert 'ENCODER' in joint7['faults']
    assert float(joint7['servo_fault_since_s']) - SILENT_AT_S <= 2 * MINOR_FRAME_S + 1e-3
    # A dead transceiver (bus A on joint 4, the standby bus B on joint 5) raises the terminal
    # flag in the joint's answers on its other bus: seen within 2 frames, B's death too although
    # B carries no traffic. Joint 4's transfers are retried on B, which it now prefers; joint 5
    # keeps answering on A: both stay online.
    for joint in (4, 5):
        flagged = end[f'central_controller: joint{joint}']['terminal_flag_since_s']
        assert float(flagged) - SILENT_AT_S <= 2 * MINOR_FRAME_S + 1e-3, (joint, flagged)
    assert end['central_controller: joint4']['preferred_bus'] == 'B'
    assert end['central_controller: joint5']['preferred_bus'] == 'A'
    for joint in (1, 2, 4, 5, 7):
        assert end[f'central_controller: joint{joint}']['offline_since_s'] == 'online'


def test_no_response_is_counted_before_any_fault(two_runs):
    """Up to the injection every transfer was answered: no DDS delay becomes a no-response."""
    _, central, _ = two_runs[0]
    before = central[round(SILENT_AT_S * 1e9)]
    for bus in ('A', 'B'):
        assert int(before[f'central_controller: joint bus {bus}'].get('no_responses', 0)) == 0
    assert int(before['central_controller: rig'].get('missed_frames', 0)) == 0
    assert math.isclose(
        float(before['central_controller: rig']['frames']), SILENT_AT_S / MINOR_FRAME_S + 1
    )
