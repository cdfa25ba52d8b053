"""Every benchmark in one go; writes bench/RESULTS.md (issue 5). `make bench` runs this.

Run: `source env.sh && python bench/run_all.py [--quick] [--out PATH] [--scenes N] [--only S..]`

Runs the step-cost, distance-index, peers, memory, graph, response-time, VR render, Fig. 5
(VR against machine vision), DDS-delivery and network (split hosts, batch) benchmarks in this
order (each in this process, except what they start themselves), prints every table and
writes them with the machine, versions, date and repetitions to bench/RESULTS.md (or --out).
Sections not run (`--only`; the network section by default, `make bench-network` runs it) are
kept from the file it overwrites, with their date.
"""

from __future__ import annotations

import argparse
import datetime
import re
import sys
import time
import warnings
from pathlib import Path

import bench_delivery
import bench_distance_index
import bench_fig5
import bench_graph
import bench_memory
import bench_network
import bench_peers
import bench_render
import bench_response
import bench_step_cost
from bench_common import BENCH_DIR, machine_lines

SECTIONS = (
    'step',
    'index',
    'peers',
    'memory',
    'graph',
    'response',
    'render',
    'fig5',
    'delivery',
    'network',
)
DEFAULT_SECTIONS = SECTIONS[:-1]
"""`make bench`: every section but the network one (~27 min here: `make bench-network`)."""
_BLOCK = re.compile(r'<!-- section: (\w+) -->\n(.*?)\n<!-- /section -->', re.S)
_DATE = re.compile(r'^Date: (.*)$', re.M)
_KEPT = 'kept from the results of'  # a kept section keeps its first note


def kept_sections(previous: str, run_now: tuple[str, ...]) -> dict[str, str]:
    """The sections of an earlier results document that this run does not redo, each noting
    the date of the run that measured it."""
    found = _DATE.search(previous)
    date = found.group(1) if found else 'an earlier run'
    return {
        name: text if _KEPT in text else f'{text}\n\n({_KEPT} {date})'
        for name, text in _BLOCK.findall(previous)
        if name not in run_now
    }


def run(quick: bool, out: Path, scenes: int, only: tuple[str, ...] = DEFAULT_SECTIONS) -> str:
    """The sections run now, plus those of `out` that were not run now (kept), as one markdown
    document (also written to `out`)."""
    warnings.simplefilter('ignore')
    started = time.perf_counter()
    header = [
        '# Benchmark results',
        '',
        f'Date: {datetime.datetime.now().astimezone().isoformat(timespec="seconds")}'
        + (' (QUICK run: tiny inputs, not results)' if quick else ''),
        *machine_lines(),
        '',
    ]
    plot = None if quick else BENCH_DIR / 'index_scaling.png'
    kept = kept_sections(out.read_text() if out.is_file() else '', only)
    sections = []
    for name, section in (
        ('step', lambda: bench_step_cost.run(quick)),
        ('index', lambda: bench_distance_index.run(quick, plot)),
        ('peers', lambda: bench_peers.run(quick, scenes)),
        ('memory', lambda: bench_memory.run(quick)),
        ('graph', lambda: bench_graph.run(quick)),
        ('response', lambda: bench_response.run(quick)),
        ('render', lambda: bench_render.run(20 if quick else 200)),
        (
            'fig5',
            lambda: bench_fig5.run(quick, plot_path=None if quick else bench_fig5.DEFAULT_PLOT),
        ),
        ('delivery', lambda: bench_delivery.run(quick)),
        ('network', lambda: bench_network.run(quick)),
    ):
        if name not in only:
            if name in kept:
                sections.append(_block(name, kept[name]))
            continue
        t0 = time.perf_counter()
        text = section()
        sections.append(_block(name, f'{text}\n\n({name}: {time.perf_counter() - t0:.0f} s)'))
        print(sections[-1], '\n', flush=True)
    total = time.perf_counter() - started
    document = (
        '\n'.join(header)
        + '\n'
        + '\n\n'.join(sections)
        + (f'\n\nTotal benchmark wall time: {total:.0f} s.\n')
    )
    out.write_text(document)
    return document


def _block(name: str, text: str) -> str:
    return f'<!-- section: {name} -->\n{text}\n<!-- /section -->'


def main(argv: list[str]) -> None:
    """Command line entry."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--quick', action='store_true', help='tiny input (tests)')
    parser.add_argument('--out', type=Path, default=BENCH_DIR / 'RESULTS.md')
    parser.add_argument('--scenes', type=int, default=100)
    parser.add_argument(
        '--only',
        nargs='+',
        choices=SECTIONS,
        default=list(DEFAULT_SECTIONS),
        help='run only these sections (default: all but network); the others are kept from --out',
    )
    args = parser.parse_args(argv)
    run(args.quick, args.out, args.scenes, tuple(args.only))
    print(f'wrote {args.out}')


if __name__ == '__main__':
    main(sys.argv[1:])
