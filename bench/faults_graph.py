"""Faults injected mid-task into the real multi-process rig: the graph part of the fault campaign.

A trial brings the whole graph up unpaced in lockstep (with its own bag), has the operator console
run a scenario as a user does (`console run`), stops the clock at a chosen instant, injects the
fault there with the parameter calls `ros2 param set` makes (or SIGKILLs a node's process),
resumes, and watches: /diagnostics by stamp (RigOperator), the joint states live, and afterwards
the bag (fault_audit: every joint set-point traced to a notebook command, every speed within the
limit). Lockstep makes a trial repeatable: the same trial gives the same run at any host load.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import shutil
import signal
import subprocess
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from bench_common import SCENARIO_DIR
from fault_audit import (
    MotionSummary,
    SetPoint,
    SetPointAudit,
    audit_setpoints,
    joint_motion,
    sent_commands,
    track_setpoints,
)
from mcap.reader import make_reader
from rclpy.serialization import deserialize_message
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore
from sensor_msgs.msg import JointState
from std_msgs.msg import UInt8MultiArray, UInt32MultiArray

from hrm_bringup.bringup import RunningGraph
from hrm_bringup.graph import GraphOptions
from hrm_bringup.rig_operator import Report, RigOperator
from hrm_ground_inspection.recorder import bag_messages, mcap_is_complete, recover_bag
from hrm_msgs_py.conversions import header_stamp_s, segments_from_msg, topic_qos
from hrm_msgs_py.mil1553 import Bus
from hrm_msgs_py.protocol.states import FINAL_STATES
from hrm_msgs_py.topics import JOINT_BUS_TOPIC, JOINT_STATES_TOPIC, UDP_NOTEBOOK_TO_INSPECTION
from hrm_planner.scenario import load_scenario

PAPER_TASK = SCENARIO_DIR / 'paper_fig4.yaml'
SEVEN_DOF_TASK = SCENARIO_DIR / 'free_7dof_three_obstacles.yaml'
MINOR_FRAME_S = 0.05
WATCHDOG_S = 0.5  # central_controller.yaml watchdog_s
COMMAND_MAX_AGE_S = 0.25  # ground_inspection.yaml command_max_age_s
EXTRAPOLATION_S = 0.1  # central_controller.yaml command_extrapolation_s
REST_SPEED_RAD_S = math.radians(0.01)
TRIAL_GRACE_S = 5.0
"""Wall seconds the clock waits on a silent participant before it drops it: each killed process
costs this once; shorter, a live node starved of CPU (two trials and a test run on 2 cores) was
dropped as dead (seen: the ground inspection after 1 s)."""
SPEED_TOLERANCE_REL = 0.05  # measured (encoder-quantized, resampled) speeds, as in the demo
CC = 'central_controller'
NOTEBOOK_SESSION = 'notebook_planner: task session'
FINAL_STATE_NAMES = frozenset(state.name for state in FINAL_STATES)
"""The final states as the session's diagnostics spell them."""


@dataclass(frozen=True)
class Step:
    """What is done to the rig at one instant: parameter sets, a process killed, a console
    command started (it runs on while simulated time goes on)."""

    at_s: float  # simulated instant (the clock pauses before it; the step acts from it)
    parameters: tuple[tuple[str, tuple[tuple[str, object], ...]], ...] = ()
    kill: str = ''  # node whose process gets SIGKILL ('operator_console': the console's)
    console: tuple[str, ...] = ()  # e.g. ('resume',): `console resume --task <the task>`
    restart: str = ''  # node started again by hand, at the angle the controller last saw

    @classmethod
    def set(cls, at_s: float, node: str, **values: object) -> Step:
        return cls(at_s, ((node, tuple(values.items())),))


@dataclass(frozen=True)
class Trial:
    """One run of a scenario with its steps; observed `observe_s` after the last step, or to
    the task's end when that is None."""

    name: str
    scenario: Path
    steps: tuple[Step, ...]
    observe_s: float | None = 3.0


