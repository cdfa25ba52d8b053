"""bench/bench_memory.py runs on its tiny input."""


def test_quick_run_measures_core_and_node(run_bench):
    """The quick run reports a baseline, the planner core and the planner node above it."""
    out = run_bench('bench_memory.py', '--quick')
    values = {}
    for line in out.splitlines():
        cells = [c.strip() for c in line.split('|')[1:-1]]
        if len(cells) == 4 and cells[2].replace('.', '').isdigit():
            values[cells[0].split(',')[0]] = float(cells[2])
    assert set(values) == {
        'python + numpy (baseline)',
        'planner core',
        'notebook planner node (idle',
    }
    assert values['planner core'] > values['python + numpy (baseline)']
