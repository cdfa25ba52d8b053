"""Security rows of the fault campaign (issue 12, section 4): forged, replayed and malformed input,
the operator key file, log lines and listening sockets, each measured on the real code.

Run: source env.sh && python bench/faults_security.py [--fuzz-examples 100000] [--attacks 200]

Why each part is measured the way it is:
- Operator commands are the only input that moves the arm on someone's say-so. Each attack (a
  forged tag, a wrong key, a replay, a truncated and an oversized datagram) is sent, for every
  operator command type, to a NotebookSession whose task is RUNNING and to the ground
  inspection relay (the ESTOP path), beside an unattacked twin pair fed the same legitimate
  traffic. Refused means: not accepted, counted, and every state and output identical to the
  twin's (commands byte for byte), so a row cannot hold by looking at the wrong field.
- Every decoder of link, bus, message or file data gets random and mutated inputs (bit flips,
  truncation, extension, byte swaps, splices; for datagrams also mutations behind a fixed CRC
  and a fresh HMAC tag, so the checks behind the CRC are reached). Only the package's documented
  error base may come out, and whatever decodes must be a valid encoding: encoding it again
  gives the input bit for bit (a scenario: finite, and resolve -> parse gives it back).
- The key file, the log lines and the listening sockets are what the notebook and the ground
  inspection expose on an operator's machine: measured on temp files and on the two nodes
  started the way the bring-up starts them (`ros2 run`), on a private ROS_DOMAIN_ID, with the
  DDS settings of `source env.sh` (the row names them). With them every receiving UDP socket
  binds 127.0.0.1: env.sh's Fast DDS profile (hrm_bringup config/fastdds_localhost.xml: UDPv4
  alone, whitelisted to 127.0.0.1). Without it (a profile file of the user's, or no
  env.sh) Fast DDS binds them to 0.0.0.0 and the UDP row does not hold. Sockets no thread reads
  (Fast DDS also opens two of those per node, on 0.0.0.0 and on eth0's address) are listed as
  send-only: a datagram sent to one stays in its queue.
"""

from __future__ import annotations

import argparse
import base64
import contextlib
import copy
import dataclasses
import fcntl
import hashlib
import hmac
import math
import os
import random
import socket
import struct
import subprocess
import tempfile
import time
import zlib
from collections import Counter, defaultdict
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from fault_rows import FaultRow, fault_table

from hrm_bringup.graph import GraphOptions, graph_children
from hrm_bringup.hosts import LOCALHOST_PROFILE, localhost_dds_environment, profile_file
from hrm_bringup.process_group import ChildSpec, ProcessGroup, process_table
from hrm_ground_inspection.cdr_canonical import canonical_cdr
from hrm_ground_inspection.relay import GroundInspectionRelay, RelayConfig, RelayStep
from hrm_msgs_py import carrier, mil1553
from hrm_msgs_py.errors import KeyFileError, LinkError
from hrm_msgs_py.protocol import buses, ground_bus, joint_bus, joint_codec, states, udp
from hrm_msgs_py.protocol.udp import OPERATOR_COMMAND_TYPES, PAYLOAD_CLASSES, MessageType
from hrm_msgs_py.udp_link import (
    CRC_BYTES,
    FLAG_HMAC,
    HEADER,
    MAGIC,
    MAX_DATAGRAM_BYTES,
    TAG_BYTES,
    VERSION,
    DatagramWriter,
    decode_datagram,
    encode_datagram,
    load_key,
    split_task_text,
)
from hrm_planner.errors import ScenarioError
from hrm_planner.notebook_session import (
    CommandOutcome,
    NotebookSession,
    SessionConfig,
    TickOutput,
)
from hrm_planner.scenario import (
    Scenario,
    parse_scenario,
    resolve_scenario,
    scenario_from_yaml,
)
from hrm_planner.task_planning import PlanResult, plan_rest, plan_task

SEED = 12
OPERATOR_KEY = hashlib.sha256(b'faults_security: the operator key').digest()
WRONG_KEY = hashlib.sha256(b'faults_security: some other key').digest()

# ---- operator command attacks ---------------------------------------------------------------

CONSOLE_SENDER_ID = 0xC0C0_0001
NOTEBOOK_SENDER_ID = 0x0B00_0001
RIG_SENDER_ID = 0x0219_0001
TASK_ID = 7
OTHER_TASK_ID = 99
CAPTURED_PER_TYPE = 10
"""Signed commands of each type the console sends (and the notebook refuses) before the task
runs and while it runs: what an eavesdropper captures to replay, inside and outside the
notebook's 64-datagram replay window."""
UPLOAD_CHUNK_BYTES = 64
WARMUP_TICKS = 4
ATTACK_TICKS = 4
"""Control ticks one attack's datagrams are spread over (the commands of each are compared)."""
PERIOD_S = SessionConfig().control_period_s
COMMAND_TYPES: tuple[MessageType, ...] = tuple(sorted(OPERATOR_COMMAND_TYPES))
ATTACK_SCENARIO: dict[str, Any] = {
    'name': 'security_running_task',
    'locked_joints_deg': {1: 0.0, 2: -180.0, 6: 0.0, 7: 90.0},
    'q_initial_deg': [0.0, -180.0, -136.93, -74.31, 24.57, 0.0, 90.0],
    'q_target_deg': [0.0, -180.0, -130.0, -40.0, 30.0, 0.0, 90.0],
    'joint_limits_deg': {3: [-165.0, -90.0], 4: [-120.0, 120.0], 5: [20.0, 165.0]},
    'max_joint_speed_deg_s': 5.0,  # about 8 s of motion: RUNNING through every attack
    'obstacles': [{'shape': 'sphere', 'radius_m': 0.1, 'position_m': [3.0, 3.0, 3.0]}],
}
SESSION_REFUSAL_COUNTERS = (
    'operator_datagrams',
    'naks',
    'bad_datagrams',
    'tag_failures',
    'replays',
    'link_errors',
)
"""SessionCounters fields an attack may move; every other field must stay the twin's."""
RELAY_REFUSAL_COUNTERS = ('datagrams_in', 'datagrams_out', 'datagrams_bad')


def _with_crc(body: bytes) -> bytes:
    return body + struct.pack('<I', zlib.crc32(body))


def _tag(key: bytes, body: bytes) -> bytes:
    return hmac.new(key, body, hashlib.sha256).digest()


def _command(message_type: MessageType, task_id: int, rng: random.Random) -> udp.Payload:
    """A command of `message_type` for task `task_id` (random obstacle motion, chunk bytes)."""
    if message_type is MessageType.TASK_CHUNK:
        return udp.TaskChunk(task_id, 0, 1, rng.randbytes(rng.randrange(1, 200)))
    if message_type is MessageType.ESTOP:
        return udp.EStop()
    if message_type is MessageType.OBSTACLE_UPDATE:
        return udp.ObstacleUpdate(
            task_id,
            0,
            tuple(rng.uniform(-2, 2) for _ in range(3)),
            tuple(rng.uniform(-0.1, 0.1) for _ in range(3)),
        )
    return PAYLOAD_CLASSES[message_type](task_id)


@dataclass(frozen=True)
class AttackKind:
    """One way of attacking the operator link; `build` makes one datagram of it."""

    name: str
    fault: str
    counter: str  # the SessionCounters field that must count each datagram
    answered: bool  # answered with a NAK (else dropped without a reply)
    build: Callable[[random.Random, udp.Payload, int, int, int], bytes] | None
    # build(rng, payload, sender_id, sequence, stamp_ns); None: replay the captured datagrams


def _forged(
    rng: random.Random, payload: udp.Payload, sender_id: int, sequence: int, stamp_ns: int
) -> bytes:
    signed = encode_datagram(
        payload, sender_id=sender_id, sequence=sequence, stamp_ns=stamp_ns, key=OPERATOR_KEY
    )
    body = signed[: -(TAG_BYTES + CRC_BYTES)]
    forged = rng.randbytes(TAG_BYTES)
    while forged == signed[len(body) : -CRC_BYTES]:
        forged = rng.randbytes(TAG_BYTES)
    return _with_crc(body + forged)


def _wrong_key(
    rng: random.Random, payload: udp.Payload, sender_id: int, sequence: int, stamp_ns: int
) -> bytes:
    return encode_datagram(
        payload, sender_id=sender_id, sequence=sequence, stamp_ns=stamp_ns, key=WRONG_KEY
    )


def _truncated(
    rng: random.Random, payload: udp.Payload, sender_id: int, sequence: int, stamp_ns: int
) -> bytes:
    """A correctly signed datagram cut short; every other one with a CRC recomputed over the
    shorter bytes, so the length checks and not the CRC must refuse it."""
    signed = encode_datagram(
        payload, sender_id=sender_id, sequence=sequence, stamp_ns=stamp_ns, key=OPERATOR_KEY
    )
    if sequence % 2:
        return _with_crc(signed[: rng.randrange(len(signed) - CRC_BYTES)])
    return signed[: rng.randrange(len(signed))]


def _oversized(
    rng: random.Random, payload: udp.Payload, sender_id: int, sequence: int, stamp_ns: int
) -> bytes:
    """Longer than 1472 bytes and otherwise perfect: the payload padded, its length field, HMAC
    tag and CRC all consistent."""
    body = payload.to_bytes()
    frame = HEADER.size + TAG_BYTES + CRC_BYTES
    body += rng.randbytes(MAX_DATAGRAM_BYTES - frame - len(body) + rng.randint(1, 600))
    head = HEADER.pack(
        MAGIC,
        VERSION,
        int(type(payload).TYPE),
        FLAG_HMAC,
        sender_id,
        sequence,
        stamp_ns,
        len(body),
    )
    return _with_crc(head + body + _tag(OPERATOR_KEY, head + body))


