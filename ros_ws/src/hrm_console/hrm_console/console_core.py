"""Operator console logic without ROS: the command line, the datagrams each command sends, the
status line and progress bar, and the exit codes.

Exit codes: 0 the command was accepted (for `run`: the task SUCCEEDED); 1 the task ended
FAILED, STOPPED or ESTOPPED; 2 usage error, unreadable scenario file, missing or too-open key
file; 3 the rig refused (a NAK, or a task refused before motion), printing the reason it gave;
4 no answer from the rig in time (no notebook on the link, no ACK, run timeout).
"""

from __future__ import annotations

import argparse
import math
import os
from collections.abc import Sequence
from enum import IntEnum
from pathlib import Path

from hrm_msgs_py.protocol.states import TaskState
from hrm_msgs_py.protocol.udp import (
    EStop,
    ObstacleUpdate,
    Pause,
    Payload,
    Resume,
    Start,
    Status,
    Stop,
    TaskChunk,
)
from hrm_msgs_py.udp_link import DEFAULT_KEY_FILE, split_task_text

CONTROL_COMMANDS = {'start': Start, 'pause': Pause, 'resume': Resume, 'stop': Stop}
NO_OBSTACLE_CLEARANCE_M = 1000.0
"""The notebook reports 'no obstacle' as this clearance (Status carries finite values only)."""


class ExitCode(IntEnum):
    """Exit status of the console (see the module docstring)."""

    OK = 0
    TASK_NOT_SUCCEEDED = 1
    USAGE = 2
    REFUSED = 3
    NO_ANSWER = 4


class ConsoleError(Exception):
    """The console cannot go on; `exit_code` says how it ends, the message says why."""

    def __init__(self, message: str, exit_code: ExitCode) -> None:
        super().__init__(message)
        self.exit_code = exit_code


def build_parser() -> argparse.ArgumentParser:
    """The console's command line: `console [--key-file F] [--timeout S] COMMAND ...`."""
    parser = argparse.ArgumentParser(
        prog='console', description='Operator console of the HRM ground test rig.'
    )
    parser.add_argument(
        '--key-file',
        default=None,
        help=f'operator HMAC key (default $HRM_KEY_FILE or {DEFAULT_KEY_FILE})',
    )
    parser.add_argument(
        '--timeout',
        type=float,
        default=15.0,
        metavar='S',
        help='wall seconds to wait for the link and for each answer (15)',
    )
    commands = parser.add_subparsers(dest='command', required=True, metavar='COMMAND')
    run = commands.add_parser('run', help='load a scenario, start it, follow it to the end')
    run.add_argument('scenario', type=Path, help='scenario YAML file')
    run.add_argument(
        '--real-time-timeout',
        type=float,
        default=600.0,
        metavar='S',
        help='give up (and stop the task) after this many wall seconds (600)',
    )
    run.add_argument(
        '--task-id',
        type=int,
        default=None,
        help='task id (default: random; in lockstep, derived from the scenario and '
        'the instant the console joined)',
    )
    run.add_argument(
        '--pause-clock-at-end',
        action='store_true',
        help='in lockstep, pause the sim clock at the instant the task ends (what '
        'the graph records then ends there in every run)',
    )
    run.add_argument(
        '--summary-json',
        type=Path,
        default=None,
        metavar='PATH',
        help='write the run summary (final state, latency) as JSON',
    )
    run.add_argument(
        '--print-period',
        type=float,
        default=1.0,
        metavar='S',
        help='wall seconds between status lines when stderr is not a TTY (1)',
    )
    for name, payload in CONTROL_COMMANDS.items():
        sub = commands.add_parser(name, help=f'{name} the task ({payload.__doc__.strip()})')
        sub.add_argument(
            '--task',
            type=int,
            default=None,
            help='task id (default: the task the notebook reports)',
        )
    commands.add_parser('estop', help='emergency stop of the whole rig')
    obstacle = commands.add_parser('obstacle', help='move obstacle INDEX of the running task')
    obstacle.add_argument('index', type=int)
    obstacle.add_argument(
        '--position',
        type=float,
        nargs=3,
        required=True,
        metavar=('X', 'Y', 'Z'),
        help='world position now [m]',
    )
    obstacle.add_argument(
        '--velocity',
        type=float,
        nargs=3,
        default=(0.0, 0.0, 0.0),
        metavar=('VX', 'VY', 'VZ'),
        help='world velocity from now [m/s]',
    )
    obstacle.add_argument('--task', type=int, default=None)
    commands.add_parser('status', help="print the notebook's status once")
    return parser


