"""The demo's report: the summary of a run (summary.json, summary.md) and the Fig. 4 plot.

A summary is a frozen dataclass whose fields are summary.json's keys in their order:
DemoSummary for a task that moved, RefusedSummary for one the rig refused before any motion.
Both end with the RunFigures measured live while the graph ran (dataclass fields come from
the bases in reverse MRO order: a summary's own head first, then RunFigures', then its own).
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from hrm_bringup.demo_readback import ExecutedRun
from hrm_bringup.diagnostics_capture import FRAME_KEYS, DiagnosticsRecord
from hrm_bringup.vr_capture import VrRecord
from hrm_console.console_session import MOTION_THRESHOLD_RAD_S
from hrm_planner.plotting import plot_fig4
from hrm_planner.scenario import Scenario


@dataclass(frozen=True)
class RunCapture:
    """What the orchestration measured live while the graph ran (not read from the bag)."""

    console: dict[str, Any]  # the console's --summary-json
    console_exit_code: int
    vr: VrRecord
    diagnostics: DiagnosticsRecord
    network: dict[str, Any]  # hosts, link_loss_percent, netem, links (packet counters)
    cpu_s: dict[str, float]  # process -> CPU seconds used during the console run
    real_time_factor: float  # as set; 0.0: unpaced ('max')


@dataclass(frozen=True)
class RunFigures:
    """The last keys of every summary: the VR, the joint bus frames, the clock, the hosts."""

    camera_image_rate_hz: float
    camera_image_rate_wall_hz: float
    camera_frames: int
    overlay_frames: int
    overlay_pixel_error_first_px: float | None
    overlay_pixel_error_final_px: float | None
    overlay_pixel_errors: int
    overlay_pngs: dict[str, str]
    joint_bus_frames: dict[str, int]
    frames_started: int
    frames_missed: int
    overruns: int
    no_responses: int
    lockstep: dict[str, str]
    network: dict[str, Any]


@dataclass(frozen=True)
class _RefusedHead:
    scenario: str
    success: bool
    refused: str | None  # the rig's reason
    console: dict[str, Any]  # the console's summary and its process_exit_code
    real_time_factor_set: float | str
    demo_wall_s: float
    task_duration_sim_s: float


@dataclass(frozen=True)
class RefusedSummary(RunFigures, _RefusedHead):
    """summary.json of a task the rig refused before any motion: nothing to check."""

    def markdown(self) -> str:
        """summary.md: the refusal."""
        return (
            f'# Demo: {self.scenario}\n\nThe rig refused the task before any motion: '
            f'{self.refused}\n'
        )


@dataclass(frozen=True)
class CheckFigures:
    """The independent checker's verdict on the executed trajectory, with the measured
    deviations the read-back adjusted away."""

    ok: bool
    violations: list[str]
    collision: bool
    max_joint_speed_rad_s: float
    speed_violations: int
    joint_limit_violations: int
    samples: int
    start_deviation_rad: float
    locked_joint_max_deviation_rad: float
    max_reported_velocity_rad_s: float


@dataclass(frozen=True)
class BagFigures:
    """The recorded bag: where, and what it holds."""

    path: str
    topics: dict[str, int]  # topic -> messages
    messages: int
    notebook_commands: int
    joint_bus_a_segments: int


@dataclass(frozen=True)
class _DemoHead:
    scenario: str
    success: bool
    console: dict[str, Any]  # the console's summary and its process_exit_code
    final_position_error_m: float
    final_position_error_mm: float
    final_joint_error_rad: float
    min_clearance_m: float | None  # None: no obstacle
    min_clearance_m_text: str
    check: CheckFigures
    latency_sim_s: float | None  # START -> first motion, as the console saw it
    latency_wall_s: float | None
    latency_sim_from_bag_s: float | None
    response_sim_from_bag_s: float | None  # START -> first TRACK joint command
    response_text: str
    latency_text: str
    bus_utilization: dict[str, dict[str, float]]
    bus_utilization_text: str
    task_duration_sim_s: float
    lower_bound_s: float  # the moving joints' largest travel at the speed limit
    run_wall_s: float
    real_time_factor_set: float | str
    real_time_factor_achieved: float
    demo_wall_s: float
    bag: BagFigures


@dataclass(frozen=True)
class DemoSummary(RunFigures, _DemoHead):
    """summary.json of a task that moved: the executed motion checked, the run's figures."""

    cpu_s_per_sim_s: dict[str, float]  # process -> CPU seconds per simulated second

    def markdown(self) -> str:
        """summary.md: one table row per figure."""
        check = self.check
        rows = [
            ('scenario', self.scenario),
            ('success', self.success),
            ('console final state', self.console['final_state']),
            ('final end error', f'{self.final_position_error_mm:.2f} mm'),
            ('minimum clearance (independent checker)', self.min_clearance_m_text),
            (
                'checker ok / violations',
                f'{check.ok} / {"; ".join(check.violations) or "none"}',
            ),
            (
                'largest joint speed: finite differences / reported by the joints',
                f'{math.degrees(check.max_joint_speed_rad_s):.3f} / '
                f'{math.degrees(check.max_reported_velocity_rad_s):.3f} deg/s',
            ),
            ("response time (the paper's Fig. 5)", self.response_text),
            (
                'VR: end camera rate (sim / wall)',
                f'{self.camera_image_rate_hz:.2f} / {self.camera_image_rate_wall_hz:.2f} Hz',
            ),
            ('VR: final mark pixel error', _pixel_error_text(self)),
            ('command-to-first-motion latency', self.latency_text),
            ('bus utilization (peak diagnostics period)', self.bus_utilization_text),
            (
                'joint bus frames since the graph started (started / missed / overruns / '
                'no-responses)',
                ' / '.join(str(self.joint_bus_frames[key]) for key in FRAME_KEYS),
            ),
            (
                'joint status -> console latency',
                _latency_text(self.console.get('joint_state_latency_sim_s')),
            ),
            (
                'simulated task duration (speed-limit lower bound)',
                f'{self.task_duration_sim_s:.2f} s ({self.lower_bound_s:.2f} s)',
            ),
            ('run wall time (START to end)', f'{self.run_wall_s:.2f} s'),
            (
                'real-time factor achieved (set)',
                f'{self.real_time_factor_achieved:.2f} ({self.real_time_factor_set})',
            ),
            ('demo wall time (bring-up to outputs)', f'{self.demo_wall_s:.1f} s'),
            (
                'bag',
                f'{self.bag.path} ({self.bag.messages} messages, {len(self.bag.topics)} topics)',
            ),
            ('hosts', _network_text(self.network)),
        ]
        lines = [
            '# Demo: the paper experiment through the node graph',
            '',
            '| quantity | value |',
            '|---|---|',
        ]
        lines += [f'| {name} | {value} |' for name, value in rows]
        return '\n'.join(lines) + '\n'


