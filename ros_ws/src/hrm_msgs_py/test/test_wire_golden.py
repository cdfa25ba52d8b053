"""Golden wire test: the bytes and words of representative messages of every type, and the
errors of bad ones, recorded as literals with the protocol code of before the field tables
(issue 13). Encoding, decoding and error messages must stay exactly these."""

# ruff: noqa: E501 (recorded literals, one per line)

import math
import struct
import zlib

import pytest

from hrm_msgs_py.protocol import buses, ground_bus, joint_bus, states, udp
from hrm_msgs_py.udp_link import decode_datagram, encode_datagram


def _encode_words(message):
    return message.to_words()


PROTOCOL = {**vars(states), **vars(buses), **vars(joint_bus), **vars(ground_bus), **vars(udp)}


def _decode_words(name, words):
    return PROTOCOL[name].from_words(words)


Q = (0.0, -math.pi, -2.39, 1.3, 0.43, 7.99, -8.0)
QD = (0.0, 0.001, -0.02, 127.9, -128.0, 1e-7, -0.0)
F = states.JointFault
BUS_MESSAGES = [
    joint_bus.JointCommand(states.JointMode.TRACK, -2.39, 0.01),
    joint_bus.JointCommand(states.JointMode.HOLD, 7.99, -128.0),
    joint_bus.JointTelemetry(1.3, -0.02, F.ENCODER | F.OFFLINE, 517),
    joint_bus.JointTelemetry(-8.0, 0.0, F(0x8000), 0xFFFF),
    ground_bus.GroundJointCommands(65535, Q, QD, 0b1010101),
    ground_bus.GroundJointCommands(0, (0.1,) * 7, (0.0,) * 7),
    ground_bus.RigCommandMessage(states.RigCommand.ESTOP, 9),
    ground_bus.RigCommandMessage(states.RigCommand.RUN, 0xFFFF),
    ground_bus.GroundJointState(4, 65000, Q, QD),
    ground_bus.GroundHealth(
        states.RigState.FAULT,
        (F.NONE,) * 5 + (F.TRACKING_ERROR, F.OFFLINE | F.WATCHDOG_HOLD),
        0x3F,
        ground_bus.BusHealth(120, 1, 2, 3),
        ground_bus.BusHealth(),
    ),
    ground_bus.GroundHealth(
        states.RigState.RUN,
        (F.NONE,) * 7,
        0x7F,
        ground_bus.BusHealth(0xFFFF, 0, 0xFFFF, 7),
        ground_bus.BusHealth(1, 2, 3, 4),
    ),
]
UDP_MESSAGES = [
    udp.TaskChunk(0x01020304, 0, 3, b'name: paper_fig4\nq_initial_deg: [0, -180]\n'),
    udp.TaskChunk(0xFFFFFFFF, 65534, 65535, bytes(range(40))),
    udp.TaskChunk(1, 0, 1, b''),
    udp.Start(0x01020304),
    udp.Pause(0),
    udp.Resume(0xFFFFFFFF),
    udp.Stop(7),
    udp.Heartbeat(0x01020304),
    udp.EStop(),
    udp.ObstacleUpdate(3, 2, (0.5, -1.0, 2.0), (0.0, 0.01, -0.02)),
    udp.Ack(12, 2),
    udp.Ack(0xFFFFFFFF, 255),
    udp.Nak(13, 6, 'refused: HMAC tag does not match'),
    udp.Nak(0, 0, ''),
    udp.Nak(1, 9, 'joint 4 failed: \u00fc'),
    udp.JointCommandSet(12.5, Q, QD),
    udp.JointCommandSet(0.0, (0.1,) * 7, (-0.1,) * 7, 0b1000001),
    udp.JointTelemetrySet(
        12.45,
        Q,
        QD,
        (F.NONE, F.ENCODER, F(0x8000), F.NONE, F.NONE, F.OFFLINE, F.NONE),
        states.RigState.RUN,
    ),
    udp.Status(3, states.TaskState.RUNNING, 0.25, 0.31, 0.002, 'joint 4 failed: \u00fc'),
    udp.Status(0, states.TaskState.IDLE, 0.0, 1000.0, 0.0, ''),
    udp.Status(9, states.TaskState.ESTOPPED, 1.0, -0.5, 1e3),
]

