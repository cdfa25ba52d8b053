"""bench/bench_response.py: its chain of tasks, and a quick run through the node graph."""

import itertools


def test_task_chain_starts_each_task_where_the_last_ended(bench_module):
    """Seeded: the same chain twice; every task from the previous target, joints 3-5 moved
    within their limits, the locked joints untouched."""
    bench = bench_module('bench_response')
    chain = bench.task_chain(4)
    assert chain == bench.task_chain(4) and len(chain) == 4
    for before, task in itertools.pairwise(chain):
        assert task['q_initial_deg'] == before['q_target_deg']
    for task in chain:
        moved = [
            abs(a - b) for a, b in zip(task['q_target_deg'], task['q_initial_deg'], strict=True)
        ]
        assert moved[0] == moved[1] == moved[5] == moved[6] == 0.0
        assert all(0.0 < m <= bench.MOVE_DEG[1] for m in moved[2:5])
        for joint, (low, high) in task['joint_limits_deg'].items():
            assert low <= task['q_target_deg'][int(joint) - 1] <= high


def test_quick_run_measures_every_task(run_bench):
    """Two tasks through one graph: both end SUCCEEDED with a response in every column; each
    START's command goes out on both buses at once (aperiodic transfers), and the console's
    probe sees it stamped with START's instant (a writer that matched the probe late hands it
    over from its history)."""
    out = run_bench('bench_response.py', '--quick', timeout_s=400.0)
    rows = [line for line in out.splitlines() if line.startswith(('| 1 |', '| 2 |'))]
    assert len(rows) == 2 and all('SUCCEEDED' in row and '| - |' not in row for row in rows)
    assert [float(row.split('|')[3]) for row in rows] == [0.0, 0.0]
    assert out.count('- START -> command, sim: p50') == 1