def parse_args(argv: Sequence[str]) -> argparse.Namespace:
    """Parse and check the command line; ConsoleError(USAGE) for bad values."""
    args = build_parser().parse_args(list(argv))
    if not (math.isfinite(args.timeout) and args.timeout > 0.0):
        raise ConsoleError(
            f'--timeout must be a positive number, got {args.timeout}', ExitCode.USAGE
        )
    if args.command == 'run':
        if not (math.isfinite(args.real_time_timeout) and args.real_time_timeout > 0.0):
            raise ConsoleError('--real-time-timeout must be a positive number', ExitCode.USAGE)
        if args.task_id is not None and not 1 <= args.task_id <= 0xFFFFFFFF:
            raise ConsoleError(f'--task-id must be in 1..{0xFFFFFFFF}', ExitCode.USAGE)
    if args.command == 'obstacle':
        values = (*args.position, *args.velocity)
        if not all(math.isfinite(v) for v in values) or not 0 <= args.index <= 0xFFFF:
            raise ConsoleError(
                'obstacle: index 0..65535 and finite position/velocity needed', ExitCode.USAGE
            )
    return args


def key_path(argument: str | None, environ: dict[str, str] | os._Environ[str]) -> Path:
    """--key-file, else $HRM_KEY_FILE, else the default path."""
    return Path(os.path.expanduser(argument or environ.get('HRM_KEY_FILE') or DEFAULT_KEY_FILE))


def task_payloads(task_id: int, scenario_text: str) -> list[TaskChunk]:
    """The TASK_CHUNKs carrying a scenario text."""
    return split_task_text(task_id, scenario_text)


def command_payload(args: argparse.Namespace, task_id: int) -> Payload:
    """The payload of a start/pause/resume/stop/estop/obstacle command for `task_id`."""
    if args.command in CONTROL_COMMANDS:
        return CONTROL_COMMANDS[args.command](task_id)
    if args.command == 'estop':
        return EStop()
    if args.command == 'obstacle':
        return ObstacleUpdate(task_id, args.index, tuple(args.position), tuple(args.velocity))
    raise ConsoleError(f'{args.command} sends no single command', ExitCode.USAGE)


def needs_task_id(args: argparse.Namespace) -> bool:
    """Whether the command names a task, so the console must learn it when not given."""
    return args.command in CONTROL_COMMANDS or args.command == 'obstacle'


def final_exit_code(status: Status) -> ExitCode:
    """Exit code of `run` for a final status."""
    if status.state is TaskState.SUCCEEDED:
        return ExitCode.OK
    if status.state is TaskState.FAILED and status.fault.startswith('refused'):
        return ExitCode.REFUSED
    return ExitCode.TASK_NOT_SUCCEEDED


def _clearance_text(clearance_m: float) -> str:
    if clearance_m >= NO_OBSTACLE_CLEARANCE_M:
        return 'min dist -'
    return f'min dist {clearance_m:.3f} m'


def format_status(status: Status, q_rad: Sequence[float] | None) -> str:
    """One status line: task, state, progress, joint angles [deg], min distance, end error,
    fault."""
    parts = [
        f'task {status.task_id}',
        f'{status.state.name:<9}',
        f'{100.0 * status.progress:5.1f}%',
    ]
    if q_rad is not None:
        parts.append('q [' + ' '.join(f'{math.degrees(v):7.2f}' for v in q_rad) + '] deg')
    parts.append(_clearance_text(status.min_clearance_m))
    parts.append(f'end err {1000.0 * status.end_error_m:7.2f} mm')
    if status.fault:
        parts.append(f'fault: {status.fault}')
    return '  '.join(parts)


def progress_bar(status: Status, q_rad: Sequence[float] | None, width: int = 30) -> str:
    """The one-line progress bar shown on a TTY (rewritten with a carriage return)."""
    filled = round(width * min(max(status.progress, 0.0), 1.0))
    bar = '#' * filled + '-' * (width - filled)
    return f'[{bar}] {format_status(status, q_rad)}'