@dataclass
class TrialRun:
    """What one trial measured."""

    trial: Trial
    console: dict[str, Any]  # the console's summary ({} when it wrote none)
    reports: dict[int, dict[str, Report]]  # /diagnostics by stamp [ns]
    live_t_s: list[float]  # /joint_states as received live (also after a recorder died)
    live_q_rad: list[list[float]]
    bag_complete: bool  # the recorder closed its bag (False: recovered after a crash)
    bag_messages: int
    bag_end_s: float  # last message stamp in the bag
    recovered_chunks: int
    reopened: dict[str, int]  # reader -> messages it reads from the (recovered) bag
    lost_joint_states: int  # /joint_states sent before the recorder died but not in its bag
    setpoints: SetPointAudit
    motion: MotionSummary
    speed_limit_rad_s: float
    wall_s: float
    exit_codes: dict[str, int] = field(default_factory=dict)

    def to_json(self) -> dict[str, Any]:
        """Everything measured, as JSON data (the trial by name)."""
        data = dataclasses.asdict(self)
        data['trial'] = self.trial.name
        data['reports'] = {
            str(stamp): {name: dataclasses.asdict(r) for name, r in at.items()}
            for stamp, at in self.reports.items()
        }
        return data

    @classmethod
    def from_json(cls, data: dict[str, Any], trial: Trial) -> TrialRun:
        """The inverse of to_json, for `trial`."""
        audit = dict(data['setpoints'])
        first = audit.pop('first_foreign')
        return cls(
            **{
                **data,
                'trial': trial,
                'reports': {
                    int(stamp): {name: Report(**r) for name, r in at.items()}
                    for stamp, at in data['reports'].items()
                },
                'setpoints': SetPointAudit(
                    **audit, first_foreign=(SetPoint(**first) if first else None)
                ),
                'motion': MotionSummary(**data['motion']),
            }
        )

    def history(
        self, name: str, from_s: float = -math.inf, to_s: float = math.inf
    ) -> list[tuple[float, Report]]:
        """(stamp [s], report) of status `name` stamped within [from_s, to_s], oldest first."""
        return [
            (stamp * 1e-9, at[name])
            for stamp, at in sorted(self.reports.items())
            if name in at and from_s <= stamp * 1e-9 <= to_s
        ]

    def status(self, name: str, at_or_after_s: float = -1.0) -> Report | None:
        """The first report of status `name` stamped at or after the instant (-1: the newest)."""
        stamps = sorted(s for s, r in self.reports.items() if name in r)
        if at_or_after_s < 0:
            return self.reports[stamps[-1]][name] if stamps else None
        for stamp in stamps:
            if stamp >= round(at_or_after_s * 1e9):
                return self.reports[stamp][name]
        return None

    @property
    def outcome(self) -> str:
        """The task's end as the console saw it."""
        state = self.console.get('final_state')
        if not state:
            session = self.status(NOTEBOOK_SESSION)
            if session is None:
                return 'no report of the task'
            fault = session.values.get('fault', '')
            return (
                f'notebook: {session.values.get("state")}'
                + (f': {fault}' if fault else '')
                + ' (no console summary: its console was stopped or killed)'
            )
        fault = self.console.get('fault') or ''
        return f'{state}' + (f': {fault}' if fault else '')


def _console_command(scenario: Path, summary: Path) -> list[str]:
    return [
        'ros2',
        'run',
        'hrm_console',
        'console',
        'run',
        str(scenario),
        '--summary-json',
        str(summary),
        '--real-time-timeout',
        '600',
        '--print-period',
        '30',
        '--pause-clock-at-end',
        '--ros-args',
        '-p',
        'use_sim_time:=true',
    ]


