"""The bring-up on three hosts (network namespaces): a free-running graph reports what lossy
links do to it on /diagnostics; Ctrl-C leaves nothing behind; after a bring-up is killed,
`bringup --clean-up` removes its hosts and the processes on them."""

from __future__ import annotations

import json
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from hrm_bringup.hosts import parse_counters, pid_running, stale_namespaces
from hrm_bringup.on_host import main as on_host

REPO = Path(__file__).resolve().parents[1]

pytestmark = pytest.mark.skipif(
    os.geteuid() != 0 or shutil.which('nft') is None,
    reason='the split rig needs root and nftables (make installs nftables)',
)

_PROBE = """
import json, sys, time
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
rclpy.init()
node = rclpy.create_node('split_probe')
found = {}
def failures():
    return sum(int(v) for k, v in found.items() if k.endswith(('no_responses', 'late_responses')))
def on_diagnostics(msg):
    for status in msg.status:
        if status.name == 'ground_inspection: ground bus':
            found.update({kv.key: kv.value for kv in status.values})
node.create_subscription(DiagnosticArray, '/diagnostics', on_diagnostics, 50)
deadline = time.monotonic() + float(sys.argv[1])
while time.monotonic() < deadline and not (found and failures() > 0):
    rclpy.spin_once(node, timeout_sec=0.1)
print(json.dumps(found))
"""


class SplitBringUp:
    """`ros2 run hrm_bringup bringup --hosts split ...` as a process."""

    def __init__(self, tmp_path: Path, *options: str) -> None:
        self.out_path = tmp_path / 'bringup.out'
        self._out = open(self.out_path, 'w')  # noqa: SIM115 (closed in close)
        self.process = subprocess.Popen(
            [
                'ros2',
                'run',
                'hrm_bringup',
                'bringup',
                '--hosts',
                'split',
                '--no-monitor',
                '--no-vr',
                '--log-dir',
                str(tmp_path / 'logs'),
                *options,
            ],
            env=os.environ.copy(),
            stdout=self._out,
            stderr=subprocess.STDOUT,
            start_new_session=True,
        )

    def output(self) -> str:
        return self.out_path.read_text()

    def wait_for(self, text: str, timeout_s: float) -> None:
        deadline = time.monotonic() + timeout_s
        while text not in self.output():
            assert time.monotonic() < deadline and self.process.poll() is None, self.output()
            time.sleep(0.1)

    def namespace(self, host: str) -> str:
        found = re.search(rf'netns (hrm\d+-{host}):', self.output())
        assert found, self.output()
        return found.group(1)

    def close(self) -> None:
        if self.process.poll() is None:
            os.killpg(self.process.pid, signal.SIGINT)
            try:
                self.process.wait(timeout=40)
            except subprocess.TimeoutExpired:
                os.killpg(self.process.pid, signal.SIGKILL)
                self.process.wait()
        self._out.close()
        subprocess.run(
            ['ros2', 'run', 'hrm_bringup', 'bringup', '--clean-up'],
            env=os.environ.copy(),
            capture_output=True,
            timeout=60,
        )


def _namespaces() -> set[str]:
    listed = subprocess.run(['ip', 'netns', 'list'], capture_output=True, text=True, check=True)
    return {line.split()[0] for line in listed.stdout.splitlines() if line.strip()}


def _pids_in(namespaces: set[str]) -> list[int]:
    pids = []
    for name in namespaces:
        listed = subprocess.run(['ip', 'netns', 'pids', name], capture_output=True, text=True)
        pids += [int(p) for p in listed.stdout.split()]
    return pids


