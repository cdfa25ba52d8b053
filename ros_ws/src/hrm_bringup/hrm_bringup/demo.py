"""The main job (`make demo` = `python -m hrm_bringup.demo --out outputs`): the paper's experiment
through the whole node graph.

Brings the graph up (bring-up core, lockstep simulated time paced at --real-time-factor, or
unpaced with 'max'; the links recorded into <out>/bag), has the operator console run the
scenario (default scenarios/paper_fig4.yaml) as a user would (`ros2 run hrm_console console run
...`), waits for the end (the console pauses the lockstep clock at the instant the task ends, so
the bag ends there in every run), tears the graph down (`--hosts split`: the graph on three
hosts in network namespaces, this process and the console on the desk host; `--link-loss PCT`
drops that share of the packets on every link), then writes into <out>/: scenario.yaml
(resolve_scenario: every default written out), the bag,
fig4.png (the EXECUTED joint angles and velocities read back from the bag's /joint_states, the
minimum distance recomputed with runner.PlanningChecker), summary.json and summary.md.

The executed trajectory is checked with the independent checker (trajectory_check) after two
documented adjustments for measured data: the checker wants q_rad[0] == q_initial exactly and
locked joints exactly at their locked angle (1e-9 rad), while the encoders quantize (2**-20 rad);
so the checked trajectory starts with q_initial at t = 0 (the START instant) followed by the
measured samples, and locked joints are set to their locked angle. The measured deviation of the
locked joints and of the start are reported beside the check.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import shutil
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.serialization import deserialize_message
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore
from sensor_msgs.msg import JointState
from std_msgs.msg import UInt8MultiArray, UInt32MultiArray

from hrm_bringup.bringup import RunningGraph, network_for, real_time_factor
from hrm_bringup.graph import GraphOptions
from hrm_bringup.hosts import HOST_MODES
from hrm_bringup.process_group import BringupError
from hrm_bringup.vr_capture import VrCapture, VrRecord
from hrm_msgs_py.conversions import segments_from_msg, topic_qos
from hrm_msgs_py.errors import LinkError
from hrm_msgs_py.joint_bus_watch import track_commands
from hrm_msgs_py.mil1553 import Bus
from hrm_msgs_py.protocol.states import TaskState
from hrm_msgs_py.protocol.udp import JointCommandSet, MessageType, Status
from hrm_msgs_py.topics import (
    DIAGNOSTICS_TOPIC,
    JOINT_BUS_TOPIC,
    JOINT_STATES_TOPIC,
    UDP_CONSOLE_TO_NOTEBOOK,
    UDP_NOTEBOOK_TO_CONSOLE,
    UDP_NOTEBOOK_TO_INSPECTION,
)
from hrm_msgs_py.udp_link import decode_datagram
from hrm_planner.errors import PlannerError
from hrm_planner.plotting import plot_fig4
from hrm_planner.runner import PlanningChecker
from hrm_planner.scenario import Scenario, load_scenario, resolve_scenario
from hrm_planner.trajectory_check import check_trajectory

JOINT_BUS_TOPIC_A = JOINT_BUS_TOPIC[Bus.A]
JOINT_BUS_TOPICS = frozenset(JOINT_BUS_TOPIC.values())
FINAL_STATES = {TaskState.SUCCEEDED, TaskState.FAILED, TaskState.STOPPED, TaskState.ESTOPPED}
STAND_IN = {
    'name': 'paper_fig4_stand_in',
    'description': 'the paper task without its obstacle (stand-in until scenarios/paper_fig4.yaml '
    'ships)',
    'locked_joints_deg': {1: 0.0, 2: -180.0, 6: 0.0, 7: 90.0},
    'q_initial_deg': [0, -180, -136.93, -74.31, 24.57, 0, 90],
    'q_target_deg': [0, -180, -139.92, 40.68, 20.57, 0, 90],
    'joint_limits_deg': {3: [-165, -90], 4: [-120, 120], 5: [20, 165]},
    'max_joint_speed_deg_s': 2.0,
}


class DemoError(Exception):
    """The demo could not run to the end; the message says where it stopped."""


# Measured joint states are stamped with the joints' own sample times and each position is
# interpolated between that joint's own samples to the frame's stamp, so finite differences
# stay within the joints' speed limit (the paper run: at most 2.000 deg/s). The speed check of
# measured data keeps a 5 % allowance for a joint that had no earlier sample to interpolate
# from; the summary shows the measured and the joint-reported maxima.
MEASURED_SPEED_TOLERANCE_REL = 0.05


@dataclass(frozen=True)
class BagContents:
    """What the demo reads back from the bag (times are bag timestamps: sim time of receipt)."""

    topics: dict[str, int]  # topic -> message count
    joint_t_s: np.ndarray  # (n,) /joint_states header stamps [s, sim]
    joint_q_rad: np.ndarray  # (n, 7)
    joint_v_rad_s: np.ndarray  # (n, 7)
    start_s: float | None  # receipt of the console's START
    first_track_s: float | None  # the first TRACK joint command on the joint bus after it
    end_s: float | None  # first final STATUS of the task
    notebook_commands: int  # JointCommandSet datagrams the notebook sent
    joint_bus_a_segments: int


def default_scenario_path() -> Path:
    """scenarios/paper_fig4.yaml of the repository ($HRM_ROOT or the working directory)."""
    return Path(os.environ.get('HRM_ROOT', '.')) / 'scenarios' / 'paper_fig4.yaml'


def read_bag(bag_dir: Path) -> BagContents:
    """Read the recorded links back: rosbags reads the bag; the CDR is decoded with rclpy, because
    rosbags 0.11 rejects Fast DDS's CDR of a message that ends in an empty float64 sequence (the
    trailing alignment padding fails its size check), e.g. a JointState without efforts."""
    typestore = get_typestore(Stores.ROS2_JAZZY)
    t, q, v = [], [], []
    start_s = end_s = first_track_s = None
    commands = segments = 0
    with AnyReader([bag_dir], default_typestore=typestore) as reader:
        topics = {c.topic: c.msgcount for c in reader.connections}
        for connection, stamp_ns, raw in reader.messages():
            topic = connection.topic
            if topic == JOINT_STATES_TOPIC:
                msg = deserialize_message(raw, JointState)
                t.append(msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9)
                q.append(list(msg.position))
                v.append(list(msg.velocity))
            elif topic in JOINT_BUS_TOPICS:
                segments += topic == JOINT_BUS_TOPIC_A
                if (
                    start_s is not None
                    and first_track_s is None
                    and track_commands(
                        segments_from_msg(deserialize_message(raw, UInt32MultiArray))
                    )
                ):
                    first_track_s = stamp_ns * 1e-9
            elif topic in (
                UDP_CONSOLE_TO_NOTEBOOK,
                UDP_NOTEBOOK_TO_CONSOLE,
                UDP_NOTEBOOK_TO_INSPECTION,
            ):
                data = bytes(deserialize_message(raw, UInt8MultiArray).data)
                try:
                    datagram = decode_datagram(data, verify_tag=False)
                except LinkError:
                    continue
                if topic == UDP_NOTEBOOK_TO_INSPECTION:
                    commands += isinstance(datagram.payload, JointCommandSet)
                elif datagram.message_type is MessageType.START and start_s is None:
                    start_s = stamp_ns * 1e-9
                elif (
                    isinstance(datagram.payload, Status)
                    and start_s is not None
                    and end_s is None
                    and datagram.payload.state in FINAL_STATES
                ):
                    end_s = stamp_ns * 1e-9
    order = np.argsort(t, kind='stable')
    return BagContents(
        topics,
        np.array(t)[order],
        np.array(q).reshape(-1, 7)[order],
        np.array(v).reshape(-1, 7)[order],
        start_s,
        first_track_s,
        end_s,
        commands,
        segments,
    )


def executed_trajectory(
    bag: BagContents, scenario: Scenario, settle_s: float = 1.0
) -> tuple[np.ndarray, np.ndarray, dict[str, float]]:
    """(t_s from START, q_rad, deviations) of the executed motion, prepared for the checker."""
    if bag.start_s is None:
        raise DemoError('the bag holds no START from the console')
    end_s = (bag.end_s if bag.end_s is not None else bag.joint_t_s[-1]) + settle_s
    keep = (bag.joint_t_s > bag.start_s) & (bag.joint_t_s <= end_s)
    t = np.concatenate([[0.0], bag.joint_t_s[keep] - bag.start_s])
    q = np.vstack([scenario.q_initial_rad, bag.joint_q_rad[keep]])
    before = bag.joint_q_rad[bag.joint_t_s <= bag.start_s]
    deviations = {
        'start_deviation_rad': float(np.abs(before[-1] - scenario.q_initial_rad).max())
        if len(before)
        else math.nan
    }
    locked = 0.0
    for joint, angle in scenario.locked_joints_rad.items():
        locked = max(locked, float(np.abs(q[1:, joint - 1] - angle).max(initial=0.0)))
        q[:, joint - 1] = angle
    deviations['locked_joint_max_deviation_rad'] = locked
    unique = np.concatenate([[True], np.diff(t) > 0.0])
    return t[unique], q[unique], deviations


def _number(text: str) -> float | None:
    """A diagnostics value as a number; None for the ones that are not ('n/a')."""
    try:
        return float(text)
    except ValueError:
        return None


FRAME_KEYS = ('frames', 'missed_frames', 'frame_overruns', 'no_responses')  # counters
# the central controller's statuses of the joint bus it controls (names end with these)
JOINT_BUS_STATUSES = (': rig', ': joint bus A', ': joint bus B')


class DiagnosticsCollector:
    """Keeps the peak bus-utilization values (per diagnostics period) and the latest frame
    counters (frames started and missed, overruns, no-responses) published on /diagnostics
    during the run."""

    def __init__(self, graph: RunningGraph) -> None:
        assert graph.watcher is not None
        self.values: dict[str, dict[str, float]] = {}
        self.frames: dict[str, dict[str, int]] = {}
        self.first_frames: dict[str, dict[str, int]] = {}  # as first heard: after bring-up
        self.lockstep: dict[str, str] = {}  # the clock's last lockstep status values
        self._lock = threading.Lock()
        self._watcher = graph.watcher
        graph.watcher.node.create_subscription(
            DiagnosticArray, DIAGNOSTICS_TOPIC, self._on_diagnostics, topic_qos(DIAGNOSTICS_TOPIC)
        )
        graph.watcher.spin_in_background()

    def _on_diagnostics(self, msg: DiagnosticArray) -> None:
        with self._lock:
            for status in msg.status:
                if status.name.endswith(': lockstep clock'):
                    self.lockstep = {kv.key: kv.value for kv in status.values}
                found = {
                    kv.key: _number(kv.value) for kv in status.values if 'utilization' in kv.key
                }
                found = {key: value for key, value in found.items() if value is not None}
                if found:  # the peak of each figure over the run's diagnostics windows
                    kept = self.values.setdefault(status.name, {})
                    for key, value in found.items():
                        kept[key] = max(value, kept.get(key, value))
                if not status.name.endswith(JOINT_BUS_STATUSES):
                    continue
                frames = {
                    kv.key: int(_number(kv.value) or 0)
                    for kv in status.values
                    if kv.key in FRAME_KEYS
                }
                if frames:
                    self.first_frames.setdefault(status.name, frames)
                    self.frames[status.name] = frames

    def stop(self) -> tuple[dict[str, dict[str, float]], dict[str, int], dict[str, str]]:
        """Stop listening: the utilization values per status, and how much each frame counter
        grew while the collector listened (the console run), summed over the statuses."""
        self._watcher.stop_spinning()
        with self._lock:
            totals = dict.fromkeys(FRAME_KEYS, 0)
            for name, counters in self.frames.items():
                first = self.first_frames[name]
                for key, count in counters.items():
                    totals[key] += count - first.get(key, 0)
            return dict(self.values), totals, dict(self.lockstep)


def _pixel_error_text(summary: dict[str, Any]) -> str:
    error = summary['overlay_pixel_error_final_px']
    pngs = ', '.join(summary['overlay_pngs'].values()) or 'no overlay frames'
    if error is None:
        return f'the marks were never all seen ({pngs})'
    return f'{error:.3f} px ({pngs})'


def _start_sent_s(console_summary_path: Path) -> float:
    """The console's START instant (0 when it never sent one or left no summary)."""
    if not console_summary_path.is_file():
        return 0.0
    return float(json.loads(console_summary_path.read_text()).get('start_sent_sim_s') or 0.0)


