"""Latency, bus utilization, missed bus frames and the highest sustainable real-time factor of
the node graph (issue 5, item 4).

Run: `source env.sh && python bench/bench_graph.py [--quick] [--factors F ...]`

Runs the main job (`python -m hrm_bringup.demo`: bring-up of every node as its own process, the
console running paper_fig4 through the links) once per real-time factor, lowest first, and
reads its summary.json:
- command -> first motion: START sent by the console to the first moving joint state it sees
  (one sample per run, simulated and wall time);
- joint status -> console: the joint's own sample stamp to the console's receipt of the
  /joint_states message, every message of the run (p50/p99, simulated time at the /clock step);
- bus utilization measured by the central controller, with its schedule's busiest minor frame;
- joint-bus minor frames started, missed (the frame timer ran past a whole frame), overruns
  (transfers still open at the next frame) and no-responses, during the console run.
A factor is sustained when the run succeeds (console SUCCEEDED and the independent checker ok),
achieves at least 90% of the factor set and misses no bus frame. The ladder stops at the first
factor not sustained above a sustained one.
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
FACTORS = (1.0, 2.0, 3.0, 4.0)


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
    return f'{1000 * float(value):.0f}' if isinstance(value, (int, float)) else '-'


def _utilization(summary: dict[str, Any]) -> str:
    """Measured joint-bus A/B and ground-bus A utilization, and the schedule's busiest frame."""
    values = summary.get('bus_utilization') or {}

    def pick(name_end: str, key: str) -> str:
        for name, found in values.items():
            if name.endswith(name_end) and key in found:
                return f'{100 * float(found[key]):.1f}%'
        return '-'

    return (f"joint A {pick('joint bus A', 'utilization')} / B "
            f"{pick('joint bus B', 'utilization')} (schedule "
            f"{pick('joint bus A', 'schedule_busiest_minor_frame_utilization')}), ground A "
            f"{pick('ground bus A (RT 10)', 'utilization')}")


def verdict(summary: dict[str, Any], factor: float) -> tuple[bool, str]:
    """Whether the run sustained the factor, and why not."""
    achieved = float(summary.get('real_time_factor_achieved') or 0.0)
    missed = (summary.get('joint_bus_frames') or {}).get('missed_frames')
    reasons = []
    if not summary.get('success'):
        violations = '; '.join(summary.get('check', {}).get('violations', []))[:80]
        reasons.append(f"run failed (console {summary.get('console', {}).get('final_state')}"
                       + (f', checker: {violations}' if violations else '') + ')')
    if achieved < SUSTAINED_FRACTION * factor:
        reasons.append(f'achieved {achieved:.2f}')
    if missed is None or missed > 0:
        reasons.append(f'{missed} missed frames')
    return not reasons, 'sustained' if not reasons else 'not sustained: ' + ', '.join(reasons)


def run(quick: bool = False, factors: tuple[float, ...] = FACTORS) -> str:
    """The graph table as markdown."""
    scenario = SCENARIO_DIR / ('moving_obstacle.yaml' if quick else 'paper_fig4.yaml')
    factors = (20.0,) if quick else tuple(sorted(factors))
    rows, sustained = [], []
    for factor in factors:
        s = demo_run(factor, scenario, 120.0 if quick else 300.0)
        if 'error' in s:
            rows.append((f'{factor:g}', *['-'] * 9, s['error'][:120]))
            ok = False
        else:
            ok, text = verdict(s, factor)
            frames = s.get('joint_bus_frames') or {}
            status = s.get('console', {}).get('joint_state_latency_sim_s') or {}
            rows.append((
                f'{factor:g}', f"{float(s.get('real_time_factor_achieved') or 0):.2f}",
                s.get('success'),
                ' / '.join(str(frames.get(k, '-')) for k in ('frames', 'missed_frames',
                                                            'frame_overruns', 'no_responses')),
                _ms(s.get('latency_sim_s')), _ms(s.get('latency_wall_s')),
                f"{_ms(status.get('p50'))} / {_ms(status.get('p99'))}",
                status.get('count', '-'), _utilization(s), f"{s.get('run_wall_s', 0):.1f}", text))
        if ok:
            sustained.append(factor)
        elif sustained:
            break  # higher factors load the host more: not sustained either
    best = f'{max(sustained):g}' if sustained else 'none of those tried'
    return '\n'.join([
        '### Node graph', '',
        f'One demo run of `{scenario.name}` per real-time factor (11 node processes, DDS on '
        'localhost). Frames: joint-bus minor frames started / missed / overruns / '
        'no-responses during the console run (planning included). Command -> first motion is '
        'one sample per run; '
        'joint status -> console is every /joint_states message of the run (simulated time, '
        'resolution one /clock step of 10 ms).', '',
        markdown_table(('factor set', 'achieved', 'success',
                        'frames started / missed / overruns / no-responses',
                        'command -> first motion [ms sim]', '[ms wall]',
                        'joint status -> console p50 / p99 [ms sim]', 'joint states',
                        'bus utilization (measured)', 'run wall [s]', 'verdict'), rows),
        '', f'Highest sustained real-time factor: {best} (criteria in bench_graph.py: run ok, '
        f'>= {100 * SUSTAINED_FRACTION:.0f}% of the factor achieved, no missed frame).'])


def main(argv: list[str]) -> None:
    """Command line entry: print the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--quick', action='store_true', help='tiny input (tests)')
    parser.add_argument('--factors', type=float, nargs='+', default=list(FACTORS))
    args = parser.parse_args(argv)
    print(run(args.quick, tuple(args.factors)))


if __name__ == '__main__':
    main(sys.argv[1:])
