"""The `ros2` entry point: argparse dispatch to run/topic/node/param, ros2cli's exit codes.

A verb returns None (exit 0), an int (that exit code) or a string (printed to stderr, exit 1);
a Ros2CliError is reported like a returned string, and Ctrl-C exits with code 2 (SIGINT),
as ros2cli does.
"""

import argparse
import signal
import sys
from collections.abc import Callable, Sequence

from hrm_ros2cli import verb_run
from hrm_ros2cli.errors import Ros2CliError

_COMMANDS: dict[str, str] = {
    'run': 'Run a package specific executable',
    'topic': 'Various topic related sub-commands',
    'node': 'Various node related sub-commands',
    'param': 'Various param related sub-commands',
}


def _graph_command(module_name: str) -> tuple[Callable, Callable]:
    """Import a graph verb module (which loads rclpy) only when its command is used."""
    import importlib

    module = importlib.import_module(f'hrm_ros2cli.{module_name}')
    return module.add_arguments, module.main


def build_parser(argv: Sequence[str]) -> argparse.ArgumentParser:
    """The top-level parser; only the selected command's module is imported."""
    parser = argparse.ArgumentParser(
        prog='ros2',
        description='ros2 is an extensible command-line tool for ROS 2.',
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument(
        '--use-python-default-buffering',
        action='store_true',
        help='Do not force line buffering in stdout and instead use the python default buffering',
    )
    commands = parser.add_subparsers(
        dest='command', metavar='Call `ros2 <command> -h` for more detailed usage.'
    )
    selected = next((a for a in argv if not a.startswith('-')), None)
    for name, description in _COMMANDS.items():
        sub = commands.add_parser(name, help=description, description=description)
        if name != selected:
            continue
        if name == 'run':
            verb_run.add_arguments(sub)
            sub.set_defaults(command_main=verb_run.main)
        else:
            add_arguments, command_main = _graph_command(f'verb_{name}')
            add_arguments(sub)
            sub.set_defaults(command_main=command_main)
    return parser


def run(argv: Sequence[str]) -> int:
    """Parse `argv`, run the command, and map its outcome to an exit code."""
    parser = build_parser(argv)
    args = parser.parse_args(argv)
    if not args.use_python_default_buffering:
        sys.stdout.reconfigure(line_buffering=True)
    if getattr(args, 'command_main', None) is None:
        parser.print_help()
        return 0
    try:
        rc = args.command_main(args)
    except KeyboardInterrupt:
        rc = int(signal.SIGINT)
    except Ros2CliError as error:
        rc = str(error)
    except Exception as error:
        if type(error).__name__ != 'ExternalShutdownException':
            raise
        rc = int(signal.SIGINT)
    if isinstance(rc, str):
        print(rc, file=sys.stderr)
        return 1
    return 0 if rc is None else rc


def main() -> None:
    """Console-script entry point."""
    sys.exit(run(sys.argv[1:]))