ATTACK_KINDS = (
    AttackKind(
        'forged',
        'operator commands with a forged HMAC tag (32 random bytes)',
        'tag_failures',
        True,
        _forged,
    ),
    AttackKind(
        'wrong key',
        'operator commands signed with a wrong 32-byte key',
        'tag_failures',
        True,
        _wrong_key,
    ),
    AttackKind(
        'replay',
        'operator commands replayed (captured signed datagrams, byte for byte)',
        'replays',
        True,
        None,
    ),
    AttackKind(
        'truncated',
        'operator commands truncated (half with a recomputed CRC)',
        'bad_datagrams',
        False,
        _truncated,
    ),
    AttackKind(
        'oversized',
        'operator commands of 1473-2072 bytes (tag and CRC valid)',
        'bad_datagrams',
        False,
        _oversized,
    ),
)


class _IdealRig:
    """The rig as the notebook sees it: joints that integrate the commanded velocity."""

    def __init__(self, q_deg: Sequence[float]) -> None:
        self.q_rad = np.radians(q_deg)
        self.writer = DatagramWriter(sender_id=RIG_SENDER_ID)

    def telemetry(self, now_s: float) -> bytes:
        payload = udp.JointTelemetrySet(
            now_s,
            tuple(self.q_rad),
            (0.0,) * 7,
            (states.JointFault.NONE,) * 7,
            states.RigState.RUN,
        )
        return self.writer.encode(payload, round(now_s * 1e9))

    def apply(self, datagrams: Sequence[bytes]) -> None:
        for data in datagrams:
            payload = decode_datagram(data, key=OPERATOR_KEY).payload
            if isinstance(payload, udp.JointCommandSet):
                self.q_rad = self.q_rad + np.array(payload.velocities_rad_s) * PERIOD_S


@dataclass
class _Notebook:
    """A notebook session and the relay its datagrams go to."""

    session: NotebookSession
    relay: GroundInspectionRelay

    @classmethod
    def new(cls) -> _Notebook:
        session = NotebookSession(OPERATOR_KEY, SessionConfig())
        session.set_sender_id(NOTEBOOK_SENDER_ID)
        relay = GroundInspectionRelay(RelayConfig(), OPERATOR_KEY)
        relay.set_sender_id(RIG_SENDER_ID)
        return cls(session, relay)


def _payloads_of(datagrams: Sequence[bytes]) -> list[udp.Payload]:
    return [decode_datagram(d, verify_tag=False).payload for d in datagrams]


def _tick_differences(
    tick: int, attacked: tuple[TickOutput, RelayStep], twin: tuple[TickOutput, RelayStep]
) -> list[str]:
    """What one tick's outputs of the attacked pair do differently from the twin's. The
    console's and the relay's writers number the NAKs too, so their datagrams are compared by
    payload; the commands to the rig byte for byte."""
    (out, step), (twin_out, twin_step) = attacked, twin
    found = []
    if out.to_inspection != twin_out.to_inspection:
        found.append(f'tick {tick}: commands to the rig differ')
    if _payloads_of(out.to_console) != _payloads_of(twin_out.to_console):
        found.append(f'tick {tick}: status to the console differs')
    if step.bus_sends != twin_step.bus_sends:
        found.append(f'tick {tick}: relay bus transfers differ')
    if _payloads_of(step.datagrams) != _payloads_of(twin_step.datagrams):
        found.append(f'tick {tick}: relay telemetry differs')
    return found


def _counters(session: NotebookSession) -> dict[str, Any]:
    """A copy of the session's counters (dataclasses.asdict would garble the Counter)."""
    return {
        f.name: copy.copy(getattr(session.counters, f.name))
        for f in dataclasses.fields(session.counters)
    }


def _session_state(session: NotebookSession) -> dict[str, object]:
    counters = _counters(session)
    planner = session.planner
    return {
        'state': session.state,
        'task_id': session.task_id,
        'fault': session.fault,
        'plan': id(session.plan),
        'task_time_s': session.task_time_s,
        'progress': session.progress,
        'end_error_m': session.end_error_m,
        'min_clearance_m': session.min_clearance_m,
        'reference': None if planner is None else id(planner.reference),
        'obstacles': None if planner is None else tuple(o.spec for o in planner.obstacles),
        'active_joints': None if planner is None else tuple(planner.active.tolist()),
        'telemetry': session.telemetry,
        **{f'counters.{k}': v for k, v in counters.items() if k not in SESSION_REFUSAL_COUNTERS},
    }


def _relay_state(relay: GroundInspectionRelay) -> dict[str, object]:
    counters = {
        k: v
        for k, v in relay.counters.items()
        if k not in RELAY_REFUSAL_COUNTERS and not k.startswith('bad:')
    }
    return {
        'estop_latched': relay.estop_latched,
        'last_forwarded': relay.last_forwarded_sequence,
        **{f'counters.{k}': v for k, v in sorted(counters.items())},
    }


def _state_differences(where: str, mine: dict[str, object], twin: dict[str, object]) -> list[str]:
    return [
        f'{where} {key}: {mine.get(key)!r} vs {twin.get(key)!r}'
        for key in sorted(set(mine) | set(twin))
        if mine.get(key) != twin.get(key)
    ]


@dataclass(frozen=True)
class AttackMeasurement:
    """What one attack kind did to the attacked notebook and relay, beside the twin pair."""

    kind: AttackKind
    start_s: float
    end_s: float
    session_sent: int
    session_refused: int
    session_naks: int
    session_counted: int  # increase of kind.counter
    session_operator_datagrams: int  # increase of operator_datagrams
    session_errors: dict[str, int]  # increase of each link_errors['operator:<error class>']
    relay_sent: int
    relay_refused: int
    relay_counted: int  # increase of datagrams_bad
    relay_errors: dict[str, int]  # increase of each bad:<error class>
    state_at_attack: str
    differences: tuple[str, ...]  # state or output differences from the twin
    ticks_compared: int

    @property
    def holds(self) -> bool:
        """Every datagram refused and counted, nothing different from the twin."""
        return (
            self.session_refused
            == self.session_sent
            == self.session_counted
            == self.session_operator_datagrams
            and self.relay_refused == self.relay_sent == self.relay_counted
            and not self.differences
            and (
                self.session_naks == self.session_sent
                if self.kind.answered
                else self.session_naks == 0
            )
        )


class _AttackBench:
    """The attacked notebook + relay and the twin, driven to a running task with the same
    legitimate traffic; `attack` feeds one attack kind to the attacked pair only."""

    def __init__(self, rng: random.Random) -> None:
        self.rng = rng
        self.console = DatagramWriter(key=OPERATOR_KEY, sender_id=CONSOLE_SENDER_ID)
        self.attacked, self.twin = _Notebook.new(), _Notebook.new()
        self.captured_console: dict[MessageType, list[bytes]] = defaultdict(list)
        self.captured_relay: dict[MessageType, list[bytes]] = defaultdict(list)
        self.rig = _IdealRig(ATTACK_SCENARIO['q_initial_deg'])
        self.now_s = 0.0
        self.fresh_sequence = 1_000_000  # above every sequence the console and notebook use
        self._run_to_running_task()

    def _send(self, payload: udp.Payload, capture: bool = False) -> CommandOutcome:
        datagram = self.console.encode(payload, round(self.now_s * 1e9))
        if capture:
            self.captured_console[type(payload).TYPE].append(datagram)
        outcome = None
        for notebook in (self.attacked, self.twin):
            outcome = notebook.session.on_operator_datagram(datagram, self.now_s)
            for forwarded in outcome.to_inspection:
                notebook.relay.on_datagram(forwarded, self.now_s)
        assert outcome is not None
        for forwarded in outcome.to_inspection:
            self.captured_relay[MessageType(forwarded[5])].append(forwarded)
        return outcome

    def _capture_refused_commands(self, types: Sequence[MessageType]) -> None:
        for message_type in types:
            for _ in range(CAPTURED_PER_TYPE):
                self._send(_command(message_type, OTHER_TASK_ID, self.rng), capture=True)

    def _run_to_running_task(self) -> None:
        self._capture_refused_commands(COMMAND_TYPES)  # idle: refused or harmless (ESTOP)
        request = None
        text = yaml.safe_dump(ATTACK_SCENARIO)
        for chunk in split_task_text(TASK_ID, text, UPLOAD_CHUNK_BYTES):
            request = self._send(chunk).load or request
        assert request is not None
        plan: PlanResult = plan_task(request, self.twin.session.planner_config)
        rest = (
            plan_rest(plan, self.twin.session.planner_config) if plan.prefix is not None else None
        )
        for notebook in (self.attacked, self.twin):
            notebook.session.plan_ready(plan)
            if rest is not None:
                notebook.session.rest_ready(rest)
            notebook.session.on_telemetry_datagram(self.rig.telemetry(self.now_s), self.now_s)
        self._send(udp.Start(TASK_ID), capture=True)
        for _ in range(WARMUP_TICKS):
            self.tick()
        self._capture_refused_commands([t for t in COMMAND_TYPES if t is not MessageType.ESTOP])
        for notebook in (self.attacked, self.twin):
            if notebook.session.state is not states.TaskState.RUNNING:
                raise RuntimeError(
                    f'the attack bench task is {notebook.session.state.name}, '
                    f'not RUNNING: {notebook.session.fault}'
                )

    def tick(self) -> list[str]:
        """One control period for both pairs; the differences of the attacked pair's outputs."""
        telemetry = self.rig.telemetry(self.now_s)
        outputs = []
        for notebook in (self.attacked, self.twin):
            notebook.session.on_telemetry_datagram(telemetry, self.now_s)
            out = notebook.session.tick(self.now_s)
            for datagram in out.to_inspection:
                notebook.relay.on_datagram(datagram, self.now_s)
            outputs.append((out, notebook.relay.on_tick(self.now_s)))
        self.rig.apply(outputs[1][0].to_inspection)
        differences = _tick_differences(round(self.now_s / PERIOD_S), outputs[0], outputs[1])
        self.now_s += PERIOD_S
        return differences

    def _datagrams(
        self,
        kind: AttackKind,
        per_type: int,
        sender_id: int,
        captured: dict[MessageType, list[bytes]],
    ) -> list[bytes]:
        """`per_type` datagrams of each command type in a shuffled order. Fresh sequences are
        numbered in the order `attack` sends them (spread over ATTACK_TICKS ticks), so an
        authentic datagram is never refused as older than one sent before it."""
        if kind.build is None:
            out = []
            for message_type in COMMAND_TYPES:
                replays = captured.get(message_type, [])
                out += [replays[i % len(replays)] for i in range(per_type)] if replays else []
            self.rng.shuffle(out)
            return out
        types = [t for t in COMMAND_TYPES for _ in range(per_type)]
        self.rng.shuffle(types)
        built = [b''] * len(types)
        for index in sorted(range(len(types)), key=lambda i: (i % ATTACK_TICKS, i)):
            self.fresh_sequence += 1
            payload = _command(types[index], TASK_ID, self.rng)
            built[index] = kind.build(
                self.rng, payload, sender_id, self.fresh_sequence, round(self.now_s * 1e9)
            )
        return built

    def attack(self, kind: AttackKind, per_type: int) -> AttackMeasurement:
        session, relay = self.attacked.session, self.attacked.relay
        to_session = self._datagrams(kind, per_type, CONSOLE_SENDER_ID, self.captured_console)
        to_relay = self._datagrams(kind, per_type, NOTEBOOK_SENDER_ID, self.captured_relay)
        counters_before = _counters(session)
        relay_before = Counter(relay.counters)
        start_s, state = self.now_s, session.state.name
        refused = naks = relay_refused = 0
        differences: list[str] = []
        for tick in range(ATTACK_TICKS):
            for data in to_session[tick::ATTACK_TICKS]:
                outcome = session.on_operator_datagram(data, self.now_s)
                refused += (
                    not outcome.accepted and outcome.load is None and not (outcome.to_inspection)
                )
                naks += sum(isinstance(p, udp.Nak) for p in _payloads_of(outcome.replies))
            for data in to_relay[tick::ATTACK_TICKS]:
                relay_refused += not relay.on_datagram(data, self.now_s).accepted
            differences += self.tick()
        differences += _state_differences(
            'notebook', _session_state(session), _session_state(self.twin.session)
        )
        differences += _state_differences(
            'relay', _relay_state(relay), _relay_state(self.twin.relay)
        )
        counters_after = _counters(session)
        errors = Counter(counters_after['link_errors'])
        errors.subtract(counters_before['link_errors'])
        relay_delta = Counter(relay.counters)
        relay_delta.subtract(relay_before)
        return AttackMeasurement(
            kind,
            start_s,
            self.now_s,
            len(to_session),
            refused,
            naks,
            counters_after[kind.counter] - counters_before[kind.counter],
            counters_after['operator_datagrams'] - counters_before['operator_datagrams'],
            {k.split(':', 1)[1]: v for k, v in sorted(errors.items()) if v},
            len(to_relay),
            relay_refused,
            relay_delta['datagrams_bad'],
            {k[4:]: v for k, v in sorted(relay_delta.items()) if k.startswith('bad:') and v},
            state,
            tuple(differences),
            ATTACK_TICKS,
        )


