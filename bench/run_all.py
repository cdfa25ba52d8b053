"""Every benchmark in one go; writes bench/RESULTS.md (issue 5). `make bench` runs this.

Run: `source env.sh && python bench/run_all.py [--quick] [--out PATH] [--scenes N] [--only S..]`

Runs the step-cost, distance-index, peers, memory, graph, DDS-delivery and network (split
hosts, batch) benchmarks in this order (each in this process, except what they start
themselves), prints every table and writes them with the machine, versions, date and
repetitions to bench/RESULTS.md (or --out).
"""

from __future__ import annotations

import argparse
import datetime
import sys
import time
import warnings
from pathlib import Path

import bench_delivery
import bench_distance_index
import bench_graph
import bench_memory
import bench_network
import bench_peers
import bench_step_cost
from bench_common import BENCH_DIR, machine_lines

SECTIONS = ('step', 'index', 'peers', 'memory', 'graph', 'delivery', 'network')


def run(quick: bool, out: Path, scenes: int, only: tuple[str, ...] = SECTIONS) -> str:
    """All sections as one markdown document (also written to `out`)."""
    warnings.simplefilter('ignore')
    started = time.perf_counter()
    header = ['# Benchmark results', '',
              f'Date: {datetime.datetime.now().astimezone().isoformat(timespec="seconds")}'
              + (' (QUICK run: tiny inputs, not results)' if quick else ''),
              *machine_lines(), '']
    plot = None if quick else BENCH_DIR / 'index_scaling.png'
    sections = []
    for name, section in (
            ('step', lambda: bench_step_cost.run(quick)),
            ('index', lambda: bench_distance_index.run(quick, plot)),
            ('peers', lambda: bench_peers.run(quick, scenes)),
            ('memory', lambda: bench_memory.run(quick)),
            ('graph', lambda: bench_graph.run(quick)),
            ('delivery', lambda: bench_delivery.run(quick)),
            ('network', lambda: bench_network.run(quick))):
        if name not in only:
            continue
        t0 = time.perf_counter()
        text = section()
        sections.append(f'{text}\n\n({name}: {time.perf_counter() - t0:.0f} s)')
        print(sections[-1], '\n', flush=True)
    total = time.perf_counter() - started
    document = '\n'.join(header) + '\n' + '\n\n'.join(sections) + (
        f'\n\nTotal benchmark wall time: {total:.0f} s.\n')
    out.write_text(document)
    return document


def main(argv: list[str]) -> None:
    """Command line entry."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--quick', action='store_true', help='tiny input (tests)')
    parser.add_argument('--out', type=Path, default=BENCH_DIR / 'RESULTS.md')
    parser.add_argument('--scenes', type=int, default=100)
    parser.add_argument('--only', nargs='+', choices=SECTIONS, default=list(SECTIONS),
                        help='run only these sections')
    args = parser.parse_args(argv)
    run(args.quick, args.out, args.scenes, tuple(args.only))
    print(f'wrote {args.out}')


if __name__ == '__main__':
    main(sys.argv[1:])
