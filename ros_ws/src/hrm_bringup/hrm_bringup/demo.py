"""The main job (`make demo` = `python -m hrm_bringup.demo --out outputs`): the paper's experiment
through the whole node graph.

Brings the graph up (bring-up core, lockstep simulated time paced at --real-time-factor, or
unpaced with 'max'; the links recorded into <out>/bag), has the operator console run the
scenario (default scenarios/paper_fig4.yaml; a missing scenario is an error) as a user would
(`ros2 run hrm_console console run ...`), waits for the end (the console pauses the lockstep
clock at the instant the task ends, so the bag ends there in every run), tears the graph down
(`--hosts split`: the graph on three hosts in network namespaces, this process and the console
on the desk host; `--link-loss PCT` drops that share of the packets on every link), then writes
into <out>/: scenario.yaml (resolve_scenario: every default written out), the bag, fig4.png
(the EXECUTED joint angles and velocities read back from the bag's /joint_states, the minimum
distance recomputed with runner.PlanningChecker), summary.json and summary.md.

This module is the orchestration; demo_readback reads the bag back (bag -> executed motion,
checked), demo_report writes the summary and the plot.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import time
from collections.abc import Sequence
from pathlib import Path

import yaml

from hrm_bringup.bringup import RunningGraph, network_for, real_time_factor
from hrm_bringup.demo_readback import ReadbackError, read_back
from hrm_bringup.demo_report import (
    DemoSummary,
    RefusedSummary,
    RunCapture,
    demo_summary,
    plot_executed,
    refused_summary,
    write_summary,
)
from hrm_bringup.diagnostics_capture import DiagnosticsCollector
from hrm_bringup.graph import GraphOptions
from hrm_bringup.hosts import HOST_MODES
from hrm_bringup.process_group import BringupError
from hrm_bringup.vr_capture import VrCapture
from hrm_planner.errors import PlannerError
from hrm_planner.scenario import load_scenario, resolve_scenario

READERS_MATCH_TIMEOUT_S = 30.0
"""Wall time the demo's own readers get to match the graph's publishers before the task."""


class DemoError(Exception):
    """The demo could not run to the end; the message says where it stopped."""


def default_scenario_path() -> Path:
    """scenarios/paper_fig4.yaml of the repository ($HRM_ROOT or the working directory)."""
    return Path(os.environ.get('HRM_ROOT', '.')) / 'scenarios' / 'paper_fig4.yaml'


def scenario_file(scenario_path: Path | None) -> Path:
    """The scenario to run: the one given, else the default; DemoError naming the path when it
    is not a file."""
    path = default_scenario_path() if scenario_path is None else scenario_path
    if not path.is_file():
        raise DemoError(f'scenario {path} not found')
    return path


def _start_sent_s(console_summary_path: Path) -> float:
    """The console's START instant (0 when it never sent one or left no summary)."""
    if not console_summary_path.is_file():
        return 0.0
    return float(json.loads(console_summary_path.read_text()).get('start_sent_sim_s') or 0.0)


def _console_command(scenario_path: Path, summary_path: Path, timeout_s: float) -> list[str]:
    return [
        'ros2',
        'run',
        'hrm_console',
        'console',
        'run',
        str(scenario_path),
        '--summary-json',
        str(summary_path),
        '--real-time-timeout',
        f'{timeout_s:g}',
        '--print-period',
        '5',
        '--pause-clock-at-end',
        '--ros-args',
        '-p',
        'use_sim_time:=true',
    ]


def run_console(graph: RunningGraph, command: list[str], timeout_s: float) -> int:
    """Run the console as a process; a node of the graph dying stops it (DemoError)."""
    console = subprocess.Popen(command, env=os.environ.copy(), start_new_session=True)
    deadline = time.monotonic() + timeout_s + 30.0
    try:
        while True:
            code = console.poll()
            if code is not None:
                return code
            died = graph.group.poll()
            if died is not None:
                raise DemoError(f'{died.describe()} during the run')
            if time.monotonic() > deadline:
                raise DemoError('the console did not finish in time')
            time.sleep(0.1)
    finally:
        if console.poll() is None:
            console.terminate()
            try:
                console.wait(timeout=5.0)
            except subprocess.TimeoutExpired:
                console.kill()
                console.wait()


def _rtf_text(real_time_factor: float) -> str:
    return 'max (unpaced)' if real_time_factor == 0.0 else f'{real_time_factor:g}'


