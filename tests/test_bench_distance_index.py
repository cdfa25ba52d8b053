"""bench/bench_distance_index.py runs on its tiny input."""


def test_quick_run_agrees_with_brute_force_and_plots(tmp_path, run_bench):
    """The pre-selected index agrees exactly with brute force, and the plot is written."""
    plot = tmp_path / 'scaling.png'
    out = run_bench('bench_distance_index.py', '--quick', '--plot', str(plot))
    assert plot.stat().st_size > 0
    rows = [line for line in out.splitlines() if '| pre-selected |' in line]
    assert len(rows) == 2
    for row in rows:
        worst_m = float(row.split('|')[-2].split(' m,')[0])
        assert worst_m < 1e-9 and ' 0 safe-flag mismatches' in row
