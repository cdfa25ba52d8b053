"""bench/bench_graph.py runs on its tiny input (one demo run through the node graph), and
decides "sustained" from a run's summary as documented."""

import importlib
import os
import subprocess
import sys
from pathlib import Path

BENCH_DIR = Path(__file__).resolve().parents[1] / 'bench'


def run_script(name: str, *args: str, timeout_s: float = 240.0) -> str:
    """stdout of `python bench/<name> args...` as a user runs it; fails on a non-zero exit."""
    done = subprocess.run([sys.executable, str(BENCH_DIR / name), *args], env=os.environ,
                          capture_output=True, text=True, timeout=timeout_s)
    assert done.returncode == 0, done.stderr[-3000:]
    return done.stdout


def test_quick_run_reports_one_factor():
    """One row for the single factor of the quick run, and the sustained-factor line."""
    out = run_script('bench_graph.py', '--quick', timeout_s=400.0)
    assert '| 20 |' in out
    assert 'Highest sustained real-time factor:' in out


def _bench_graph():
    if str(BENCH_DIR) not in sys.path:
        sys.path.insert(0, str(BENCH_DIR))
    return importlib.import_module('bench_graph')


def _summary(success=True, achieved=1.95, missed=0):
    return {'success': success, 'real_time_factor_achieved': achieved,
            'joint_bus_frames': {'frames': 1500, 'missed_frames': missed},
            'console': {'final_state': 'SUCCEEDED' if success else 'FAILED'},
            'check': {'violations': [] if success else ['speed: 2 entries above 2 deg/s']}}


def test_verdict_needs_success_speed_and_every_frame():
    """Sustained only with a good run, >= 90% of the factor and no missed frame."""
    verdict = _bench_graph().verdict
    assert verdict(_summary(), 2.0) == (True, 'sustained')
    ok, text = verdict(_summary(achieved=1.7), 2.0)
    assert not ok and 'achieved 1.70' in text
    ok, text = verdict(_summary(missed=3), 2.0)
    assert not ok and '3 missed frames' in text
    ok, text = verdict(_summary(success=False), 2.0)
    assert not ok and 'checker: speed' in text


def test_utilization_picks_the_measured_figures():
    """The compact utilization cell reads the central controller's statuses."""
    summary = {'bus_utilization': {
        'central_controller: joint bus A': {'utilization': '0.029',
                                            'schedule_busiest_minor_frame_utilization': '0.0468'},
        'central_controller: joint bus B': {'utilization': '0.019'},
        'central_controller: ground bus A (RT 10)': {'utilization': '0.0276'}}}
    assert _bench_graph()._utilization(summary) == (
        'joint A 2.9% / B 1.9% (schedule 4.7%), ground A 2.8%')