def _vr_fields(vr: VrRecord) -> dict[str, Any]:
    """The VR figures of the summary, measured from the camera and overlay topics."""
    return {
        'camera_image_rate_hz': vr.camera_image_rate_hz,
        'camera_image_rate_wall_hz': vr.camera_image_rate_wall_hz,
        'camera_frames': vr.camera_frames,
        'overlay_frames': vr.overlay_frames,
        'overlay_pixel_error_first_px': vr.overlay_pixel_error_first_px,
        'overlay_pixel_error_final_px': vr.overlay_pixel_error_final_px,
        'overlay_pixel_errors': vr.overlay_pixel_errors,
        'overlay_pngs': vr.pngs,
    }


def _latency_text(latency: dict[str, float] | None) -> str:
    if not latency:
        return 'no joint states seen'
    return (
        f'p50 {1000 * latency["p50"]:.0f} ms, p99 {1000 * latency["p99"]:.0f} ms, max '
        f'{1000 * latency["max"]:.0f} ms sim over {latency["count"]:.0f} joint states'
    )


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


def _markdown(summary: dict[str, Any]) -> str:
    rows = [
        ('scenario', summary['scenario']),
        ('success', summary['success']),
        ('console final state', summary['console']['final_state']),
        ('final end error', f'{summary["final_position_error_mm"]:.2f} mm'),
        ('minimum clearance (independent checker)', summary['min_clearance_m_text']),
        (
            'checker ok / violations',
            f'{summary["check"]["ok"]} / {"; ".join(summary["check"]["violations"]) or "none"}',
        ),
        (
            'largest joint speed: finite differences / reported by the joints',
            f'{math.degrees(summary["check"]["max_joint_speed_rad_s"]):.3f} / '
            f'{math.degrees(summary["check"]["max_reported_velocity_rad_s"]):.3f} deg/s',
        ),
        ("response time (the paper's Fig. 5)", summary['response_text']),
        (
            'VR: end camera rate (sim / wall)',
            f'{summary["camera_image_rate_hz"]:.2f} / '
            f'{summary["camera_image_rate_wall_hz"]:.2f} Hz',
        ),
        ('VR: final mark pixel error', _pixel_error_text(summary)),
        ('command-to-first-motion latency', summary['latency_text']),
        ('bus utilization (peak diagnostics period)', summary['bus_utilization_text']),
        (
            'joint bus frames during the run (started / missed / overruns / no-responses)',
            ' / '.join(str(summary['joint_bus_frames'][key]) for key in FRAME_KEYS),
        ),
        (
            'joint status -> console latency',
            _latency_text(summary['console'].get('joint_state_latency_sim_s')),
        ),
        (
            'simulated task duration (speed-limit lower bound)',
            f'{summary["task_duration_sim_s"]:.2f} s ({summary["lower_bound_s"]:.2f} s)',
        ),
        ('run wall time (START to end)', f'{summary["run_wall_s"]:.2f} s'),
        (
            'real-time factor achieved (set)',
            f'{summary["real_time_factor_achieved"]:.2f} ({summary["real_time_factor_set"]})',
        ),
        ('demo wall time (bring-up to outputs)', f'{summary["demo_wall_s"]:.1f} s'),
        (
            'bag',
            f'{summary["bag"]["path"]} ({summary["bag"]["messages"]} messages, '
            f'{len(summary["bag"]["topics"])} topics)',
        ),
        ('hosts', _network_text(summary['network'])),
    ]
    lines = [
        '# Demo: the paper experiment through the node graph',
        '',
        '| quantity | value |',
        '|---|---|',
    ]
    lines += [f'| {name} | {value} |' for name, value in rows]
    return '\n'.join(lines) + '\n'


