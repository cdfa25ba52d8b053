"""Rows of the fault campaign run as tests: the same trials and judges as `make faults`.

Three trials fit the suite's budget (about 45 s each here): a silent joint, word errors on both
buses, and the relay (with the recorder) killed mid-task. The rest run in `make faults`.
"""

from __future__ import annotations

import pytest

from hrm_msgs_py.diagnostics import LOCKSTEP_CLOCK_STATUS


@pytest.fixture(scope='module')
def cases(bench_module):
    return {case.trial.name: case for case in bench_module('faults_rig').rig_cases()}


@pytest.fixture(scope='module')
def graph(bench_module):
    return bench_module('faults_graph')


def _rows(cases, graph, name, tmp_path):
    run = graph.run_trial(cases[name].trial, tmp_path / name, log=lambda _text: None)
    return run, cases[name].rows(run)


def test_silent_joint_is_offline_within_two_frames_and_the_arm_is_held(cases, graph, tmp_path):
    """Joint 4 stops answering mid-motion: offline within 2 frames, FAULT, every joint at rest
    within the hold bound, no foreign set-point, no speed over the limit; the notebook finds
    the paper target out of reach of joints 3 and 5 with joint 4 locked and stops the task
    (the rig keeps its FAULT). The trial's folder holds an earlier run's bag, as on a second
    `make faults`: the trial replaces it."""
    stale = tmp_path / 'joint_no_response' / 'bag'
    stale.mkdir(parents=True)
    (stale / 'stale_0.mcap').write_bytes(b'an earlier run')
    run, (row,) = _rows(cases, graph, 'joint_no_response', tmp_path)
    assert not (stale / 'stale_0.mcap').exists()
    assert row.holds, row
    assert 0 <= float(row.detection_frames) <= 2
    assert run.console['final_state'] == 'STOPPED' and run.setpoints.foreign == 0
    assert run.console['fault'].startswith('joint 4 failed (OFFLINE) at ')
    assert 'out of reach of joints 3, 5' in run.console['fault']
    assert run.setpoints.checked > 1000 and run.bag_complete
    rig = run.status('central_controller: rig')
    assert rig.values['rig_state'] == 'FAULT' and 'joint4 offline' in rig.message


def test_word_errors_are_counted_and_retried_on_the_other_bus(cases, graph, tmp_path):
    """Parity errors on bus A, then sync errors on bus B, in joint 4's answers: each kind is
    counted on its bus, every failed transfer retried on the other, and the task goes on."""
    run, rows = _rows(cases, graph, 'word_errors_parity_a_sync_b', tmp_path)
    clock = run.status(f'sim_clock: {LOCKSTEP_CLOCK_STATUS}')
    assert [r.holds for r in rows] == [True, True], [
        *((r.fault, r.diagnostics, r.reaction, r.note) for r in rows),
        run.setpoints,
        clock.values if clock else 'no clock report',
    ]
    a_after = run.status('central_controller: joint bus A', 11.0).values
    b_after = run.status('central_controller: joint bus B', 12.0).values
    assert int(a_after['parity_errors']) > 0 and int(a_after.get('sync_errors', 0)) == 0
    assert int(b_after['sync_errors']) > 0
    assert run.status('central_controller: rig').values['fault_latched_s'] == 'never'


def test_killed_relay_leaves_the_arm_held_and_a_bag_that_reopens(cases, graph, tmp_path):
    """The ground inspection process (relay and recorder) SIGKILLed mid-task: the central
    controller's watchdog holds the arm; the recovered bag reads back in mcap and rosbags and
    lost only its open chunk."""
    run, (row,) = _rows(cases, graph, 'relay_killed', tmp_path)
    assert row.holds, row
    assert not run.bag_complete and run.recovered_chunks > 0
    assert run.reopened == {'mcap': run.bag_messages, 'rosbags': run.bag_messages}
    assert 0 <= run.lost_joint_states <= 40
