"""Tests of ground_inspection_node: relays between a fake RT 10 and a fake notebook, records."""

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from ground_rt_double import GroundRtDouble
from rclpy.clock import ClockType
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore
from sensor_msgs.msg import JointState
from std_msgs.msg import UInt8MultiArray, UInt32MultiArray

from hrm_ground_inspection.ground_inspection_node import GroundInspectionNode
from hrm_ground_inspection.recorder import mcap_is_complete
from hrm_ground_inspection.relay import JOINT_COMMANDS, JOINT_STATE
from hrm_msgs_py.conversions import (
    datagram_from_msg,
    datagram_to_msg,
    segment_from_msg,
    segment_to_msg,
    topic_qos,
)
from hrm_msgs_py.mil1553 import Bus
from hrm_msgs_py.protocol.ground_bus import GROUND_JOINT_COMMANDS_WORDS
from hrm_msgs_py.protocol.states import RigCommand
from hrm_msgs_py.protocol.udp import JointCommandSet, JointTelemetrySet
from hrm_msgs_py.topics import (
    DIAGNOSTICS_TOPIC,
    GROUND_BUS_TOPIC,
    GROUND_TELEMETRY_TOPIC,
    UDP_INSPECTION_TO_NOTEBOOK,
    UDP_NOTEBOOK_TO_INSPECTION,
)
from hrm_msgs_py.udp_link import DatagramWriter, decode_datagram

COMMAND_PERIOD_S = 0.05


class FakeCentralControllerRt(Node):
    """Answers ground-bus BC segments like RT 10, on the bus they came on."""

    def __init__(self, context: object) -> None:
        super().__init__('fake_central_controller_rt', context=context)
        self.rt = GroundRtDouble(silent_on=Bus.A)
        self.pubs = {
            bus: self.create_publisher(
                UInt32MultiArray, GROUND_BUS_TOPIC[bus], topic_qos(GROUND_BUS_TOPIC[bus])
            )
            for bus in Bus
        }
        for bus in Bus:
            self.create_subscription(
                UInt32MultiArray,
                GROUND_BUS_TOPIC[bus],
                lambda msg, bus=bus: self.on_segment(bus, msg),
                topic_qos(GROUND_BUS_TOPIC[bus]),
            )

    def on_segment(self, bus: Bus, msg: UInt32MultiArray) -> None:
        """Answer BC segments (ignore RT ones, including our own)."""
        segment = segment_from_msg(msg)
        if segment.source == 'bc':
            reply = self.rt.answer(bus, segment)
            if reply is not None:
                self.pubs[bus].publish(segment_to_msg(reply))


class FakeNotebook(Node):
    """Sends a JointCommandSet every 50 ms of wall time; keeps what comes back."""

    def __init__(self, context: object) -> None:
        super().__init__('fake_notebook', context=context)
        self.writer = DatagramWriter()
        self.sent: list[JointCommandSet] = []
        self.telemetry: list[JointTelemetrySet] = []
        self.joint_states: list[JointState] = []
        self.diagnostics: list[DiagnosticArray] = []
        self.start_wall = time.monotonic()
        self.udp_pub = self.create_publisher(
            UInt8MultiArray, UDP_NOTEBOOK_TO_INSPECTION, topic_qos(UDP_NOTEBOOK_TO_INSPECTION)
        )
        self.create_subscription(
            UInt8MultiArray,
            UDP_INSPECTION_TO_NOTEBOOK,
            self.on_udp,
            topic_qos(UDP_INSPECTION_TO_NOTEBOOK),
        )
        self.create_subscription(
            JointState,
            GROUND_TELEMETRY_TOPIC,
            self.joint_states.append,
            topic_qos(GROUND_TELEMETRY_TOPIC),
        )
        self.create_subscription(
            DiagnosticArray,
            DIAGNOSTICS_TOPIC,
            self.diagnostics.append,
            topic_qos(DIAGNOSTICS_TOPIC),
        )
        wall = rclpy.clock.Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(COMMAND_PERIOD_S, self.on_command, clock=wall)
        self.sending = False

    def sim_s(self) -> float:
        """The node clock (wall time) [s]."""
        return self.get_clock().now().nanoseconds * 1e-9

    def on_command(self) -> None:
        """Send the next JointCommandSet while `sending`."""
        if not self.sending:
            return
        i = len(self.sent)
        command = JointCommandSet(
            self.sim_s(), tuple(0.001 * i + 0.1 * j for j in range(7)), (0.02,) * 7
        )
        self.sent.append(command)
        self.udp_pub.publish(
            datagram_to_msg(self.writer.encode(command, round(self.sim_s() * 1e9)))
        )

    def on_udp(self, msg: UInt8MultiArray) -> None:
        """Keep telemetry datagrams."""
        payload = decode_datagram(datagram_from_msg(msg)).payload
        if isinstance(payload, JointTelemetrySet):
            self.telemetry.append(payload)


