"""Process helpers for the ros2cli tests: run `ros2`, start a peer, read its output, stop it.

Every process gets os.environ (the test run's ROS_DOMAIN_ID and localhost discovery) and is
killed when stopped, so no process is left behind.
"""

import contextlib
import os
import queue
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

SUPPORT_DIR = Path(__file__).resolve().parent
RUN_TIMEOUT_S = 30.0


def run_ros2(*args: str, timeout_s: float = RUN_TIMEOUT_S) -> subprocess.CompletedProcess:
    """Run `ros2 args...` to completion and return its output and exit code."""
    return subprocess.run(
        ['ros2', *args],
        env=os.environ,
        capture_output=True,
        text=True,
        timeout=timeout_s,
        check=False,
    )


class Background:
    """A child process whose stdout is read line by line on a thread (stderr kept whole on
    another, so a full pipe never blocks it, and a failing test can show it)."""

    def __init__(self, command: list[str]) -> None:
        self.process = subprocess.Popen(
            command,
            env=os.environ,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            start_new_session=True,
        )
        self.lines: list[str] = []
        self._queue: queue.Queue[str] = queue.Queue()
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()
        self._stderr: list[str] = []
        self._stderr_reader = threading.Thread(target=self._read_stderr, daemon=True)
        self._stderr_reader.start()

    def _read(self) -> None:
        assert self.process.stdout is not None
        for line in self.process.stdout:
            self._queue.put(line.rstrip('\n'))

    def _read_stderr(self) -> None:
        assert self.process.stderr is not None
        self._stderr.extend(self.process.stderr)

    def stderr_text(self) -> str:
        """What the process and its children wrote on stderr (whole once `stop()` returned)."""
        return ''.join(self._stderr)

    def wait_for_line(self, text: str, timeout_s: float = 15.0) -> bool:
        """True once a stdout line equal to `text` has been printed (within the timeout)."""
        deadline = time.monotonic() + timeout_s
        while text not in self.lines:
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                return False
            try:
                self.lines.append(self._queue.get(timeout=remaining))
            except queue.Empty:
                return False
        return True

    def interrupt(self, signum: int = signal.SIGINT, timeout_s: float = 10.0) -> tuple[int, str]:
        """Send `signum` to the process only, wait, return (exit code, whole stdout)."""
        self.process.send_signal(signum)
        try:
            code = self.process.wait(timeout=timeout_s)
        finally:
            self.stop()
        while not self._queue.empty():
            self.lines.append(self._queue.get())
        return code, '\n'.join(self.lines) + '\n'

    def stop(self) -> None:
        """SIGINT the whole session, then SIGKILL what is still alive (its children too, also
        when the process itself has ended)."""
        if self.process.poll() is None:
            os.killpg(self.process.pid, signal.SIGINT)
            with contextlib.suppress(subprocess.TimeoutExpired):
                self.process.wait(timeout=5.0)
        with contextlib.suppress(ProcessLookupError):  # the whole session has ended
            os.killpg(self.process.pid, signal.SIGKILL)
        self.process.wait(timeout=5.0)
        for reader in (self._reader, self._stderr_reader):  # at the pipes' end, all being dead
            reader.join(timeout=5.0)
        for stream in (self.process.stdout, self.process.stderr):
            if stream is not None:
                stream.close()


def start_talker() -> Background:
    """Start talker.py and wait until it says it is ready."""
    talker = Background([sys.executable, str(SUPPORT_DIR / 'talker.py')])
    if not talker.wait_for_line('ready', timeout_s=20.0):
        talker.stop()
        raise RuntimeError('talker.py did not become ready')
    return talker
