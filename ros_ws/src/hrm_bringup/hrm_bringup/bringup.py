"""Bring-up of the whole rig (`ros2 run hrm_bringup bringup [--real-time-factor F|max]
[--bag PATH] [--no-monitor] [--expect NODE] [--scenario S | --initial-deg Q1..Q7]
[--log-dir DIR] [--free-running] [--hosts one|split [--link-loss PCT] [--netem ARGS]]
[--no-vr] [--viewer] [--clean-up]`).

With the VR (the default; `--no-vr` without it) the end camera and the VR overlay run too;
`--viewer` adds the live 3-D viewer and prints its URL (a page on 127.0.0.1 only).

`--hosts split` runs the graph on three hosts built as network namespaces (hrm_bringup.hosts):
this process and what it starts itself (the demo's console) on the desk host.

Starts every node as its own process the way `ros2 run` starts it (graph.graph_children), waits
until every node name is visible in the ROS graph (an rclpy node in this process watches it) and
prints 'all N nodes up'; then runs until Ctrl-C / SIGTERM or until one node dies ('node <name>
(pid N) exited with code C: stopping the graph'), and tears everything down (process_group).
Exit code 0 after Ctrl-C/SIGTERM, 1 when a node died, 2 on bad arguments, 3 when the graph did
not come up in time.
"""

from __future__ import annotations

import argparse
import math
import os
import signal
import sys
import tempfile
import threading
import time
from collections.abc import Sequence
from pathlib import Path

import rclpy
from ament_index_python.packages import get_package_share_directory
from rclpy.context import Context
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.subscription import Subscription
from rclpy.utilities import remove_ros_args

from hrm_bringup.graph import PAPER_INITIAL_DEG, GraphOptions, graph_children, node_names
from hrm_bringup.hosts import (
    HEARTBEAT_PROFILE,
    HOST_MODES,
    SplitNetwork,
    dds_environment,
    profile_file,
    remove_stale,
)
from hrm_bringup.process_group import BringupError, ChildExit, ChildSpec, ProcessGroup

EXIT_NODE_DIED = 1
EXIT_USAGE = 2
EXIT_NOT_UP = 3


def share_directory(package: str) -> Path:
    """The installed share directory of a package."""
    return Path(get_package_share_directory(package))