def measure_operator_attacks(
    per_type: int = 200, seed: int = SEED, kinds: Sequence[AttackKind] = ATTACK_KINDS
) -> list[AttackMeasurement]:
    """Each attack kind, `per_type` datagrams of each operator command type, one kind after
    the other against the same running task."""
    bench = _AttackBench(random.Random(seed))
    return [bench.attack(kind, per_type) for kind in kinds]


def _increases(counts: dict[str, int]) -> str:
    return ', '.join(f'{name} +{count}' for name, count in counts.items()) or 'none'


def attack_row(m: AttackMeasurement) -> FaultRow:
    """The campaign row of one attack measurement."""
    per_type = m.session_sent // len(COMMAND_TYPES)
    answer = (
        f'NAK to each of {m.session_naks}'
        if m.kind.answered
        else f'dropped without a reply ({m.session_naks} NAKs)'
    )
    unchanged = (
        "task, planner, obstacles, counters and e-stop latch as the twin's; "
        f'commands byte-identical over {m.ticks_compared} ticks'
        if not m.differences
        else f'{len(m.differences)} differences from the twin'
    )
    note = '; '.join(m.differences[:3]) if m.differences else ''
    if not note and not m.holds:
        note = 'not every datagram refused, counted and answered as required'
    return FaultRow(
        fault=m.kind.fault,
        injected=(
            f'{per_type} x {len(COMMAND_TYPES)} types = {m.session_sent} to the notebook, '
            f'{m.relay_sent} to the relay; task {m.state_at_attack}, '
            f't = {m.start_s:.2f}-{m.end_s:.2f} s sim'
        ),
        detection_frames='0 (each datagram on arrival)',
        diagnostics=(
            f'notebook {m.kind.counter} +{m.session_counted}, operator_datagrams '
            f'+{m.session_operator_datagrams}, link_errors: '
            f'{_increases(m.session_errors)}; relay datagrams_bad +{m.relay_counted} '
            f'({_increases(m.relay_errors)})'
        ),
        reaction=f'{answer}; {unchanged}',
        outcome=(
            f'{m.session_refused} of {m.session_sent} refused (notebook), '
            f'{m.relay_refused} of {m.relay_sent} (relay)'
        ),
        data_lost='0' if not m.differences else f'{len(m.differences)} outputs differ',
        holds=m.holds,
        note=note,
    )


# ---- fuzzing --------------------------------------------------------------------------------

INTERESTING_BYTES = (0x00, 0x01, 0x7F, 0x80, 0xFE, 0xFF)
INTERESTING_WORDS = (0, 1, 0x7FFF, 0x8000, 0xFFFF, -1, 0x10000, 0x7FFFFFFF, 2**32, 2**40)
YAML_TOKENS = (
    ':',
    ': ',
    '- ',
    '[',
    ']',
    '{',
    '}',
    ',',
    '"',
    "'",
    '!!',
    '!!binary ',
    '!!float ',
    '!!int ',
    '!!timestamp ',
    '!!python/object ',
    '&a ',
    '*a',
    '<<: *a',
    '? ',
    '|',
    '>',
    '#',
    '\n',
    '\t',
    '  ',
    '1e999',
    '.nan',
    '.inf',
    '-.inf',
    '2001-02-30',
    '2001-13-01 12:00',
    '0x1F',
    '0o17',
    '0b101',
    '1_000',
    '\u00b2',
    '\u0663',
    '~',
    'null',
    'true',
    'no',
    '9' * 400,
    '---',
    '...',
    '%YAML 1.1\n',
    '\x00',
    '\ufeff',
    '\udcff',
    '-1',
    '0',
    '1e3',
    '3',
)
"""Pieces of text a scenario mutation inserts: YAML syntax, special scalars and tags, an invalid
date, a 400-digit integer, digits that str.isdigit() accepts and int() does not (superscript
two) and a non-ASCII decimal digit."""
YAML_TEXT_SHARE = 20
"""The YAML text target gets fuzz_examples / this many inputs: PyYAML's pure-Python loader (the
one the notebook uses) takes about a millisecond per scenario, a hundred times a link decoder;
the mapping parser behind it gets the full count."""


@dataclass(frozen=True)
class FuzzTarget:
    """A decoder, its input generator, its documented errors and its re-encoding check."""

    name: str
    make_input: Callable[[random.Random], Any]
    decode: Callable[[Any], Any]
    is_valid_encoding: Callable[[Any, Any], bool]  # (input, decoded): see valid_means
    documented: tuple[type[BaseException], ...]
    documented_name: str
    share: int = 1  # gets fuzz_examples // share inputs
    valid_means: str = 'its re-encoding bit-identical'  # what is_valid_encoding checks


@dataclass(frozen=True)
class FuzzResult:
    """Counts of one fuzz run."""

    target: str
    inputs: int
    documented_errors: Counter[str]
    crashes: Counter[str]
    first_crash: str
    accepted_valid: int
    accepted_invalid: int
    first_invalid: str
    elapsed_s: float

    @property
    def holds(self) -> bool:
        """Nothing but documented errors, nothing invalid accepted."""
        return not self.crashes and not self.accepted_invalid

    @property
    def inputs_per_s(self) -> float:
        return self.inputs / self.elapsed_s if self.elapsed_s > 0 else math.inf


def run_fuzz(target: FuzzTarget, inputs: int, seed: int = SEED) -> FuzzResult:
    """Feed `inputs` generated inputs to the target's decoder and count what came out."""
    rng = random.Random(f'{seed}:{target.name}')
    documented: Counter[str] = Counter()
    crashes: Counter[str] = Counter()
    first_crash = first_invalid = ''
    valid = invalid = 0
    started = time.perf_counter()
    for _ in range(inputs):
        data = target.make_input(rng)
        try:
            decoded = target.decode(data)
        except target.documented as error:
            documented[type(error).__name__] += 1
            continue
        except Exception as error:
            crashes[type(error).__name__] += 1
            first_crash = first_crash or f'{type(error).__name__}: {error} on {data!r:.200}'
            continue
        if target.is_valid_encoding(data, decoded):
            valid += 1
        else:
            invalid += 1
            first_invalid = first_invalid or f'{data!r:.200} -> {decoded!r:.200}'
    return FuzzResult(
        target.name,
        inputs,
        documented,
        crashes,
        first_crash,
        valid,
        invalid,
        first_invalid,
        time.perf_counter() - started,
    )


def _mutate_bytes(rng: random.Random, data: bytes, corpus: Sequence[bytes]) -> bytes:
    """One mutation: bit flips, truncation, extension, a byte swap, an interesting byte, a splice
    with another valid input."""
    b = bytearray(data)
    kind = rng.randrange(6)
    if kind == 0 and b:
        for _ in range(rng.randint(1, 4)):
            bit = rng.randrange(8 * len(b))
            b[bit >> 3] ^= 1 << (bit & 7)
    elif kind == 1 and b:
        del b[rng.randrange(len(b)) :]
    elif kind == 2:
        b += rng.randbytes(rng.randint(1, 16))
    elif kind == 3 and len(b) > 1:
        i, j = rng.randrange(len(b)), rng.randrange(len(b))
        b[i], b[j] = b[j], b[i]
    elif kind == 4 and b:
        b[rng.randrange(len(b))] = rng.choice(INTERESTING_BYTES)
    else:
        other = rng.choice(corpus)
        b = b[: rng.randint(0, len(b))] + other[rng.randint(0, len(other)) :]
    return bytes(b)


