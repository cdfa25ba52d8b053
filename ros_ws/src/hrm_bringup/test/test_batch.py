"""Tests of hrm_bringup.batch (task list, totals, table) and hrm_bringup.domains; the batch
through real graphs is tests/test_graph_process.py's two_demos."""

from __future__ import annotations

from pathlib import Path

import pytest

from hrm_bringup.batch import TaskResult, main, table, task_list, throughput
from hrm_bringup.domains import DOMAIN_IDS, claim_domain_id


def _result(index: int, ran: bool = True, success: bool = True) -> TaskResult:
    return TaskResult(
        index,
        'paper_fig4',
        10 + index,
        ran,
        success,
        'SUCCEEDED' if success else 'FAILED',
        60.0,
        40.0 + index,
        50.0 + index,
    )


def test_task_list_cycles_through_the_scenarios_in_order():
    a, b = Path('a.yaml'), Path('b.yaml')
    assert task_list([a, b], 5) == [a, b, a, b, a]
    with pytest.raises(ValueError, match='no scenario'):
        task_list([], 3)
    with pytest.raises(ValueError, match='at least 1'):
        task_list([a], 0)


def test_throughput_counts_tasks_that_ran_over_the_batch_wall_time():
    results = [_result(0), _result(1, success=False), _result(2, ran=False, success=False)]
    totals = throughput(results, 120.0)
    assert totals['tasks'] == 3 and totals['tasks_ran'] == 2 and totals['tasks_succeeded'] == 1
    assert totals['tasks_per_hour'] == pytest.approx(60.0)
    assert totals['mean_task_wall_s'] == pytest.approx(40.5)
    assert totals['mean_task_cpu_s'] == pytest.approx(50.5)
    assert throughput([], 0.0)['tasks_per_hour'] == 0.0


def test_table_has_a_row_per_task_and_the_totals():
    report = {
        'jobs': 2,
        'tasks': [vars(_result(0)), vars(_result(1))],
        'totals': throughput([_result(0), _result(1)], 90.0),
    }
    text = table(report)
    assert text.count('| paper_fig4 |') == 2
    assert '2/2 tasks ran, 2 succeeded, 2 at a time: 90.0 s wall, **80.0 tasks/hour**' in text


def test_bad_arguments_fail_before_any_graph_starts(tmp_path: Path, capsys):
    assert main([str(tmp_path / 'missing.yaml')]) == 2
    assert 'no such scenario' in capsys.readouterr().err
    scenario = tmp_path / 's.yaml'
    scenario.write_text('{}\n')
    assert main([str(scenario), '--jobs', '0', '--out', str(tmp_path / 'o')]) == 2
    assert 'jobs 0: expected at least 1' in capsys.readouterr().err
    assert not (tmp_path / 'o').exists()
    with pytest.raises(SystemExit):
        main([str(scenario), '--real-time-factor', 'fast'])


def test_a_claimed_domain_is_not_given_twice_until_released():
    first, lock = claim_domain_id()
    second, other = claim_domain_id()
    try:
        assert first != second and {first, second} <= set(DOMAIN_IDS)
    finally:
        other.close()
    lock.close()