def test_free_running_graph_on_lossy_links_reports_it_and_ctrl_c_leaves_nothing(tmp_path: Path):
    """Free-running (wall clock, no lockstep) on three hosts with 10 % loss on every link:
    on the ground bus, whose controller (inspection host) and terminal (rig host) talk over
    a link, answers that a lost packet delays past the response timeout are counted on
    /diagnostics as no-responses or late responses and retried, not hidden;
    a user's `tools/on_host desk ros2 topic echo` sees the rig's joint states from the desk;
    Ctrl-C (SIGINT to the foreground process group, as a terminal sends it) stops everything
    with exit code 0 and leaves no namespace and no process."""
    graph = SplitBringUp(tmp_path, '--free-running', '--link-loss', '10')
    try:
        graph.wait_for('all 10 nodes up', 90.0)
        hosts = {graph.namespace(h) for h in ('switch', 'desk', 'inspection', 'rig')}
        assert hosts <= _namespaces()
        pids = _pids_in(hosts)
        assert len(pids) >= 10
        echo = subprocess.run(
            [
                str(REPO / 'tools' / 'on_host'),
                'desk',
                'ros2',
                'topic',
                'echo',
                '/joint_states',
                '--once',
            ],
            capture_output=True,
            text=True,
            timeout=60,
        )
        assert echo.returncode == 0 and '- joint1\n' in echo.stdout, echo.stdout + echo.stderr
        time.sleep(2.0)  # more frames over the lossy links
        probe = subprocess.run(
            [str(REPO / 'tools' / 'on_host'), 'desk', sys.executable, '-c', _PROBE, '30'],
            capture_output=True,
            text=True,
            timeout=60,
        )
        ground_bus = json.loads(probe.stdout or '{}')
        assert 'bus_a_no_responses' in ground_bus, probe.stderr
        failed = sum(
            int(ground_bus[f'bus_{b}_{kind}'])
            for b in 'ab'
            for kind in ('no_responses', 'late_responses')
        )
        # a failed first attempt is retried on the other bus, and counted there: on B while A
        # is preferred, on A only after a switch to B (a loaded run had 31 failed on A, no
        # switch, and so bus_a_retries 0)
        retries = sum(int(ground_bus[f'bus_{b}_retries']) for b in 'ab')
        assert failed > 0 and retries > 0, ground_bus
        dropped = subprocess.run(
            [
                'ip',
                'netns',
                'exec',
                graph.namespace('rig'),
                'nft',
                'list',
                'table',
                'ip',
                'hrm_link',
            ],
            capture_output=True,
            text=True,
        )
        assert parse_counters(dropped.stdout)[1] > 0, dropped.stdout

        os.killpg(graph.process.pid, signal.SIGINT)
        assert graph.process.wait(timeout=40) == 0
        assert 'graph stopped' in graph.output()
        assert not hosts & _namespaces()
        assert not [pid for pid in pids if pid_running(pid)]
    finally:
        graph.close()


_OWNER = """
import subprocess, sys, time
from hrm_bringup.hosts import SplitNetwork
network = SplitNetwork()
network.create()
subprocess.Popen(['ip', 'netns', 'exec', network.namespace('rig'), 'sleep', '300'],
                 start_new_session=True)
print(network.namespace('rig'), flush=True)
time.sleep(300)
"""


def test_hosts_of_a_killed_bring_up_are_removed_by_clean_up():
    """A bring-up killed with SIGKILL cannot tear down: its hosts and what runs on them stay,
    are seen as stale once it is dead, and `bringup --clean-up` kills the processes left on
    them and deletes every namespace."""
    owner = subprocess.Popen(
        [sys.executable, '-c', _OWNER], stdout=subprocess.PIPE, text=True, env=os.environ.copy()
    )
    try:
        rig = owner.stdout.readline().strip()
        prefix = rig[: -len('rig')]
        hosts = {prefix + h for h in ('switch', 'desk', 'inspection', 'rig')}
        deadline = time.monotonic() + 20.0
        while not _pids_in({rig}):
            assert time.monotonic() < deadline, 'the process on the rig host did not start'
            time.sleep(0.05)
        left_behind = _pids_in({rig})
        assert hosts <= _namespaces() and not hosts & set(stale_namespaces())
    finally:
        owner.kill()
        owner.wait()
    assert hosts <= set(stale_namespaces())
    cleaned = subprocess.run(
        ['ros2', 'run', 'hrm_bringup', 'bringup', '--clean-up'],
        env=os.environ.copy(),
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert cleaned.returncode == 0, cleaned
    assert all(name in cleaned.stdout for name in hosts), cleaned.stdout
    assert not hosts & _namespaces()
    assert not [pid for pid in left_behind if pid_running(pid)]


def test_on_host_needs_a_host_and_a_command(capsys):
    assert on_host(['desk']) == 2 and on_host(['moon', 'ls']) == 2
    assert 'usage: on_host desk|inspection|rig COMMAND' in capsys.readouterr().err
