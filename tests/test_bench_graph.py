"""bench/bench_graph.py runs on its tiny input (one demo run through the node graph), and
decides "sustained" from a run's summary as documented."""


def test_quick_run_reports_the_unpaced_run_and_cpu_per_node(run_bench):
    """One row for the unpaced quick run (sustained, nothing missed), and a CPU table naming
    every node."""
    out = run_bench('bench_graph.py', '--quick', timeout_s=400.0)
    assert '| max |' in out and '/ 0 / 0 / 0 |' in out and 'sustained' in out
    for node in ('central_controller', 'joint_controller_7', 'notebook_planner', 'all nodes'):
        assert f'| {node} |' in out


def _summary(success=True, achieved=1.95, missed=0):
    return {
        'success': success,
        'real_time_factor_achieved': achieved,
        'joint_bus_frames': {'frames': 1500, 'missed_frames': missed},
        'console': {'final_state': 'SUCCEEDED' if success else 'FAILED'},
        'check': {'violations': [] if success else ['speed: 2 entries above 2 deg/s']},
    }


def test_verdict_needs_success_speed_and_every_frame(bench_module):
    """Sustained only with a good run, >= 90% of the factor and no missed frame."""
    verdict = bench_module('bench_graph').verdict
    assert verdict(_summary(), 2.0) == (True, 'sustained')
    assert verdict(_summary(achieved=0.5), None) == (True, 'sustained')  # unpaced
    ok, text = verdict(_summary(achieved=1.7), 2.0)
    assert not ok and 'achieved 1.70' in text
    ok, text = verdict(_summary(missed=3), 2.0)
    assert not ok and '3 missed frames' in text
    ok, text = verdict(_summary(success=False), 2.0)
    assert not ok and 'checker: speed' in text


def test_utilization_picks_the_measured_figures(bench_module):
    """The compact utilization cell reads the central controller's statuses."""
    summary = {
        'bus_utilization': {
            'central_controller: joint bus A': {
                'utilization': '0.029',
                'schedule_busiest_minor_frame_utilization': '0.0468',
            },
            'central_controller: joint bus B': {'utilization': '0.019'},
            'central_controller: ground bus A (RT 10)': {'utilization': '0.0276'},
        }
    }
    assert bench_module('bench_graph')._utilization(summary) == (
        'joint A 2.9% / B 1.9% (schedule 4.7%), ground A 2.8%'
    )