def _byte_input(corpus: Sequence[bytes], max_random: int) -> Callable[[random.Random], bytes]:
    """Inputs: a tenth random bytes, the rest one to three mutations of a valid encoding."""

    def make(rng: random.Random) -> bytes:
        if rng.random() < 0.1:
            return rng.randbytes(rng.randrange(max_random))
        data = rng.choice(corpus)
        for _ in range(rng.randint(1, 3)):
            data = _mutate_bytes(rng, data, corpus)
        return data

    return make


def _mutate_words(
    rng: random.Random, words: Sequence[int], corpus: Sequence[Sequence[int]], bits: int
) -> list[int]:
    """One mutation of a word list: bit flips (up to bit `bits` - 1, past the valid range),
    truncation, extension, a swap, an interesting value, a splice."""
    w = list(words)
    kind = rng.randrange(6)
    if kind == 0 and w:
        i = rng.randrange(len(w))
        w[i] ^= 1 << rng.randrange(bits)
    elif kind == 1 and w:
        del w[rng.randrange(len(w)) :]
    elif kind == 2:
        w += [rng.randrange(1 << bits) for _ in range(rng.randint(1, 4))]
    elif kind == 3 and len(w) > 1:
        i, j = rng.randrange(len(w)), rng.randrange(len(w))
        w[i], w[j] = w[j], w[i]
    elif kind == 4 and w:
        w[rng.randrange(len(w))] = rng.choice(INTERESTING_WORDS)
    else:
        other = rng.choice(corpus)
        w = w[: rng.randint(0, len(w))] + list(other[rng.randint(0, len(other)) :])
    return w


def _word_input(
    corpus: Sequence[Sequence[int]], bits: int = 17
) -> Callable[[random.Random], list[int]]:
    def make(rng: random.Random) -> list[int]:
        if rng.random() < 0.1:
            return [rng.randrange(1 << bits) for _ in range(rng.randrange(40))]
        words = rng.choice(corpus)
        for _ in range(rng.randint(1, 3)):
            words = _mutate_words(rng, words, corpus, bits)
        return list(words)

    return make


# -- valid encodings


def _sample_payloads() -> list[udp.Payload]:
    q_rad = (0.0, -math.pi, -2.39, -1.3, 0.43, 0.0, math.pi / 2)
    qd_rad_s = (0.0, 0.0, 0.01, -0.02, 0.005, 0.0, -0.0)
    faults = (
        states.JointFault.NONE,
        states.JointFault.ENCODER,
        states.JointFault(0x8000),
        *(states.JointFault.NONE,) * 4,
    )
    return [
        udp.TaskChunk(TASK_ID, 0, 3, b'name: paper_fig4\nq_initial_deg: [0, -180]\n'),
        udp.TaskChunk(0xFFFFFFFF, 65534, 65535, bytes(range(256))),
        udp.TaskChunk(1, 0, 1, b''),
        udp.Start(TASK_ID),
        udp.Pause(0),
        udp.Resume(0xFFFFFFFF),
        udp.Stop(TASK_ID),
        udp.Heartbeat(TASK_ID),
        udp.EStop(),
        udp.ObstacleUpdate(TASK_ID, 2, (0.5, -1.0, 2.0), (0.0, 0.01, -0.02)),
        udp.Ack(12, int(MessageType.START)),
        udp.Nak(13, 6, 'refused: HMAC tag does not match'),
        udp.Nak(0, 0, ''),
        udp.JointCommandSet(12.5, q_rad, qd_rad_s),
        udp.JointTelemetrySet(12.45, q_rad, qd_rad_s, faults, states.RigState.RUN),
        udp.Status(TASK_ID, states.TaskState.RUNNING, 0.25, 0.31, 0.002, 'joint 4 failed: \u00fc'),
        udp.Status(TASK_ID, states.TaskState.IDLE, 0.0, 1000.0, 0.0, ''),
    ]


def _sample_datagrams(payloads: Sequence[udp.Payload]) -> list[bytes]:
    return [
        encode_datagram(
            p, sender_id=0x1234_5678 + i, sequence=i + 1, stamp_ns=i * 50_000_000, key=OPERATOR_KEY
        )
        for i, p in enumerate(payloads)
    ]


def _datagram_input(corpus: Sequence[bytes]) -> Callable[[random.Random], bytes]:
    """Raw mutations (the CRC should catch them), mutations behind a recomputed CRC, and
    mutations of header and payload behind a fresh HMAC tag and CRC."""
    raw = _byte_input(corpus, 1600)

    def make(rng: random.Random) -> bytes:
        choice = rng.random()
        if choice < 0.4:
            return raw(rng)
        valid = rng.choice(corpus)
        if choice < 0.7:
            return _with_crc(_mutate_bytes(rng, valid[:-CRC_BYTES], corpus))
        tagged = valid[6] & FLAG_HMAC
        body = valid[: -(CRC_BYTES + (TAG_BYTES if tagged else 0))]
        body = _mutate_bytes(rng, body, corpus)
        return _with_crc(
            body + (_tag(OPERATOR_KEY, body) if tagged or rng.random() < 0.1 else b'')
        )

    return make


def _datagram_is_valid(verify_tag: bool) -> Callable[[bytes, Any], bool]:
    def check(data: bytes, datagram: Any) -> bool:
        again = encode_datagram(
            datagram.payload,
            sender_id=datagram.sender_id,
            sequence=datagram.sequence,
            stamp_ns=datagram.stamp_ns,
            key=OPERATOR_KEY,
        )
        if verify_tag or datagram.message_type not in OPERATOR_COMMAND_TYPES:
            return again == data
        unverified = len(data) - CRC_BYTES - TAG_BYTES  # the tag went unchecked: all but it
        return len(again) == len(data) and again[:unverified] == data[:unverified]

    return check


def _payload_targets(payloads: Sequence[udp.Payload]) -> list[FuzzTarget]:
    corpus = [p.to_bytes() for p in payloads]
    targets = []
    for cls in PAYLOAD_CLASSES.values():
        own = [p.to_bytes() for p in payloads if type(p) is cls]

        def make(rng: random.Random, own: list[bytes] = own) -> bytes:
            if rng.random() < 0.1:
                return rng.randbytes(rng.randrange(300))
            data = rng.choice(own)
            for _ in range(rng.randint(1, 3)):
                data = _mutate_bytes(rng, data, corpus)
            return data

        targets.append(
            FuzzTarget(
                f'protocol.{cls.__name__}.from_bytes',
                make,
                cls.from_bytes,
                lambda data, p, cls=cls: type(p) is cls and p.to_bytes() == data,
                (LinkError,),
                'LinkError',
            )
        )
    by_code = {int(type(p).TYPE): p.to_bytes() for p in payloads}
    payload_bytes = _byte_input(corpus, 300)

    def make_typed(rng: random.Random) -> tuple[int, bytes]:
        code = rng.choice(list(by_code)) if rng.random() < 0.8 else rng.randrange(-2, 300)
        return code, payload_bytes(rng)

    targets.insert(
        0,
        FuzzTarget(
            'protocol.decode_payload',
            make_typed,
            lambda x: udp.decode_payload(*x),
            lambda x, p: int(type(p).TYPE) == x[0] and p.to_bytes() == x[1],
            (LinkError,),
            'LinkError',
        ),
    )
    return targets


def _bus_message_samples() -> list[buses.BusMessage]:
    q_rad = (0.0, -math.pi, -2.39, -1.3, 0.43, 0.0, math.pi / 2)
    qd_rad_s = (0.0, 0.0, 0.01, -0.02, 0.005, 0.0, -0.0)
    health = ground_bus.GroundHealth(
        states.RigState.RUN,
        (states.JointFault.NONE,) * 6 + (states.JointFault.TRACKING_ERROR,),
        0x7F,
        ground_bus.BusHealth(120, 1, 2, 3),
        ground_bus.BusHealth(),
    )
    return [
        joint_bus.JointCommand(states.JointMode.TRACK, -2.39, 0.01),
        joint_bus.JointTelemetry(1.3, -0.02, states.JointFault.ENCODER, 517),
        ground_bus.GroundJointCommands(65535, q_rad, qd_rad_s),
        ground_bus.RigCommandMessage(states.RigCommand.ESTOP, 9),
        ground_bus.GroundJointState(4, 65000, q_rad, qd_rad_s),
        health,
    ]


def _bus_message_target(cls: type[buses.BusMessage], corpus: list[list[int]]) -> FuzzTarget:
    return FuzzTarget(
        f'protocol.{cls.__name__}.from_words',
        _word_input(corpus),
        cls.from_words,
        lambda w, m: type(m) is cls and m.to_words() == list(w),
        (LinkError,),
        'LinkError',
    )


def _bus_targets() -> list[FuzzTarget]:
    samples = _bus_message_samples()
    corpus = [message.to_words() for message in samples]
    targets = [
        _bus_message_target(type(message), [words, *corpus])
        for message, words in zip(samples, corpus, strict=True)
    ]
    commands = [
        joint_bus.joint_command_word(5),
        joint_bus.joint_telemetry_word(5),
        *(
            ground_bus.ground_command_word(t, sa)
            for t, sa in ((False, 1), (False, 2), (True, 3), (True, 4))
        ),
        mil1553.CommandWord.mode(5, 17),
    ]
    words = _word_input(corpus)

    def make(rng: random.Random) -> tuple[str, mil1553.CommandWord, list[int]]:
        kind = rng.choice(('joint', 'ground')) if rng.random() < 0.98 else 'bus'
        command = rng.choice(commands)
        if rng.random() < 0.2:
            with contextlib.suppress(LinkError):
                command = mil1553.CommandWord.from_bits(rng.randrange(0x10000))
        return kind, command, words(rng)

    def is_valid(x: tuple[str, mil1553.CommandWord, list[int]], message: Any) -> bool:
        return message is None or message.to_words() == list(x[2])

    targets.append(
        FuzzTarget(
            'protocol.decode_bus_message',
            make,
            lambda x: buses.decode_bus_message(*x),
            is_valid,
            (LinkError,),
            'LinkError',
        )
    )
    return targets