def _telemetry_shows(notebook: FakeNotebook, positions_rad: tuple[float, ...]) -> bool:
    """The notebook's latest telemetry carries these positions."""
    return bool(notebook.telemetry) and (
        max(
            abs(a - b)
            for a, b in zip(notebook.telemetry[-1].positions_rad, positions_rad, strict=True)
        )
        < 1e-8
    )


def test_node_relays_both_ways_and_records_every_link(tmp_path):
    """On the wall clock (no use_sim_time: the free-running mode): commands reach RT 10 via bus
    B (A dead), telemetry reaches the notebook, the bag has every link."""
    bag = tmp_path / 'bag'
    context = rclpy.Context()
    rclpy.init(context=context)
    executor = SingleThreadedExecutor(context=context)
    node = rt = notebook = None
    try:
        node = GroundInspectionNode(
            context=context,
            parameter_overrides=[
                Parameter('key_file', value=''),
                Parameter('bag_path', value=str(bag)),
                Parameter('bag_flush_period_s', value=0.5),
            ],
        )
        rt, notebook = FakeCentralControllerRt(context), FakeNotebook(context)
        for n in (node, rt, notebook):
            executor.add_node(n)
        deadline = time.monotonic() + 20.0
        while time.monotonic() < deadline and (
            notebook.count_subscribers(UDP_NOTEBOOK_TO_INSPECTION) < 2
            or rt.count_publishers(GROUND_BUS_TOPIC[Bus.B]) < 2
        ):
            executor.spin_once(timeout_sec=0.01)
        notebook.sending = True
        while time.monotonic() < deadline + 10.0 and len(notebook.sent) < 40:
            executor.spin_once(timeout_sec=0.01)
        notebook.sending = False
        settle = time.monotonic() + 10.0  # wall clock: a loaded host answers later
        while time.monotonic() < settle and not (
            rt.rt.commands and rt.rt.commands[-1].sequence == len(notebook.sent)
        ):
            executor.spin_once(timeout_sec=0.01)
        # Then a frame's telemetry of the final state: on the wall clock a loaded host can cut
        # frames (overruns) for a while, so wait for it rather than a fixed time.
        settle = time.monotonic() + 10.0
        while time.monotonic() < settle and not _telemetry_shows(notebook, rt.rt.positions_rad):
            executor.spin_once(timeout_sec=0.01)
        end = time.monotonic() + 0.5
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.01)
        relay = node.relay
        counters = dict(relay.counters)
        bc_counts = {bus: dict(c) for bus, c in relay.bc.counts.items()}
    finally:
        executor.shutdown()
        for made in (node, rt, notebook):  # none may outlive the test in this process
            if made is not None:
                made.destroy_node()
        rclpy.try_shutdown(context=context)
    sent_sequences = list(range(1, len(notebook.sent) + 1))
    forwarded = [c.sequence for c in rt.rt.commands]
    assert len(sent_sequences) == 40
    assert set(forwarded) <= set(sent_sequences) and forwarded == sorted(forwarded)
    # Free-running: a late answer on a loaded host fails a transfer, and the relay counts it;
    # every command from the 12th on is forwarded or counted as failed, superseded or stale.
    missing = set(range(12, 41)) - set(forwarded)
    accounted = (
        counters.get(f'failed:{JOINT_COMMANDS}', 0)
        + counters.get('commands_superseded', 0)
        + counters.get('commands_stale', 0)
    )
    assert len(missing) <= accounted, (forwarded, counters, bc_counts)
    assert len(forwarded) >= 10  # the relay works at all, however loaded the host
    by_sequence = dict(zip(sent_sequences, notebook.sent, strict=True))
    for command in rt.rt.commands:
        expected = by_sequence[command.sequence].positions_rad
        assert max(abs(a - b) for a, b in zip(command.positions_rad, expected, strict=True)) < 1e-8
    assert rt.rt.rig_commands[0].command is RigCommand.RUN
    # Bus A is dead: it failed and never answered; bus B carried every forwarded command. Which
    # bus the controller ends on is load-dependent on the wall clock (late answers on B under
    # a loaded host count as failures there and can send it back to A).
    assert bc_counts[Bus.A]['no_responses'] >= 1 and bc_counts[Bus.A].get('late_answers', 0) == 0
    assert bc_counts[Bus.B]['transfers'] >= len(forwarded)
    # Free-running: each ground frame of the >= 2 s run (40 commands, 50 ms apart) delivers
    # telemetry, or its transfer is counted as failed, or the frame as skipped (a loaded host
    # may fail many: "frame overrun"); what was sent reached the notebook.
    accounted_frames = (
        counters.get('telemetry_out', 0)
        + counters.get(f'failed:{JOINT_STATE}', 0)
        + counters.get('frames_skipped', 0)
    )
    assert accounted_frames >= 20, counters
    assert 1 <= len(notebook.telemetry) <= counters['telemetry_out']
    assert len(notebook.joint_states) >= 1
    assert _telemetry_shows(notebook, rt.rt.positions_rad)
    assert notebook.joint_states[-1].name == [f'joint{i}' for i in range(1, 8)]
    names = {s.name for d in notebook.diagnostics for s in d.status}
    assert {'ground_inspection: ground bus', 'ground_inspection: recorder'} <= names
    assert mcap_is_complete(bag / 'bag_0.mcap')
    with AnyReader([bag], default_typestore=get_typestore(Stores.EMPTY)) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
        bus_b = [
            reader.deserialize(raw, c.msgtype)
            for c, _t, raw in reader.messages()
            if c.topic == GROUND_BUS_TOPIC[Bus.B]
        ]
        stamps = [t for _c, t, _raw in reader.messages()]
    assert counts[UDP_NOTEBOOK_TO_INSPECTION] == 40
    # On the wall clock the node is stopped while telemetry flows: the datagram then in flight may
    # have reached the notebook and not yet the recorder.
    assert counts[UDP_INSPECTION_TO_NOTEBOOK] >= len(notebook.telemetry) - 1
    assert counts[GROUND_TELEMETRY_TOPIC] >= len(notebook.joint_states)
    assert counts[GROUND_BUS_TOPIC[Bus.A]] >= 3 and len(bus_b) > 100
    commands_size = 1 + GROUND_JOINT_COMMANDS_WORDS  # command word + data
    assert sum(
        1 for m in bus_b if m.layout.dim[0].label == 'bc' and m.data.size == commands_size
    ) == len(forwarded)
    assert min(stamps) >= 1_000_000_000