def _network_text(network: dict[str, Any]) -> str:
    if network['hosts'] != 'split':
        return "one (this machine's network)"
    links = network['links'].values()
    arrived = sum(link['packets_in'] for link in links)
    dropped = sum(link['packets_dropped'] for link in links)
    netem = f', netem {network["netem"]}' if network['netem'] else ''
    return (
        f'split: desk, inspection, rig (network namespaces){netem}; link loss '
        f'{network["link_loss_percent"]:g} %: {dropped} of {arrived} packets dropped'
    )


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
) -> dict[str, Any]:
    """Run the whole demo; returns the summary written to <out>/summary.json."""
    demo_started = time.monotonic()
    network = network_for(hosts, link_loss_percent, netem)
    out_dir.mkdir(parents=True, exist_ok=True)
    note = ''
    if scenario_path is None:
        scenario_path = default_scenario_path()
        if not scenario_path.is_file():
            scenario_path = Path(tempfile.mkdtemp(prefix='hrm_demo_')) / 'stand_in.yaml'
            scenario_path.write_text(yaml.safe_dump(STAND_IN, sort_keys=False))
            note = (
                'scenarios/paper_fig4.yaml not found: ran the obstacle-free stand-in '
                f'{scenario_path}'
            )
            print(f'demo: {note}', flush=True)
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
        collector = DiagnosticsCollector(graph)
        vr_capture = VrCapture(graph.watcher.node)  # spun by the collector's thread
        cpu_before = graph.group.cpu_seconds()
        console_code = run_console(
            graph, _console_command(scenario_path, console_summary_path, timeout_s), timeout_s
        )
        cpu_after = graph.group.cpu_seconds()
        vr = vr_capture.finish(_start_sent_s(console_summary_path), out_dir)
        utilization, frame_counts, lockstep = collector.stop()
        links = network.link_counters() if network is not None else {}
        print('demo: stopping the graph', flush=True)
    if not console_summary_path.is_file():
        raise DemoError(f'the console exited with code {console_code} without a summary')
    console = json.loads(console_summary_path.read_text())
    run_record = {
        **_vr_fields(vr),
        'joint_bus_frames': frame_counts,
        'frames_started': frame_counts['frames'],
        'frames_missed': frame_counts['missed_frames'],
        'overruns': frame_counts['frame_overruns'],
        'no_responses': frame_counts['no_responses'],
        'lockstep': lockstep,
        'network': {
            'hosts': hosts,
            'link_loss_percent': link_loss_percent,
            'netem': netem,
            'links': links,
        },
    }
    if console.get('start_sent_sim_s') is None:  # refused before any motion: nothing to check
        summary = {
            'scenario': scenario.name,
            'note': note,
            'success': False,
            'refused': console.get('fault') or console.get('final_state'),
            'console': {**console, 'process_exit_code': console_code},
            'real_time_factor_set': 'max' if real_time_factor == 0.0 else real_time_factor,
            'demo_wall_s': time.monotonic() - demo_started,
            'task_duration_sim_s': 0.0,
            **run_record,
        }
        (out_dir / 'summary.json').write_text(json.dumps(summary, indent=2) + '\n')
        (out_dir / 'summary.md').write_text(
            f'# Demo: {scenario.name}\n\nThe rig refused the task before any motion: '
            f'{summary["refused"]}\n'
        )
        return summary
    bag = read_bag(bag_dir)
    t_s, q_rad, deviations = executed_trajectory(bag, scenario)
    resolved = resolve_scenario(scenario)
    report = check_trajectory(
        resolved, t_s.tolist(), q_rad.tolist(), speed_tolerance_rel=MEASURED_SPEED_TOLERANCE_REL
    )
    checker = PlanningChecker(scenario)
    clearance = [checker.min_clearance_m(q, t) for t, q in zip(t_s, q_rad, strict=True)]
    plot_fig4(
        t_s,
        q_rad,
        scenario.moving_joints,
        clearance,
        scenario.safety_threshold_m,
        f'{scenario.name}: executed through the node graph (from the bag)',
        out_dir / 'fig4.png',
        max_joint_speed_rad_s=scenario.max_joint_speed_rad_s,
    )
    summary = _summary(
        scenario,
        note,
        console,
        console_code,
        bag,
        bag_dir,
        t_s,
        report,
        deviations,
        utilization,
        real_time_factor,
        time.monotonic() - demo_started,
    )
    summary.update(run_record)
    sim_s = summary['task_duration_sim_s']
    summary['cpu_s_per_sim_s'] = (
        {name: (cpu_after[name] - cpu_before.get(name, 0.0)) / sim_s for name in sorted(cpu_after)}
        if sim_s > 0
        else {}
    )
    (out_dir / 'summary.json').write_text(json.dumps(summary, indent=2) + '\n')
    (out_dir / 'summary.md').write_text(_markdown(summary))
    return summary