def _sample_transfers() -> list[mil1553.Transfer]:
    cw, sw = mil1553.CommandWord, mil1553.StatusWord
    receive, transmit = cw.data_transfer(3, False, 1, 5), cw.data_transfer(4, True, 2, 5)
    data = (1, 0x8000, 0xFFFF, 42, 7)
    return [
        mil1553.Transfer(receive, data, statuses=(sw(3),)),
        mil1553.Transfer(transmit, data, statuses=(sw(4, service_request=True),)),
        mil1553.Transfer(transmit, (), statuses=(sw(4, busy=True),)),
        mil1553.Transfer(
            cw.data_transfer(3, False, 1, 5), data, tx_command=transmit, statuses=(sw(4), sw(3))
        ),
        mil1553.Transfer(cw.mode(3, 2), statuses=(sw(3),)),
        mil1553.Transfer(cw.mode(3, 16), (0x1234,), statuses=(sw(3),)),
        mil1553.Transfer(cw.mode(3, 17), (0x4321,), statuses=(sw(3),)),
        mil1553.Transfer(cw.data_transfer(31, False, 1, 2), (5, 6)),
        mil1553.Transfer(
            cw.data_transfer(31, False, 1, 5), data, tx_command=transmit, statuses=(sw(4),)
        ),
        mil1553.Transfer(cw.mode(31, 1)),
        mil1553.Transfer(cw.mode(31, 17), (9,)),
        mil1553.Transfer(transmit, (), statuses=(), no_response=True),
    ]


def _mil1553_targets() -> list[FuzzTarget]:
    transfers = _sample_transfers()
    segments = [mil1553.transfer_segments(t) for t in transfers]
    bc_words = [list(s[0].words) for s in segments]
    rt_words = [list(seg.words) for s in segments for seg in s[1:]]
    all_words = bc_words + rt_words
    wire = [w for words in all_words for w in words]

    def make_wire(rng: random.Random) -> int:
        if rng.random() < 0.1:
            return rng.randrange(-4, 1 << 21)
        return rng.choice(wire) ^ (1 << rng.randrange(33) if rng.random() < 0.9 else 0)

    def make_bits(rng: random.Random) -> int:
        return rng.randrange(0x10000) if rng.random() < 0.95 else rng.randrange(-8, 0x10008)

    bc_input, rt_input = _word_input(bc_words + rt_words, 20), _word_input(rt_words + bc_words, 20)

    def make_rt(rng: random.Random) -> tuple[list[int], int | None, int | None]:
        return (rt_input(rng), rng.choice((None, 0, 1, 2, 5, 32)), rng.choice((None, 3, 4, 31)))

    def make_transfer(rng: random.Random) -> tuple[list[tuple[str, list[int]]], bool]:
        segs = [(s.source, list(s.words)) for s in rng.choice(segments)]
        for _ in range(rng.randint(1, 3)):
            kind = rng.randrange(5)
            if kind == 0 and segs:
                i = rng.randrange(len(segs))
                segs[i] = (segs[i][0], _mutate_words(rng, segs[i][1], all_words, 20))
            elif kind == 1 and segs:
                del segs[rng.randrange(len(segs))]
            elif kind == 2:
                segs.append(rng.choice([(s.source, list(s.words)) for s in rng.choice(segments)]))
            elif kind == 3 and len(segs) > 1:
                i, j = rng.randrange(len(segs)), rng.randrange(len(segs))
                segs[i], segs[j] = segs[j], segs[i]
            elif segs:
                i = rng.randrange(len(segs))
                segs[i] = ('rt' if segs[i][0] == 'bc' else 'bc', segs[i][1])
        return segs, rng.random() < 0.3

    def decode_transfer(x: tuple[list[tuple[str, list[int]]], bool]) -> mil1553.Transfer:
        return mil1553.parse_transfer([mil1553.BusSegment(s, w) for s, w in x[0]], x[1])

    def transfer_valid(x: tuple[list[tuple[str, list[int]]], bool], t: mil1553.Transfer) -> bool:
        return [(s.source, list(s.words)) for s in mil1553.transfer_segments(t)] == x[0]

    def decode_bc(words: list[int]) -> mil1553.BcSegmentContent:
        return mil1553.decode_bc_segment(mil1553.BusSegment('bc', words))

    def bc_valid(words: list[int], c: mil1553.BcSegmentContent) -> bool:
        return list(mil1553.bc_segment(c.command, c.data, c.tx_command).words) == words

    def decode_rt(x: tuple[list[int], int | None, int | None]) -> mil1553.RtSegmentContent:
        return mil1553.decode_rt_segment(mil1553.BusSegment('rt', x[0]), x[1], x[2])

    def rt_valid(x: tuple[list[int], int | None, int | None], c: mil1553.RtSegmentContent) -> bool:
        return list(mil1553.rt_segment(c.status, c.data).words) == x[0]

    def wire_valid(raw: int, decoded: tuple[mil1553.SyncType, int]) -> bool:
        return mil1553.encode_wire_word(*decoded) == raw

    return [
        FuzzTarget(
            'mil1553.decode_wire_word',
            make_wire,
            mil1553.decode_wire_word,
            wire_valid,
            (LinkError,),
            'LinkError',
        ),
        FuzzTarget(
            'mil1553.CommandWord.from_bits',
            make_bits,
            mil1553.CommandWord.from_bits,
            lambda v, c: c.to_bits() == v,
            (LinkError,),
            'LinkError',
        ),
        FuzzTarget(
            'mil1553.StatusWord.from_bits',
            make_bits,
            mil1553.StatusWord.from_bits,
            lambda v, s: s.to_bits() == v,
            (LinkError,),
            'LinkError',
        ),
        FuzzTarget(
            'mil1553.decode_bc_segment', bc_input, decode_bc, bc_valid, (LinkError,), 'LinkError'
        ),
        FuzzTarget(
            'mil1553.decode_rt_segment', make_rt, decode_rt, rt_valid, (LinkError,), 'LinkError'
        ),
        FuzzTarget(
            'mil1553.parse_transfer',
            make_transfer,
            decode_transfer,
            transfer_valid,
            (LinkError,),
            'LinkError',
        ),
    ]


def _carrier_target() -> FuzzTarget:
    segments = [seg for t in _sample_transfers() for seg in mil1553.transfer_segments(t)]
    words = _word_input([list(s.words) for s in segments], 33)
    labels = ('bc', 'rt', 'BC', 'r', 'rtt', '', 'b\u0441', 'sim_ns=5')

    def make(rng: random.Random) -> tuple[str, list[int]]:
        return rng.choice(labels[:2] * 4 + labels), words(rng)

    return FuzzTarget(
        'carrier.segment_from_array',
        make,
        lambda x: carrier.segment_from_array(*x),
        lambda x, s: carrier.segment_to_array(s) == (x[0], list(x[1])),
        (LinkError,),
        'LinkError',
    )


def _joint_codec_targets() -> list[FuzzTarget]:
    angles = [list(joint_codec.encode_angle_rad(v)) for v in (0.0, -math.pi, 7.99, -8.0, 1e-9)]
    speeds = [list(joint_codec.encode_velocity_rad_s(v)) for v in (0.0, -0.03, 127.9, -128.0)]
    ints = [list(joint_codec.encode_int32(v)) for v in (0, -1, 2**31 - 1, -(2**31), 12345)]
    corpus = angles + speeds + ints
    cases = (
        ('decode_int32', joint_codec.decode_int32, joint_codec.encode_int32),
        ('decode_angle_rad', joint_codec.decode_angle_rad, joint_codec.encode_angle_rad),
        (
            'decode_velocity_rad_s',
            joint_codec.decode_velocity_rad_s,
            joint_codec.encode_velocity_rad_s,
        ),
    )
    return [
        FuzzTarget(
            f'joint_codec.{name}',
            _word_input(corpus),
            decode,
            lambda w, v, encode=encode: list(encode(v)) == list(w),
            (LinkError,),
            'LinkError',
        )
        for name, decode, encode in cases
    ]


SCENARIO_SEEDS: tuple[dict[str, Any], ...] = (
    ATTACK_SCENARIO,
    {
        'name': 'minimal',
        'q_initial_deg': [0, -180, -136.93, -74.31, 24.57, 0, 90],
        'q_target_deg': [0, -180, -139.92, 40.68, 20.57, 0, 90],
    },
    {
        'name': 'obstacles',
        'description': 'three shapes, a failure',
        'q_initial_deg': [0, -180, -136.93, -74.31, 24.57, 0, 90],
        'q_target_deg': [0, -180, -139.92, 40.68, 20.57, 0, 90],
        'time_limit_s': 120.0,
        'goal_tolerance_m': 0.01,
        'goal_joint_tolerance_deg': 0.5,
        'safety_threshold_m': 0.05,
        'obstacles': [
            {
                'shape': 'box',
                'size_m': [0.1, 0.2, 0.3],
                'position_m': [1, 0, 0.5],
                'rpy_deg': [0, 0, 45],
            },
            {
                'shape': 'capsule',
                'radius_m': 0.05,
                'length_m': 0.4,
                'position_m': [0.5, 0.5, 0.5],
                'velocity_m_s': [0.01, 0, 0],
            },
        ],
        'joint_failures': [{'joint': 4, 't_s': 10.0}],
    },
)
INTERESTING_VALUES: tuple[object, ...] = (
    None,
    True,
    False,
    0,
    1,
    -1,
    3,
    8,
    1.5,
    -0.0,
    1e308,
    -1e308,
    math.nan,
    math.inf,
    10**400,
    '',
    'x',
    '3',
    ' 4 ',
    '\u00b2',
    '\u0663',
    'sphere',
    [],
    {},
    [0.0] * 3,
    [0.0] * 7,
    [1, 2],
    {3: [0, 1]},
    {'3': 1.0},
    {'\u00b2': 1.0},
    [[1]],
    'robot',
)