def _udp_status(notebook: FakeNotebook) -> dict[str, str] | None:
    """The values of the latest 'UDP link to notebook' status (with level and message)."""
    for array in reversed(notebook.diagnostics):
        for status in array.status:
            if status.name == 'ground_inspection: UDP link to notebook':
                return {
                    **{kv.key: kv.value for kv in status.values},
                    'level': status.level,
                    'message': status.message,
                }
    return None


def test_link_faults_set_at_run_time_are_counted_on_diagnostics():
    """Link faults set at run time through the parameter service (as `ros2 param set` does):
    on the link from the notebook, every duplicate is refused by the relay as a duplicate and
    every corrupted datagram as a CRC error, and /diagnostics shows both counts beside the
    injected ones (WARN while injecting); an unknown link is refused with the reason."""
    context = rclpy.Context()
    rclpy.init(context=context)
    executor = SingleThreadedExecutor(context=context)
    node = notebook = None
    key = f'link_faults {UDP_NOTEBOOK_TO_INSPECTION}'

    def spin_until(done, timeout_s: float, what: str) -> None:
        deadline = time.monotonic() + timeout_s
        while not done():
            assert time.monotonic() < deadline, f'timed out waiting for {what}'
            executor.spin_once(timeout_sec=0.01)

    def set_parameters(**values: object) -> list:
        future = client.set_parameters([Parameter(n, value=v) for n, v in values.items()])
        spin_until(future.done, 20.0, f'setting {values}')
        return future.result().results

    def counted(name: str, at_least: int) -> bool:
        values = _udp_status(notebook) or {}
        return int(values.get(name, 0)) >= at_least

    try:
        node = GroundInspectionNode(
            context=context,
            parameter_overrides=[
                Parameter('key_file', value=''),
                Parameter('bag_path', value=''),
                Parameter('diagnostics_period_s', value=0.1),
            ],
        )
        notebook = FakeNotebook(context)
        client = AsyncParameterClient(notebook, 'ground_inspection')
        executor.add_node(node)
        executor.add_node(notebook)
        spin_until(
            lambda: (
                notebook.count_subscribers(UDP_NOTEBOOK_TO_INSPECTION) >= 1
                and client.services_are_ready()
            ),
            20.0,
            'the node',
        )
        notebook.sending = True
        assert all(r.successful for r in set_parameters(link_fault_duplicate=1.0))
        relay, injector = node.relay, node.link_faults.injectors[UDP_NOTEBOOK_TO_INSPECTION]
        spin_until(lambda: relay.counters['commands_duplicate'] >= 5, 20.0, 'duplicates')
        assert all(
            r.successful for r in set_parameters(link_fault_duplicate=0.0, link_fault_corrupt=1.0)
        )
        spin_until(lambda: counted('bad:CrcError', 5), 20.0, 'CRC errors on /diagnostics')
        notebook.sending = False
        settle = time.monotonic() + 0.5  # the datagram in flight arrives
        spin_until(lambda: time.monotonic() > settle, 5.0, 'the last datagram')
        spin_until(
            lambda: counted('bad:CrcError', relay.counters['bad:CrcError']),
            5.0,
            'the last count on /diagnostics',
        )
        [refused] = set_parameters(link_fault_links=['/hrm/udp/notebook_to_console'])
        counts = injector.counts
        counters = dict(relay.counters)
        values = _udp_status(notebook)
    finally:
        executor.shutdown()
        for made in (node, notebook):
            if made is not None:
                made.destroy_node()
        rclpy.try_shutdown(context=context)
    assert counters['commands_duplicate'] == counts.duplicated >= 5
    assert counters['bad:CrcError'] == counts.corrupted >= 5
    assert values['bad:CrcError'] == str(counts.corrupted)
    assert values[key].startswith(
        'loss 0 duplicate 0 reorder 0 corrupt 1: dropped 0 '
        f'duplicated {counts.duplicated} reordered 0 corrupted '
        f'{counts.corrupted} held 0 of '
    )
    assert values['level'] == DiagnosticStatus.WARN and 'link faults injected' in values['message']
    assert not refused.successful and UDP_NOTEBOOK_TO_INSPECTION in refused.reason


