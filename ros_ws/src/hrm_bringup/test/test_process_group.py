"""Tests of hrm_bringup.process_group with dummy processes (no ROS): exits are reported with the
child's name and code, and a teardown leaves no process behind, stubborn ones and grandchildren
included."""

from __future__ import annotations

import os
import signal
import sys
import time
from pathlib import Path

import pytest

from hrm_bringup.process_group import (
    BringupError,
    ChildExit,
    ChildSpec,
    ProcessGroup,
    process_table,
)

PY = sys.executable
SLEEPER = [PY, '-c', 'import time\nwhile True: time.sleep(0.05)']


def _ignoring(*signals: str) -> list[str]:
    """A child that ignores these signals and prints 'ready' once it does."""
    ignore = ''.join(f'signal.signal(signal.{name}, signal.SIG_IGN)\n' for name in signals)
    return [
        PY,
        '-c',
        f'import signal, time\n{ignore}print("ready", flush=True)\nwhile True: time.sleep(0.05)',
    ]


IGNORES_INT = _ignoring('SIGINT')
IGNORES_INT_TERM = _ignoring('SIGINT', 'SIGTERM')


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    with open(f'/proc/{pid}/stat') as stat:
        return stat.read().split()[2] != 'Z'


def _wait_for_line(log: Path, line: str | None, timeout_s: float = 30.0) -> str:
    """The first line of the log that is `line` (None: all digits), once it is written."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        for found in log.read_text().splitlines() if log.exists() else ():
            if found == line or (line is None and found.isdigit()):
                return found
        time.sleep(0.02)
    raise AssertionError(f'no line {line or "of digits"} in {log} within {timeout_s:g} s')


def _wait_exit(group: ProcessGroup, timeout_s: float = 10.0) -> ChildExit:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        died = group.poll()
        if died is not None:
            return died
        time.sleep(0.02)
    raise AssertionError('no child exited')


def test_first_exit_is_named_with_its_code(tmp_path: Path):
    """A child exiting with code 3 is reported once, by name, pid and code; logs are written."""
    with ProcessGroup(log_dir=tmp_path) as group:
        group.start(ChildSpec('sleeper', tuple(SLEEPER)))
        pid = group.start(ChildSpec('quitter', (PY, '-c', 'print("bye"); raise SystemExit(3)')))
        died = _wait_exit(group)
        assert died == ChildExit('quitter', pid, 3)
        assert died.describe() == f'node quitter (pid {pid}) exited with code 3'
        assert group.poll() is None and group.alive() == ['sleeper']
    assert (tmp_path / 'quitter.log').read_text() == 'bye\n'


def test_sigkill_is_named_with_the_signal():
    """A child killed with SIGKILL is reported with code -9 and the signal's name."""
    with ProcessGroup() as group:
        pid = group.start(ChildSpec('victim', tuple(SLEEPER)))
        os.kill(pid, signal.SIGKILL)
        died = _wait_exit(group)
        assert died.returncode == -9 and died.describe().endswith('(killed by SIGKILL)')
    assert ChildExit('n', 1, 247).describe().endswith('code 247 (killed by SIGKILL)')


def test_stop_escalates_and_leaves_nothing_behind(tmp_path: Path):
    """SIGINT stops the polite child; SIGTERM, then SIGKILL, the stubborn ones; every pid gone."""
    group = ProcessGroup(log_dir=tmp_path, interrupt_s=1.0, terminate_s=1.0)
    pids = [
        group.start(ChildSpec(name, tuple(argv)))
        for name, argv in (
            ('polite', SLEEPER),
            ('no_int', IGNORES_INT),
            ('no_int_term', IGNORES_INT_TERM),
        )
    ]
    for name in ('no_int', 'no_int_term'):  # their handlers installed (a loaded host is slow)
        _wait_for_line(tmp_path / f'{name}.log', 'ready')
    started = time.monotonic()
    codes = group.stop()
    assert codes['polite'] != 0 and codes['no_int'] == -signal.SIGTERM
    assert codes['no_int_term'] == -signal.SIGKILL
    assert 1.8 < time.monotonic() - started < 6.0
    assert not any(_alive(pid) for pid in pids)


def test_grandchildren_are_stopped_with_their_group(tmp_path: Path):
    """A grandchild that ignores SIGINT and SIGTERM is still killed at teardown."""
    script = (
        'import subprocess, sys, time\n'
        f'p = subprocess.Popen({IGNORES_INT_TERM!r})\n'
        'print(p.pid, flush=True)\n'
        'time.sleep(60)'
    )
    group = ProcessGroup(log_dir=tmp_path, interrupt_s=0.5, terminate_s=0.5)
    group.start(ChildSpec('parent', (PY, '-c', script)))
    grandchild = int(_wait_for_line(tmp_path / 'parent.log', None))
    assert _alive(grandchild)
    group.stop()
    assert not _alive(grandchild)


def test_bad_specs_are_refused():
    """An empty command, a duplicate name and a missing executable raise BringupError."""
    with pytest.raises(BringupError):
        ChildSpec('x', ())
    with ProcessGroup() as group:
        group.start(ChildSpec('a', tuple(SLEEPER)))
        with pytest.raises(BringupError, match='started twice'):
            group.start(ChildSpec('a', tuple(SLEEPER)))
        with pytest.raises(BringupError, match='cannot start b'):
            group.start(ChildSpec('b', ('/nonexistent/hrm_binary',)))


def test_a_node_that_hangs_prints_its_stacks_and_its_launcher_lives_on(tmp_path: Path):
    """dump_stacks: the launcher's child (a node, node_main imported) prints the stack of the
    call it is stuck in into the log; the launcher itself (no handler) is not signalled."""
    node = 'import hrm_msgs_py.node_main, time\nprint("up", flush=True)\ntime.sleep(60)'
    launcher = (
        f'import subprocess, sys\nsys.exit(subprocess.call([sys.executable, "-c", {node!r}]))'
    )
    group = ProcessGroup(log_dir=tmp_path, interrupt_s=0.5, terminate_s=0.5)
    pid = group.start(ChildSpec('stuck', (PY, '-c', launcher)))
    deadline = time.monotonic() + 30.0
    while 'up' not in group.log_tail('stuck') and time.monotonic() < deadline:
        time.sleep(0.05)
    group.dump_stacks(['stuck'])
    while 'most recent call first' not in group.log_tail('stuck') and time.monotonic() < deadline:
        time.sleep(0.05)
    tail = group.log_tail('stuck')
    assert 'most recent call first' in tail and 'File "<string>", line 3' in tail, tail
    assert group.alive() == ['stuck'] and _alive(pid)
    group.stop()


def test_process_table_reads_this_process_as_the_kernel_says():
    """Our own row: parent and process group as os reports them, and CPU ticks counted."""
    (me,) = [p for p in process_table() if p.pid == os.getpid()]
    assert (me.ppid, me.pgrp) == (os.getppid(), os.getpgrp())
    assert me.cpu_ticks > 0