def _mutate_tree(rng: random.Random, node: object, depth: int = 0) -> object:
    """A copy of `node` with one mutation somewhere below it (containers on the path copied)."""
    children = (
        list(node.items())
        if isinstance(node, dict)
        else (list(enumerate(node)) if isinstance(node, list) else [])
    )
    if not children or rng.random() < 0.25 + 0.1 * depth:
        kind = rng.randrange(4) if children else 0
        if kind == 0:
            return rng.choice(INTERESTING_VALUES)
        if kind == 1:  # drop an entry
            key = rng.choice(children)[0]
            return (
                {k: v for k, v in node.items() if k != key}
                if isinstance(node, dict)
                else [v for i, v in enumerate(node) if i != key]
            )
        if kind == 2:  # add or duplicate an entry
            if isinstance(node, dict):
                return {
                    **node,
                    rng.choice((*INTERESTING_VALUES[3:9], 'extra', 'name')): rng.choice(children)[
                        1
                    ],
                }
            return [*node, rng.choice(children)[1]]
        if isinstance(node, dict):  # re-key an entry
            key, value = rng.choice(children)
            rekeyed = {k: v for k, v in node.items() if k != key}
            rekeyed[str(key) if not isinstance(key, str) else rng.choice(('\u00b2', 3, '9'))] = (
                value
            )
            return rekeyed
        return list(reversed(node))
    key, value = rng.choice(children)
    mutated = _mutate_tree(rng, value, depth + 1)
    if isinstance(node, dict):
        return {**node, key: mutated}
    copy = list(node)
    copy[key] = mutated
    return copy


def _scenario_is_valid(scenario: Scenario) -> bool:
    """A scenario the format allows: finite everywhere, and resolve -> parse gives it back."""
    arrays = (scenario.q_initial_rad, scenario.q_target_rad, scenario.joint_limits_rad)
    return (
        all(np.isfinite(a).all() for a in arrays)
        and bool((scenario.joint_limits_rad[:, 0] <= scenario.joint_limits_rad[:, 1]).all())
        and parse_scenario(resolve_scenario(scenario)) == scenario
    )


SCENARIO_VALID = 'finite values, ordered limits, resolve -> parse giving it back'


def _scenario_targets() -> list[FuzzTarget]:
    resolved = [resolve_scenario(parse_scenario(s)) for s in SCENARIO_SEEDS]

    def make_mapping(rng: random.Random) -> object:
        tree: object = rng.choice(resolved)
        for _ in range(rng.randint(1, 3)):
            tree = _mutate_tree(rng, tree)
        return tree

    texts = [
        yaml.safe_dump(s, default_flow_style=flow, sort_keys=False)
        for s in SCENARIO_SEEDS[:2]
        for flow in (False, True)
    ]

    def make_text(rng: random.Random) -> str:
        text = rng.choice(texts)
        for _ in range(rng.randint(1, 3)):
            kind = rng.randrange(5)
            i, j = sorted((rng.randrange(len(text) + 1), rng.randrange(len(text) + 1)))
            if kind == 0:
                text = text[:i] + rng.choice(YAML_TOKENS) + text[i:]
            elif kind == 1:
                text = text[:i] + rng.choice(YAML_TOKENS) + text[j:]
            elif kind == 2:
                text = text[:i] + text[j:]
            elif kind == 3:
                text = text[:j] + text[i:j] + text[j:]
            else:
                text = text[:i] + chr(rng.randrange(32, 0x3000)) + text[i + 1 :]
        return text

    return [
        FuzzTarget(
            'scenario.parse_scenario (mappings)',
            make_mapping,
            parse_scenario,
            lambda _x, s: _scenario_is_valid(s),
            (ScenarioError,),
            'ScenarioError',
            valid_means=SCENARIO_VALID,
        ),
        FuzzTarget(
            'scenario.scenario_from_yaml (YAML text, as the notebook)',
            make_text,
            scenario_from_yaml,
            lambda _x, s: _scenario_is_valid(s),
            (ScenarioError,),
            'ScenarioError',
            share=YAML_TEXT_SHARE,
            valid_means=SCENARIO_VALID,
        ),
    ]


def _message_targets() -> list[FuzzTarget]:
    """The carrier messages and the raw CDR peeks of hrm_msgs_py.conversions (bytes from any DDS
    participant) and the recorder's canonical CDR: documented to return None (or the bytes
    unchanged) on what they cannot read, never to raise."""
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState
    from std_msgs.msg import MultiArrayDimension, UInt32MultiArray

    from hrm_msgs_py import conversions

    segments = [mil1553.transfer_segments(t) for t in _sample_transfers()]
    messages = [conversions.segments_to_msg(s, 1_250_000_000 * i) for i, s in enumerate(segments)]
    messages.append(conversions.segments_to_msg(segments[0]))
    state = JointState(name=['joint_1', 'joint_2'], position=[0.1, 0.2], velocity=[0.0, 1.0])
    state.header.stamp.sec, state.header.frame_id = 12, 'base'
    cdr = [serialize_message(m) for m in messages]
    cdr += [
        serialize_message(conversions.datagram_to_msg(d))
        for d in _sample_datagrams(_sample_payloads())
    ]
    cdr.append(serialize_message(state))
    cdr_input = _byte_input(cdr, 300)
    peeks = (
        conversions.segment_source_of_cdr,
        conversions.segment_stamp_of_cdr,
        conversions.datagram_stamp_of_cdr,
        conversions.header_stamp_of_cdr,
    )

    def peek_all(raw: bytes) -> tuple[object, ...]:
        return tuple(peek(raw) for peek in peeks)

    def peeks_valid(_raw: bytes, values: tuple[object, ...]) -> bool:
        source, *stamps = values
        return source in (None, 'bc', 'rt') and all(
            s is None or (isinstance(s, int) and s >= -(2**31) * 10**9) for s in stamps
        )

    types = (
        'std_msgs/msg/UInt32MultiArray',
        'std_msgs/msg/UInt8MultiArray',
        'sensor_msgs/msg/JointState',
    )

    def make_canonical(rng: random.Random) -> tuple[str, bytes]:
        return rng.choice(types), cdr_input(rng)

    def canonical_valid(x: tuple[str, bytes], out: bytes) -> bool:
        return len(out) == len(x[1]) and out[:4] == x[1][:4]

    labels = (
        'bc',
        'rt',
        'sim_ns=1250000000',
        'sim_ns=',
        'sim_ns=-5',
        'sim_ns=\u00b2',
        'sim_ns=\u0663',
        'sim_ns=12x',
        '',
        'rtt',
    )
    words = _word_input([list(s.words) for seg in segments for s in seg], 32)

    def make_message(rng: random.Random) -> UInt32MultiArray:
        data = [w & 0xFFFFFFFF for w in words(rng)]
        dims, left = [], len(data)
        for _ in range(rng.randrange(4)):
            size = rng.randrange(left + 1) if rng.random() < 0.9 else rng.randrange(50)
            dims.append(MultiArrayDimension(label=rng.choice(labels), size=size, stride=size))
            left = max(0, left - size)
        if rng.random() < 0.5:
            dims.append(MultiArrayDimension(label=rng.choice(labels)))
        msg = UInt32MultiArray()
        msg.layout.dim, msg.data = dims, data
        return msg

    def decode_message(msg: UInt32MultiArray) -> tuple[list[mil1553.BusSegment], int | None]:
        stamp = conversions.segment_stamp_ns(msg)
        return conversions.segments_from_msg(msg), stamp

    def message_valid(
        msg: UInt32MultiArray, out: tuple[list[mil1553.BusSegment], int | None]
    ) -> bool:
        segs, stamp = out
        dims = [
            d for d in msg.layout.dim if not d.label.startswith(conversions.STAMP_LABEL_PREFIX)
        ]
        again = conversions.segments_to_msg(segs)
        return (
            [(d.label, d.size) for d in again.layout.dim] == [(d.label, d.size) for d in dims]
            and list(again.data) == list(msg.data)
            and (stamp is None or (isinstance(stamp, int) and stamp >= 0))
        )

    return [
        FuzzTarget(
            'conversions.segments_from_msg + segment_stamp_ns',
            make_message,
            decode_message,
            message_valid,
            (LinkError,),
            'LinkError',
            valid_means='labels, sizes and data re-encoded, a stamp int >= 0',
        ),
        FuzzTarget(
            'conversions CDR peeks (source, 3 stamps)',
            cdr_input,
            peek_all,
            peeks_valid,
            (),
            'none: None when unreadable',
            valid_means="None, 'bc'/'rt' and int stamps only",
        ),
        FuzzTarget(
            'cdr_canonical.canonical_cdr',
            make_canonical,
            lambda x: canonical_cdr(*x),
            canonical_valid,
            (),
            'none: bytes unchanged when unreadable',
            valid_means='the length and encapsulation header kept',
        ),
    ]


def fuzz_targets() -> list[FuzzTarget]:
    """Every decoder of the project's link, bus, message and scenario data."""
    payloads = _sample_payloads()
    datagrams = _sample_datagrams(payloads)
    make_datagram = _datagram_input(datagrams)
    return [
        FuzzTarget(
            'udp_link.decode_datagram (with the key)',
            make_datagram,
            lambda d: decode_datagram(d, key=OPERATOR_KEY),
            _datagram_is_valid(True),
            (LinkError,),
            'LinkError',
        ),
        FuzzTarget(
            'udp_link.decode_datagram (no key)',
            make_datagram,
            decode_datagram,
            _datagram_is_valid(True),
            (LinkError,),
            'LinkError',
        ),
        FuzzTarget(
            'udp_link.decode_datagram (verify_tag=False)',
            make_datagram,
            lambda d: decode_datagram(d, verify_tag=False),
            _datagram_is_valid(False),
            (LinkError,),
            'LinkError',
        ),
        *_payload_targets(payloads),
        *_bus_targets(),
        *_mil1553_targets(),
        _carrier_target(),
        *_joint_codec_targets(),
        *_scenario_targets(),
        *_message_targets(),
    ]


