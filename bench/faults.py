"""The fault, bad-input and security campaign (`make faults`): one table, bench/FAULTS.md.

Run: `source env.sh && python bench/faults.py [--jobs N] [--only SECTION ..] [--cases NAME ..]
[--fuzz N] [--out PATH]`

Sections: 'rig' (faults injected mid-task into the real multi-process graph: joints, 1553B word
errors, UDP link faults, crashed nodes; faults_rig), 'security' (forged and malformed operator
commands, decoder fuzzing, key file and sockets; faults_security) and 'bad_input' (malformed
scenarios, out-of-range and unknown parameters; faults_bad_input). Each graph trial runs in a
process of its own with its own ROS_DOMAIN_ID (hrm_bringup.domains), `--jobs` at once; lockstep
time makes the result of a trial independent of how many run beside it. Prints the table and
writes it with the machine, the date and the wall time of each section.
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import signal
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from bench_common import BENCH_DIR, REPO_DIR, machine_lines
from fault_rows import FaultRow, fault_table

SECTIONS = ('rig', 'security', 'bad_input')
TRIAL_TIMEOUT_S = 600.0  # one graph trial (the longest takes ~2 min here)
FUZZ_EXAMPLES = 100_000


def _rig_cases() -> dict:
    from faults_rig import rig_cases  # imports rclpy and the graph: only where they are used

    return {case.trial.name: case for case in rig_cases()}


def run_one_trial(name: str, out_dir: Path) -> None:
    """Child mode: run trial `name` in a domain of its own, write out_dir/run.json."""
    from faults_graph import run_trial

    from hrm_bringup.domains import claim_domain_id

    domain_id, lock = claim_domain_id()
    os.environ['ROS_DOMAIN_ID'] = str(domain_id)
    try:
        run = run_trial(_rig_cases()[name].trial, out_dir, log=lambda _text: None)
    finally:
        lock.close()
    (out_dir / 'run.json').write_text(json.dumps(run.to_json()))


def rig_rows(names: list[str], out_dir: Path, jobs: int) -> list[FaultRow]:
    """Run the graph trials (`jobs` child processes at once) and judge each run."""
    from faults_graph import TrialRun

    cases = _rig_cases()

    def run(name: str) -> list[FaultRow]:
        trial_dir = out_dir / name
        started = time.perf_counter()
        child = subprocess.Popen(
            [
                sys.executable,
                str(BENCH_DIR / 'faults.py'),
                '--run-trial',
                name,
                '--trial-out',
                str(trial_dir),
            ],
            env=os.environ.copy(),
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            start_new_session=True,
        )
        try:
            _, stderr = child.communicate(timeout=TRIAL_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            os.killpg(child.pid, signal.SIGINT)  # the child's bring-up tears its graph down
            try:
                _, stderr = child.communicate(timeout=30.0)
            except subprocess.TimeoutExpired:
                os.killpg(child.pid, signal.SIGKILL)
                _, stderr = child.communicate()
            stderr += f'\ntimed out after {TRIAL_TIMEOUT_S:g} s of wall time'
        wall_s = time.perf_counter() - started
        if child.returncode != 0 or not (trial_dir / 'run.json').is_file():
            print(f'  {name}: FAILED to run ({wall_s:.0f} s): {stderr[-2000:]}', flush=True)
            return [
                FaultRow(
                    name,
                    '-',
                    '-',
                    '-',
                    '-',
                    'the trial did not run',
                    '-',
                    False,
                    stderr.strip().splitlines()[-1] if stderr.strip() else '',
                )
            ]
        data = json.loads((trial_dir / 'run.json').read_text())
        rows = cases[name].rows(TrialRun.from_json(data, cases[name].trial))
        verdicts = ', '.join('holds' if r.holds else 'DOES NOT HOLD' for r in rows)
        print(f'  {name}: {wall_s:.0f} s wall, {verdicts}', flush=True)
        return rows

    with ThreadPoolExecutor(max_workers=jobs) as pool:
        return [row for rows in pool.map(run, names) for row in rows]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--only', nargs='+', choices=SECTIONS, default=list(SECTIONS))
    parser.add_argument(
        '--cases',
        nargs='+',
        default=None,
        metavar='NAME',
        help='graph trials to run (default: all)',
    )
    parser.add_argument('--jobs', type=int, default=2, help='graph trials at once (2)')
    parser.add_argument(
        '--fuzz', type=int, default=FUZZ_EXAMPLES, help=f'inputs per decoder ({FUZZ_EXAMPLES})'
    )
    parser.add_argument('--out', type=Path, default=BENCH_DIR / 'FAULTS.md')
    parser.add_argument(
        '--work',
        type=Path,
        default=REPO_DIR / 'outputs' / 'faults',
        help='bags and logs of the trials',
    )
    parser.add_argument('--run-trial', default=None, help=argparse.SUPPRESS)
    parser.add_argument('--trial-out', type=Path, default=None, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.run_trial:
        run_one_trial(args.run_trial, args.trial_out)
        return 0
    if not 1 <= args.jobs <= 8:
        parser.error('--jobs: 1..8')
    started = time.perf_counter()
    rows: list[FaultRow] = []
    timings = []
    for section in args.only:
        print(f'== {section}', flush=True)
        section_started = time.perf_counter()
        if section == 'rig':
            names = args.cases or list(_rig_cases())
            unknown = sorted(set(names) - set(_rig_cases()))
            if unknown:
                parser.error(f'unknown trials {unknown}; known: {sorted(_rig_cases())}')
            rows += rig_rows(names, args.work, args.jobs)
        elif section == 'security':
            from faults_security import security_rows

            rows += security_rows(args.fuzz)
        else:
            from faults_bad_input import bad_input_rows

            rows += bad_input_rows()
        timings.append(f'{section} {time.perf_counter() - section_started:.0f} s')
    table = fault_table(rows)
    failing = [r for r in rows if not r.holds]
    total_s = time.perf_counter() - started
    document = '\n'.join(
        [
            '# Fault campaign',
            '',
            f'Date: {datetime.datetime.now().astimezone().isoformat(timespec="seconds")}',
            *machine_lines(),
            f'- wall time {total_s:.0f} s ({", ".join(timings)}); '
            f'graph trials {args.jobs} at once',
            '',
            f'{len(rows) - len(failing)} of {len(rows)} rows hold.',
            '',
            table,
            '',
        ]
    )
    print(table)
    print(f'{len(rows) - len(failing)} of {len(rows)} rows hold; {total_s:.0f} s')
    args.out.write_text(document)
    return 0 if not failing else 1


if __name__ == '__main__':
    sys.exit(main())
