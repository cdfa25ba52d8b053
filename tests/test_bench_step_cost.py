"""bench/bench_step_cost.py runs on its tiny input."""


def test_quick_run_prints_step_table_and_profile(run_bench):
    """The quick run prints the step table with the 10-obstacle row and its target verdicts."""
    out = run_bench('bench_step_cost.py', '--quick')
    assert '### Planner step cost' in out
    assert '| 7-DOF, 10 obstacles | 10 |' in out
    assert 'numpy.linalg.pinv (3x7)' in out
    assert ('p50 met' in out) or ('Profile of one replay' in out)
