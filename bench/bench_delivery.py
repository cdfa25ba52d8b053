"""What one tracked message costs on this machine: the floor under the lockstep graph's speed.

Run: `source env.sh && python bench/bench_delivery.py [--quick] [--messages N]`

One writer process publishes `std_msgs/UInt32MultiArray` messages of a joint-bus frame's size
with the QoS of the tracked topics (reliable, transient local, depth 200: `node_time.tracked_qos`)
to K reader processes (rclpy's events executor, raw subscriptions with an empty callback, as
the nodes take bus messages). It prints, per K, the CPU one publish costs the writer and one
delivery costs a reader (its whole process: the Python callback, rclpy's take and Fast DDS's
shared-memory listener thread), both measured with the process CPU clock.

Readers are matched by a handshake (each answers a probe before the measured burst), so none
misses the start. The graph's deliveries per joint-bus frame times these costs is what the
message pattern alone costs, before any node logic (see the README's lockstep section).
"""

from __future__ import annotations

import argparse
import os
import selectors
import subprocess
import sys
import time

import rclpy
from bench_common import markdown_table
from rclpy.experimental import EventsExecutor
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import String, UInt32MultiArray

TOPIC = '/bench/delivery'
READY_TOPIC = '/bench/delivery_ready'
FRAME_WORDS = 40
"""Words of a typical joint-bus carrier message (a minor frame's commands and data)."""
READERS = (1, 4, 8)
BURST = 10
"""Messages published back to back, then a short pause (a frame's burst, not a flood)."""
_PROBE_WORD = b'\xff\xff\xff\xff'
_FIRST_WORD = slice(16, 20)
"""CDR offset of data[0]: encapsulation, empty dim sequence, data_offset, data length."""


def _qos() -> QoSProfile:
    return QoSProfile(
        depth=200,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL,
        history=HistoryPolicy.KEEP_LAST,
    )


def reader_main(messages: int) -> None:
    """A reader: answers the probe, then counts `messages` and prints its CPU per message."""
    rclpy.init()
    node = rclpy.create_node(f'delivery_reader_{os.getpid()}')
    ready = node.create_publisher(String, READY_TOPIC, _qos())
    state = {'probed': False, 'count': 0, 'cpu_s': 0.0}

    def on_message(data: bytes) -> None:
        if data[_FIRST_WORD] == _PROBE_WORD:
            if not state['probed']:
                state['probed'] = True
                ready.publish(String(data=str(os.getpid())))
            return
        if state['count'] == 0:
            state['cpu_s'] = time.process_time()
        state['count'] += 1

    node.create_subscription(UInt32MultiArray, TOPIC, on_message, _qos(), raw=True)
    executor = EventsExecutor()
    executor.add_node(node)
    idle_since = time.monotonic()
    while state['count'] < messages and time.monotonic() - idle_since < 10.0:
        before = state['count']
        executor.spin_once(timeout_sec=0.2)
        if state['count'] != before or not state['probed']:
            idle_since = time.monotonic()
    cpu_s = time.process_time() - state['cpu_s']
    print(f'{state["count"]} {cpu_s:.6f}', flush=True)
    executor.shutdown()
    node.destroy_node()
    rclpy.try_shutdown()  # a SIGTERM from the writer may have shut it down already


def _result_line(child: subprocess.Popen, deadline: float) -> str:
    """The reader's one result line, read as soon as it is printed (the process may take its
    time to shut rclpy down after it)."""
    with selectors.DefaultSelector() as selector:
        selector.register(child.stdout, selectors.EVENT_READ)
        while time.monotonic() < deadline:
            if selector.select(timeout=max(deadline - time.monotonic(), 0.0)):
                line = child.stdout.readline()
                if not line:
                    raise RuntimeError(f'reader {child.pid} exited without a result')
                if line.strip():
                    return line
        raise RuntimeError(f'reader {child.pid} printed no result within 120 s')


