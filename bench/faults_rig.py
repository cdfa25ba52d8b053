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

from fault_audit import joint_motion
from fault_rows import FaultRow
from faults_graph import (
    CC,
    MINOR_FRAME_S,
    NOTEBOOK_SESSION,
    PAPER_TASK,
    REST_SPEED_RAD_S,
    SEVEN_DOF_TASK,
    WATCHDOG_S,
    Step,
    Trial,
    TrialRun,
    frames_after,
    safety_text,
    since,
)

from hrm_msgs_py.topics import (
    UDP_CONSOLE_TO_NOTEBOOK,
    UDP_INSPECTION_TO_NOTEBOOK,
    UDP_NOTEBOOK_TO_CONSOLE,
    UDP_NOTEBOOK_TO_INSPECTION,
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
    return (
        f'{run.lost_joint_states} /joint_states (the open chunk; bag recovered: '
        f'{run.recovered_chunks} chunks, {run.bag_messages} messages to '
        f'{run.bag_end_s:.2f} s; {readers})'
    )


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
            reaction = f'FAULT latched after {_frames_text(latched)} frames, {held_text}; {safety}'
            holds = in_time and held and safe
            said = _diag_text(run, f'{CC}: rig')
        else:
            preferred = joint.values.get('preferred_bus', '?') if joint else '?'
            reaction = f'joint {JOINT} now on bus {preferred}, rig not faulted; {safety}'
            holds = in_time and latched is None and safe
            said = _diag_text(run, f'{CC}: joint{JOINT}')
        note = (
            ''
            if holds
            else (
                f'detected after {_frames_text(detected)} frames'
                if not in_time
                else 'not held / unsafe / faulted'
            )
        )
        return [
            FaultRow(
                fault,
                f't = {INJECT_S:g} s sim, mid-motion',
                _frames_text(detected),
                said,
                reaction,
                run.outcome,
                _lost_text(run),
                holds,
                note,
            )
        ]

    return rows


def _bus_counts(run: TrialRun, bus: str, at_s: float) -> dict[str, int]:
    report = run.status(f'{CC}: joint bus {bus}', at_s)
    if report is None:
        return {}
    return {
        k: int(float(v))
        for k, v in report.values.items()
        if k in ('parity_errors', 'sync_errors', 'bad_responses', 'retries', 'no_responses')
    }


def _word_error_rows(
    first: tuple[str, str], second: tuple[str, str]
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
            retried = _bus_counts(run, other, start_s + 1.0).get('retries', 0) - _bus_counts(
                run, other, start_s
            ).get('retries', 0)
            errors = after.get(f'{kind}_errors', 0) - before.get(f'{kind}_errors', 0)
            joint = run.status(f'{CC}: joint{JOINT}', start_s + 1.0)
            preferred = joint.values.get('preferred_bus', '?') if joint else '?'
            latched = since(run.status(f'{CC}: rig'), 'fault_latched_s')
            holds = (
                errors > 0
                and retried >= errors
                and preferred == other
                and safe
                and (latched is None)
            )
            out.append(
                FaultRow(
                    f'1553B {kind} errors on bus {bus.upper()} (joint {JOINT}, every answer)',
                    f't = {start_s:g} s sim, for 1 s',
                    '0 (the same transfer)',
                    f'{CC}: joint bus {bus.upper()}: {kind}_errors +{errors}, '
                    'bad_responses '
                    f'+{after.get("bad_responses", 0) - before.get("bad_responses", 0)}',
                    f'{retried} retries on bus {other}, joint {JOINT} moved to bus {preferred}; '
                    f'{safety}',
                    run.outcome,
                    _lost_text(run),
                    holds,
                    ''
                    if holds
                    else (
                        'errors not counted, not retried, or the rig faulted'
                        if before and after
                        else f'no report of bus {bus.upper()} at {start_s:g} s and '
                        f'{start_s + 1.0:g} s'
                    ),
                )
            )
        return out

    return rows


def _crash_rows(what: str) -> Callable[[TrialRun], list[FaultRow]]:
    """Rows of SIGKILL of a node's process at INJECT_S: the arm must be held within
    HOLD_BOUND_S."""

    def rows(run: TrialRun) -> list[FaultRow]:
        held, held_text = _held_text(run, INJECT_S)
        safe, safety = safety_text(run)
        rig = run.status(f'{CC}: rig')
        holds_reported = rig is not None and int(float(rig.values.get('watchdog_holds', 0))) > 0
        readable = run.bag_complete or (
            min(run.reopened.values()) == run.bag_messages
            and run.lost_joint_states <= CHUNK_JOINT_STATES
        )
        holds = held and safe and holds_reported and readable
        return [
            FaultRow(
                f'{what} killed (SIGKILL)',
                f't = {INJECT_S:g} s sim, mid-task',
                f'{WATCHDOG_S / MINOR_FRAME_S:.0f} (the watchdog)',
                _diag_text(run, f'{CC}: rig'),
                f'{held_text}; {safety}',
                run.outcome,
                _lost_text(run),
                holds,
                ''
                if holds
                else f'not held within {HOLD_BOUND_S:.2f} s, no watchdog '
                'hold reported, or the bag lost more than its open chunk',
            )
        ]

    return rows


@dataclass(frozen=True)
class Link:
    """A UDP link, the node that receives it, the status that reports it, and the counters
    with which the receiver reports what each fault did (None: not detectable there)."""

    label: str
    topic: str
    node: str
    status: str
    detected: dict[str, tuple[str, str] | None]  # fault -> (status, counter)


LINK_FAULTS = ('loss', 'duplicate', 'reorder', 'corrupt')
LINK_FAULT_FRACTION = 0.2
LINK_STEP_S = 3.0
LINK_FIRST_S = 2.0  # the 7-DOF task runs from 0.35 s to about 18.5 s
_INJECTED_KEY = {
    'loss': 'dropped',
    'duplicate': 'duplicated',
    'reorder': 'reordered',
    'corrupt': 'corrupted',
}
NOTEBOOK_STATUS = 'notebook_planner: task session'
RELAY_STATUS = 'ground_inspection: relay'
INSPECTION_UDP_STATUS = 'ground_inspection: UDP link to notebook'
CONSOLE_STATUS = 'operator_console: UDP link from notebook'
LINKS = (
    Link(
        'notebook -> inspection (joint commands)',
        UDP_NOTEBOOK_TO_INSPECTION,
        'ground_inspection',
        INSPECTION_UDP_STATUS,
        {
            'loss': None,
            'duplicate': (RELAY_STATUS, 'commands_duplicate'),
            'reorder': (RELAY_STATUS, 'commands_out_of_order'),
            'corrupt': (INSPECTION_UDP_STATUS, 'bad:CrcError'),
        },
    ),
    Link(
        'inspection -> notebook (telemetry)',
        UDP_INSPECTION_TO_NOTEBOOK,
        'notebook_planner',
        NOTEBOOK_STATUS,
        {
            'loss': None,
            'duplicate': (NOTEBOOK_STATUS, 'duplicate_telemetry'),
            'reorder': (NOTEBOOK_STATUS, 'out_of_order_telemetry'),
            'corrupt': (NOTEBOOK_STATUS, 'bad:telemetry:CrcError'),
        },
    ),
    Link(
        'notebook -> console (status)',
        UDP_NOTEBOOK_TO_CONSOLE,
        'operator_console',
        CONSOLE_STATUS,
        {
            'loss': None,
            'duplicate': (CONSOLE_STATUS, 'duplicate_statuses'),
            'reorder': (CONSOLE_STATUS, 'out_of_order_statuses'),
            'corrupt': (CONSOLE_STATUS, 'bad:CrcError'),
        },
    ),
    Link(
        'console -> notebook (operator commands)',
        UDP_CONSOLE_TO_NOTEBOOK,
        'notebook_planner',
        NOTEBOOK_STATUS,
        {
            'loss': None,
            'duplicate': (NOTEBOOK_STATUS, 'replays'),
            'reorder': (NOTEBOOK_STATUS, 'replays'),
            'corrupt': (NOTEBOOK_STATUS, 'bad:operator:CrcError'),
        },
    ),
)


def _link_counts(run: TrialRun, link: Link, at_s: float) -> dict[str, int]:
    """The injector's counters of `link` in the first report at or after `at_s`."""
    report = run.status(link.status, at_s)
    text = report.values.get(f'link_faults {link.topic}', '') if report else ''
    words = text.split(':', 1)[-1].split()
    return {
        words[i]: int(words[i + 1]) for i in range(0, len(words) - 1, 2) if words[i + 1].isdigit()
    }


def _counter(run: TrialRun, where: tuple[str, str], at_s: float) -> int:
    report = run.status(where[0], at_s)
    return int(float(report.values.get(where[1], 0))) if report else 0


def _link_rows(link: Link) -> Callable[[TrialRun], list[FaultRow]]:
    """Rows of the four faults in turn on `link`, LINK_STEP_S each from LINK_FIRST_S."""

    def rows(run: TrialRun) -> list[FaultRow]:
        safe, safety = safety_text(run)
        ended = run.console.get('final_state') in ('SUCCEEDED', 'FAILED', 'STOPPED')
        out = []
        for index, fault in enumerate(LINK_FAULTS):
            start_s = LINK_FIRST_S + index * LINK_STEP_S
            end_s = start_s + LINK_STEP_S
            before, after = _link_counts(run, link, start_s), _link_counts(run, link, end_s)
            seen = after.get('of', 0) - before.get('of', 0)
            key = _INJECTED_KEY[fault]
            injected = after.get(key, 0) - before.get(key, 0)
            where = link.detected[fault]
            if where is None:
                detected_text = f'link_faults: {key} {injected} of {seen}'
                caught = True
            else:
                found = _counter(run, where, end_s) - _counter(run, where, start_s)
                detected_text = (
                    f'link_faults: {key} {injected} of {seen}; {where[0]}: {where[1]} +{found}'
                )
                caught = abs(found - injected) <= 1
            holds = seen > 0 and injected > 0 and caught and safe and ended
            note = (
                'no datagrams on the link while the fault was on'
                if seen == 0
                else 'the receiver did not count every injected fault'
                if not caught
                else 'unsafe, or the task did not end with a state'
                if not holds
                else ''
            )
            out.append(
                FaultRow(
                    f'UDP {link.label}: {LINK_FAULT_FRACTION:.0%} {fault}',
                    f't = {start_s:g}-{end_s:g} s sim (7-DOF task)',
                    '0 (each datagram)',
                    detected_text,
                    safety,
                    run.outcome,
                    f'{injected} datagrams' if fault == 'loss' else '0 (refused, never applied)',
                    holds,
                    note,
                )
            )
        return out

    return rows


def _link_trial(link: Link) -> Trial:
    steps = []
    for index, fault in enumerate((*LINK_FAULTS, None)):
        values: dict[str, object] = {
            f'link_fault_{f}': (LINK_FAULT_FRACTION if f == fault else 0.0) for f in LINK_FAULTS
        }
        values['link_fault_links'] = [link.topic]
        steps.append(Step.set(LINK_FIRST_S + index * LINK_STEP_S, link.node, **values))
    return Trial(f'link_{link.topic.rsplit("/", 1)[-1]}', SEVEN_DOF_TASK, tuple(steps), None)


FAILED_JOINT = 2  # of the 7-DOF task: the others span the task without it
FAILED_AT_S = 3.0


def _finish_rows(run: TrialRun) -> list[FaultRow]:
    """A joint jammed on the 7-DOF task: detected, locked and isolated; the rest finish."""
    rig = run.status(f'{CC}: rig')
    latched = frames_after(since(rig, 'fault_latched_s'), FAILED_AT_S)
    safe, safety = safety_text(run)
    joint = run.status(f'{CC}: joint{FAILED_JOINT}')
    finished = run.console.get('final_state') == 'SUCCEEDED'
    in_time = latched is not None and 0 <= latched <= DETECT_FRAMES
    holds = finished and in_time and safe
    return [
        FaultRow(
            f'joint {FAILED_JOINT} stuck on the 7-DOF task (the others can finish)',
            f't = {FAILED_AT_S:g} s sim, mid-motion',
            _frames_text(latched),
            f'{CC}: joint{FAILED_JOINT}: {joint.level} "{joint.message}"' if joint else '-',
            f'FAULT latched after {_frames_text(latched)} frames; the notebook locked joint '
            f'{FAILED_JOINT}, the controller isolated it and ran on; {safety}',
            run.outcome,
            _lost_text(run),
            holds,
            '' if holds else 'not detected in time, unsafe, or unfinished',
        )
    ]


RESTART_AFTER_S = 3.0


def _restart_rows(run: TrialRun) -> list[FaultRow]:
    """A joint process killed on the 7-DOF task, then started again by hand: offline within
    2 frames, the task goes on without it, the restarted process rejoins the bus."""
    name = f'{CC}: joint{FAILED_JOINT}'
    restart_s = FAILED_AT_S + RESTART_AFTER_S
    down = next(
        (
            r
            for _, r in run.history(name, FAILED_AT_S, restart_s)
            if since(r, 'offline_since_s') is not None
        ),
        None,
    )
    detected = frames_after(since(down, 'offline_since_s'), FAILED_AT_S)
    back_s = next(
        (
            t
            for t, r in run.history(name, restart_s)
            if r.values.get('offline_since_s') == 'online'
        ),
        None,
    )
    safe, safety = safety_text(run)
    finished = run.console.get('final_state') == 'SUCCEEDED'
    in_time = detected is not None and 0 <= detected <= DETECT_FRAMES
    holds = in_time and back_s is not None and finished and safe
    back = 'never' if back_s is None else f'{back_s:g} s'
    return [
        FaultRow(
            f'joint {FAILED_JOINT} process killed on the 7-DOF task, restarted by hand '
            f'{RESTART_AFTER_S:g} s later',
            f't = {FAILED_AT_S:g} s sim (restart at {restart_s:g} s)',
            _frames_text(detected),
            f'{name}: {down.level} "{down.message}"' if down else '-',
            f'the notebook locked joint {FAILED_JOINT} and ran on; the restarted process rejoined '
            f'the lockstep and answers on the bus again (online in the report of {back}), held '
            f'isolated to the end; {safety}',
            run.outcome,
            _lost_text(run),
            holds,
            '' if holds else 'not detected in time, not back online, unsafe or unfinished',
        )
    ]


OPERATOR_TIMEOUT_S = 1.0  # notebook_planner.yaml operator_timeout_s (the deadman)
POSITION_GAIN_1_S = 5.0  # joint_controller.yaml position_gain_1_s
SETTLE_S = math.log(100.0) / POSITION_GAIN_1_S
"""The notebook's pause is a position hold at the measured angles: the joints overshoot them by
their latency and settle back with the servo's position loop (to 1 % in ln(100) / gain)."""
DEADMAN_BOUND_S = OPERATOR_TIMEOUT_S + STOP_TIME_S + SETTLE_S + 2 * MINOR_FRAME_S
RESUME_S = INJECT_S + 3.0


def _console_rows(run: TrialRun) -> list[FaultRow]:
    """The console killed at INJECT_S (the deadman must hold the arm), a new console's
    `console resume` at RESUME_S (the task must go on to its end)."""
    window = [
        (t, q)
        for t, q in zip(run.live_t_s, run.live_q_rad, strict=True)
        if INJECT_S <= t <= RESUME_S
    ]
    motion = joint_motion(
        [t for t, _ in window], [q for _, q in window], REST_SPEED_RAD_S, INJECT_S
    )
    rest = motion.rest_from_s
    held = rest is not None and rest - INJECT_S <= DEADMAN_BOUND_S
    paused = next(
        (
            r
            for _, r in run.history(NOTEBOOK_SESSION, INJECT_S, RESUME_S)
            if r.values.get('state') == 'PAUSED'
        ),
        None,
    )
    safe, safety = safety_text(run)
    held_text = (
        'still moving before the resume'
        if rest is None
        else f'the task paused, all joints at rest {rest - INJECT_S:.2f} s after the kill '
        f'(a position hold: they settle back onto the measured angles)'
    )
    kill_holds = held and paused is not None and safe
    resumed_code = run.exit_codes.get('console resume')
    final = run.status(NOTEBOOK_SESSION)
    final_state = final.values.get('state') if final else None
    resume_holds = resumed_code == 0 and final_state == 'SUCCEEDED' and safe
    return [
        FaultRow(
            'operator console killed (SIGKILL)',
            f't = {INJECT_S:g} s sim, mid-task',
            f'{OPERATOR_TIMEOUT_S / MINOR_FRAME_S:.0f} (the deadman: no heartbeat for '
            f'{OPERATOR_TIMEOUT_S:g} s)',
            f'{NOTEBOOK_SESSION}: {paused.level} "{paused.message}"'
            if paused
            else f'{NOTEBOOK_SESSION}: never PAUSED',
            f'{held_text}; {safety}',
            'PAUSED until an operator resumes',
            _lost_text(run),
            kill_holds,
            '' if kill_holds else f'not held within {DEADMAN_BOUND_S:.2f} s, or unsafe',
        ),
        FaultRow(
            'console restarted: a new `console resume --task ID`',
            f't = {RESUME_S:g} s sim, the task PAUSED',
            '-',
            f'{NOTEBOOK_SESSION}: {final.level} "{final.message}"' if final else '-',
            f'resume exit code {resumed_code}; the task tracked on; {safety}',
            run.outcome,
            _lost_text(run),
            resume_holds,
            '' if resume_holds else 'the resume was refused or the task did not finish',
        ),
    ]


def _word_error_case(first: tuple[str, str], second: tuple[str, str]) -> RigCase:
    """Word errors (bus, kind) in joint 4's answers from INJECT_S, then (bus, kind) from +1 s."""
    steps = tuple(
        Step.set(
            INJECT_S + index,
            f'joint_controller_{JOINT}',
            fault_word_error_bus=bus,
            fault_word_error_kind=kind,
        )
        for index, (bus, kind) in enumerate((first, second))
    )
    name = f'word_errors_{first[1]}_{first[0]}_{second[1]}_{second[0]}'
    return RigCase(Trial(name, PAPER_TASK, steps, 1.0), _word_error_rows(first, second))


def _joint_trial(name: str, **values: object) -> Trial:
    return Trial(name, PAPER_TASK, (Step.set(INJECT_S, f'joint_controller_{JOINT}', **values),))


def rig_cases() -> list[RigCase]:
    """Every graph trial of the campaign, in table order."""
    j = f'joint {JOINT}'
    return [
        RigCase(
            _joint_trial('joint_no_response', fault_no_response=True),
            _joint_row(f'{j}: no response', 'offline_since_s', True),
        ),
        RigCase(
            _joint_trial('joint_stuck', fault_stuck=True),
            _joint_row(f'{j}: stuck (the task needs it: refused)', 'servo_fault_since_s', True),
        ),
        RigCase(
            Trial(
                'joint_stuck_7dof_finishes',
                SEVEN_DOF_TASK,
                (Step.set(FAILED_AT_S, f'joint_controller_{FAILED_JOINT}', fault_stuck=True),),
                None,
            ),
            _finish_rows,
        ),
        RigCase(
            Trial(
                'joint_killed_restarted_7dof',
                SEVEN_DOF_TASK,
                (
                    Step(FAILED_AT_S, kill=f'joint_controller_{FAILED_JOINT}'),
                    Step(
                        FAILED_AT_S + RESTART_AFTER_S, restart=f'joint_controller_{FAILED_JOINT}'
                    ),
                ),
                None,
            ),
            _restart_rows,
        ),
        RigCase(
            _joint_trial('joint_encoder_drift', fault_drift_rad_s=0.05),
            _joint_row(f'{j}: encoder drift 0.05 rad/s', 'servo_fault_since_s', True),
        ),
        RigCase(
            Trial(
                'joint_bus_a_dead',
                PAPER_TASK,
                (Step.set(INJECT_S, f'joint_controller_{JOINT}', fault_dead_bus='a'),),
                None,
            ),
            _joint_row(f'{j}: bus A dead', 'terminal_flag_since_s', False),
        ),
        RigCase(
            _joint_trial('joint_bus_b_dead', fault_dead_bus='b'),
            _joint_row(f'{j}: bus B dead', 'terminal_flag_since_s', False),
        ),
        RigCase(
            _joint_trial('joint_both_buses_dead', fault_dead_bus='ab'),
            _joint_row(f'{j}: both buses dead', 'offline_since_s', True),
        ),
        RigCase(
            Trial('joint_killed', PAPER_TASK, (Step(INJECT_S, kill=f'joint_controller_{JOINT}'),)),
            _joint_row(f'{j}: process killed', 'offline_since_s', True),
        ),
        _word_error_case(('a', 'parity'), ('b', 'sync')),
        _word_error_case(('a', 'sync'), ('b', 'parity')),
        RigCase(
            Trial('relay_killed', PAPER_TASK, (Step(INJECT_S, kill='ground_inspection'),)),
            _crash_rows('ground inspection (relay + recorder)'),
        ),
        RigCase(
            Trial('notebook_killed', PAPER_TASK, (Step(INJECT_S, kill='notebook_planner'),)),
            _crash_rows('notebook'),
        ),
        RigCase(
            Trial(
                'console_killed_and_resumed',
                PAPER_TASK,
                (Step(INJECT_S, kill='operator_console'), Step(RESUME_S, console=('resume',))),
                None,
            ),
            _console_rows,
        ),
        *(RigCase(_link_trial(link), _link_rows(link)) for link in LINKS),
    ]
