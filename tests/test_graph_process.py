"""Process-level tests of the node graph: the bring-up starts every node as its own process the
way `ros2 run` does; users' tools see them; killing any node stops the whole graph and names it;
the demo's bag holds every link, the notebook's commands reach the ground and joint buses, and
two runs of the demo record the same bag (lockstep)."""

from __future__ import annotations

import json
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
from rclpy.serialization import deserialize_message
from rosbags.highlevel import AnyReader
from std_msgs.msg import UInt8MultiArray, UInt32MultiArray

from hrm_bringup.graph import GraphOptions, graph_children, node_names
from hrm_bringup.hosts import pid_running, stale_namespaces
from hrm_bringup.process_group import process_table
from hrm_ground_inspection.bag_compare import compare_streams, topic_streams
from hrm_msgs_py.conversions import segments_from_msg
from hrm_msgs_py.mil1553 import Bus, decode_bc_segment
from hrm_msgs_py.protocol.ground_bus import SA_GROUND_JOINT_COMMANDS, GroundJointCommands
from hrm_msgs_py.protocol.joint_bus import SA_JOINT_COMMAND, JointCommand
from hrm_msgs_py.protocol.states import JointMode
from hrm_msgs_py.protocol.udp import JointCommandSet
from hrm_msgs_py.topics import (
    GROUND_BUS_TOPIC,
    JOINT_BUS_TOPIC,
    JOINT_STATES_TOPIC,
    LINK_TOPICS,
    UDP_NOTEBOOK_TO_INSPECTION,
)
from hrm_msgs_py.udp_link import decode_datagram

REPO = Path(__file__).resolve().parents[1]
EXPECTED_NODES = node_names(
    graph_children(GraphOptions(monitor=False, vr=True), lambda p: Path('/'))
)
STANDBY_BUS_TOPICS = {JOINT_BUS_TOPIC[Bus.B], GROUND_BUS_TOPIC[Bus.B]}
EXTRAPOLATION_S = 0.1  # central controller: longest extrapolation of a ground set-point


def _descendants(pid: int) -> list[int]:
    """Every live process below pid (from /proc)."""
    children: dict[int, list[int]] = {}
    for proc in process_table():
        children.setdefault(proc.ppid, []).append(proc.pid)
    found, todo = [], [pid]
    while todo:
        for child in children.get(todo.pop(), []):
            found.append(child)
            todo.append(child)
    return found


class BringUp:
    """`ros2 run hrm_bringup bringup` as a process, its output collected line by line."""

    def __init__(self, tmp_path: Path) -> None:
        self.out_path = tmp_path / 'bringup.out'
        self._out = open(self.out_path, 'w')  # noqa: SIM115 (closed in stop)
        self.process = subprocess.Popen(
            [
                'ros2',
                'run',
                'hrm_bringup',
                'bringup',
                '--real-time-factor',
                '1',
                '--no-monitor',
                '--log-dir',
                str(tmp_path / 'logs'),
            ],
            env=os.environ.copy(),
            stdout=self._out,
            stderr=subprocess.STDOUT,
            start_new_session=True,
        )

    def output(self) -> str:
        return self.out_path.read_text()

    def wait_for(self, text: str, timeout_s: float) -> str:
        deadline = time.monotonic() + timeout_s
        while text not in self.output():
            if time.monotonic() > deadline or self.process.poll() is not None:
                raise AssertionError(f'no {text!r} in the bring-up output:\n{self.output()}')
            time.sleep(0.1)
        return self.output()

    def stop(self) -> None:
        if self.process.poll() is None:
            self.process.send_signal(signal.SIGINT)
            try:
                self.process.wait(timeout=30)
            except subprocess.TimeoutExpired:
                os.killpg(self.process.pid, signal.SIGKILL)
                self.process.wait()
        self._out.close()


@pytest.fixture
def bringup(tmp_path: Path) -> Iterator[BringUp]:
    graph = BringUp(tmp_path)
    try:
        yield graph
    finally:
        graph.stop()