def fuzz_row(result: FuzzResult, target: FuzzTarget) -> FaultRow:
    """The campaign row of one fuzz run."""
    top = ', '.join(f'{name} {count}' for name, count in result.documented_errors.most_common(3))
    more = len(result.documented_errors) - 3
    top += f' (+{more} more kinds)' if more > 0 else ''
    documented = sum(result.documented_errors.values())
    crashes = sum(result.crashes.values())
    crash_kinds = ', '.join(f'{n} {c}' for n, c in result.crashes.items())
    notes = []
    if result.crashes:
        notes.append(f'{crashes} crashes ({crash_kinds}); first: {result.first_crash}')
    if result.accepted_invalid:
        notes.append(
            f'{result.accepted_invalid} invalid inputs accepted; first: {result.first_invalid}'
        )
    return FaultRow(
        fault=f'fuzz {result.target}',
        injected=(
            f'{result.inputs} random + mutated inputs, {result.elapsed_s:.1f} s '
            f'({result.inputs_per_s:,.0f} inputs/s)'
        ),
        detection_frames='n/a',
        diagnostics=top or 'no errors',
        reaction=(
            f'{documented} documented errors ({target.documented_name}), {crashes} '
            'crashes' + (f' ({crash_kinds})' if crashes else '')
        ),
        outcome=(
            f'{result.accepted_valid} decoded, each with {target.valid_means}; '
            f'{result.accepted_invalid} invalid accepted'
        ),
        data_lost='n/a',
        holds=result.holds,
        note='; '.join(notes),
    )