# fmt: off
BUS_GOLDEN = [
    ('JointCommand', [1, 55746, 36700, 2, 36700], 'JointCommand(mode=<JointMode.TRACK: 1>, position_rad=-2.3900000005960464, velocity_rad_s=0.009999990463256836)'),
    ('JointCommand', [0, 32727, 2621, 32768, 0], 'JointCommand(mode=<JointMode.HOLD: 0>, position_rad=7.989999998360872, velocity_rad_s=-128.0)'),
    ('JointTelemetry', [5324, 52429, 65530, 57672, 72, 517], 'JointTelemetry(position_rad=1.300000000745058, velocity_rad_s=-0.019999980926513672, faults=<JointFault.ENCODER|OFFLINE: 72>, sample_time_ticks=517)'),
    ('JointTelemetry', [32768, 0, 0, 0, 32768, 65535], 'JointTelemetry(position_rad=-8.0, velocity_rad_s=0.0, faults=<JointFault: 32768>, sample_time_ticks=65535)'),
    ('GroundJointCommands', [65535, 0, 0, 52668, 2391, 55746, 36700, 5324, 52429, 1761, 18350, 32727, 2621, 32768, 0, 0, 0, 0, 16777, 65530, 57672, 32742, 26214, 32768, 0, 0, 2, 0, 0, 85], 'GroundJointCommands(sequence=65535, positions_rad=(0.0, -3.1415926553308964, -2.3900000005960464, 1.300000000745058, 0.4299999997019768, 7.989999998360872, -8.0), velocities_rad_s=(0.0, 0.0009999871253967285, -0.019999980926513672, 127.89999997615814, -128.0, 1.1920928955078125e-07, 0.0), isolated_mask=85)'),
    ('GroundJointCommands', [0, 409, 39322, 409, 39322, 409, 39322, 409, 39322, 409, 39322, 409, 39322, 409, 39322, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0], 'GroundJointCommands(sequence=0, positions_rad=(0.10000000149011612, 0.10000000149011612, 0.10000000149011612, 0.10000000149011612, 0.10000000149011612, 0.10000000149011612, 0.10000000149011612), velocities_rad_s=(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0), isolated_mask=0)'),
    ('RigCommandMessage', [2, 9], 'RigCommandMessage(command=<RigCommand.ESTOP: 2>, sequence=9)'),
    ('RigCommandMessage', [1, 65535], 'RigCommandMessage(command=<RigCommand.RUN: 1>, sequence=65535)'),
    ('GroundJointState', [4, 65000, 0, 0, 52668, 2391, 55746, 36700, 5324, 52429, 1761, 18350, 32727, 2621, 32768, 0, 0, 0, 0, 16777, 65530, 57672, 32742, 26214, 32768, 0, 0, 2, 0, 0], 'GroundJointState(frame_counter=4, applied_sequence=65000, positions_rad=(0.0, -3.1415926553308964, -2.3900000005960464, 1.300000000745058, 0.4299999997019768, 7.989999998360872, -8.0), velocities_rad_s=(0.0, 0.0009999871253967285, -0.019999980926513672, 127.89999997615814, -128.0, 1.1920928955078125e-07, 0.0))'),
    ('GroundHealth', [4, 0, 0, 0, 0, 0, 4, 80, 63, 120, 1, 2, 3, 0, 0, 0, 0], 'GroundHealth(rig_state=<RigState.FAULT: 4>, joint_faults=(<JointFault.NONE: 0>, <JointFault.NONE: 0>, <JointFault.NONE: 0>, <JointFault.NONE: 0>, <JointFault.NONE: 0>, <JointFault.TRACKING_ERROR: 4>, <JointFault.WATCHDOG_HOLD|OFFLINE: 80>), joints_online_mask=63, bus_a=BusHealth(transfers=120, no_responses=1, message_errors=2, retries=3), bus_b=BusHealth(transfers=0, no_responses=0, message_errors=0, retries=0))'),
    ('GroundHealth', [1, 0, 0, 0, 0, 0, 0, 0, 127, 65535, 0, 65535, 7, 1, 2, 3, 4], 'GroundHealth(rig_state=<RigState.RUN: 1>, joint_faults=(<JointFault.NONE: 0>, <JointFault.NONE: 0>, <JointFault.NONE: 0>, <JointFault.NONE: 0>, <JointFault.NONE: 0>, <JointFault.NONE: 0>, <JointFault.NONE: 0>), joints_online_mask=127, bus_a=BusHealth(transfers=65535, no_responses=0, message_errors=65535, retries=7), bus_b=BusHealth(transfers=1, no_responses=2, message_errors=3, retries=4))'),
]
# fmt: on
# fmt: off
UDP_GOLDEN = [
    (1, '04030201000003006e616d653a2070617065725f666967340a715f696e697469616c5f6465673a205b302c202d3138305d0a', "TaskChunk(task_id=16909060, index=0, count=3, data=b'name: paper_fig4\\nq_initial_deg: [0, -180]\\n')"),
    (1, 'fffffffffeffffff000102030405060708090a0b0c0d0e0f101112131415161718191a1b1c1d1e1f2021222324252627', 'TaskChunk(task_id=4294967295, index=65534, count=65535, data=b\'\\x00\\x01\\x02\\x03\\x04\\x05\\x06\\x07\\x08\\t\\n\\x0b\\x0c\\r\\x0e\\x0f\\x10\\x11\\x12\\x13\\x14\\x15\\x16\\x17\\x18\\x19\\x1a\\x1b\\x1c\\x1d\\x1e\\x1f !"#$%&\\\'\')'),
    (1, '0100000000000100', "TaskChunk(task_id=1, index=0, count=1, data=b'')"),
    (2, '04030201', 'Start(task_id=16909060)'),
    (3, '00000000', 'Pause(task_id=0)'),
    (4, 'ffffffff', 'Resume(task_id=4294967295)'),
    (5, '07000000', 'Stop(task_id=7)'),
    (13, '04030201', 'Heartbeat(task_id=16909060)'),
    (6, '', 'EStop()'),
    (7, '030000000200000000000000e03f000000000000f0bf000000000000004000000000000000007b14ae47e17a843f7b14ae47e17a94bf', 'ObstacleUpdate(task_id=3, index=2, position_m=(0.5, -1.0, 2.0), velocity_m_s=(0.0, 0.01, -0.02))'),
    (8, '0c00000002', 'Ack(sequence=12, acked_type=2)'),
    (8, 'ffffffffff', 'Ack(sequence=4294967295, acked_type=255)'),
    (9, '0d000000062000726566757365643a20484d41432074616720646f6573206e6f74206d61746368', "Nak(sequence=13, refused_type=6, reason='refused: HMAC tag does not match')"),
    (9, '00000000000000', "Nak(sequence=0, refused_type=0, reason='')"),
    (9, '010000000912006a6f696e742034206661696c65643a20c3bc', "Nak(sequence=1, refused_type=9, reason='joint 4 failed: ü')"),
    (10, '00000000000029400000000000000000182d4454fb2109c01f85eb51b81e03c0cdccccccccccf43f85eb51b81e85db3ff6285c8fc2f51f4000000000000020c00000000000000000fca9f1d24d62503f7b14ae47e17a94bf9a99999999f95f4000000000000060c048afbc9af2d77a3e000000000000008000', 'JointCommandSet(sim_time_s=12.5, positions_rad=(0.0, -3.141592653589793, -2.39, 1.3, 0.43, 7.99, -8.0), velocities_rad_s=(0.0, 0.001, -0.02, 127.9, -128.0, 1e-07, -0.0), isolated_mask=0)'),
    (10, '00000000000000009a9999999999b93f9a9999999999b93f9a9999999999b93f9a9999999999b93f9a9999999999b93f9a9999999999b93f9a9999999999b93f9a9999999999b9bf9a9999999999b9bf9a9999999999b9bf9a9999999999b9bf9a9999999999b9bf9a9999999999b9bf9a9999999999b9bf41', 'JointCommandSet(sim_time_s=0.0, positions_rad=(0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1), velocities_rad_s=(-0.1, -0.1, -0.1, -0.1, -0.1, -0.1, -0.1), isolated_mask=65)'),
    (11, '6666666666e628400000000000000000182d4454fb2109c01f85eb51b81e03c0cdccccccccccf43f85eb51b81e85db3ff6285c8fc2f51f4000000000000020c00000000000000000fca9f1d24d62503f7b14ae47e17a94bf9a99999999f95f4000000000000060c048afbc9af2d77a3e0000000000000080000008000080000000004000000001', 'JointTelemetrySet(sim_time_s=12.45, positions_rad=(0.0, -3.141592653589793, -2.39, 1.3, 0.43, 7.99, -8.0), velocities_rad_s=(0.0, 0.001, -0.02, 127.9, -128.0, 1e-07, -0.0), joint_faults=(<JointFault.NONE: 0>, <JointFault.ENCODER: 8>, <JointFault: 32768>, <JointFault.NONE: 0>, <JointFault.NONE: 0>, <JointFault.OFFLINE: 64>, <JointFault.NONE: 0>), rig_state=<RigState.RUN: 1>)'),
    (12, '0300000003000000000000d03fd7a3703d0ad7d33ffca9f1d24d62603f12006a6f696e742034206661696c65643a20c3bc', "Status(task_id=3, state=<TaskState.RUNNING: 3>, progress=0.25, min_clearance_m=0.31, end_error_m=0.002, fault='joint 4 failed: ü')"),
    (12, '000000000000000000000000000000000000408f4000000000000000000000', "Status(task_id=0, state=<TaskState.IDLE: 0>, progress=0.0, min_clearance_m=1000.0, end_error_m=0.0, fault='')"),
    (12, '0900000008000000000000f03f000000000000e0bf0000000000408f400000', "Status(task_id=9, state=<TaskState.ESTOPPED: 8>, progress=1.0, min_clearance_m=-0.5, end_error_m=1000.0, fault='')"),
]
# fmt: on
# fmt: off
DATAGRAM_GOLDEN = [
    ('48524d4701020178563412010000000000000000000000040004030201dd09a2f5c83790966a933ddab43033ccd9b277df188a22e94cb6b4a24baf03c4e94929c3'),
    ('48524d47010800795634120200000080f0fa020000000005000c000000026ee60644'),
    ('48524d47010a007a5634120300000000e1f50500000000790000000000000029400000000000000000182d4454fb2109c01f85eb51b81e03c0cdccccccccccf43f85eb51b81e85db3ff6285c8fc2f51f4000000000000020c00000000000000000fca9f1d24d62503f7b14ae47e17a94bf9a99999999f95f4000000000000060c048afbc9af2d77a3e0000000000000080003792ea9c'),
    ('48524d47010c007b5634120400000080d1f0080000000031000300000003000000000000d03fd7a3703d0ad7d33ffca9f1d24d62603f12006a6f696e742034206661696c65643a20c3bca8aea8a8'),
]
# fmt: on