def run_demo(
    out_dir: Path,
    scenario_path: Path | None,
    real_time_factor: float,
    monitor: bool,
    timeout_s: float,
    hosts: str = 'one',
    link_loss_percent: float = 0.0,
    netem: str = '',
) -> DemoSummary | RefusedSummary:
    """Run the whole demo; returns the summary written to <out>/summary.json."""
    demo_started = time.monotonic()
    scenario_path = scenario_file(scenario_path)
    network = network_for(hosts, link_loss_percent, netem)
    out_dir.mkdir(parents=True, exist_ok=True)
    scenario = load_scenario(scenario_path)
    (out_dir / 'scenario.yaml').write_text(
        yaml.safe_dump(resolve_scenario(scenario), sort_keys=False)
    )
    bag_dir = out_dir / 'bag'
    if bag_dir.exists():
        shutil.rmtree(bag_dir)
    console_summary_path = out_dir / 'console_summary.json'
    console_summary_path.unlink(missing_ok=True)
    options = GraphOptions(
        real_time_factor=real_time_factor,
        bag_path=str(bag_dir.resolve()),
        monitor=monitor,
        initial_positions_rad=tuple(float(v) for v in scenario.q_initial_rad),
        extra_participants=('operator_console',),
        vr=True,
    )
    print(
        f'demo: bringing up the graph (real-time factor {_rtf_text(real_time_factor)}, logs '
        f'in {out_dir / "logs"})',
        flush=True,
    )
    with RunningGraph(options, out_dir / 'logs', network=network) as graph:
        died = graph.start()
        if died is not None:
            raise DemoError(f'{died.describe()} during start-up')
        print(f'demo: all {len(graph.names)} nodes up; running {scenario_path}', flush=True)
        collector = DiagnosticsCollector(graph.watcher)
        vr_capture = VrCapture(graph.watcher.node)  # spun by the collector's thread
        # Simulated time stands at 0 until the console joins (an expected participant): readers
        # matched now hear the run from its first message (else the peak bus utilization, the
        # one of START's period, was missed in one of two runs).
        if not graph.watcher.wait_until_matched(
            [collector.subscription, *vr_capture.subscriptions], READERS_MATCH_TIMEOUT_S
        ):
            raise DemoError(
                f"the demo's readers of /diagnostics and the VR topics did not match their "
                f'publishers within {READERS_MATCH_TIMEOUT_S:g} s'
            )
        cpu_before = graph.group.cpu_seconds()
        console_code = run_console(
            graph, _console_command(scenario_path, console_summary_path, timeout_s), timeout_s
        )
        cpu_after = graph.group.cpu_seconds()
        vr = vr_capture.finish(_start_sent_s(console_summary_path), out_dir)
        diagnostics = collector.stop()
        links = network.link_counters() if network is not None else {}
        print('demo: stopping the graph', flush=True)
    if not console_summary_path.is_file():
        raise DemoError(f'the console exited with code {console_code} without a summary')
    run = RunCapture(
        console=json.loads(console_summary_path.read_text()),
        console_exit_code=console_code,
        vr=vr,
        diagnostics=diagnostics,
        network={
            'hosts': hosts,
            'link_loss_percent': link_loss_percent,
            'netem': netem,
            'links': links,
        },
        cpu_s={name: cpu_after[name] - cpu_before.get(name, 0.0) for name in sorted(cpu_after)},
        real_time_factor=real_time_factor,
    )
    summary: DemoSummary | RefusedSummary
    if run.console.get('start_sent_sim_s') is None:  # refused before any motion: nothing to check
        summary = refused_summary(scenario, run, time.monotonic() - demo_started)
    else:
        executed = read_back(bag_dir, scenario)
        plot_executed(executed, scenario, out_dir / 'fig4.png')
        summary = demo_summary(scenario, run, executed, time.monotonic() - demo_started)
    write_summary(summary, out_dir)
    return summary


def main(argv: Sequence[str] | None = None) -> int:
    """`python -m hrm_bringup.demo --out outputs [--scenario S] [--real-time-factor F]`."""
    parser = argparse.ArgumentParser(prog='hrm_bringup.demo', description=__doc__.split('\n\n')[0])
    parser.add_argument('--out', type=Path, default=Path('outputs'))
    parser.add_argument(
        '--scenario',
        type=Path,
        default=None,
        help='scenario YAML (default scenarios/paper_fig4.yaml)',
    )
    parser.add_argument(
        '--real-time-factor',
        type=real_time_factor,
        default=1.0,
        help="simulated seconds per wall second (1.0), or 'max': unpaced, as "
        'fast as the machine allows; the results are the same',
    )
    parser.add_argument('--monitor', action='store_true', help='also run the bus monitor')
    parser.add_argument(
        '--timeout', type=float, default=300.0, help='wall seconds the console may take (300)'
    )
    parser.add_argument(
        '--hosts',
        choices=HOST_MODES,
        default='one',
        help="'split': the graph on three hosts in network namespaces (root)",
    )
    parser.add_argument(
        '--link-loss',
        type=float,
        default=0.0,
        metavar='PCT',
        help='with --hosts split: drop this share of the packets on each link',
    )
    parser.add_argument(
        '--netem',
        default='',
        metavar='ARGS',
        help='with --hosts split: tc netem arguments for every link',
    )
    args = parser.parse_args(argv)
    try:
        summary = run_demo(
            args.out,
            args.scenario,
            args.real_time_factor,
            args.monitor,
            args.timeout,
            args.hosts,
            args.link_loss,
            args.netem,
        )
    except (DemoError, ReadbackError, BringupError, PlannerError, OSError) as error:
        print(f'demo: FAILED: {error}', file=sys.stderr)
        return 1
    print((args.out / 'summary.md').read_text())
    print(
        f'demo: outputs in {args.out.resolve()}/ (scenario.yaml, bag/, fig4.png, summary.json, '
        f'summary.md, logs/)',
        flush=True,
    )
    return 0 if summary.success else 1


if __name__ == '__main__':
    sys.exit(main())
