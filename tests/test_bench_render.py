"""bench/bench_render.py: a quick run prints the frame-cost table and the module's visibility."""


def test_quick_run_prints_every_stage_and_the_visibility(run_bench):
    out = run_bench('bench_render.py', '--quick', timeout_s=300.0)
    assert '### VR frame cost' in out
    for stage in ('scene assembly', 'ray cast'):
        assert stage in out, out
    assert 'all marks found from s = ' in out and 'never' not in out.split('all marks')[1][:30]
    assert 'End camera frame p99' in out