KEY = bytes(range(32))
DATAGRAM_PAYLOADS = [UDP_MESSAGES[i] for i in (3, 10, 15, 18)]


def test_bus_messages_encode_to_the_recorded_words():
    """Each bus message encodes to its recorded words and decodes to the recorded value."""
    assert len(BUS_MESSAGES) == len(BUS_GOLDEN)
    for message, (name, words, decoded) in zip(BUS_MESSAGES, BUS_GOLDEN, strict=True):
        assert type(message).__name__ == name
        assert list(_encode_words(message)) == words, name
        assert repr(_decode_words(name, words)) == decoded, name


def test_udp_payloads_encode_to_the_recorded_bytes():
    """Each UDP payload encodes to its recorded bytes and decodes to the recorded value."""
    for payload, (code, data, decoded) in zip(UDP_MESSAGES, UDP_GOLDEN, strict=True):
        assert int(payload.TYPE) == code
        assert payload.to_bytes().hex() == data, decoded
        assert repr(udp.decode_payload(code, bytes.fromhex(data))) == decoded


def test_datagrams_frame_to_the_recorded_bytes():
    """Whole datagrams (header, payload, tag, CRC) are the recorded bytes and decode back."""
    for i, (payload, data) in enumerate(zip(DATAGRAM_PAYLOADS, DATAGRAM_GOLDEN, strict=True)):
        framed = encode_datagram(
            payload, sender_id=0x12345678 + i, sequence=i + 1, stamp_ns=i * 50_000_000, key=KEY
        )
        assert framed.hex() == data
        assert decode_datagram(framed, key=KEY).payload == payload


