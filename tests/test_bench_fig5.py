"""bench/bench_fig5.py: its verifications, and a quick run of both methods through the graph."""

import itertools

import numpy as np


def test_verifications_start_where_the_last_ended_and_see_every_mark(bench_module):
    """Seeded; joints 3-5 within the spread of the paper's target and inside the limits; the
    locked joints untouched; every mark seen whole from every start."""
    bench = bench_module('bench_fig5')
    chain = bench.verification_chain(4)
    assert chain == bench.verification_chain(4) and len(chain) == 4
    for before, task in itertools.pairwise(chain):
        assert task['q_initial_deg'] == before['q_target_deg']
    base = bench.yaml.safe_load((bench.SCENARIO_DIR / 'paper_fig4.yaml').read_text())
    for task in chain:
        target = np.array(task['q_target_deg'])
        offset = np.abs(target - np.array(base['q_target_deg']))
        assert offset[[0, 1, 5, 6]].max() == 0.0
        assert offset[2:5].max() <= bench.SPREAD_DEG + 1e-3
        for joint, (low, high) in task['joint_limits_deg'].items():
            assert low <= target[int(joint) - 1] <= high
        camera = bench.EndCamera(0.1)
        scenario = bench.parse_scenario(task)
        camera.set_task(bench.TaskView(0, scenario, 0.0))
        assert bench.detect_marks(camera.film(scenario.q_initial_rad, 0.0).rgb).all_found


def test_quick_run_answers_both_methods(run_bench):
    """Two verifications per method through their graphs: every one SUCCEEDED; the vision
    method waits for a camera frame after the upload, so it answers later in simulated time."""
    out = run_bench('bench_fig5.py', '--quick', '--plot', '', timeout_s=600.0)
    rows = {
        line.split('|')[1].strip(): line.split('|')
        for line in out.splitlines()
        if line.startswith(('| VR |', '| vision |'))
    }
    assert set(rows) == {'VR', 'vision'}
    for cells in rows.values():
        assert cells[2].strip() == '2/2', cells
    assert float(rows['vision'][3]) > float(rows['VR'][3])  # p50, simulated