class GraphWatcher:
    """An rclpy node (own context) that lists the node names visible in the graph."""

    def __init__(self, name: str = 'hrm_bringup_watcher') -> None:
        self.context = Context()
        rclpy.init(context=self.context)
        self.node = Node(name, context=self.context, start_parameter_services=False)
        self._spinning = False
        self._spin_thread: threading.Thread | None = None

    def visible(self) -> set[str]:
        """Fully qualified names of the nodes discovered so far."""
        return {
            f'{ns.rstrip("/")}/{name}' for name, ns in self.node.get_node_names_and_namespaces()
        }

    def wait_until_matched(self, subscriptions: Sequence[Subscription], timeout_s: float) -> bool:
        """Until each subscription of this node has matched every publisher the graph shows on
        its topic, and at least one; False after `timeout_s`. The watcher has been in the graph
        since the bring-up, so it knows those publishers; a subscription made later matches
        them only a moment after, and a volatile topic's messages before that are lost to it."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if all(
                0 < self.node.count_publishers(s.topic_name) <= s.get_publisher_count()
                for s in subscriptions
            ):
                return True
            time.sleep(0.02)
        return False

    def spin_in_background(self) -> None:
        """Run the watcher node's callbacks (subscriptions added by readers of the run) on a
        thread of its own until `stop_spinning` or shutdown."""
        executor = SingleThreadedExecutor(context=self.context)
        executor.add_node(self.node)
        self._spinning = True

        def spin() -> None:
            while self._spinning:
                try:
                    executor.spin_once(timeout_sec=0.1)
                except (ExternalShutdownException, RuntimeError):  # the context shut down
                    return

        self._spin_thread = threading.Thread(target=spin, daemon=True, name='watcher')
        self._spin_thread.start()

    def stop_spinning(self) -> None:
        """Stop the thread of `spin_in_background` (no callback runs after this returns)."""
        self._spinning = False
        if self._spin_thread is not None:
            self._spin_thread.join(timeout=2.0)
            self._spin_thread = None

    def close(self) -> None:
        self.stop_spinning()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


def wait_until_up(
    group: ProcessGroup, watcher: GraphWatcher, names: Sequence[str], timeout_s: float
) -> ChildExit | None:
    """Wait until every name is visible; a child dying first is returned. BringupError on
    timeout, naming the nodes still missing, with the tails of their logs after each was asked
    for its Python stacks (ProcessGroup.dump_stacks)."""
    deadline = time.monotonic() + timeout_s
    while True:
        died = group.poll()
        if died is not None:
            return died
        missing = [n for n in names if n not in watcher.visible()]
        if not missing:
            return None
        if time.monotonic() > deadline:
            children = [n.lstrip('/') for n in missing]
            group.dump_stacks(children)
            time.sleep(1.0)  # the dump is written from the signal handler
            tails = ''.join(f'\n--- {n}.log:\n{group.log_tail(n)}' for n in children)
            raise BringupError(f'nodes not up after {timeout_s:g} s: {", ".join(missing)}{tails}')
        time.sleep(0.1)


class RunningGraph:
    """The graph's processes plus the watcher: start, wait until up, watch, stop. With a
    network, every node runs on its host and this process moves to the desk host on start."""

    def __init__(
        self,
        options: GraphOptions,
        log_dir: Path | None,
        startup_timeout_s: float = 60.0,
        network: SplitNetwork | None = None,
    ) -> None:
        self.children: list[ChildSpec] = graph_children(options, share_directory)
        self.names = node_names(self.children)
        self.group = ProcessGroup(log_dir=log_dir)
        self.startup_timeout_s = startup_timeout_s
        self.watcher: GraphWatcher | None = None
        self.network = network

    def __enter__(self) -> RunningGraph:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.stop()

    def start(self) -> ChildExit | None:
        """Start every node and wait until all are visible (a node that died is returned)."""
        children = self.children
        if self.network is not None:
            self.network.create()
            environment = dds_environment(profile_file(HEARTBEAT_PROFILE))
            os.environ.update(environment)  # the watcher and what this process starts later
            self.group.env.update(environment)
            self.network.enter('desk')
            children = [ChildSpec(c.name, self.network.wrap(c.name, c.argv)) for c in children]
        self.watcher = GraphWatcher()
        self.group.start_all(children)
        return wait_until_up(self.group, self.watcher, self.names, self.startup_timeout_s)

    def stop(self) -> dict[str, int]:
        """Tear every process down (and the hosts); returns name -> exit code."""
        codes = self.group.stop()
        if self.watcher is not None:
            self.watcher.close()
            self.watcher = None
        if self.network is not None:
            self.network.destroy()
        return codes


def _initial_positions(args: argparse.Namespace) -> tuple[float, ...]:
    if args.scenario is not None:
        from hrm_planner.scenario import load_scenario  # the bring-up needs it only here

        return tuple(float(q) for q in load_scenario(args.scenario).q_initial_rad)
    return tuple(math.radians(v) for v in args.initial_deg)


def real_time_factor(text: str) -> float:
    """'max' -> 0.0 (unpaced), else the number."""
    if text.strip().lower() == 'max':
        return 0.0
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: a number or 'max'") from None


def build_parser() -> argparse.ArgumentParser:
    """The bring-up's command line."""
    parser = argparse.ArgumentParser(prog='bringup', description=__doc__.split('\n\n')[0])
    parser.add_argument(
        '--real-time-factor',
        type=real_time_factor,
        default=1.0,
        help="simulated seconds per wall second (1.0), or 'max': unpaced, as "
        'fast as the machine allows (the results are the same)',
    )
    parser.add_argument(
        '--expect',
        action='append',
        default=[],
        metavar='NODE',
        help='also wait for this node (e.g. operator_console) to join before '
        'simulated time starts',
    )
    parser.add_argument('--bag', default='', help='record the links into this bag folder')
    parser.add_argument('--no-monitor', action='store_true', help='without the bus monitor')
    start = parser.add_mutually_exclusive_group()
    start.add_argument(
        '--scenario', type=Path, default=None, help="start the joints at this scenario's q_initial"
    )
    start.add_argument(
        '--initial-deg',
        type=float,
        nargs=7,
        default=list(PAPER_INITIAL_DEG),
        metavar='Q',
        help="initial joint angles [deg] (default: the paper's)",
    )
    parser.add_argument(
        '--log-dir',
        type=Path,
        default=None,
        help='one log file per node here (default: a new temporary folder)',
    )
    parser.add_argument(
        '--startup-timeout',
        type=float,
        default=60.0,
        help='wall seconds for every node to appear (60)',
    )
    parser.add_argument(
        '--free-running',
        action='store_true',
        help='no lockstep: every node on the wall clock, no sim clock (late '
        'answers count as late answers, as on real hardware)',
    )
    parser.add_argument(
        '--hosts',
        choices=HOST_MODES,
        default='one',
        help="'split': three hosts in network namespaces (desk, inspection, "
        "rig; needs root); 'one' (default): this machine's network",
    )
    parser.add_argument(
        '--link-loss',
        type=float,
        default=0.0,
        metavar='PCT',
        help='with --hosts split: drop this share of the packets each host '
        'receives on its link (0)',
    )
    parser.add_argument(
        '--netem',
        default='',
        metavar='ARGS',
        help='with --hosts split: tc netem arguments for every link, e.g. '
        "'delay 5ms 1ms reorder 25%%' (needs the kernel's netem)",
    )
    parser.add_argument(
        '--no-vr', action='store_true', help='without the end camera and the VR overlay'
    )
    parser.add_argument(
        '--viewer',
        action='store_true',
        help='with the live 3-D viewer (a web page on 127.0.0.1; URL printed)',
    )
    parser.add_argument(
        '--clean-up',
        action='store_true',
        help='only delete the namespaces left by a split bring-up that was killed, and exit',
    )
    return parser


