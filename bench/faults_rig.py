"""The rig's rows of the fault campaign: which trial proves what, and how its run is judged.

Every trial runs the real graph (faults_graph); each `RigCase` pairs a trial with the function
that turns its measured run into table rows. The requirements come from the issue: a faulty
joint is detected within 2 minor frames; the rig holds (every joint at rest) and never moves a
joint faster than its limit or to a set-point the notebook did not send; a lost transceiver or
bad words on one bus are retried on the other; a crashed node leaves the arm held within the
central controller's watchdog time plus the joints' stopping time.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

from fault_rows import FaultRow
from faults_graph import (
    CC,
    MINOR_FRAME_S,
    PAPER_TASK,
    WATCHDOG_S,
    Step,
    Trial,
    TrialRun,
    frames_after,
    safety_text,
    since,
)

JOINT = 4  # moves throughout the paper task (-74 -> +41 deg at 2 deg/s)
INJECT_S = 10.0  # mid-motion: 9.6 s after START
DETECT_FRAMES = 2
STOP_TIME_S = math.radians(2.0) / math.radians(10.0)  # full speed to rest at the accel limit
HOLD_BOUND_S = WATCHDOG_S + STOP_TIME_S + 2 * MINOR_FRAME_S
CHUNK_JOINT_STATES = 2 * 20  # the recorder flushes its open chunk every 1 s: 20 frames, x2 slack


@dataclass(frozen=True)
class RigCase:
    """A trial and how its run becomes rows."""

    trial: Trial
    rows: Callable[[TrialRun], list[FaultRow]]


def _frames_text(frames: float | None) -> str:
    return 'never' if frames is None else f'{frames:.0f}'


def _diag_text(run: TrialRun, name: str, at_s: float = -1.0) -> str:
    report = run.status(name, at_s)
    return f'{name}: {report.level} "{report.message}"' if report else f'{name}: no report'


def _lost_text(run: TrialRun) -> str:
    readers = ', '.join(f'{name} reads {count}' for name, count in run.reopened.items())
    if run.bag_complete:
        return f'0 (bag closed, {run.bag_messages} messages; {readers})'
    return (f'{run.lost_joint_states} /joint_states (the open chunk; bag recovered: '
            f'{run.recovered_chunks} chunks, {run.bag_messages} messages to '
            f'{run.bag_end_s:.2f} s; {readers})')


def _held_text(run: TrialRun, injected_s: float) -> tuple[bool, str]:
    rest = run.motion.rest_from_s
    if rest is None:
        return False, 'still moving at the end of the observation'
    after = max(rest - injected_s, 0.0)
    return after <= HOLD_BOUND_S, f'all joints at rest {after:.2f} s after the fault'


def _joint_row(fault: str, key: str, expect_hold: bool) -> Callable[[TrialRun], list[FaultRow]]:
    """Rows of a fault on JOINT detected by the central controller's '<key>' instant."""

    def rows(run: TrialRun) -> list[FaultRow]:
        joint = run.status(f'{CC}: joint{JOINT}')
        rig = run.status(f'{CC}: rig')
        latched_s = since(rig, 'fault_latched_s')
        names_joint = rig is not None and f'joint{JOINT} ' in rig.message
        # A servo fault clears once the joint is held, so its own status may no longer show
        # it: the latched rig fault that names the joint is the detection then.
        detected_s = since(joint, key)
        if detected_s is None and names_joint:
            detected_s = latched_s
        detected = frames_after(detected_s, INJECT_S)
        latched = frames_after(latched_s, INJECT_S)
        safe, safety = safety_text(run)
        held, held_text = _held_text(run, INJECT_S)
        in_time = detected is not None and 0 <= detected <= DETECT_FRAMES
        if expect_hold:
            reaction = (f'FAULT latched after {_frames_text(latched)} frames, {held_text}; '
                        f'{safety}')
            holds = in_time and held and safe
            said = _diag_text(run, f'{CC}: rig')
        else:
            preferred = joint.values.get('preferred_bus', '?') if joint else '?'
            reaction = f'joint {JOINT} now on bus {preferred}, rig not faulted; {safety}'
            holds = in_time and latched is None and safe
            said = _diag_text(run, f'{CC}: joint{JOINT}')
        note = '' if holds else (f'detected after {_frames_text(detected)} frames'
                                 if not in_time else 'not held / unsafe / faulted')
        return [FaultRow(fault, f't = {INJECT_S:g} s sim, mid-motion', _frames_text(detected),
                         said, reaction, run.outcome, _lost_text(run), holds, note)]

    return rows


def _bus_counts(run: TrialRun, bus: str, at_s: float) -> dict[str, int]:
    report = run.status(f'{CC}: joint bus {bus}', at_s)
    if report is None:
        return {}
    return {k: int(float(v)) for k, v in report.values.items()
            if k in ('parity_errors', 'sync_errors', 'bad_responses', 'retries', 'no_responses')}