def run_figures(run: RunCapture) -> dict[str, Any]:
    """The RunFigures fields of a run, as keyword arguments of a summary."""
    vr, frames = run.vr, run.diagnostics.frames
    return vars(
        RunFigures(
            camera_image_rate_hz=vr.camera_image_rate_hz,
            camera_image_rate_wall_hz=vr.camera_image_rate_wall_hz,
            camera_frames=vr.camera_frames,
            overlay_frames=vr.overlay_frames,
            overlay_pixel_error_first_px=vr.overlay_pixel_error_first_px,
            overlay_pixel_error_final_px=vr.overlay_pixel_error_final_px,
            overlay_pixel_errors=vr.overlay_pixel_errors,
            overlay_pngs=vr.pngs,
            joint_bus_frames=frames,
            frames_started=frames['frames'],
            frames_missed=frames['missed_frames'],
            overruns=frames['frame_overruns'],
            no_responses=frames['no_responses'],
            lockstep=run.diagnostics.lockstep,
            network=run.network,
        )
    )


def _rtf_set(real_time_factor: float) -> float | str:
    return 'max' if real_time_factor == 0.0 else real_time_factor


def _console(run: RunCapture) -> dict[str, Any]:
    return {**run.console, 'process_exit_code': run.console_exit_code}


def refused_summary(scenario: Scenario, run: RunCapture, demo_wall_s: float) -> RefusedSummary:
    """The summary of a task refused before any motion."""
    return RefusedSummary(
        scenario=scenario.name,
        success=False,
        refused=run.console.get('fault') or run.console.get('final_state'),
        console=_console(run),
        real_time_factor_set=_rtf_set(run.real_time_factor),
        demo_wall_s=demo_wall_s,
        task_duration_sim_s=0.0,
        **run_figures(run),
    )


def _bag_latency_s(executed: ExecutedRun) -> float | None:
    """START -> the first joint state in the bag that shows motion, as the console sees it
    [s, sim]."""
    bag = executed.bag
    if bag.start_s is None:
        return None
    moving = np.flatnonzero(
        (bag.joint_t_s > bag.start_s)
        & (np.abs(bag.joint_v_rad_s).max(axis=1) > MOTION_THRESHOLD_RAD_S)
    )
    return float(bag.joint_t_s[moving[0]] - bag.start_s) if moving.size else None


def _response_text(console: dict[str, Any]) -> str:
    if console.get('response_sim_s') is None:
        return 'no joint command seen'
    return (
        f'START -> first joint command {console["response_sim_s"] * 1000:.0f} ms sim, '
        f'{console["response_wall_s"] * 1000:.0f} ms wall; task upload -> first joint '
        f'command {console["task_response_sim_s"] * 1000:.0f} ms sim, '
        f'{console["task_response_wall_s"] * 1000:.0f} ms wall (planning included)'
    )


def _motion_latency_text(
    latency_sim: float | None, latency_wall: float | None, bag_latency_s: float | None
) -> str:
    if latency_sim is None or latency_wall is None or bag_latency_s is None:
        return 'no motion seen'
    return (
        f'{latency_sim * 1000:.0f} ms sim, {latency_wall * 1000:.0f} ms wall '
        f'(bag: {bag_latency_s * 1000:.0f} ms sim)'
    )