def fuzz_rows(fuzz_examples: int, seed: int = SEED) -> list[FaultRow]:
    """One row per decoder, `fuzz_examples` inputs each (the YAML text: a share of them)."""
    rows = []
    for target in fuzz_targets():
        result = run_fuzz(target, max(1, fuzz_examples // target.share), seed)
        rows.append(fuzz_row(result, target))
    return rows


# ---- the key file ---------------------------------------------------------------------------

KEY_FILE_MODES = (0o600, 0o400, 0o640, 0o644, 0o604, 0o660, 0o602, 0o620)


@dataclass(frozen=True)
class KeyFileCase:
    """One key file load_key was given: what it was, whether it must load, what happened."""

    name: str
    must_load: bool
    loaded: bool
    reason: str


def measure_key_files() -> list[KeyFileCase]:
    """load_key on files of each mode, a directory, symlinks, a short and a non-hex key."""
    cases = []
    key_hex = OPERATOR_KEY.hex()
    with tempfile.TemporaryDirectory(prefix='hrm_keyfile_') as tmp:
        root = Path(tmp)

        def attempt(name: str, path: Path, must_load: bool) -> None:
            try:
                loaded, reason = load_key(path) == OPERATOR_KEY, 'loaded'
            except KeyFileError as error:
                loaded, reason = False, error.reason
            cases.append(KeyFileCase(name, must_load, loaded, reason))

        for mode in KEY_FILE_MODES:
            path = root / f'mode_{mode:o}.key'
            path.write_text(key_hex + '\n')
            path.chmod(mode)
            attempt(f'mode {mode:o}', path, not mode & 0o077)
        folder = root / 'a_directory'
        folder.mkdir(mode=0o700)
        attempt('directory', folder, False)
        for mode in (0o600, 0o644):
            link = root / f'link_to_{mode:o}.key'
            link.symlink_to(root / f'mode_{mode:o}.key')
            attempt(f'symlink to mode {mode:o}', link, mode == 0o600)
        attempt('missing file', root / 'missing.key', False)
        for name, text in (('8-byte key', OPERATOR_KEY[:8].hex()), ('not hex', 'zz' * 32)):
            path = root / f'{name}.key'
            path.write_text(text)
            path.chmod(0o600)
            attempt(name, path, False)
    return cases


def key_file_row(cases: Sequence[KeyFileCase]) -> FaultRow:
    """The campaign row of the key file cases."""
    wrong = [c for c in cases if c.loaded != c.must_load]
    loaded = [c.name for c in cases if c.loaded]
    refused = [c.name for c in cases if not c.loaded]
    example = next((c.reason for c in cases if 'group/others' in c.reason), '')
    return FaultRow(
        fault='operator key file: group/world access, not a file, bad content',
        injected=f'{len(cases)} files to udp_link.load_key (as root, in a temp dir)',
        detection_frames='n/a (at node start)',
        diagnostics=f'KeyFileError naming the fix, e.g. "{example.rsplit(" ", 1)[0]} <file>"',
        reaction=(
            f"loaded: {', '.join(loaded)} (a symlink: its target's mode is checked); "
            f'refused: {", ".join(refused)}'
        ),
        outcome=f'{len(cases) - len(wrong)} of {len(cases)} as required',
        data_lost='n/a',
        holds=not wrong,
        note='; '.join(f'{c.name}: {"loaded" if c.loaded else "refused"}' for c in wrong),
    )


# ---- the nodes: log lines and listening sockets ---------------------------------------------

PRIVATE_DOMAIN_IDS = range(170, 233)
NODES = ('ground_inspection', 'notebook_planner')
NODE_READY_TIMEOUT_S = 90.0
LOG_WAIT_S = 20.0
PROBE_SETTLE_S = 0.5


@contextlib.contextmanager
def _private_domain() -> Iterator[int]:
    """A ROS_DOMAIN_ID in 170..232 no other holder on this machine has (the same lock files as
    hrm_bringup.domains, another range)."""
    for domain_id in PRIVATE_DOMAIN_IDS:
        with open(f'/tmp/hrm_ros_domain_{domain_id}.lock', 'w') as lock:
            try:
                fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                continue
            yield domain_id
            return
    raise RuntimeError(
        f'every ROS_DOMAIN_ID in {PRIVATE_DOMAIN_IDS.start}..{PRIVATE_DOMAIN_IDS.stop - 1} is held'
    )


@dataclass(frozen=True)
class Socket:
    """One socket of `ss -lntup`: protocol, local address and port, owning node, and for UDP
    whether the node reads what arrives on it (False: a send-only socket)."""

    protocol: str
    address: str
    port: int
    node: str
    receives: bool = True

    @property
    def loopback(self) -> bool:
        return self.address in ('127.0.0.1', '::1') or self.address.startswith('127.')


@dataclass(frozen=True)
class NodeMeasurement:
    """What the two nodes logged and which sockets they listened on."""

    domain_id: int
    log_lines: int
    key_hits: tuple[str, ...]  # log lines holding the key in any encoding
    handled: tuple[str, ...]  # probe reactions found in the logs (proof the logs were read)
    sockets: tuple[Socket, ...]
    node_pids: dict[str, tuple[int, ...]]
    dds_settings: str

    @property
    def tcp(self) -> tuple[Socket, ...]:
        return tuple(s for s in self.sockets if s.protocol == 'tcp')

    @property
    def udp(self) -> tuple[Socket, ...]:
        return tuple(s for s in self.sockets if s.protocol == 'udp')


def _group_pids(leader: int) -> tuple[int, ...]:
    """Every process of the process group `leader` leads (ros2 run, the node, its workers)."""
    return tuple(sorted(proc.pid for proc in process_table() if proc.pgrp == leader))


def _ss_sockets(pids_by_node: dict[str, tuple[int, ...]]) -> dict[Socket, int]:
    """TCP listening and UDP sockets of the given processes, from `ss -lntupH`, with their
    receive queue [bytes]."""
    done = subprocess.run(
        ['ss', '-lntupH'], capture_output=True, text=True, check=True, timeout=30
    )
    owner = {pid: node for node, pids in pids_by_node.items() for pid in pids}
    found = {}
    for line in done.stdout.splitlines():
        parts = line.split()
        if len(parts) < 6:
            continue
        nodes = {owner[p] for p in map(int, _pid_fields(line)) if p in owner}
        address, _, port = parts[4].rpartition(':')
        address = address.strip('[]').split('%')[0]
        for node in nodes:
            found[Socket(parts[0], address, int(port), node)] = int(parts[2])
    return found


def _listening_sockets(pids_by_node: dict[str, tuple[int, ...]]) -> list[Socket]:
    """The sockets of the given processes; each UDP one gets a 64-byte datagram of zeros (not
    RTPS: DDS drops it), and one whose receive queue grows is one nobody reads."""
    before = _ss_sockets(pids_by_node)
    with contextlib.closing(socket.socket(socket.AF_INET, socket.SOCK_DGRAM)) as sender:
        for s in before:
            if s.protocol == 'udp' and ':' not in s.address:
                target = '127.0.0.1' if s.address == '0.0.0.0' else s.address
                sender.sendto(bytes(64), (target, s.port))
    time.sleep(PROBE_SETTLE_S)
    after = _ss_sockets(pids_by_node)
    found = {
        dataclasses.replace(s, receives=s.protocol == 'tcp' or after.get(s, 0) <= queued)
        for s, queued in before.items()
    }
    return sorted(found, key=lambda s: (s.node, s.protocol, s.address, s.port))


def _pid_fields(line: str) -> list[str]:
    return [chunk.split(',')[0] for chunk in line.split('pid=')[1:]]


def _key_encodings(key: bytes) -> tuple[str, ...]:
    return (
        key.hex(),
        key.hex().upper(),
        base64.b64encode(key).decode(),
        repr(key)[2:-1],
        key.hex()[:32],
        key.hex()[32:],
    )


def _probe_datagrams() -> tuple[list[bytes], list[bytes]]:
    """What the probe sends: to the notebook a forged START, a START for an unknown task, a
    malformed scenario, a corrupted datagram and an ESTOP (forwarded to the relay); to the
    relay a forged ESTOP."""
    console = DatagramWriter(key=OPERATOR_KEY, sender_id=CONSOLE_SENDER_ID)
    rng = random.Random(SEED)
    forged = _forged(rng, udp.Start(TASK_ID), CONSOLE_SENDER_ID, 10_000, 0)
    corrupted = bytearray(console.encode(udp.Stop(TASK_ID), 0))
    corrupted[9] ^= 0x10
    to_notebook = [
        forged,
        console.encode(udp.Start(OTHER_TASK_ID), 0),
        *(console.encode(c, 0) for c in split_task_text(3, 'name: [unclosed\n')),
        bytes(corrupted),
        console.encode(udp.EStop(), 0),
    ]
    to_relay = [_forged(rng, udp.EStop(), NOTEBOOK_SENDER_ID, 20_000, 0)]
    return to_notebook, to_relay


PROBE_REACTIONS = (
    'HMAC tag does not match',
    'unknown task id',
    'malformed scenario',
    'dropped a bad operator datagram',
    'E-STOP by the operator',
)


def _publish_probe(
    domain_id: int, to_notebook: Sequence[bytes], to_relay: Sequence[bytes], timeout_s: float
) -> None:
    """Publish the probe datagrams from an in-process node once both nodes subscribe."""
    import rclpy
    from rclpy.context import Context
    from std_msgs.msg import UInt8MultiArray

    from hrm_msgs_py.conversions import datagram_to_msg, topic_qos
    from hrm_msgs_py.topics import UDP_CONSOLE_TO_NOTEBOOK, UDP_NOTEBOOK_TO_INSPECTION

    context = Context()
    rclpy.init(context=context, domain_id=domain_id)
    try:
        node = rclpy.create_node('faults_security_probe', context=context)
        publishers = [
            (node.create_publisher(UInt8MultiArray, topic, topic_qos(topic)), data)
            for topic, data in (
                (UDP_CONSOLE_TO_NOTEBOOK, to_notebook),
                (UDP_NOTEBOOK_TO_INSPECTION, to_relay),
            )
        ]
        deadline = time.monotonic() + timeout_s
        while any(p.get_subscription_count() == 0 for p, _ in publishers):
            if time.monotonic() > deadline:
                raise RuntimeError(
                    f'the nodes did not subscribe to the probe within {timeout_s:g} s'
                )
            time.sleep(0.1)
        time.sleep(0.5)  # let both ends finish matching the reliable endpoints
        for publisher, datagrams in publishers:
            for data in datagrams:
                publisher.publish(datagram_to_msg(data))
        time.sleep(1.0)  # reliable delivery before the publisher goes away
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)


def _read_logs(log_dir: Path, ros_log_dir: Path) -> list[str]:
    lines = []
    for path in sorted([*log_dir.glob('*.log'), *ros_log_dir.rglob('*')]):
        if path.is_file():
            lines += path.read_text(errors='replace').splitlines()
    return lines


def _node_specs(key_file: Path) -> list[ChildSpec]:
    """The two nodes as the bring-up starts them (free-running: no sim clock), with the key
    file and debug logging."""
    from ament_index_python.packages import get_package_share_directory

    specs = graph_children(
        GraphOptions(lockstep=False, monitor=False),
        lambda package: Path(get_package_share_directory(package)),
    )
    extra = ('-p', f'key_file:={key_file}', '--log-level', 'debug')
    return [ChildSpec(s.name, (*s.argv, *extra)) for s in specs if s.name in NODES]


def measure_nodes(ready_timeout_s: float = NODE_READY_TIMEOUT_S) -> NodeMeasurement:
    """Start the notebook and the ground inspection with a temp key file on a private domain,
    send the probe, read every log line and `ss` for their sockets, stop them."""
    with (
        _private_domain() as domain_id,
        tempfile.TemporaryDirectory(prefix='hrm_faults_security_') as tmp,
    ):
        root = Path(tmp)
        key_file = root / 'operator.key'
        key_file.write_text(OPERATOR_KEY.hex() + '\n')
        key_file.chmod(0o600)
        ros_log_dir = root / 'ros_log'
        env = {
            **os.environ,
            'ROS_DOMAIN_ID': str(domain_id),
            'ROS_LOG_DIR': str(ros_log_dir),
            **localhost_dds_environment(profile_file(LOCALHOST_PROFILE)),
            'HRM_KEY_FILE': str(key_file),
            'PYTHONUNBUFFERED': '1',
        }
        dds = ', '.join(
            f'{k}={env[k]}'
            for k in sorted(env)
            if k.startswith(
                ('FASTDDS_', 'FASTRTPS_', 'RMW_', 'ROS_AUTOMATIC', 'ROS_STATIC', 'ROS_LOCALHOST')
            )
        )
        to_notebook, to_relay = _probe_datagrams()
        with ProcessGroup(env=env, log_dir=root / 'logs') as group:
            group.start_all(_node_specs(key_file))
            _publish_probe(domain_id, to_notebook, to_relay, ready_timeout_s)
            deadline = time.monotonic() + LOG_WAIT_S
            while time.monotonic() < deadline:
                text = '\n'.join(_read_logs(root / 'logs', ros_log_dir))
                if all(reaction in text for reaction in PROBE_REACTIONS):
                    break
                time.sleep(0.2)
            pids = {name: _group_pids(pid) for name, pid in group.pids.items()}
            sockets = _listening_sockets(pids)
            exited = group.poll()
            if exited is not None:
                raise RuntimeError(f'{exited.describe()} during the measurement')
        lines = _read_logs(root / 'logs', ros_log_dir)
        encodings = _key_encodings(OPERATOR_KEY)
        hits = tuple(line for line in lines if any(e in line for e in encodings))
        text = '\n'.join(lines)
        handled = tuple(r for r in PROBE_REACTIONS if r in text)
        return NodeMeasurement(
            domain_id, len(lines), hits, handled, tuple(sockets), pids, dds or 'none set'
        )


def node_rows(m: NodeMeasurement) -> list[FaultRow]:
    """The log row, the TCP row and the UDP row of the node measurement."""
    probed = len(m.handled) == len(PROBE_REACTIONS)
    log_row = FaultRow(
        fault='operator key in a log line (hex, HEX, base64, bytes, either half)',
        injected=(
            f'{" + ".join(NODES)} via ros2 run, --log-level debug, temp key file; probe: '
            'forged START, unknown task, malformed scenario, corrupted datagram, ESTOP'
        ),
        detection_frames='n/a',
        diagnostics=f'{m.log_lines} log lines (stdout, stderr, ROS_LOG_DIR files)',
        reaction=f'probe handled: {", ".join(m.handled) or "nothing found in the logs"}',
        outcome=f'{len(m.key_hits)} lines with the key',
        data_lost='n/a',
        holds=not m.key_hits and probed,
        note=(
            '; '.join(m.key_hits[:2])
            if m.key_hits
            else ''
            if probed
            else 'the logs do not show every probe reaction'
        ),
    )

    def listed(sockets: Sequence[Socket]) -> str:
        return ', '.join(f'{s.node} {s.address}:{s.port}' for s in sockets) or 'none'

    open_tcp = [s for s in m.tcp if not s.loopback]
    tcp_row = FaultRow(
        fault='TCP listening sockets of the notebook and the ground inspection',
        injected=f'ss -lntup over their {sum(map(len, m.node_pids.values()))} processes, '
        f'ROS_DOMAIN_ID {m.domain_id}',
        detection_frames='n/a',
        diagnostics=f'DDS settings: {m.dds_settings}',
        reaction=f'TCP listening: {listed(m.tcp)}',
        outcome=f'{len(m.tcp) - len(open_tcp)} of {len(m.tcp)} bound to loopback',
        data_lost='n/a',
        holds=not open_tcp,
        note=f'bound beyond loopback: {listed(open_tcp)}' if open_tcp else '',
    )
    receiving = [s for s in m.udp if s.receives]
    open_udp = [s for s in receiving if not s.loopback]
    udp_row = FaultRow(
        fault='UDP sockets (DDS) of the notebook and the ground inspection',
        injected=(
            f'ss -lntup over their processes, ROS_DOMAIN_ID {m.domain_id}; one '
            '64-byte non-RTPS datagram to each (a queue that grows: nobody reads it)'
        ),
        detection_frames='n/a',
        diagnostics=f'DDS settings: {m.dds_settings}',
        reaction=(
            f'receiving: {listed(receiving)}; send-only: '
            f'{listed([s for s in m.udp if not s.receives])}'
        ),
        outcome=f'{len(receiving) - len(open_udp)} of {len(receiving)} receiving sockets bound '
        'to loopback',
        data_lost='n/a',
        holds=not open_udp,
        note=(
            f'{len(open_udp)} receiving sockets bound to 0.0.0.0: RTPS from any host that '
            'reaches this one is read (a discovery range limits whom a participant announces '
            "itself to, not where it listens); env.sh's profile fastdds_localhost.xml (UDPv4 "
            'whitelisted to 127.0.0.1) binds them to loopback'
            if open_udp
            else ''
        ),
    )
    return [log_row, tcp_row, udp_row]


# ---- the whole section ----------------------------------------------------------------------


def security_rows(fuzz_examples: int, attacks_per_type: int = 200) -> list[FaultRow]:
    """Every security row of the campaign: the operator link attacks, the decoder fuzzing, the
    key file, the log lines and the listening sockets."""
    rows = [attack_row(m) for m in measure_operator_attacks(attacks_per_type)]
    rows += fuzz_rows(fuzz_examples)
    rows.append(key_file_row(measure_key_files()))
    rows += node_rows(measure_nodes())
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--fuzz-examples', type=int, default=100_000)
    parser.add_argument('--attacks', type=int, default=200, help='datagrams per command type')
    args = parser.parse_args()
    started = time.perf_counter()
    rows = security_rows(args.fuzz_examples, args.attacks)
    print(fault_table(rows))
    print(
        f'\n{sum(r.holds for r in rows)} of {len(rows)} rows hold; '
        f'{time.perf_counter() - started:.1f} s wall'
    )


if __name__ == '__main__':
    main()
