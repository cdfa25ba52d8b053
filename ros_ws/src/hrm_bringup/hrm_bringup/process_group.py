"""Start a set of child processes, notice the first one that dies, and tear all of them down.

Pure Python (no rclpy). Each child runs in its own session (its own process group), so a
teardown reaches the processes it started too (`ros2 run` starts the node as its child).
Teardown: SIGINT to each child (the process `ros2 run` forwards it to the node: sending it to the
whole group would deliver it twice), then SIGTERM to each process group after `interrupt_s`,
then SIGKILL to each process group after `terminate_s`; every child is reaped. A group whose
leader already exited is still killed, so no orphaned node survives its `ros2 run`.
"""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import IO


class BringupError(Exception):
    """Base of the bring-up's errors; the message says what and which child."""


@dataclass(frozen=True)
class ProcStat:
    """What /proc/<pid>/stat says of one process that the bring-up needs."""

    pid: int
    ppid: int
    pgrp: int
    cpu_ticks: int  # user + system, in clock ticks


def process_table() -> list[ProcStat]:
    """Every live process, from /proc (a process that exits while it is read is left out)."""
    table = []
    for stat in Path('/proc').glob('[0-9]*/stat'):
        try:
            fields = stat.read_text().rsplit(')', 1)[1].split()  # after the command's name
        except OSError:
            continue
        cpu_ticks = int(fields[11]) + int(fields[12])
        table.append(ProcStat(int(stat.parent.name), int(fields[1]), int(fields[2]), cpu_ticks))
    return table


@dataclass(frozen=True)
class ChildSpec:
    """One child: the ROS node name it brings up and the command line that starts it."""

    name: str
    argv: tuple[str, ...]

    def __post_init__(self) -> None:
        if not self.name or not self.argv:
            raise BringupError(f'child spec needs a name and a command, got {self!r}')


@dataclass(frozen=True)
class ChildExit:
    """A child that ended: its name, pid and exit code (-N: killed by signal N)."""

    name: str
    pid: int
    returncode: int

    def describe(self) -> str:
        """'node <name> (pid N) exited with code C', plus the signal that killed it: -N from a
        direct child, 256-N from `ros2 run` (it exits with the node's -N, as ros2cli does)."""
        text = f'node {self.name} (pid {self.pid}) exited with code {self.returncode}'
        signum = -self.returncode if self.returncode < 0 else 256 - self.returncode
        if self.returncode < 0 or self.returncode > 128:
            with contextlib.suppress(ValueError):
                text += f' (killed by {signal.Signals(signum).name})'
        return text