def network_for(hosts: str, link_loss_percent: float, netem: str = '') -> SplitNetwork | None:
    """The split network for --hosts/--link-loss/--netem (None on one host); BringupError when
    the combination makes no sense."""
    if hosts == 'one':
        if link_loss_percent or netem:
            raise BringupError('--link-loss and --netem need --hosts split (links between hosts)')
        return None
    return SplitNetwork(link_loss_percent, netem=netem)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of `ros2 run hrm_bringup bringup`."""
    argv = list(sys.argv if argv is None else argv)
    args = build_parser().parse_args(remove_ros_args(argv)[1:])
    if args.clean_up:
        removed = remove_stale()
        print(
            f'removed {len(removed)} namespaces of killed split bring-ups'
            + (f': {", ".join(removed)}' if removed else ''),
            flush=True,
        )
        return 0
    try:
        network = network_for(args.hosts, args.link_loss, args.netem)
        options = GraphOptions(
            real_time_factor=args.real_time_factor,
            bag_path=args.bag,
            monitor=not args.no_monitor,
            initial_positions_rad=_initial_positions(args),
            extra_participants=tuple(args.expect),
            lockstep=not args.free_running,
            vr=not args.no_vr,
            viewer=args.viewer,
        )
    except (BringupError, OSError, ValueError) as error:
        print(f'bringup: {error}', file=sys.stderr)
        return EXIT_USAGE
    log_dir = args.log_dir or Path(tempfile.mkdtemp(prefix='hrm_bringup_'))
    stopping: list[int] = []

    def on_signal(signum: int, _frame: object) -> None:
        stopping.append(signum)

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    graph = RunningGraph(options, log_dir, args.startup_timeout, network)
    code = 0
    try:
        print(f'starting {len(graph.children)} nodes (logs in {log_dir})', flush=True)
        died = graph.start()
        if network is not None:
            print(
                f'hosts (run a command on one: tools/on_host HOST COMMAND ...):\n'
                f'{network.describe([c.name for c in graph.children])}',
                flush=True,
            )
        if died is None and not stopping:
            print(f'all {len(graph.names)} nodes up', flush=True)
        while died is None and not stopping:
            time.sleep(0.1)
            died = graph.group.poll()
        if died is not None:
            print(f'{died.describe()}: stopping the graph', flush=True)
            code = EXIT_NODE_DIED
    except BringupError as error:
        print(f'bringup: {error}: stopping the graph', file=sys.stderr, flush=True)
        code = EXIT_NOT_UP
    except ExternalShutdownException:
        pass
    finally:
        graph.stop()
        print('graph stopped', flush=True)
    return code


if __name__ == '__main__':
    sys.exit(main())
