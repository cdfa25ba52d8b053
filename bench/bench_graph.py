"""Latency, bus utilization and the highest sustainable real-time factor of the node graph
(issue 5, item 4).

Run: `source env.sh && python bench/bench_graph.py [--quick] [--factors F ...]`

Runs the main job (`python -m hrm_bringup.demo`: bring-up of every node as its own process, the
console running paper_fig4 through the links) once per real-time factor and reads its
summary.json: command-to-first-motion latency (simulated and wall), bus utilization from the
timing model as the central controller reports it, the real-time factor achieved, and whether
the run succeeded. A factor counts as sustained when the run succeeded and achieved at least
90% of the factor set. What this does not measure yet: the joint-status -> console latency
(the demo summary carries no such figure) and missed bus frames (no counter is published).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from bench_common import SCENARIO_DIR, markdown_table

SUSTAINED_FRACTION = 0.9


def demo_run(factor: float, scenario: Path, timeout_s: float) -> dict[str, Any]:
    """One demo run at a real-time factor: its summary.json (or the failure)."""
    with tempfile.TemporaryDirectory(prefix='hrm_bench_graph_') as out:
        started = time.perf_counter()
        try:
            done = subprocess.run(
                [sys.executable, '-m', 'hrm_bringup.demo', '--out', out, '--scenario',
                 str(scenario), '--real-time-factor', f'{factor:g}', '--timeout',
                 f'{timeout_s:g}'], env=os.environ, capture_output=True, text=True,
                timeout=timeout_s + 120.0)
        except subprocess.TimeoutExpired:
            return {'error': f'demo did not finish within {timeout_s + 120:g} s'}
        summary_path = Path(out) / 'summary.json'
        if not summary_path.is_file():
            tail = (done.stdout + done.stderr).strip().splitlines()[-3:]
            return {'error': f'exit {done.returncode}: {" | ".join(tail)}'}
        summary = json.loads(summary_path.read_text())
        summary['bench_wall_s'] = time.perf_counter() - started
        return summary


def _ms(value: Any) -> str:
    return f'{1000 * float(value):.1f}' if isinstance(value, (int, float)) else '-'


def run(quick: bool = False, factors: tuple[float, ...] = (5.0, 10.0, 20.0, 40.0)) -> str:
    """The graph table as markdown."""
    scenario = SCENARIO_DIR / ('moving_obstacle.yaml' if quick else 'paper_fig4.yaml')
    factors = (20.0,) if quick else factors
    rows, sustained = [], []
    for factor in factors:
        s = demo_run(factor, scenario, 120.0 if quick else 300.0)
        if 'error' in s:
            rows.append((f'{factor:g}', '-', '-', '-', '-', '-', '-', s['error'][:120]))
            continue
        achieved = float(s.get('real_time_factor_achieved') or 0.0)
        ok = bool(s.get('success')) and achieved >= SUSTAINED_FRACTION * factor
        if ok:
            sustained.append(factor)
        utilization = s.get('bus_utilization_text') or json.dumps(s.get('bus_utilization'))
        rows.append((f'{factor:g}', f'{achieved:.2f}', s.get('success'),
                     _ms(s.get('latency_sim_s')), _ms(s.get('latency_wall_s')),
                     utilization, f"{s.get('run_wall_s', float('nan')):.1f}",
                     'sustained' if ok else
                     f"not sustained (console: {s.get('console', {}).get('final_state')})"))
    best = f'{max(sustained):g}' if sustained else 'none of those tried'
    return '\n'.join([
        '### Node graph', '',
        f'One demo run of `{scenario.name}` per real-time factor (each latency figure is one '
        'sample per run: p50/p99 over runs need more runs than this budget allows).', '',
        markdown_table(('factor set', 'achieved', 'success', 'command -> first motion [ms sim]',
                        '[ms wall]', 'bus utilization', 'run wall [s]', 'verdict'), rows),
        '', f'Highest sustained real-time factor tried: {best}.',
        'Not measured: joint status -> console latency and missed bus frames (the graph '
        'publishes neither figure yet).'])


def main(argv: list[str]) -> None:
    """Command line entry: print the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--quick', action='store_true', help='tiny input (tests)')
    parser.add_argument('--factors', type=float, nargs='+', default=[5.0, 10.0, 20.0, 40.0])
    args = parser.parse_args(argv)
    print(run(args.quick, tuple(args.factors)))


if __name__ == '__main__':
    main(sys.argv[1:])