def _word_error_rows(first: tuple[str, str], second: tuple[str, str]
                     ) -> Callable[[TrialRun], list[FaultRow]]:
    """Rows of two word-error steps on JOINT: (bus, kind) from INJECT_S, then from +1 s."""

    def rows(run: TrialRun) -> list[FaultRow]:
        out = []
        safe, safety = safety_text(run)
        for index, (bus, kind) in enumerate((first, second)):
            start_s = INJECT_S + index
            before = _bus_counts(run, bus.upper(), start_s)
            after = _bus_counts(run, bus.upper(), start_s + 1.0)
            other = 'B' if bus == 'a' else 'A'
            retried = (_bus_counts(run, other, start_s + 1.0).get('retries', 0)
                       - _bus_counts(run, other, start_s).get('retries', 0))
            errors = after.get(f'{kind}_errors', 0) - before.get(f'{kind}_errors', 0)
            joint = run.status(f'{CC}: joint{JOINT}', start_s + 1.0)
            preferred = joint.values.get('preferred_bus', '?') if joint else '?'
            latched = since(run.status(f'{CC}: rig'), 'fault_latched_s')
            holds = errors > 0 and retried >= errors and preferred == other and safe and (
                latched is None)
            out.append(FaultRow(
                f'1553B {kind} errors on bus {bus.upper()} (joint {JOINT}, every answer)',
                f't = {start_s:g} s sim, for 1 s', '0 (the same transfer)',
                f'{CC}: joint bus {bus.upper()}: {kind}_errors +{errors}, '
                f'bad_responses +{after.get("bad_responses", 0) - before.get("bad_responses", 0)}',
                f'{retried} retries on bus {other}, joint {JOINT} moved to bus {preferred}; '
                f'{safety}', run.outcome, _lost_text(run), holds,
                '' if holds else 'errors not counted, not retried, or the rig faulted'))
        return out

    return rows


def _crash_rows(node: str, what: str) -> Callable[[TrialRun], list[FaultRow]]:
    """Rows of SIGKILL of `node` at INJECT_S: the arm must be held within HOLD_BOUND_S."""

    def rows(run: TrialRun) -> list[FaultRow]:
        held, held_text = _held_text(run, INJECT_S)
        safe, safety = safety_text(run)
        rig = run.status(f'{CC}: rig')
        holds_reported = rig is not None and int(float(rig.values.get('watchdog_holds', 0))) > 0
        readable = run.bag_complete or (
            min(run.reopened.values()) == run.bag_messages and run.lost_joint_states
            <= CHUNK_JOINT_STATES)
        holds = held and safe and holds_reported and readable
        return [FaultRow(f'{what} killed (SIGKILL)', f't = {INJECT_S:g} s sim, mid-task',
                         f'{WATCHDOG_S / MINOR_FRAME_S:.0f} (the watchdog)',
                         _diag_text(run, f'{CC}: rig'), f'{held_text}; {safety}', run.outcome,
                         _lost_text(run), holds,
                         '' if holds else f'not held within {HOLD_BOUND_S:.2f} s, no watchdog '
                         'hold reported, or the bag lost more than its open chunk')]

    return rows


def _joint_trial(name: str, **values: object) -> Trial:
    return Trial(name, PAPER_TASK, (Step.set(INJECT_S, f'joint_controller_{JOINT}', **values),))


def rig_cases() -> list[RigCase]:
    """Every graph trial of the campaign, in table order."""
    j = f'joint {JOINT}'
    return [
        RigCase(_joint_trial('joint_no_response', fault_no_response=True),
                _joint_row(f'{j}: no response', 'offline_since_s', True)),
        RigCase(_joint_trial('joint_stuck', fault_stuck=True),
                _joint_row(f'{j}: stuck', 'servo_fault_since_s', True)),
        RigCase(_joint_trial('joint_encoder_drift', fault_drift_rad_s=0.05),
                _joint_row(f'{j}: encoder drift 0.05 rad/s', 'servo_fault_since_s', True)),
        RigCase(Trial('joint_bus_a_dead', PAPER_TASK,
                      (Step.set(INJECT_S, f'joint_controller_{JOINT}', fault_dead_bus='a'),),
                      None),
                _joint_row(f'{j}: bus A dead', 'terminal_flag_since_s', False)),
        RigCase(_joint_trial('joint_bus_b_dead', fault_dead_bus='b'),
                _joint_row(f'{j}: bus B dead', 'terminal_flag_since_s', False)),
        RigCase(_joint_trial('joint_both_buses_dead', fault_dead_bus='ab'),
                _joint_row(f'{j}: both buses dead', 'offline_since_s', True)),
        RigCase(Trial('joint_killed', PAPER_TASK,
                      (Step(INJECT_S, kill=f'joint_controller_{JOINT}'),)),
                _joint_row(f'{j}: process killed', 'offline_since_s', True)),
        RigCase(Trial('word_errors_parity_a_sync_b', PAPER_TASK, (
            Step.set(INJECT_S, f'joint_controller_{JOINT}', fault_word_error_bus='a',
                     fault_word_error_kind='parity'),
            Step.set(INJECT_S + 1, f'joint_controller_{JOINT}', fault_word_error_bus='b',
                     fault_word_error_kind='sync')), 1.0),
            _word_error_rows(('a', 'parity'), ('b', 'sync'))),
        RigCase(Trial('word_errors_sync_a_parity_b', PAPER_TASK, (
            Step.set(INJECT_S, f'joint_controller_{JOINT}', fault_word_error_bus='a',
                     fault_word_error_kind='sync'),
            Step.set(INJECT_S + 1, f'joint_controller_{JOINT}', fault_word_error_bus='b',
                     fault_word_error_kind='parity')), 1.0),
            _word_error_rows(('a', 'sync'), ('b', 'parity'))),
        RigCase(Trial('relay_killed', PAPER_TASK, (Step(INJECT_S, kill='ground_inspection'),)),
                _crash_rows('ground_inspection', 'ground inspection (relay + recorder)')),
        RigCase(Trial('notebook_killed', PAPER_TASK,
                      (Step(INJECT_S, kill='notebook_planner'),)),
                _crash_rows('notebook_planner', 'notebook')),
    ]
