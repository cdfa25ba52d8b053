"""`ros2 run <pkg> <exe> [args...]`: find the executable through the ament index and run it.

The package prefix comes from ament_index_python (AMENT_PREFIX_PATH); the executable is an
executable file under `<prefix>/lib/<pkg>/`. Every further argument (`--ros-args ...` too) is
passed through and the child's exit status is returned as ros2cli returns it. SIGINT and SIGTERM
sent to `ros2 run` by another process are forwarded to the child; a Ctrl-C from the terminal
already reaches the child through the process group, so it is not sent twice. No rclpy here.
"""

import argparse
import os
import shlex
import signal
import sys

from ament_index_python.packages import PackageNotFoundError, get_package_prefix

from hrm_ros2cli.errors import Ros2CliError

_FORWARDED_SIGNALS = (signal.SIGINT, signal.SIGTERM)
_SI_KERNEL = 0x80  # si_code of a signal the kernel generated, e.g. Ctrl-C on the terminal


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of `ros2 run`, as ros2cli declares them."""
    parser.add_argument(
        '--prefix',
        help='Prefix command, which should go before the executable. Command must '
        "be wrapped in quotes if it contains spaces (e.g. --prefix 'gdb -ex run --args').",
    )
    parser.add_argument('package_name', help='Name of the ROS package')
    parser.add_argument('executable_name', help='Name of the executable')
    parser.add_argument(
        'argv', nargs=argparse.REMAINDER, help='Pass arbitrary arguments to the executable'
    )


def get_executable_paths(package_name: str) -> list[str]:
    """Every executable file under `<prefix>/lib/<pkg>` (dot-directories skipped), sorted."""
    try:
        prefix = get_package_prefix(package_name)
    except PackageNotFoundError as error:
        raise Ros2CliError(f"Package '{package_name}' not found") from error
    paths: list[str] = []
    for dirpath, dirnames, filenames in os.walk(os.path.join(prefix, 'lib', package_name)):
        dirnames[:] = sorted(d for d in dirnames if not d.startswith('.'))
        for filename in sorted(filenames):
            path = os.path.join(dirpath, filename)
            if os.path.isfile(path) and os.access(path, os.X_OK):
                paths.append(path)
    return paths


def get_executable_path(package_name: str, executable_name: str) -> str:
    """The one executable named `executable_name` in the package, or ros2cli's error."""
    matches = [
        p for p in get_executable_paths(package_name) if os.path.basename(p) == executable_name
    ]
    if not matches:
        raise Ros2CliError('No executable found')
    if len(matches) > 1:
        raise Ros2CliError('Multiple executables found:' + ''.join(f'\n- {p}' for p in matches))
    return matches[0]


def run_executable(command: list[str]) -> int:
    """Run `command`, forwarding SIGINT/SIGTERM from other processes; return its status.

    A child killed by signal N gives -N, as subprocess (and so ros2cli) reports it.
    """
    watched = {*_FORWARDED_SIGNALS, signal.SIGCHLD}
    previous_mask = signal.pthread_sigmask(signal.SIG_BLOCK, watched)
    try:
        sys.stdout.flush()
        sys.stderr.flush()
        pid = os.posix_spawnp(command[0], command, os.environ, setsigmask=previous_mask)
        while True:
            info = signal.sigwaitinfo(watched)
            if info.si_signo == signal.SIGCHLD:
                waited_pid, status = os.waitpid(pid, os.WNOHANG)
                if waited_pid == pid:
                    return os.waitstatus_to_exitcode(status)
            elif info.si_code != _SI_KERNEL:
                os.kill(pid, info.si_signo)
    except FileNotFoundError as error:
        raise Ros2CliError(f"Cannot run '{command[0]}': {error.strerror}") from error
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, previous_mask)


def main(args: argparse.Namespace) -> int:
    """Entry of `ros2 run`."""
    path = get_executable_path(args.package_name, args.executable_name)
    prefix = shlex.split(args.prefix) if args.prefix else []
    return run_executable([*prefix, path, *args.argv])