def test_nodes_listed_and_joint_states_echoed(bringup: BringUp):
    """Every node is its own process and `ros2 node list` names it; `ros2 topic echo
    /joint_states --once` prints a JointState; Ctrl-C stops everything with exit code 0."""
    bringup.wait_for(f'all {len(EXPECTED_NODES)} nodes up', 90.0)
    deadline, listed = time.monotonic() + 60.0, []
    while not set(EXPECTED_NODES) <= set(listed) and time.monotonic() < deadline:
        listed = subprocess.run(
            ['ros2', 'node', 'list'],
            env=os.environ.copy(),
            capture_output=True,
            text=True,
            timeout=60,
        ).stdout.split()
    assert set(EXPECTED_NODES) <= set(listed), listed
    echo = subprocess.run(
        ['ros2', 'topic', 'echo', JOINT_STATES_TOPIC, '--once'],
        env=os.environ.copy(),
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert echo.returncode == 0, echo.stderr
    assert re.search(r'^name:\n- joint1\n', echo.stdout, re.M) and 'position:' in echo.stdout
    processes = _descendants(bringup.process.pid)
    bringup.process.send_signal(signal.SIGINT)
    assert bringup.process.wait(timeout=40) == 0
    assert 'graph stopped' in bringup.output()
    assert not [pid for pid in processes if pid_running(pid)]


def _cmdline(pid: int) -> str:
    try:
        return Path(f'/proc/{pid}/cmdline').read_bytes().replace(b'\0', b' ').decode()
    except OSError:
        return ''


@pytest.mark.parametrize(
    'victim, executable, argument',
    [
        ('joint_controller_4', '/lib/hrm_joint_sim/joint_controller ', 'joint_index:=4 '),
        ('notebook_planner', '/lib/hrm_planner/notebook_planner ', ''),
    ],
)
def test_killing_a_node_stops_the_graph(
    bringup: BringUp, victim: str, executable: str, argument: str
):
    """SIGKILL of one node's process: the bring-up names it, stops every other node, exits 1."""
    bringup.wait_for(f'all {len(EXPECTED_NODES)} nodes up', 90.0)
    processes = _descendants(bringup.process.pid)
    node_pids = [
        pid
        for pid in processes
        if executable in _cmdline(pid) + ' '
        and argument in _cmdline(pid) + ' '
        and 'ros2 run' not in _cmdline(pid)
    ]
    assert len(node_pids) == 1, node_pids
    os.kill(node_pids[0], signal.SIGKILL)
    assert bringup.process.wait(timeout=60) == 1
    output = bringup.output()
    assert re.search(
        rf'node {victim} \(pid \d+\) exited with code 247 \(killed by SIGKILL\): '
        'stopping the graph',
        output,
    ), output
    assert not [pid for pid in processes if pid_running(pid)]


def _short_demo(tmp: Path, short_task, *options: str) -> Path:
    """The demo of the graph bench's quick input, unpaced: its output folder."""
    out = tmp / 'out'
    result = subprocess.run(
        [
            sys.executable,
            '-m',
            'hrm_bringup.demo',
            '--out',
            str(out),
            '--scenario',
            str(short_task(tmp)),
            '--real-time-factor',
            'max',
            '--timeout',
            '120',
            *options,
        ],
        env=os.environ.copy(),
        capture_output=True,
        text=True,
        timeout=280,
    )
    assert result.returncode == 0, result.stdout + result.stderr
    return out


@pytest.fixture(scope='module')
def two_demos(tmp_path_factory, bench_module) -> list[Path]:
    """The demo of the graph bench's quick input (the paper task's start, a target 6 deg away)
    run twice, unpaced, at the same time by the batch runner (two graphs in two domains): the
    two output folders."""
    tmp = tmp_path_factory.mktemp('batch')
    scenario = bench_module('bench_graph').short_task(tmp)
    result = subprocess.run(
        [
            sys.executable,
            '-m',
            'hrm_bringup.batch',
            '--jobs',
            '2',
            '--tasks',
            '2',
            '--out',
            str(tmp / 'out'),
            str(scenario),
        ],
        env=os.environ.copy(),
        capture_output=True,
        text=True,
        timeout=400,
    )
    task_logs = ''.join(
        f'\n--- {log.name} (end):\n' + log.read_text(errors='replace')[-1500:]
        for log in sorted((tmp / 'out').glob('task_*.log'))
    )
    assert result.returncode == 0, result.stdout + result.stderr + task_logs
    return [tmp / 'out' / 'task_000', tmp / 'out' / 'task_001']


def test_batch_runs_two_graphs_at_once_in_their_own_domains(two_demos: list[Path]):
    """The batch record: both tasks ran and succeeded, each in its own ROS_DOMAIN_ID (not this
    run's), with its whole cost measured; the throughput follows from the batch's wall time."""
    report = json.loads((two_demos[0].parent / 'batch.json').read_text())
    tasks, totals = report['tasks'], report['totals']
    assert [t['index'] for t in tasks] == [0, 1] and report['jobs'] == 2
    assert all(t['ran'] and t['success'] and t['outcome'] == 'SUCCEEDED' for t in tasks)
    domains = {t['domain_id'] for t in tasks}
    assert len(domains) == 2 and os.environ['ROS_DOMAIN_ID'] not in {str(d) for d in domains}
    assert all(t['cpu_s'] > 5.0 and t['wall_s'] > t['cpu_s'] / 2.0 for t in tasks)
    assert totals['tasks_per_hour'] == pytest.approx(3600.0 * 2 / totals['wall_s'])
    assert totals['wall_s'] >= max(t['wall_s'] for t in tasks)


@pytest.mark.skipif(
    os.geteuid() != 0 or shutil.which('nft') is None,
    reason='the split rig needs root and nftables (make installs nftables)',
)
def test_split_over_three_hosts_with_lossy_links_records_the_same_bag(
    two_demos: list[Path], tmp_path: Path, bench_module
):
    """The same task on three hosts (network namespaces, DDS over UDP between them) with 5 %
    of the packets lost on every link: lockstep makes the bag identical, message for message,
    to the one-host run's; the loss happened (counted per link) and nothing is left behind."""
    out = _short_demo(
        tmp_path, bench_module('bench_graph').short_task, '--hosts', 'split', '--link-loss', '5'
    )
    assert compare_streams(topic_streams(two_demos[0] / 'bag'), topic_streams(out / 'bag')) == []
    summary = json.loads((out / 'summary.json').read_text())
    assert summary['success']
    assert (summary['no_responses'], summary['frames_missed'], summary['overruns']) == (0, 0, 0)
    links = summary['network']['links']
    assert set(links) == {'desk', 'inspection', 'rig'}
    for host, link in links.items():
        assert link['packets_in'] > 1000, (host, link)
        assert 0.02 < link['packets_dropped'] / link['packets_in'] < 0.08, (host, link)
    assert stale_namespaces() == []


def test_two_demo_runs_record_the_same_bag_and_summary(two_demos: list[Path]):
    """Lockstep: every link topic and /joint_states identical message by message (payloads and
    simulated stamps); the summaries differ only in wall-time fields; no no-response, missed
    frame or overrun without an injected fault."""
    first, second = (topic_streams(out / 'bag') for out in two_demos)
    assert set(LINK_TOPICS) - STANDBY_BUS_TOPICS | {JOINT_STATES_TOPIC} <= set(first)
    assert compare_streams(first, second) == []
    summaries = [json.loads((out / 'summary.json').read_text()) for out in two_demos]
    for summary in summaries:
        assert summary['success'] and summary['real_time_factor_set'] == 'max'
        assert (summary['no_responses'], summary['frames_missed'], summary['overruns']) == (
            0,
            0,
            0,
        )
        assert summary['frames_started'] > 0
    wall_keys = {
        'demo_wall_s',
        'run_wall_s',
        'real_time_factor_achieved',
        'latency_wall_s',
        'camera_image_rate_wall_hz',
        'latency_text',
        'response_text',
        'console',
        'bag',
        'cpu_s_per_sim_s',
        'lockstep',
        'check',
    }
    same = [{k: v for k, v in s.items() if k not in wall_keys} for s in summaries]
    assert same[0] == same[1]
    console = [
        {k: v for k, v in s['console'].items() if not k.endswith(('wall_s', 'exit_code'))}
        for s in summaries
    ]
    assert console[0] == console[1]


def test_demo_bag_holds_every_link_and_the_commands(two_demos: list[Path]):
    """The demo (short task) succeeds; its bag holds every link topic and /joint_states, at least
    95 % of the notebook's commands are on the ground bus with their sequence and exact values
    (the relay forwards the newest two per frame), and the joint bus carries
    at least 90 % of the moving set-points (extrapolated by their velocity for at most 0.1 s) to
    every joint (one frame forwards only the newest command)."""
    out = two_demos[0]
    summary = json.loads((out / 'summary.json').read_text())
    assert summary['success'] and summary['final_position_error_m'] < 0.01
    assert (out / 'fig4.png').stat().st_size > 10_000 and (out / 'scenario.yaml').is_file()
    assert summary['latency_sim_s'] is not None and summary['latency_sim_s'] > 0.0
    # The bag has the first TRACK command after START in START's instant (both buses send it as
    # aperiodic transfers), and the console's passive probe saw it with that stamp.
    assert summary['response_sim_from_bag_s'] == 0.0 < summary['latency_sim_s']
    assert summary['console']['response_sim_s'] == 0.0

    notebook: dict[int, JointCommandSet] = {}
    ground: dict[int, tuple[float, ...]] = {}
    joint_bus: list[tuple[int, float]] = []  # (rt, commanded position) of TRACK commands
    with AnyReader([out / 'bag']) as reader:
        recorded = {c.topic for c in reader.connections}
        topics = {c.topic for c in reader.connections if c.msgcount > 0}
        assert set(LINK_TOPICS) | {JOINT_STATES_TOPIC} <= recorded
        # Bus B is the standby of each bus: with no fault nothing is ever retried on it.
        assert set(LINK_TOPICS) - STANDBY_BUS_TOPICS | {JOINT_STATES_TOPIC} <= topics
        assert not topics & STANDBY_BUS_TOPICS
        for connection, _, raw in reader.messages():
            if connection.topic == UDP_NOTEBOOK_TO_INSPECTION:
                datagram = decode_datagram(
                    bytes(deserialize_message(raw, UInt8MultiArray).data), verify_tag=False
                )
                if isinstance(datagram.payload, JointCommandSet):
                    notebook[datagram.sequence & 0xFFFF] = datagram.payload
                continue
            if connection.topic not in (*GROUND_BUS_TOPIC.values(), *JOINT_BUS_TOPIC.values()):
                continue
            for segment in segments_from_msg(deserialize_message(raw, UInt32MultiArray)):
                if segment.source != 'bc':
                    continue
                content = decode_bc_segment(segment)
                command = content.command
                if command.transmit or not content.data:
                    continue
                if connection.topic in GROUND_BUS_TOPIC.values():
                    if command.subaddress == SA_GROUND_JOINT_COMMANDS:
                        message = GroundJointCommands.from_words(content.data)
                        ground[message.sequence] = message.positions_rad
                elif command.subaddress == SA_JOINT_COMMAND:
                    joint = JointCommand.from_words(content.data)
                    if joint.mode is JointMode.TRACK:
                        joint_bus.append((command.rt_address, joint.position_rad))
    # The relay forwards at most two commands a frame, newest first, so a burst can drop one.
    forwarded = set(notebook) & set(ground)
    assert notebook and len(forwarded) >= 0.95 * len(notebook), (len(forwarded), len(notebook))
    for sequence in forwarded:
        assert ground[sequence] == pytest.approx(notebook[sequence].positions_rad, abs=1e-7)
    by_rt: dict[int, list[float]] = {}
    for rt, position in joint_bus:
        by_rt.setdefault(rt, []).append(position)
    # The central controller commands the joints once per minor frame from the newest ground
    # command (the newest wins when two arrive within one frame), so nearly every notebook
    # command, not always each one, shows on the joint bus, extrapolated along its velocity.
    moving = [c for c in notebook.values() if any(abs(v) > 1e-6 for v in c.velocities_rad_s)]
    seen = 0
    for sent in moving:
        seen += all(
            any(low - 1e-6 <= x <= high + 1e-6 for x in by_rt[index + 1])
            for index, (low, high) in enumerate(
                sorted((p, p + v * EXTRAPOLATION_S))
                for p, v in zip(sent.positions_rad, sent.velocities_rad_s, strict=True)
            )
        )
    assert moving and seen >= 0.9 * len(moving), (seen, len(moving))


def test_batch_reports_a_refused_scenario_as_a_task_that_ran(tmp_path: Path):
    """An infeasible target: the notebook refuses it before any motion; the demo writes a
    summary saying so (success false, the rig's reason) and the batch counts a task that ran,
    with that reason as its outcome."""
    result = subprocess.run(
        [
            sys.executable,
            '-m',
            'hrm_bringup.batch',
            '--jobs',
            '1',
            '--out',
            str(tmp_path),
            str(REPO / 'scenarios' / 'infeasible_target.yaml'),
        ],
        env=os.environ.copy(),
        capture_output=True,
        text=True,
        timeout=200,
    )
    assert result.returncode == 0, result.stdout + result.stderr
    task = json.loads((tmp_path / 'batch.json').read_text())['tasks'][0]
    assert task['ran'] and not task['success']
    assert task['outcome'].startswith('refused: target configuration in collision'), task
    summary = json.loads((tmp_path / 'task_000' / 'summary.json').read_text())
    assert summary['refused'] == task['outcome'] and summary['task_duration_sim_s'] == 0.0
