"""Paced and unpaced lockstep runs of the node graph: real-time factor achieved, frames, latency,
bus utilization and the CPU each node spends per simulated second (issue 5 item 4, issue 9).

Run: `source env.sh && python bench/bench_graph.py [--quick] [--factors 1 max ...]`

Runs the main job (`python -m hrm_bringup.demo`: bring-up of every node as its own process, the
console running paper_fig4 through the links) once per real-time factor ('max' = unpaced, as
fast as the machine allows) and reads its summary.json:
- the factor achieved over the console's run (START to the end of the task, simulated seconds
  per wall second), the run's and the whole demo's wall time (bring-up, planning, run, outputs);
- joint-bus minor frames started, missed, overruns and no-responses during the console run
  (under lockstep all must be 0 without an injected fault);
- command -> first motion (one sample per run) in simulated and wall time;
- bus utilization measured by the central controller, with its schedule's busiest minor frame;
- CPU seconds (user + system, every process of the node's process group: the planning worker is
  the notebook's) per simulated second of the task, per node, over the console run.
A factor is sustained when the run succeeds (console SUCCEEDED and the independent checker ok),
achieves at least 90% of the factor set (unpaced: any) and no frame is missed.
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

import yaml
from bench_common import SCENARIO_DIR, markdown_table

from hrm_msgs_py.diagnostics import GROUND_BUS_RT_STATUS, JOINT_BUS_STATUS, subject_of
from hrm_msgs_py.mil1553 import Bus

SUSTAINED_FRACTION = 0.9
FACTORS = ('1', 'max')


def demo_run(factor: str, scenario: Path, timeout_s: float) -> dict[str, Any]:
    """One demo run at a real-time factor: its summary.json (or the failure)."""
    with tempfile.TemporaryDirectory(prefix='hrm_bench_graph_') as out:
        started = time.perf_counter()
        try:
            done = subprocess.run(
                [
                    sys.executable,
                    '-m',
                    'hrm_bringup.demo',
                    '--out',
                    out,
                    '--scenario',
                    str(scenario),
                    '--real-time-factor',
                    factor,
                    '--timeout',
                    f'{timeout_s:g}',
                ],
                env=os.environ,
                capture_output=True,
                text=True,
                timeout=timeout_s + 120.0,
            )
        except subprocess.TimeoutExpired:
            return {'error': f'demo did not finish within {timeout_s + 120:g} s'}
        summary_path = Path(out) / 'summary.json'
        if not summary_path.is_file():
            # The whole output goes to stderr: a bring-up error carries the missing nodes'
            # stacks and log tails, which the table's cell cannot hold.
            print(done.stdout + done.stderr, file=sys.stderr, flush=True)
            first = next(
                (line for line in done.stderr.splitlines() if line.startswith('demo:')),
                'see stderr',
            )
            return {'error': f'exit {done.returncode}: {first}'}
        summary = json.loads(summary_path.read_text())
        summary['bench_wall_s'] = time.perf_counter() - started
        return summary


def _ms(value: Any) -> str:
    return f'{1000 * float(value):.0f}' if isinstance(value, (int, float)) else '-'


def _utilization(summary: dict[str, Any]) -> str:
    """Measured joint-bus A/B and ground-bus A utilization, and the schedule's busiest frame."""
    values = summary.get('bus_utilization') or {}

    def pick(subject: str, key: str) -> str:
        for name, found in values.items():
            if subject_of(name) == subject and key in found:
                return f'{100 * float(found[key]):.1f}%'
        return '-'

    joint_a, joint_b = JOINT_BUS_STATUS[Bus.A], JOINT_BUS_STATUS[Bus.B]
    return (
        f'joint A {pick(joint_a, "utilization")} / B {pick(joint_b, "utilization")} (schedule '
        f'{pick(joint_a, "schedule_busiest_minor_frame_utilization")}), ground A '
        f'{pick(GROUND_BUS_RT_STATUS[Bus.A], "utilization")}'
    )


def verdict(summary: dict[str, Any], factor: float | None) -> tuple[bool, str]:
    """Whether the run sustained the factor (None: unpaced), and why not."""
    achieved = float(summary.get('real_time_factor_achieved') or 0.0)
    missed = (summary.get('joint_bus_frames') or {}).get('missed_frames')
    reasons = []
    if not summary.get('success'):
        violations = '; '.join(summary.get('check', {}).get('violations', []))[:80]
        reasons.append(
            f'run failed (console {summary.get("console", {}).get("final_state")}'
            + (f', checker: {violations}' if violations else '')
            + ')'
        )
    if factor is not None and achieved < SUSTAINED_FRACTION * factor:
        reasons.append(f'achieved {achieved:.2f}')
    if missed is None or missed > 0:
        reasons.append(f'{missed} missed frames')
    return not reasons, 'sustained' if not reasons else 'not sustained: ' + ', '.join(reasons)