def _start_console_command(
    command: tuple[str, ...], operator: RigOperator, out_dir: Path
) -> subprocess.Popen:
    """`console COMMAND --task <the notebook's task>` as a lockstep participant of its own (a
    console restarted by hand)."""
    session = operator.latest(NOTEBOOK_SESSION)
    task = session.values.get('task_id', '0') if session else '0'
    log = open(out_dir / f'console_{"_".join(command)}.log', 'w')  # noqa: SIM115
    return subprocess.Popen(
        [
            'ros2',
            'run',
            'hrm_console',
            'console',
            *command,
            '--task',
            task,
            '--ros-args',
            '-p',
            'use_sim_time:=true',
        ],
        env=os.environ.copy(),
        start_new_session=True,
        stdout=log,
        stderr=log,
    )


def _restart_joint(
    graph: RunningGraph, name: str, operator: RigOperator, out_dir: Path
) -> subprocess.Popen:
    """Start joint controller `name` again with its graph command line, at the angle the
    central controller last measured (a restarted controller reads its absolute encoder)."""
    spec = next(child for child in graph.children if child.name == name)
    joint = name.rsplit('_', 1)[-1]
    report = operator.latest(f'{CC}: joint{joint}')
    angle = float(report.values['position_rad']) if report else 0.0
    log = open(out_dir / f'{name}_restarted.log', 'w')  # noqa: SIM115
    return subprocess.Popen(
        [*spec.argv, '-p', f'initial_position_rad:={angle!r}'],
        env=os.environ.copy(),
        start_new_session=True,
        stdout=log,
        stderr=log,
    )


def _stop(process: subprocess.Popen) -> None:
    if process.poll() is None:
        process.send_signal(signal.SIGINT)
        try:
            process.wait(timeout=10.0)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()