T = udp.MessageType
z7 = (0.0,) * 7
status = udp.Status(1, states.TaskState.RUNNING, 0.5, 0.1, 0.0).to_bytes()
jcs = udp.JointCommandSet(0.0, z7, z7).to_bytes()
jts = udp.JointTelemetrySet(
    0.0, z7, z7, (states.JointFault.NONE,) * 7, states.RigState.RUN
).to_bytes()
obst = udp.ObstacleUpdate(1, 0, (0.0,) * 3, (0.0,) * 3).to_bytes()


def nan_at(data, offset):
    return data[:offset] + struct.pack('<d', math.inf) + data[offset + 8 :]


def f64_at(data, offset, v):
    return data[:offset] + struct.pack('<d', v) + data[offset + 8 :]


start = encode_datagram(udp.Ack(1, 2), sender_id=1, sequence=1, stamp_ns=0)
body = start[:5] + bytes([99]) + start[6:-4]
unknown_dg = body + struct.pack('<I', zlib.crc32(body))
CASES = [
    ('decode_joint_command', [0] * 4),
    ('decode_joint_command', [7, 0, 0, 0, 0]),
    ('decode_joint_command', [0, 0x10000, 0, 0, 0]),
    ('decode_joint_telemetry', [0] * 7),
    ('decode_ground_joint_commands', [0] * 29),
    ('decode_ground_joint_commands', [0] * 29 + [128]),
    ('decode_rig_command', [3, 0]),
    ('decode_ground_joint_state', [0] * 31),
    ('decode_ground_health', [9] + [0] * 16),
    ('decode_ground_health', [0] * 8 + [128] + [0] * 8),
    ('decode_ground_health', [0] * 16 + [-1]),
    ('decode_payload', (T.START, b'\x00' * 3)),
    ('decode_payload', (T.ESTOP, b'\x00')),
    ('decode_payload', (T.NAK, b'\x01\x00\x00')),
    ('decode_payload', (T.NAK, b'\x01\x00\x00\x00\x02\x01')),
    ('decode_payload', (T.NAK, udp.Nak(1, 2, 'abc').to_bytes()[:-1])),
    ('decode_payload', (T.NAK, b'\x01\x00\x00\x00\x02\x01\x00\xff')),
    ('decode_payload', (T.STATUS, status[:4] + b'\x63' + status[5:])),
    ('decode_payload', (T.STATUS, f64_at(status, 5, 1.5))),
    ('decode_payload', (T.STATUS, f64_at(status, 21, -1.0))),
    ('decode_payload', (T.STATUS, status[:-1])),
    ('decode_payload', (T.JOINT_COMMAND, nan_at(jcs, 8 + 16))),
    ('decode_payload', (T.JOINT_COMMAND, nan_at(jcs, 8 + 56 + 48))),
    ('decode_payload', (T.JOINT_COMMAND, jcs[:-1] + b'\x80')),
    ('decode_payload', (T.JOINT_COMMAND, jcs + b'\x00')),
    ('decode_payload', (T.JOINT_TELEMETRY, jts[:-1] + b'\x09')),
    ('decode_payload', (T.OBSTACLE_UPDATE, nan_at(obst, 6))),
    ('decode_payload', (T.OBSTACLE_UPDATE, nan_at(obst, 6 + 40))),
    ('decode_payload', (T.TASK_CHUNK, struct.pack('<IHH', 1, 3, 3))),
    ('decode_payload', (T.TASK_CHUNK, struct.pack('<IHH', 1, 0, 0))),
    ('decode_payload', (T.TASK_CHUNK, b'\x00' * 7)),
    ('decode_payload', (T.ACK, b'\x00' * 6)),
    ('decode_payload', (99, b'')),
    ('decode_payload', (0, b'')),
    ('decode_datagram', unknown_dg),
    ('decode_bus_message', ('air', joint_bus.joint_command_word(1), [0] * 5)),
    ('decode_bus_message', ('ground', ground_bus.ground_command_word(False, 1), [0] * 5)),
    ('ground_command_word', (True, 2)),
    ('JointCommand', (5, 0.0, 0.0)),
    ('JointCommand', (1, 9.0, 0.0)),
    ('JointCommand', (1, 0.0, -200.0)),
    ('JointTelemetry', (0.0, 0.0, 0x10000)),
    ('JointTelemetry', (0.0, 0.0, 0, -1)),
    ('GroundJointCommands', (70000, z7, z7)),
    ('GroundJointCommands', (0, (0.0,) * 6, z7)),
    ('GroundJointCommands', (0, (math.nan,) + (0.0,) * 6, z7)),
    ('GroundJointCommands', (0, z7, (0.0,) * 3 + ('x',) + (0.0,) * 3)),
    ('GroundJointCommands', (0, (9.0,) * 7, z7)),
    ('GroundJointCommands', (0, z7, (200.0,) * 7)),
    ('GroundJointCommands', (0, z7, z7, 128)),
    ('GroundJointCommands', (0, z7, z7, -1)),
    ('GroundJointCommands', (0, z7, z7, True)),
    ('RigCommandMessage', (5, 0)),
    ('RigCommandMessage', (1, 0x10000)),
    ('GroundJointState', (0, -1, z7, z7)),
    ('GroundHealth', (7, (0,) * 7, 0, ground_bus.BusHealth(), ground_bus.BusHealth())),
    ('GroundHealth', (1, (0,) * 6, 0, ground_bus.BusHealth(), ground_bus.BusHealth())),
    ('GroundHealth', (1, (0,) * 7, 128, ground_bus.BusHealth(), ground_bus.BusHealth())),
    ('BusHealth', (-1,)),
    ('BusHealth', (0, 0, 0, 0x10000)),
    ('TaskChunk', (1, 0, 0, b'')),
    ('TaskChunk', (1, 2, 2, b'')),
    ('TaskChunk', (1, 0, 1, 'text')),
    ('TaskChunk', (-1, 0, 1, b'')),
    ('Start', (-1,)),
    ('Heartbeat', (2**32,)),
    ('ObstacleUpdate', (1, 70000, (0.0,) * 3, (0.0,) * 3)),
    ('ObstacleUpdate', (1, 0, (0.0,) * 2, (0.0,) * 3)),
    ('ObstacleUpdate', (1, 0, (0.0,) * 3, (0.0, math.inf, 0.0))),
    ('Ack', (-1, 0)),
    ('Ack', (0, 256)),
    ('Nak', (0, 256, 'x')),
    ('Nak', (0, 0, None)),
    ('JointCommandSet', (0.0, (0.0,) * 6, z7)),
    ('JointCommandSet', (0.0, z7, z7, 128)),
    ('JointTelemetrySet', (0.0, z7, z7, (0,) * 7, 9)),
    ('JointTelemetrySet', (0.0, z7, z7, (0,) * 8, 1)),
    ('Status', (1, 99, 0.5, 0.0, 0.0)),
    ('Status', (1, 3, 1.5, 0.0, 0.0)),
    ('Status', (1, 3, -0.1, 0.0, 0.0)),
    ('Status', (1, 3, 0.5, 0.0, -1.0)),
    ('Status', (1, 3, 0.5, 0.0, 0.0, 5)),
]
# fmt: off
ERROR_GOLDEN = [
    ('WordCountMismatch', 'word count mismatch in joint command: expected 5, got 4'),
    ('WordFormatError', 'bad word 0x7: joint command mode: not a JointMode'),
    ('WordFormatError', 'bad word 0x10000: joint command: data word value must be 0..0xFFFF'),
    ('WordCountMismatch', 'word count mismatch in joint telemetry: expected 6, got 7'),
    ('WordCountMismatch', 'word count mismatch in ground joint commands: expected 30, got 29'),
    ('WordFormatError', 'bad word 0x80: ground joint commands: isolated mask beyond joint 7'),
    ('WordFormatError', 'bad word 0x3: rig command: not a RigCommand'),
    ('WordCountMismatch', 'word count mismatch in ground joint state: expected 30, got 31'),
    ('WordFormatError', 'bad word 0x9: ground health rig state: not a RigState'),
    ('WordFormatError', 'bad word 0x80: ground health: joints-online mask beyond joint 7'),
    ('WordFormatError', 'bad word 0x-1: ground health: data word value must be 0..0xFFFF'),
    ('LengthError', 'length error in START payload: 3 bytes/words, expected 4'),
    ('LengthError', 'length error in ESTOP payload: 1 bytes/words, expected 0'),
    ('LengthError', 'length error in NAK payload: 3 bytes/words, expected >= 5'),
    ('LengthError', 'length error in NAK payload: 6 bytes/words, expected >= 7'),
    ('LengthError', 'length error in NAK payload: 9 bytes/words, expected 10'),
    ('PayloadError', "bad NAK payload field reason=b'\\xff': not UTF-8: 'utf-8' codec can't decode byte 0xff in position 0: invalid start byte"),
    ('PayloadError', 'bad STATUS payload field state=99: state=99 cannot be encoded: valid range [0, 8]'),
    ('PayloadError', 'bad STATUS payload field progress=1.5: progress=1.5 cannot be encoded: valid range [0.0, 1.0]'),
    ('PayloadError', 'bad STATUS payload field end_error_m=-1.0: end_error_m=-1.0 cannot be encoded: valid range [0.0, inf]'),
    ('LengthError', 'length error in STATUS payload: 30 bytes/words, expected >= 31'),
    ('PayloadError', 'bad JOINT_COMMAND payload field positions_rad[2]=inf: positions_rad[2]=inf cannot be encoded: valid range [-inf, inf (finite)]'),
    ('PayloadError', 'bad JOINT_COMMAND payload field velocities_rad_s[6]=inf: velocities_rad_s[6]=inf cannot be encoded: valid range [-inf, inf (finite)]'),
    ('PayloadError', 'bad JOINT_COMMAND payload field isolated_mask=128: isolated_mask=128 cannot be encoded: valid range [0, 127]'),
    ('LengthError', 'length error in JOINT_COMMAND payload: 122 bytes/words, expected 121'),
    ('PayloadError', 'bad JOINT_TELEMETRY payload field rig_state=9: rig_state=9 cannot be encoded: valid range [0, 4]'),
    ('PayloadError', 'bad OBSTACLE_UPDATE payload field position_m[0]=inf: position_m[0]=inf cannot be encoded: valid range [-inf, inf (finite)]'),
    ('PayloadError', 'bad OBSTACLE_UPDATE payload field velocity_m_s[2]=inf: velocity_m_s[2]=inf cannot be encoded: valid range [-inf, inf (finite)]'),
    ('PayloadError', 'bad TASK_CHUNK payload field index=3: index=3 cannot be encoded: valid range [0, 2]'),
    ('PayloadError', 'bad TASK_CHUNK payload field count=0: count=0 cannot be encoded: valid range [1, 65535]'),
    ('LengthError', 'length error in TASK_CHUNK payload: 7 bytes/words, expected >= 8'),
    ('LengthError', 'length error in ACK payload: 6 bytes/words, expected 5'),
    ('UnknownTypeError', 'unknown message type 99; known types: TASK_CHUNK, START, PAUSE, RESUME, STOP, ESTOP, OBSTACLE_UPDATE, ACK, NAK, JOINT_COMMAND, JOINT_TELEMETRY, STATUS, HEARTBEAT'),
    ('UnknownTypeError', 'unknown message type 0; known types: TASK_CHUNK, START, PAUSE, RESUME, STOP, ESTOP, OBSTACLE_UPDATE, ACK, NAK, JOINT_COMMAND, JOINT_TELEMETRY, STATUS, HEARTBEAT'),
    ('UnknownTypeError', 'unknown message type 99; known types: TASK_CHUNK, START, PAUSE, RESUME, STOP, HEARTBEAT, ESTOP, OBSTACLE_UPDATE, ACK, NAK, JOINT_COMMAND, JOINT_TELEMETRY, STATUS'),
    ('UnknownTypeError', "unknown message type 'air'; known types: joint, ground"),
    ('WordCountMismatch', 'word count mismatch in ground joint commands: expected 30, got 5'),
    ('EncodeRangeError', 'ground (transmit, subaddress)=(True, 2) cannot be encoded: valid range [one of, [(False, 1), (False, 2), (True, 3), (True, 4)]]'),
    ('EncodeRangeError', 'mode=5 cannot be encoded: valid range [0, 1]'),
    ('EncodeRangeError', 'angle_rad=9.0 cannot be encoded: valid range [-8.0, 7.99999999627471]'),
    ('EncodeRangeError', 'velocity_rad_s=-200.0 cannot be encoded: valid range [-128.0, 127.99999994039536]'),
    ('EncodeRangeError', 'faults=65536 cannot be encoded: valid range [0, 65535]'),
    ('EncodeRangeError', 'sample_time_ticks=-1 cannot be encoded: valid range [0, 65535]'),
    ('EncodeRangeError', 'sequence=70000 cannot be encoded: valid range [0, 65535]'),
    ('EncodeRangeError', 'len(positions_rad)=6 cannot be encoded: valid range [7, 7]'),
    ('EncodeRangeError', 'positions_rad[0]=nan cannot be encoded: valid range [-inf, inf (finite)]'),
    ('EncodeRangeError', "velocities_rad_s[3]='x' cannot be encoded: valid range [-inf, inf (finite)]"),
    ('EncodeRangeError', 'angle_rad=9.0 cannot be encoded: valid range [-8.0, 7.99999999627471]'),
    ('EncodeRangeError', 'velocity_rad_s=200.0 cannot be encoded: valid range [-128.0, 127.99999994039536]'),
    ('EncodeRangeError', 'isolated_mask=128 cannot be encoded: valid range [0, 127]'),
    ('EncodeRangeError', 'isolated_mask=-1 cannot be encoded: valid range [0, 127]'),
    ('EncodeRangeError', 'isolated_mask=True cannot be encoded: valid range [0, 127]'),
    ('EncodeRangeError', 'command=5 cannot be encoded: valid range [0, 2]'),
    ('EncodeRangeError', 'sequence=65536 cannot be encoded: valid range [0, 65535]'),
    ('EncodeRangeError', 'applied_sequence=-1 cannot be encoded: valid range [0, 65535]'),
    ('EncodeRangeError', 'rig_state=7 cannot be encoded: valid range [0, 4]'),
    ('EncodeRangeError', 'len(joint_faults)=6 cannot be encoded: valid range [7, 7]'),
    ('EncodeRangeError', 'joints_online_mask=128 cannot be encoded: valid range [0, 127]'),
    ('EncodeRangeError', 'transfers=-1 cannot be encoded: valid range [0, 65535]'),
    ('EncodeRangeError', 'retries=65536 cannot be encoded: valid range [0, 65535]'),
    ('EncodeRangeError', 'count=0 cannot be encoded: valid range [1, 65535]'),
    ('EncodeRangeError', 'index=2 cannot be encoded: valid range [0, 1]'),
    ('EncodeRangeError', "data='str' cannot be encoded: valid range [bytes, bytes]"),
    ('EncodeRangeError', 'task_id=-1 cannot be encoded: valid range [0, 4294967295]'),
    ('EncodeRangeError', 'task_id=-1 cannot be encoded: valid range [0, 4294967295]'),
    ('EncodeRangeError', 'task_id=4294967296 cannot be encoded: valid range [0, 4294967295]'),
    ('EncodeRangeError', 'index=70000 cannot be encoded: valid range [0, 65535]'),
    ('EncodeRangeError', 'len(position_m)=2 cannot be encoded: valid range [3, 3]'),
    ('EncodeRangeError', 'velocity_m_s[1]=inf cannot be encoded: valid range [-inf, inf (finite)]'),
    ('EncodeRangeError', 'sequence=-1 cannot be encoded: valid range [0, 4294967295]'),
    ('EncodeRangeError', 'acked_type=256 cannot be encoded: valid range [0, 255]'),
    ('EncodeRangeError', 'refused_type=256 cannot be encoded: valid range [0, 255]'),
    ('EncodeRangeError', 'reason=None cannot be encoded: valid range [str, str]'),
    ('EncodeRangeError', 'len(positions_rad)=6 cannot be encoded: valid range [7, 7]'),
    ('EncodeRangeError', 'isolated_mask=128 cannot be encoded: valid range [0, 127]'),
    ('EncodeRangeError', 'rig_state=9 cannot be encoded: valid range [0, 4]'),
    ('EncodeRangeError', 'len(joint_faults)=8 cannot be encoded: valid range [7, 7]'),
    ('EncodeRangeError', 'state=99 cannot be encoded: valid range [0, 8]'),
    ('EncodeRangeError', 'progress=1.5 cannot be encoded: valid range [0.0, 1.0]'),
    ('EncodeRangeError', 'progress=-0.1 cannot be encoded: valid range [0.0, 1.0]'),
    ('EncodeRangeError', 'end_error_m=-1.0 cannot be encoded: valid range [0.0, inf]'),
    ('EncodeRangeError', 'fault=5 cannot be encoded: valid range [str, str]'),
]
# fmt: on