class ProcessGroup:
    """The children of one bring-up, started in order, stopped all together."""

    def __init__(
        self,
        env: Mapping[str, str] | None = None,
        log_dir: Path | None = None,
        interrupt_s: float = 8.0,
        terminate_s: float = 3.0,
    ) -> None:
        self.env = dict(os.environ if env is None else env)
        self.log_dir = log_dir
        self.interrupt_s = interrupt_s
        self.terminate_s = terminate_s
        self._children: dict[str, subprocess.Popen[bytes]] = {}
        self._logs: list[IO[bytes]] = []
        self._exits: dict[str, ChildExit] = {}

    def __enter__(self) -> ProcessGroup:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.stop()

    def start(self, spec: ChildSpec) -> int:
        """Start one child (stdout and stderr to `<log_dir>/<name>.log`); returns its pid."""
        if spec.name in self._children:
            raise BringupError(f'child {spec.name} started twice')
        output: IO[bytes] | int = subprocess.DEVNULL
        if self.log_dir is not None:
            self.log_dir.mkdir(parents=True, exist_ok=True)
            log = open(self.log_dir / f'{spec.name}.log', 'wb')  # noqa: SIM115 (closed in stop)
            self._logs.append(log)
            output = log
        try:
            process = subprocess.Popen(
                list(spec.argv),
                env=self.env,
                stdin=subprocess.DEVNULL,
                stdout=output,
                stderr=subprocess.STDOUT,
                start_new_session=True,
            )
        except OSError as error:
            raise BringupError(f'cannot start {spec.name} ({spec.argv[0]}): {error}') from None
        self._children[spec.name] = process
        return process.pid

    def start_all(self, specs: Sequence[ChildSpec]) -> None:
        """Start every child in order."""
        for spec in specs:
            self.start(spec)

    @property
    def pids(self) -> dict[str, int]:
        """Child name -> pid, in start order."""
        return {name: process.pid for name, process in self._children.items()}

    def poll(self) -> ChildExit | None:
        """The first child found to have exited (each is reported once), or None."""
        for name, process in self._children.items():
            if name in self._exits:
                continue
            code = process.poll()
            if code is not None:
                self._exits[name] = ChildExit(name, process.pid, code)
                return self._exits[name]
        return None

    def cpu_seconds(self) -> dict[str, float]:
        """Child name -> CPU seconds (user + system) used so far by the processes of its process
        group (the `ros2 run` launcher, the node and any worker it started), from /proc."""
        ticks = os.sysconf('SC_CLK_TCK')
        by_group: dict[int, float] = {}
        for proc in process_table():
            by_group[proc.pgrp] = by_group.get(proc.pgrp, 0.0) + proc.cpu_ticks / ticks
        return {name: by_group.get(process.pid, 0.0) for name, process in self._children.items()}

    def dump_stacks(self, names: Sequence[str]) -> None:
        """Ask the nodes of these children for their Python stacks, printed into their logs:
        SIGUSR1 to each launcher's direct child (the node; hrm_msgs_py.node_main registers
        faulthandler for it), never to the `ros2 run` launcher, which has no handler."""
        launchers = {self._children[n].pid for n in names if n in self._children}
        for proc in process_table():
            if proc.ppid in launchers and proc.pgrp == proc.ppid:
                with contextlib.suppress(ProcessLookupError, PermissionError):
                    os.kill(proc.pid, signal.SIGUSR1)

    def log_tail(self, name: str, lines: int = 40) -> str:
        """The last lines of a child's log ('' without a log directory or log)."""
        if self.log_dir is None:
            return ''
        try:
            text = (self.log_dir / f'{name}.log').read_text(errors='replace')
        except OSError:
            return ''
        return '\n'.join(text.splitlines()[-lines:])

    def alive(self) -> list[str]:
        """Names of the children still running."""
        return [name for name, process in self._children.items() if process.poll() is None]

    def _signal_groups(self, signum: int) -> None:
        for process in self._children.values():
            with contextlib.suppress(ProcessLookupError, PermissionError):
                os.killpg(process.pid, signum)

    def _wait_all(self, timeout_s: float) -> bool:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if not self.alive() and not self._groups_alive():
                return True
            time.sleep(0.05)
        return not self.alive() and not self._groups_alive()

    def _groups_alive(self) -> bool:
        for process in self._children.values():
            try:
                os.killpg(process.pid, 0)
            except (ProcessLookupError, PermissionError):
                continue
            return True
        return False

    def stop(self) -> dict[str, int]:
        """Stop every child (SIGINT, SIGTERM, SIGKILL as needed); returns name -> exit code."""
        for process in self._children.values():
            if process.poll() is None:
                with contextlib.suppress(ProcessLookupError):
                    process.send_signal(signal.SIGINT)
        if not self._wait_all(self.interrupt_s):
            self.dump_stacks(self.alive())
            self._signal_groups(signal.SIGTERM)
            if not self._wait_all(self.terminate_s):
                self._signal_groups(signal.SIGKILL)
                self._wait_all(self.terminate_s)
        codes = {}
        for name, process in self._children.items():
            try:
                codes[name] = process.wait(timeout=self.terminate_s)
            except subprocess.TimeoutExpired:
                process.kill()
                codes[name] = process.wait()
        for log in self._logs:
            log.close()
        self._logs.clear()
        return codes