def _summary(
    scenario: Scenario,
    note: str,
    console: dict[str, Any],
    console_code: int,
    bag: BagContents,
    bag_dir: Path,
    t_s: np.ndarray,
    report: Any,
    deviations: dict[str, float],
    utilization: dict[str, dict[str, float]],
    real_time_factor: float,
    demo_wall_s: float,
) -> dict[str, Any]:
    bag_latency_s = None
    if bag.start_s is not None:
        moving = np.flatnonzero(
            (bag.joint_t_s > bag.start_s) & (np.abs(bag.joint_v_rad_s).max(axis=1) > 1e-5)
        )
        if moving.size:
            bag_latency_s = float(bag.joint_t_s[moving[0]] - bag.start_s)
    duration_sim_s = float(t_s[-1])
    moving_rows = [j - 1 for j in scenario.moving_joints]
    travel = np.abs(scenario.q_target_rad - scenario.q_initial_rad)[moving_rows]
    lower_bound_s = float(travel.max(initial=0.0)) / scenario.max_joint_speed_rad_s
    run_wall_s = console.get('run_wall_s') or math.nan
    sim_run_s = (bag.end_s - bag.start_s) if bag.end_s is not None and bag.start_s else math.nan
    clearance = report.min_clearance_m
    latency_sim, latency_wall = console.get('latency_sim_s'), console.get('latency_wall_s')
    util_text = (
        '; '.join(
            f'{name}: ' + ', '.join(f'{k} {float(v):.2%}' for k, v in values.items())
            for name, values in sorted(utilization.items())
        )
        or 'not reported'
    )
    return {
        'scenario': scenario.name,
        'note': note,
        'success': bool(console.get('final_state') == 'SUCCEEDED' and report.ok),
        'console': {**console, 'process_exit_code': console_code},
        'final_position_error_m': report.final_position_error_m,
        'final_position_error_mm': 1000.0 * report.final_position_error_m,
        'final_joint_error_rad': report.final_joint_error_rad,
        'min_clearance_m': clearance if math.isfinite(clearance) else None,
        'min_clearance_m_text': (
            f'{clearance:.4f} m' if math.isfinite(clearance) else 'no obstacle (infinite)'
        ),
        'check': {
            'ok': report.ok,
            'violations': list(report.violations),
            'collision': report.collision,
            'max_joint_speed_rad_s': report.max_joint_speed_rad_s,
            'speed_violations': report.speed_violations,
            'joint_limit_violations': report.joint_limit_violations,
            'samples': report.samples,
            **deviations,
            'max_reported_velocity_rad_s': float(np.abs(bag.joint_v_rad_s).max(initial=0.0)),
        },
        'latency_sim_s': latency_sim,
        'latency_wall_s': latency_wall,
        'latency_sim_from_bag_s': bag_latency_s,
        'response_sim_from_bag_s': (
            bag.first_track_s - bag.start_s
            if bag.first_track_s is not None and bag.start_s is not None
            else None
        ),
        'response_text': (
            f'START -> first joint command {console["response_sim_s"] * 1000:.0f} ms sim, '
            f'{console["response_wall_s"] * 1000:.0f} ms wall; task upload -> first joint '
            f'command {console["task_response_sim_s"] * 1000:.0f} ms sim, '
            f'{console["task_response_wall_s"] * 1000:.0f} ms wall (planning included)'
            if console.get('response_sim_s') is not None
            else 'no joint command seen'
        ),
        'latency_text': (
            f'{latency_sim * 1000:.0f} ms sim, {latency_wall * 1000:.0f} ms wall '
            f'(bag: {bag_latency_s * 1000:.0f} ms sim)'
            if latency_sim is not None and latency_wall is not None and bag_latency_s is not None
            else 'no motion seen'
        ),
        'bus_utilization': utilization,
        'bus_utilization_text': util_text,
        'task_duration_sim_s': duration_sim_s,
        'lower_bound_s': lower_bound_s,
        'run_wall_s': run_wall_s,
        'real_time_factor_set': 'max' if real_time_factor == 0.0 else real_time_factor,
        'real_time_factor_achieved': sim_run_s / run_wall_s if run_wall_s else math.nan,
        'demo_wall_s': demo_wall_s,
        'bag': {
            'path': str(bag_dir),
            'topics': bag.topics,
            'messages': int(sum(bag.topics.values())),
            'notebook_commands': bag.notebook_commands,
            'joint_bus_a_segments': bag.joint_bus_a_segments,
        },
    }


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
    except (DemoError, BringupError, PlannerError, OSError) as error:
        print(f'demo: FAILED: {error}', file=sys.stderr)
        return 1
    print((args.out / 'summary.md').read_text())
    print(
        f'demo: outputs in {args.out.resolve()}/ (scenario.yaml, bag/, fig4.png, summary.json, '
        f'summary.md, logs/)',
        flush=True,
    )
    return 0 if summary['success'] else 1


if __name__ == '__main__':
    sys.exit(main())
