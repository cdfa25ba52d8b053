"""`hrm-plan` as a user runs it: result JSON of the format, plot, CSV, exit codes."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from scenarios_dir import SCENARIOS_DIR

from hrm_planner.trajectory_check import check_trajectory
from hrm_planner.trajectory_csv import read_trajectory_csv


def _run(module: str, *args: str, timeout_s: float) -> subprocess.CompletedProcess:
    """`python -m MODULE ARGS` as the console script runs it, output captured."""
    return subprocess.run(
        [sys.executable, '-m', module, *args],
        capture_output=True,
        text=True,
        timeout=timeout_s,
        env=os.environ.copy(),
        check=False,
    )


def _hrm_plan(*args: str) -> subprocess.CompletedProcess:
    return _run('hrm_planner.cli', *args, timeout_s=300)


def _hrm_check(*args: str) -> subprocess.CompletedProcess:
    return _run('hrm_planner.check_cli', *args, timeout_s=120)


def test_moving_obstacle_run_writes_result_plot_and_csv(tmp_path: Path) -> None:
    """Exit 0; the JSON has every key of the format and passes the checker on its own."""
    out = tmp_path / 'r.json'
    run = _hrm_plan(
        str(SCENARIOS_DIR / 'moving_obstacle.yaml'),
        '--out',
        str(out),
        '--plot',
        str(tmp_path / 'f.png'),
        '--csv',
        str(tmp_path / 't.csv'),
        '--quiet',
    )
    assert run.returncode == 0, run.stderr
    result = json.loads(out.read_text())
    for key in (
        'scenario',
        'success',
        'reason',
        't_s',
        'q_rad',
        'min_clearance_m',
        'final_position_error_m',
        'step_time_s',
        'scenario_resolved',
    ):
        assert key in result
    assert set(result['step_time_s']) == {'mean', 'p50', 'p99', 'max'}
    assert result['t_s'][0] == 0.0 and all(len(q) == 7 for q in result['q_rad'])
    assert check_trajectory(result['scenario_resolved'], result['t_s'], result['q_rad']).ok
    assert (tmp_path / 'f.png').read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    table = read_trajectory_csv(tmp_path / 't.csv')
    assert len(table.t_s) == len(result['t_s'])
    assert run.stdout.startswith('moving_obstacle: success=True')


def test_refusal_exit_code_and_result(tmp_path: Path) -> None:
    """An infeasible target: exit 2, a refusal result with t_s [0.0] and q_rad [q_initial]."""
    out = tmp_path / 'r.json'
    run = _hrm_plan(str(SCENARIOS_DIR / 'infeasible_target.yaml'), '--out', str(out))
    assert run.returncode == 2
    result = json.loads(out.read_text())
    assert result['reason'].startswith('refused:') and result['t_s'] == [0.0]
    assert len(result['q_rad']) == 1


@pytest.mark.parametrize(
    ('text', 'field'),
    [
        (
            'name: x\nq_initial_deg: [0, 0, 0, 0, 0, 0, .nan]\n'
            'q_target_deg: [0, 0, 0, 0, 0, 0, 0]\n',
            'q_initial_deg[6]',
        ),
        (
            'name: x\nq_initial_deg: [0, 0, 0, 0, 0, 0, 0]\nq_target_deg: [0, 0, 0]\n',
            'q_target_deg',
        ),
        (
            'name: x\nq_initial_deg: [0, 0, 0, 0, 0, 0, 0]\nq_target_deg: [0, 0, 0, 0, 0, 0, 0]\n'
            'speed: 3\n',
            'speed',
        ),
        (
            'name: x\nq_initial_deg: [0, 0, 0, 0, 0, 0, 1' + '0' * 400 + ']\n'
            'q_target_deg: [0, 0, 0, 0, 0, 0, 0]\n',
            'q_initial_deg[6]',
        ),
        (
            'name: x\ndescription: 2001-02-30\nq_initial_deg: [0, 0, 0, 0, 0, 0, 0]\n'
            'q_target_deg: [0, 0, 0, 0, 0, 0, 0]\n',
            's.yaml: not valid YAML',
        ),  # PyYAML ValueError
    ],
)
def test_malformed_scenario_names_the_field(tmp_path: Path, text: str, field: str) -> None:
    """NaN, wrong length, unknown key, an integer no float holds: exit 2 and the reason names
    the bad field."""
    path = tmp_path / 's.yaml'
    path.write_text(text)
    out = tmp_path / 'r.json'
    run = _hrm_plan(str(path), '--out', str(out))
    assert run.returncode == 2
    reason = json.loads(out.read_text())['reason']
    assert reason.startswith('refused: malformed scenario:') and field in reason


def test_hrm_check_passes_a_result_and_catches_a_doctored_one(tmp_path: Path) -> None:
    """`hrm-check` on an `hrm-plan` result: exit 0 against the original scenario; the same
    trajectory with a sample moved into a speed violation, or a scenario_resolved with a
    tolerance loosened, exits 1 naming the violation; an unreadable file exits 2."""
    scenario = SCENARIOS_DIR / 'free_7dof_three_obstacles.yaml'
    out = tmp_path / 'r.json'
    assert _hrm_plan(str(scenario), '--out', str(out), '--quiet').returncode == 0
    good = _hrm_check(str(out), '--scenario', str(scenario))
    assert good.returncode == 0 and 'ok=True' in good.stdout, good.stdout + good.stderr
    result = json.loads(out.read_text())
    result['q_rad'][5][3] += 0.01  # 0.2 rad/s over one 0.05 s interval
    result['scenario_resolved']['goal_tolerance_m'] = 0.5
    doctored = tmp_path / 'doctored.json'
    doctored.write_text(json.dumps(result))
    bad = _hrm_check(str(doctored), '--scenario', str(scenario))
    assert bad.returncode == 1
    assert 'violation: speed' in bad.stdout and 'violation: resolved' in bad.stdout, bad.stdout
    (tmp_path / 'broken.json').write_text('{')
    assert _hrm_check(str(tmp_path / 'broken.json')).returncode == 2
    # Its output into a pipe closed at once (`| head -0`): the verdict, no traceback.
    closed = subprocess.run(
        f'{sys.executable} -m hrm_planner.check_cli {doctored} --scenario {scenario} | head -0;'
        ' exit ${PIPESTATUS[0]}',
        shell=True,
        executable='/bin/bash',
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert closed.returncode == 1 and 'Traceback' not in closed.stderr, closed.stderr