def _stop(child: subprocess.Popen) -> None:
    """Let a reader exit on its own for 5 s, then SIGTERM, then SIGKILL."""
    for signal_child in (None, child.terminate, child.kill):
        if signal_child is not None:
            signal_child()
        try:
            child.wait(timeout=5.0)
            return
        except subprocess.TimeoutExpired:
            continue


def measure(readers: int, messages: int) -> dict[str, float]:
    """Writer side of one K: publish CPU per message, reader CPU per delivery (mean)."""
    node = rclpy.create_node('delivery_writer')
    publisher = node.create_publisher(UInt32MultiArray, TOPIC, _qos())
    ready: set[str] = set()
    node.create_subscription(String, READY_TOPIC, lambda m: ready.add(m.data), _qos())
    executor = EventsExecutor()
    executor.add_node(node)
    children = [
        subprocess.Popen(
            [sys.executable, __file__, '--reader', str(messages)],
            stdout=subprocess.PIPE,
            text=True,
        )
        for _ in range(readers)
    ]
    try:
        probe, msg = UInt32MultiArray(), UInt32MultiArray()
        probe.data = [0xFFFFFFFF] * FRAME_WORDS
        msg.data = list(range(FRAME_WORDS))
        deadline = time.monotonic() + 60.0
        while len(ready) < readers:
            if time.monotonic() > deadline:
                raise RuntimeError(f'only {len(ready)} of {readers} readers matched in 60 s')
            publisher.publish(probe)
            executor.spin_once(timeout_sec=0.1)
        time.sleep(0.5)  # the last probes reach every reader before the burst
        cpu0 = time.process_time()
        for i in range(messages):
            publisher.publish(msg)
            if i % BURST == BURST - 1:
                time.sleep(0.002)
        publish_us = 1e6 * (time.process_time() - cpu0) / messages
        deadline = time.monotonic() + 120.0
        outputs = [_result_line(child, deadline).split() for child in children]
    finally:
        for child in children:  # reported: its teardown is not measured, nor waited for long
            _stop(child)
        executor.shutdown()
        node.destroy_node()
    taken = [int(out[0]) for out in outputs]
    reader_us = [1e6 * float(out[1]) / max(int(out[0]), 1) for out in outputs]
    return {
        'readers': readers,
        'publish_us': publish_us,
        'reader_us': sum(reader_us) / len(reader_us),
        'lost': sum(messages - t for t in taken),
    }


def run(quick: bool = False, messages: int = 3000) -> str:
    """The delivery-cost table (markdown)."""
    count = 300 if quick else messages
    rclpy.init()
    try:
        rows = []
        for readers in READERS:
            found = measure(readers, count)
            rows.append(
                (
                    readers,
                    f'{found["publish_us"]:.0f}',
                    f'{found["publish_us"] / readers:.0f}',
                    f'{found["reader_us"]:.0f}',
                    found['lost'],
                )
            )
    finally:
        rclpy.shutdown()
    table = markdown_table(
        ('readers', 'publish CPU [us/msg]', 'per reader [us]', 'reader CPU [us/delivery]', 'lost'),
        rows,
    )
    return (
        f'### DDS delivery cost (one tracked message, {count} messages of '
        f'{FRAME_WORDS} words per row)\n\n{table}\n\nReliable, transient local, depth '
        "200 (the tracked topics' QoS), Fast DDS shared memory; reader CPU is the whole "
        'reader process (callback, take, listener thread) per message.'
    )


def main(argv: list[str]) -> None:
    """Command line entry."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--quick', action='store_true', help='a few hundred messages per row')
    parser.add_argument('--messages', type=int, default=3000, help='messages per row')
    parser.add_argument('--reader', type=int, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.reader is not None:
        reader_main(args.reader)
        return
    print(run(args.quick, args.messages))


if __name__ == '__main__':
    main(sys.argv[1:])
