"""The rig over a network and many graphs at once (issue 14): the paper task on one host and
split over three hosts with lossy links, and the batch throughput from 1 to 4 graphs at once.

Run: `source env.sh && python bench/bench_network.py [--quick] [--jobs 1 2 4] [--tasks N]`

Split rows (root only): one demo run each, unpaced, of the same task on one host, on three
hosts (network namespaces, DDS over UDP) and on three hosts with 5 % of the packets lost on
every link; each bag is compared message by message with the one-host bag.

Batch rows: the same tasks (the paper task N times) through `hrm_bringup.batch` with 1, 2 and
4 graphs at once, each graph unpaced in its own ROS_DOMAIN_ID. Throughput = tasks per hour of
the batch's wall time; a task's cost is its whole process tree (bring-up, planning, run,
teardown) from the kernel's accounting. The quick run uses the graph bench's short task.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

from bench_common import SCENARIO_DIR, markdown_table
from bench_graph import short_task

from hrm_ground_inspection.bag_compare import compare_streams, topic_streams

SPLIT_CASES = (
    ('one host', ()),
    ('split, 3 hosts', ('--hosts', 'split')),
    ('split, 5 % loss per link', ('--hosts', 'split', '--link-loss', '5')),
)
JOBS = (1, 2, 4)


def _demo(out: Path, scenario: Path, options: tuple[str, ...]) -> dict[str, Any]:
    done = subprocess.run(
        [
            sys.executable,
            '-m',
            'hrm_bringup.demo',
            '--out',
            str(out),
            '--scenario',
            str(scenario),
            '--real-time-factor',
            'max',
            *options,
        ],
        env=os.environ.copy(),
        capture_output=True,
        text=True,
        timeout=900,
    )
    path = out / 'summary.json'
    if not path.is_file():
        tail = (done.stdout + done.stderr).strip().splitlines()[-2:]
        return {'error': f'exit {done.returncode}: {" | ".join(tail)}'}
    return json.loads(path.read_text())


def split_table(scenario: Path, folder: Path) -> str:
    """One host vs three hosts vs three lossy hosts: factor, wall, loss, same bag."""
    if os.geteuid() != 0 or shutil.which('nft') is None:
        return '### Split hosts\n\nNot run: the split rig needs root and nftables.'
    rows, reference = [], None
    for label, options in SPLIT_CASES:
        out = folder / label.replace(' ', '_').replace(',', '').replace('%', 'pct')
        s = _demo(out, scenario, options)
        if 'error' in s:
            rows.append((label, *['-'] * 6, s['error'][:120]))
            continue
        streams = topic_streams(out / 'bag')
        if reference is None:
            reference, same = streams, 'reference'
        else:
            differences = compare_streams(reference, streams)
            same = 'identical' if not differences else f'{len(differences)} topics differ'
        links = (s.get('network') or {}).get('links') or {}
        arrived = sum(link['packets_in'] for link in links.values())
        dropped = sum(link['packets_dropped'] for link in links.values())
        rows.append(
            (
                label,
                s['success'],
                f'{s["real_time_factor_achieved"]:.2f}',
                f'{s["run_wall_s"]:.1f}',
                f'{s["demo_wall_s"]:.1f}',
                f'{s["no_responses"]} / {s["frames_missed"]} / {s["overruns"]}',
                f'{dropped} of {arrived}' if links else '-',
                same,
            )
        )
    return '\n'.join(
        [
            '### Split hosts and lossy links',
            '',
            f"`{scenario.name}` unpaced under lockstep, once per case: on this machine's "
            'network, on three hosts (desk: console + notebook; inspection; rig: central '
            'controller, joints, sim clock; network namespaces on one switch, Fast DDS over '
            'UDPv4, static peers), and on three hosts with 5 % of the packets each host '
            'receives dropped at random (nftables, in the kernel). The bag of each run is '
            "compared message by message with the one-host run's. This kernel has no netem "
            '(CONFIG_NET_SCH_NETEM), so no delay, jitter or reordering row.',
            '',
            markdown_table(
                (
                    'case',
                    'success',
                    'factor achieved',
                    'run wall [s]',
                    'demo wall [s]',
                    'no-responses / missed / overruns',
                    'packets dropped',
                    'bag vs one host',
                ),
                rows,
            ),
        ]
    )


def batch_table(scenario: Path, tasks: int, jobs: tuple[int, ...], folder: Path) -> str:
    """Throughput and whole per-task cost at each concurrency."""
    rows, base = [], None
    for n in jobs:
        out = folder / f'batch_{n}'
        done = subprocess.run(
            [
                sys.executable,
                '-m',
                'hrm_bringup.batch',
                '--jobs',
                str(n),
                '--tasks',
                str(tasks),
                '--out',
                str(out),
                str(scenario),
            ],
            env=os.environ.copy(),
            capture_output=True,
            text=True,
            timeout=3600,
        )
        path = out / 'batch.json'
        if not path.is_file():
            rows.append((n, *['-'] * 5, f'exit {done.returncode}'))
            continue
        totals = json.loads(path.read_text())['totals']
        base = base or totals['tasks_per_hour']
        rows.append(
            (
                n,
                f'{totals["tasks_succeeded"]}/{totals["tasks"]}',
                f'{totals["wall_s"]:.0f}',
                f'{totals["tasks_per_hour"]:.1f}',
                f'{totals["tasks_per_hour"] / base:.2f}',
                f'{totals["mean_task_wall_s"]:.1f}',
                f'{totals["mean_task_cpu_s"]:.1f}',
            )
        )
    return '\n'.join(
        [
            '### Batch: graphs at once',
            '',
            f'{tasks} tasks of `{scenario.name}` through `hrm_bringup.batch` (each task a whole '
            'demo: bring-up, planning, unpaced run, teardown, check), N graphs at a time, each in '
            "its own ROS_DOMAIN_ID. Speed-up is against 1 graph at a time, in this process's run. "
            'CPU per task is the whole process tree of the task (wait4).',
            '',
            markdown_table(
                (
                    'graphs at once',
                    'succeeded',
                    'batch wall [s]',
                    'tasks / hour',
                    'speed-up',
                    'wall per task [s]',
                    'CPU per task [s]',
                ),
                rows,
            ),
        ]
    )


def run(quick: bool = False, jobs: tuple[int, ...] = JOBS, tasks: int = 4) -> str:
    """Both tables as markdown."""
    with tempfile.TemporaryDirectory(prefix='hrm_bench_network_') as name:
        folder = Path(name)
        scenario = short_task(folder) if quick else SCENARIO_DIR / 'paper_fig4.yaml'
        return '\n\n'.join(
            [
                split_table(scenario, folder),
                batch_table(scenario, 2 if quick else tasks, (1, 2) if quick else jobs, folder),
            ]
        )


def main(argv: list[str]) -> None:
    """Command line entry: print the tables."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--quick', action='store_true', help='the short task (tests)')
    parser.add_argument('--jobs', type=int, nargs='+', default=list(JOBS))
    parser.add_argument('--tasks', type=int, default=4)
    args = parser.parse_args(argv)
    print(run(args.quick, tuple(args.jobs), args.tasks))


if __name__ == '__main__':
    main(sys.argv[1:])
