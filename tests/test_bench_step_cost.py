"""bench/bench_step_cost.py runs on its quick input, on scenes that keep the escape term busy."""

import re

COLUMNS = (
    'task',
    'obstacles',
    'steps timed',
    'with pairs',
    'inside',
    'pairs/step',
    'p50',
    'p99',
    'max',
    'p99 CPU',
    'plain p50',
    'plain p99',
    'p50 / plain',
    'targets',
)


def _step_rows(out: str) -> dict[str, dict[str, str]]:
    """The step table's rows by task label, each a mapping header -> cell."""
    lines = out.splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith('| task |'))
    headers = [cell.strip() for cell in lines[start].strip('|').split('|')]
    rows = {}
    for line in lines[start + 2 :]:
        if not line.startswith('|'):
            break
        cells = dict(zip(headers, (c.strip() for c in line.strip('|').split('|')), strict=True))
        rows[cells['task']] = cells
    return rows


def test_quick_run_measures_active_avoidance(run_bench):
    """The quick run prints every column; the active scene has >= 50 % of its steps with a
    critical pair, the clutter rows >= 10 obstacles inside the threshold, all measured."""
    out = run_bench('bench_step_cost.py', '--quick')
    assert '### Planner step cost under active avoidance' in out
    rows = _step_rows(out)
    assert set(COLUMNS) <= set(next(iter(rows.values())))
    active = rows['7-DOF active, 10 obstacles']
    assert active['obstacles'] == '10'
    assert float(active['with pairs'].rstrip('%')) >= 50.0
    assert int(active['inside']) >= 10
    for label, total in (
        ('7-DOF active + clutter, 100 obstacles', '100'),
        ('7-DOF active + clutter, 1000 obstacles', '1000'),
    ):
        assert rows[label]['obstacles'] == total
        assert int(rows[label]['inside']) >= 10
    for row in rows.values():
        assert int(row['steps timed']) > 0
        assert 0.0 < float(row['p50']) <= float(row['p99']) <= float(row['max'])
        assert float(row['plain p50']) > 0.0
    verdicts = re.findall(r'(p50|p99) (met|MISSED)', active['targets'])
    assert [name for name, _ in verdicts] == ['p50', 'p99']
    missed = any('MISSED' in row['targets'] for row in rows.values())
    assert missed == ('Profile of one replay of "7-DOF active, 10 obstacles"' in out)
    assert '| critical pairs | steps timed | p50 | p99 | p99 CPU | plain p50 |' in out
    assert 'numpy.linalg.pinv (3x7)' in out