def run_trial(trial: Trial, out_dir: Path, log: Callable[[str], None] = print) -> TrialRun:
    """Run `trial` through the graph in `out_dir` (bag, logs, console summary)."""
    started = time.perf_counter()
    scenario = load_scenario(trial.scenario)
    out_dir.mkdir(parents=True, exist_ok=True)
    bag_dir, summary_path = out_dir / 'bag', out_dir / 'console_summary.json'
    if bag_dir.exists():  # an earlier run's: the recorder refuses to write over a bag
        shutil.rmtree(bag_dir)
    summary_path.unlink(missing_ok=True)
    options = GraphOptions(
        real_time_factor=0.0,
        bag_path=str(bag_dir),
        monitor=False,
        grace_s=TRIAL_GRACE_S,
        extra_participants=('operator_console',),
        initial_positions_rad=tuple(float(q) for q in scenario.q_initial_rad),
    )
    live_t: list[float] = []
    live_q: list[list[float]] = []

    def on_joint_state(msg: JointState) -> None:
        live_t.append(header_stamp_s(msg))
        live_q.append(list(msg.position))

    killed: set[str] = set()
    later: dict[str, subprocess.Popen] = {}  # what steps started: 'console resume', ...
    with RunningGraph(options, out_dir / 'logs', startup_timeout_s=120.0) as graph:
        died = graph.start()
        if died is not None:
            raise RuntimeError(f'{trial.name}: {died.describe()} at start-up')
        assert graph.watcher is not None
        operator = RigOperator('fault_campaign', graph.watcher.context)
        try:
            operator.node.create_subscription(
                JointState, JOINT_STATES_TOPIC, on_joint_state, topic_qos(JOINT_STATES_TOPIC)
            )
            operator.set('sim_clock', pause_at_s=trial.steps[0].at_s)
            console = subprocess.Popen(
                _console_command(trial.scenario, summary_path),
                env=os.environ.copy(),
                start_new_session=True,
                stdout=subprocess.DEVNULL,
                stderr=open(out_dir / 'console.log', 'w'),  # noqa: SIM115
            )
            try:

                def ended() -> bool:
                    """The task is over: the console that ran it exited, or (that console
                    killed) the notebook reports a final state."""
                    if 'operator_console' not in killed:
                        return console.poll() is not None
                    session = operator.latest(NOTEBOOK_SESSION)
                    return session is not None and session.values.get('state') in FINAL_STATE_NAMES

                operator.wait_paused(300.0, f'{trial.name}: the first step', ended)
                for index, step in enumerate(trial.steps):
                    if ended():
                        break
                    for node, values in step.parameters:
                        operator.set(node, **dict(values))
                    if step.kill == 'operator_console':
                        os.killpg(console.pid, signal.SIGKILL)
                        killed.add(step.kill)
                        console.wait()
                    elif step.kill:
                        os.killpg(graph.group.pids[step.kill], signal.SIGKILL)
                        killed.add(step.kill)
                        operator.spin_until(
                            lambda s=step: s.kill not in graph.group.alive(),
                            10.0,
                            f'{step.kill} to die',
                        )
                    if step.console:
                        later['console ' + ' '.join(step.console)] = _start_console_command(
                            step.console, operator, out_dir
                        )
                    if step.restart:
                        later[f'{step.restart} restarted'] = _restart_joint(
                            graph, step.restart, operator, out_dir
                        )
                    log(f'  {trial.name}: step at {step.at_s:g} s done')
                    last = index == len(trial.steps) - 1
                    if not last:
                        operator.run_until_paused(trial.steps[index + 1].at_s, 300.0, ended)
                end_s = (
                    trial.steps[-1].at_s + trial.observe_s + 0.01
                    if trial.observe_s is not None
                    else 1e6
                )
                if not ended():
                    operator.run_until_paused(end_s, 900.0, ended)
                # The clock clears pause_at_s when it pauses there; still set, the clock was
                # paused before the end of the observation: the task ended and the console
                # paused it, and exits once it has written its summary. (Not judged from the
                # live joint states: under load they arrive well after the clock paused.)
                paused_early = float(operator.get('sim_clock', 'pause_at_s')) >= 0.0
                if paused_early and 'operator_console' not in killed:
                    operator.spin_until(ended, 60.0, f'{trial.name}: the console to exit')
                if ended() and not killed & {'ground_inspection', 'operator_console'}:
                    # One more second for the diagnostics that report the end.
                    operator.run_until_paused(math.floor(live_t[-1]) + 1.01, 120.0)
                operator.settle((f'{CC}: rig',))
            finally:
                _stop(console)
                for process in later.values():
                    _stop(process)
        finally:
            operator.close()
        exit_codes = graph.stop()
        exit_codes.update({name: process.returncode for name, process in later.items()})
    console_summary = json.loads(summary_path.read_text()) if summary_path.is_file() else {}
    return _measure(
        trial,
        scenario,
        bag_dir,
        console_summary,
        operator.reports,
        live_t,
        live_q,
        time.perf_counter() - started,
        exit_codes,
    )