def _factor(text: str) -> float | None:
    return None if text == 'max' else float(text)


def short_task(folder: Path) -> Path:
    """The quick input: the paper task's start, a target 6 deg away on joints 3-5 and no
    obstacle (a few seconds of motion through the whole graph)."""
    data = yaml.safe_load((SCENARIO_DIR / 'paper_fig4.yaml').read_text())
    data.update(
        name='paper_fig4_short',
        obstacles=[],
        q_target_deg=[0, -180, -134.93, -68.31, 27.57, 0, 90],
    )
    path = folder / 'paper_fig4_short.yaml'
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def run(quick: bool = False, factors: tuple[str, ...] = FACTORS) -> str:
    """The graph tables as markdown."""
    with tempfile.TemporaryDirectory(prefix='hrm_bench_graph_') as folder:
        scenario = short_task(Path(folder)) if quick else SCENARIO_DIR / 'paper_fig4.yaml'
        return _tables(scenario, ('max',) if quick else factors, 120.0 if quick else 300.0)


def _tables(scenario: Path, factors: tuple[str, ...], timeout_s: float) -> str:
    rows, cpu_columns, cpu = [], [], {}
    for factor in factors:
        s = demo_run(factor, scenario, timeout_s)
        if 'error' in s:
            rows.append((factor, *['-'] * 9, s['error'][:120]))
            continue
        _, text = verdict(s, _factor(factor))
        frames = s.get('joint_bus_frames') or {}
        rows.append(
            (
                factor,
                f'{float(s.get("real_time_factor_achieved") or 0):.2f}',
                s.get('success'),
                ' / '.join(
                    str(frames.get(k, '-'))
                    for k in ('frames', 'missed_frames', 'frame_overruns', 'no_responses')
                ),
                _ms(s.get('latency_sim_s')),
                _ms(s.get('latency_wall_s')),
                f'{float(s.get("task_duration_sim_s") or 0):.1f}',
                f'{float(s.get("run_wall_s") or 0):.1f}',
                f'{float(s.get("demo_wall_s") or 0):.1f}',
                _utilization(s),
                text,
            )
        )
        cpu_columns.append(factor)
        for node, value in (s.get('cpu_s_per_sim_s') or {}).items():
            cpu.setdefault(node, {})[factor] = value
    cpu_rows = [
        (node, *(f'{values[f]:.3f}' if f in values else '-' for f in cpu_columns))
        for node, values in sorted(cpu.items())
    ]
    cpu_rows.append(
        ('all nodes', *(f'{sum(v.get(f, 0.0) for v in cpu.values()):.3f}' for f in cpu_columns))
    )
    return '\n'.join(
        [
            '### Node graph',
            '',
            f'One demo run of `{scenario.name}` per real-time factor under lockstep simulated '
            "time ('max' = unpaced; 11 node processes, DDS on localhost). Frames: joint-bus "
            'minor frames started / missed / overruns / no-responses during the console run. '
            'Achieved = simulated seconds of the task per wall second of the run (START to '
            'end); the demo wall time is the whole job: bring-up, planning (the notebook holds '
            'the clock while it plans), run, teardown and outputs.',
            '',
            markdown_table(
                (
                    'factor set',
                    'achieved',
                    'success',
                    'frames started / missed / overruns / no-responses',
                    'command -> first motion [ms sim]',
                    '[ms wall]',
                    'task [s sim]',
                    'run wall [s]',
                    'demo wall [s]',
                    'bus utilization (measured)',
                    'verdict',
                ),
                rows,
            ),
            '',
            'CPU seconds per simulated second of the task, per node (process group, over the '
            'console run: planning included, in the notebook):',
            '',
            markdown_table(('node', *(f'factor {f}' for f in cpu_columns)), cpu_rows),
        ]
    )


def main(argv: list[str]) -> None:
    """Command line entry: print the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--quick', action='store_true', help='tiny input (tests)')
    parser.add_argument(
        '--factors',
        nargs='+',
        default=list(FACTORS),
        help="real-time factors, 'max' = unpaced (default: 1 max)",
    )
    args = parser.parse_args(argv)
    print(run(args.quick, tuple(args.factors)))


if __name__ == '__main__':
    main(sys.argv[1:])