def _utilization_text(utilization: dict[str, dict[str, float]]) -> str:
    return (
        '; '.join(
            f'{name}: ' + ', '.join(f'{k} {float(v):.2%}' for k, v in values.items())
            for name, values in sorted(utilization.items())
        )
        or 'not reported'
    )


def demo_summary(
    scenario: Scenario, run: RunCapture, executed: ExecutedRun, demo_wall_s: float
) -> DemoSummary:
    """The summary of a task that moved, from the live capture and the read-back."""
    bag, report, console = executed.bag, executed.check, run.console
    bag_latency_s = _bag_latency_s(executed)
    duration_sim_s = float(executed.t_s[-1])
    moving_rows = [j - 1 for j in scenario.moving_joints]
    travel = np.abs(scenario.q_target_rad - scenario.q_initial_rad)[moving_rows]
    run_wall_s = console.get('run_wall_s') or math.nan
    sim_run_s = (bag.end_s - bag.start_s) if bag.end_s is not None and bag.start_s else math.nan
    clearance = report.min_clearance_m
    latency_sim, latency_wall = console.get('latency_sim_s'), console.get('latency_wall_s')
    utilization = run.diagnostics.utilization
    return DemoSummary(
        scenario=scenario.name,
        success=bool(console.get('final_state') == 'SUCCEEDED' and report.ok),
        console=_console(run),
        final_position_error_m=report.final_position_error_m,
        final_position_error_mm=1000.0 * report.final_position_error_m,
        final_joint_error_rad=report.final_joint_error_rad,
        min_clearance_m=clearance if math.isfinite(clearance) else None,
        min_clearance_m_text=(
            f'{clearance:.4f} m' if math.isfinite(clearance) else 'no obstacle (infinite)'
        ),
        check=CheckFigures(
            ok=report.ok,
            violations=list(report.violations),
            collision=report.collision,
            max_joint_speed_rad_s=report.max_joint_speed_rad_s,
            speed_violations=report.speed_violations,
            joint_limit_violations=report.joint_limit_violations,
            samples=report.samples,
            start_deviation_rad=executed.deviations['start_deviation_rad'],
            locked_joint_max_deviation_rad=executed.deviations['locked_joint_max_deviation_rad'],
            max_reported_velocity_rad_s=float(np.abs(bag.joint_v_rad_s).max(initial=0.0)),
        ),
        latency_sim_s=latency_sim,
        latency_wall_s=latency_wall,
        latency_sim_from_bag_s=bag_latency_s,
        response_sim_from_bag_s=(
            bag.first_track_s - bag.start_s
            if bag.first_track_s is not None and bag.start_s is not None
            else None
        ),
        response_text=_response_text(console),
        latency_text=_motion_latency_text(latency_sim, latency_wall, bag_latency_s),
        bus_utilization=utilization,
        bus_utilization_text=_utilization_text(utilization),
        task_duration_sim_s=duration_sim_s,
        lower_bound_s=float(travel.max(initial=0.0)) / scenario.max_joint_speed_rad_s,
        run_wall_s=run_wall_s,
        real_time_factor_set=_rtf_set(run.real_time_factor),
        real_time_factor_achieved=sim_run_s / run_wall_s if run_wall_s else math.nan,
        demo_wall_s=demo_wall_s,
        bag=BagFigures(
            path=str(executed.bag_path),
            topics=bag.topics,
            messages=int(sum(bag.topics.values())),
            notebook_commands=bag.notebook_commands,
            joint_bus_a_segments=bag.joint_bus_a_segments,
        ),
        **run_figures(run),
        cpu_s_per_sim_s=(
            {name: cpu / duration_sim_s for name, cpu in run.cpu_s.items()}
            if duration_sim_s > 0
            else {}
        ),
    )


def plot_executed(executed: ExecutedRun, scenario: Scenario, out_path: Path) -> Path:
    """fig4.png: the executed joint angles, velocities and minimum distance."""
    return plot_fig4(
        executed.t_s,
        executed.q_rad,
        scenario.moving_joints,
        executed.clearance_m,
        scenario.safety_threshold_m,
        f'{scenario.name}: executed through the node graph (from the bag)',
        out_path,
        max_joint_speed_rad_s=scenario.max_joint_speed_rad_s,
    )


def write_summary(summary: DemoSummary | RefusedSummary, out_dir: Path) -> None:
    """<out>/summary.json (the fields in order) and summary.md."""
    (out_dir / 'summary.json').write_text(json.dumps(asdict(summary), indent=2) + '\n')
    (out_dir / 'summary.md').write_text(summary.markdown())


def _pixel_error_text(summary: DemoSummary) -> str:
    error = summary.overlay_pixel_error_final_px
    pngs = ', '.join(summary.overlay_pngs.values()) or 'no overlay frames'
    if error is None:
        return f'the marks were never all seen ({pngs})'
    return f'{error:.3f} px ({pngs})'


def _latency_text(latency: dict[str, float] | None) -> str:
    if not latency:
        return 'no joint states seen'
    return (
        f'p50 {1000 * latency["p50"]:.0f} ms, p99 {1000 * latency["p99"]:.0f} ms, max '
        f'{1000 * latency["max"]:.0f} ms sim over {latency["count"]:.0f} joint states'
    )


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