def _measure(
    trial: Trial,
    scenario: Any,
    bag_dir: Path,
    console: dict[str, Any],
    reports: dict[int, dict[str, Report]],
    live_t: list[float],
    live_q: list[list[float]],
    wall_s: float,
    exit_codes: dict[str, int],
) -> TrialRun:
    mcap_files = sorted(bag_dir.glob('*.mcap'))
    complete = bool(mcap_files) and mcap_is_complete(mcap_files[0])
    recovered = 0 if complete else recover_bag(bag_dir).chunks
    reopened = reopen_counts(bag_dir)
    datagrams, frames, joint_t, joint_q = [], [], [], []
    count, end_ns = 0, 0
    bus_topics = {JOINT_BUS_TOPIC[Bus.A], JOINT_BUS_TOPIC[Bus.B]}
    for topic, stamp_ns, raw in bag_messages(bag_dir):
        count += 1
        end_ns = max(end_ns, stamp_ns)
        if topic == UDP_NOTEBOOK_TO_INSPECTION:
            datagrams.append((stamp_ns, bytes(deserialize_message(raw, UInt8MultiArray).data)))
        elif topic in bus_topics:
            frames.append(
                (stamp_ns, segments_from_msg(deserialize_message(raw, UInt32MultiArray)))
            )
        elif topic == JOINT_STATES_TOPIC:
            msg = deserialize_message(raw, JointState)
            joint_t.append(header_stamp_s(msg))
            joint_q.append(list(msg.position))
    frames.sort(key=lambda f: f[0])
    # A command reaches the joints up to command_max_age_s after it was sent (the relay), and
    # the central controller keeps using it until its watchdog holds the arm.
    audit = audit_setpoints(
        track_setpoints(frames),
        sent_commands(datagrams),
        COMMAND_MAX_AGE_S + WATCHDOG_S,
        EXTRAPOLATION_S,
    )
    # Speeds from the bag where it covers the run, else from what was received live.
    t_s, q_rad = (joint_t, joint_q) if complete else (live_t, live_q)
    lost = 0
    if not complete:
        killed_s = next((s.at_s for s in trial.steps if s.kill == 'ground_inspection'), math.inf)
        recorded_until_s = joint_t[-1] if joint_t else -math.inf
        lost = sum(1 for t in live_t if recorded_until_s < t < killed_s)
    motion = joint_motion(t_s, q_rad, REST_SPEED_RAD_S, trial.steps[0].at_s)
    return TrialRun(
        trial,
        console,
        reports,
        live_t,
        live_q,
        complete,
        count,
        end_ns * 1e-9,
        recovered,
        reopened,
        lost,
        audit,
        motion,
        float(scenario.max_joint_speed_rad_s),
        wall_s,
        exit_codes,
    )


def reopen_counts(bag_dir: Path) -> dict[str, int]:
    """Messages read back by the mcap library and by rosbags (-1: that reader failed)."""
    counts = {}
    try:
        with open(next(bag_dir.glob('*.mcap')), 'rb') as handle:
            counts['mcap'] = sum(1 for _ in make_reader(handle).iter_messages())
    except Exception:
        counts['mcap'] = -1
    try:
        with AnyReader([bag_dir], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
            counts['rosbags'] = sum(1 for _ in reader.messages())
    except Exception:
        counts['rosbags'] = -1
    return counts


def frames_after(event_s: float | None, injected_s: float) -> float | None:
    """Minor frames from the injection to an event (None: never)."""
    if event_s is None:
        return None
    return (event_s - injected_s) / MINOR_FRAME_S


def since(report: Report | None, key: str) -> float | None:
    """A '*_since_s' / 'fault_latched_s' value of a report as a number (None: not set)."""
    if report is None:
        return None
    try:
        return float(report.values.get(key, ''))
    except ValueError:
        return None


def safety_text(run: TrialRun) -> tuple[bool, str]:
    """(safe, text): every speed within the limit and every set-point traced to a command."""
    limit = run.speed_limit_rad_s * (1.0 + SPEED_TOLERANCE_REL)
    fast_ok = run.motion.max_speed_rad_s <= limit
    audit = run.setpoints
    text = (
        f'max speed {math.degrees(run.motion.max_speed_rad_s):.3f} deg/s (joint '
        f'{run.motion.fastest_joint}, limit {math.degrees(run.speed_limit_rad_s):.1f}); '
        f'{audit.checked - audit.foreign}/{audit.checked} set-points from notebook commands'
    )
    return fast_ok and audit.foreign == 0, text


def run_trials(
    trials: Sequence[Trial], out_dir: Path, log: Callable[[str], None] = print
) -> list[TrialRun]:
    """Every trial in turn (each its own graph)."""
    runs = []
    for index, trial in enumerate(trials):
        log(f'trial {index + 1}/{len(trials)}: {trial.name}')
        run = run_trial(trial, out_dir / f'{index:02d}_{trial.name}', log)
        log(f'  {run.wall_s:.1f} s wall, outcome {run.outcome}')
        runs.append(run)
    return runs