def _command(*overrides: str) -> list[str]:
    """`ros2 run hrm_ground_inspection ground_inspection --ros-args -p ...`."""
    params = [arg for item in overrides for arg in ('-p', item)]
    if shutil.which('ros2'):
        base = ['ros2', 'run', 'hrm_ground_inspection', 'ground_inspection']
    else:
        base = [sys.executable, '-m', 'hrm_ground_inspection.ground_inspection_node']
    return [*base, '--ros-args', *params]


def test_bad_parameter_stops_the_node_naming_it(tmp_path):
    """A frame period outside its range stops the node with exit code 2 naming it."""
    result = subprocess.run(
        _command('frame_period_s:=5.0', f'bag_path:={tmp_path / "b"}'),
        env=os.environ.copy(),
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert result.returncode != 0 and 'frame_period_s' in result.stderr
    result = subprocess.run(
        _command(f'key_file:={tmp_path / "missing.key"}', "bag_path:=''"),
        env=os.environ.copy(),
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert result.returncode == 2 and 'key_file' in result.stderr


def test_process_closes_its_bag_on_sigint(tmp_path):
    """Started with ros2 run, the node records until SIGINT, then leaves a complete bag."""
    bag = tmp_path / 'proc_bag'
    process = subprocess.Popen(
        _command(f'bag_path:={bag}', "key_file:=''"),
        env=os.environ.copy(),
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    try:
        deadline = time.monotonic() + 30.0
        while time.monotonic() < deadline and not (bag / 'metadata.yaml').exists():
            time.sleep(0.05)
        time.sleep(1.0)
    finally:
        process.send_signal(signal.SIGINT)
        try:
            process.wait(timeout=15)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait(timeout=10)
    output = process.stdout.read()
    assert process.returncode == 0, output
    assert mcap_is_complete(bag / 'proc_bag_0.mcap')
    with AnyReader([Path(bag)], default_typestore=get_typestore(Stores.EMPTY)) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
    assert counts[GROUND_BUS_TOPIC[Bus.A]] > 0 and counts[GROUND_BUS_TOPIC[Bus.B]] > 0


def test_a_start_interrupted_after_the_bag_opened_leaves_it_complete(tmp_path, monkeypatch):
    """Ctrl-C while the node is still wiring its topics (after the bag is open): there is no
    node for run_node to destroy, so the constructor closes the bag, which stays readable."""

    def interrupted(self, key_loaded: bool) -> None:
        raise KeyboardInterrupt

    monkeypatch.setattr(GroundInspectionNode, '_wire', interrupted)
    bag = tmp_path / 'bag'
    context = rclpy.Context()
    rclpy.init(context=context)
    try:
        try:
            GroundInspectionNode(
                context=context,
                parameter_overrides=[
                    Parameter('key_file', value=''),
                    Parameter('bag_path', value=str(bag)),
                ],
            )
        except KeyboardInterrupt:
            pass
        else:
            raise AssertionError('the interrupt did not propagate')
    finally:
        rclpy.try_shutdown(context=context)
    assert mcap_is_complete(bag / 'bag_0.mcap') and (bag / 'metadata.yaml').is_file()