BUS_DECODERS = {
    'decode_joint_command': joint_bus.JointCommand.from_words,
    'decode_joint_telemetry': joint_bus.JointTelemetry.from_words,
    'decode_ground_joint_commands': ground_bus.GroundJointCommands.from_words,
    'decode_rig_command': ground_bus.RigCommandMessage.from_words,
    'decode_ground_joint_state': ground_bus.GroundJointState.from_words,
    'decode_ground_health': ground_bus.GroundHealth.from_words,
}


def _call(name, arg):
    if name == 'decode_datagram':
        return decode_datagram(arg)
    if name in BUS_DECODERS:
        return BUS_DECODERS[name](arg)
    return PROTOCOL[name](*arg)


@pytest.mark.parametrize('index', range(len(CASES)))
def test_bad_input_raises_the_recorded_error(index):
    """Each bad input raises the recorded error class with the recorded message."""
    name, arg = CASES[index]
    error_class, message = ERROR_GOLDEN[index]
    with pytest.raises(Exception) as raised:
        _call(name, arg)
    assert (type(raised.value).__name__, str(raised.value)) == (error_class, message)


def test_over_long_text_is_refused():
    """A NAK reason over 65535 UTF-8 bytes cannot be framed."""
    with pytest.raises(Exception) as raised:
        udp.Nak(0, 0, 'x' * 70000).to_bytes()
    assert str(raised.value) == 'text bytes=70000 cannot be encoded: valid range [0, 65535]'
