"""bench/bench_peers.py runs on its tiny input."""


def test_quick_run_scores_every_planner(run_bench):
    """Every planner appears in the shipped, random and whole-compute tables, with target
    lines (the compute one against pink's total)."""
    out = run_bench('bench_peers.py', '--quick')
    for name in (
        'ours (escape velocity)',
        'pink (CBF, DAQP)',
        'NEO (rtb + qpsolvers, DAQP)',
        'floor (plain pseudo-inverse)',
    ):
        assert out.count(f'| {name} |') == 3, name
    assert '- step p50' in out and '- whole compute (median)' in out
