"""The CLI's own node and the ROS graph queries every verb shares.

Like ros2cli without a daemon, each command starts a hidden node `_ros2cli_<pid>` and spins
it until discovery has settled (at least --spin-time, then until the graph has been unchanged
for a moment, at most a few seconds), so a node started just before is seen. Discovery between
processes started in quick succession can take a few seconds here (Fast DDS re-announcement),
so verbs that name a node or topic also wait for that target (`wait_until`, up to 6 s), and a
listing spins 2 s by default (measured: 1 s showed 2 of the rig's 12 nodes, 2 s all of them).
"""

import argparse
import os
import time
from collections.abc import Callable
from types import TracebackType
from typing import Any, NamedTuple

import rclpy
from rclpy.exceptions import InvalidTopicNameException
from rclpy.expand_topic_name import expand_topic_name as rcl_expand
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.topic_or_service_is_hidden import topic_or_service_is_hidden
from rclpy.validate_full_topic_name import validate_full_topic_name

from hrm_ros2cli.errors import Ros2CliError

NODE_NAME_PREFIX = '_ros2cli'
HIDDEN_NODE_PREFIX = '_'
DEFAULT_SPIN_TIME_S = 2.0  # a new participant meets a dozen running ones in ~1.5 s here
GRAPH_STABLE_S = 1.0  # on a loaded host discovery arrives in bursts more than 0.3 s apart
MAX_DISCOVERY_S = 6.0  # an empty graph is waited for this long: discovery may not have begun
TARGET_TIMEOUT_S = 6.0  # a named node or topic: Fast DDS on a busy host has taken 2.4 s
_POLL_S = 0.05


class NodeName(NamedTuple):
    """A node's name, namespace and full name ('/ns/name')."""

    name: str
    namespace: str
    full_name: str


class NamesAndTypes(NamedTuple):
    """A topic, service or action name with its types."""

    name: str
    types: list[str]


def add_node_arguments(parser: argparse.ArgumentParser) -> None:
    """Options ros2cli gives every graph verb (--no-daemon is accepted: there is no daemon)."""
    parser.add_argument(
        '--spin-time',
        type=float,
        default=DEFAULT_SPIN_TIME_S,
        help='Spin time in seconds to wait for discovery (default: %(default)s)',
    )
    parser.add_argument(
        '-s', '--use-sim-time', action='store_true', help='Enable ROS simulation time'
    )
    parser.add_argument(
        '--no-daemon',
        action='store_true',
        help='Do not spawn nor use an already running daemon (always the case here)',
    )


def full_node_name(name: str, namespace: str) -> str:
    """'/ns' + '/' + name, without doubling the slash of the root namespace."""
    return namespace + ('' if namespace.endswith('/') else '/') + name


def absolute_node_name(node_name: str) -> str:
    """A node name given without the leading slash is taken from the root namespace."""
    return node_name if node_name.startswith('/') else '/' + node_name


def split_full_node_name(full_name: str) -> tuple[str, str]:
    """Return (name, namespace) of '/ns/name'."""
    namespace, _, name = absolute_node_name(full_name).rpartition('/')
    return name, namespace or '/'


class CliNode:
    """Context manager: init rclpy, create the hidden CLI node, wait for discovery, clean up."""

    def __init__(
        self,
        args: argparse.Namespace,
        *,
        node_name: str | None = None,
        wait_for_discovery: bool = True,
    ) -> None:
        self._spin_time_s = float(getattr(args, 'spin_time', DEFAULT_SPIN_TIME_S))
        self._use_sim_time = bool(getattr(args, 'use_sim_time', False))
        self._node_name = node_name or f'{NODE_NAME_PREFIX}_{os.getpid()}'
        self._wait = wait_for_discovery
        self.node: Node | None = None

    def __enter__(self) -> Node:
        rclpy.init(args=[])
        self.node = rclpy.create_node(
            self._node_name,
            start_parameter_services=False,
            parameter_overrides=[Parameter('use_sim_time', value=self._use_sim_time)],
        )
        if self._wait:
            self._spin_until_discovered()
        return self.node

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        traceback: TracebackType | None,
    ) -> None:
        if self.node is not None:
            self.node.destroy_node()
        rclpy.try_shutdown()

    def _spin_until_discovered(self) -> None:
        """Spin at least --spin-time, then until the graph stops changing (bounded)."""
        assert self.node is not None
        _spin_until_settled(self.node, self._spin_time_s, max(MAX_DISCOVERY_S, self._spin_time_s))


def _spin_until_settled(node: Node, min_s: float, max_s: float) -> None:
    """Spin at least `min_s`, then until the graph has not changed for GRAPH_STABLE_S; a graph
    that shows no node but this one is not settled (discovery has not reached it yet) until
    `max_s`."""
    start = time.monotonic()
    last_change = start
    snapshot = _graph_snapshot(node)
    while True:
        rclpy.spin_once(node, timeout_sec=_POLL_S)
        now = time.monotonic()
        current = _graph_snapshot(node)
        if current != snapshot:
            snapshot, last_change = current, now
        alone = len(current[0]) <= 1
        if (now - start >= min_s and now - last_change >= GRAPH_STABLE_S and not alone) or (
            now - start >= max_s
        ):
            return


def wait_until(
    node: Node, predicate: Callable[[Node], bool], timeout_s: float = TARGET_TIMEOUT_S
) -> bool:
    """Spin until `predicate(node)` holds (then let the graph settle); False on timeout."""
    deadline = time.monotonic() + timeout_s
    while not predicate(node):
        if time.monotonic() >= deadline:
            return False
        rclpy.spin_once(node, timeout_sec=_POLL_S)
    _spin_until_settled(node, 0.0, 1.0)
    return True


def node_exists(full_name: str, *, include_hidden: bool = False) -> Callable[[Node], bool]:
    """Predicate for `wait_until`: the node `full_name` is in the graph."""
    return lambda node: any(
        n.full_name == full_name for n in get_node_names(node, include_hidden=include_hidden)
    )


def topic_published(topic_name: str) -> Callable[[Node], bool]:
    """Predicate for `wait_until`: the topic has at least one publisher."""
    return lambda node: node.count_publishers(topic_name) > 0


def _graph_snapshot(node: Node) -> tuple[Any, ...]:
    nodes = tuple(sorted(node.get_node_names_and_namespaces()))
    topics = tuple(sorted((n, tuple(t)) for n, t in node.get_topic_names_and_types()))
    services = tuple(sorted(n for n, _ in node.get_service_names_and_types()))
    return nodes, topics, services


def get_node_names(node: Node, *, include_hidden: bool = False) -> list[NodeName]:
    """Every node of the graph except the CLI's own, sorted by full name."""
    own = (node.get_name(), node.get_namespace())
    names = [
        NodeName(name, namespace, full_node_name(name, namespace))
        for name, namespace in node.get_node_names_and_namespaces()
        if (name, namespace) != own
        and name
        and (include_hidden or not name.startswith(HIDDEN_NODE_PREFIX))
    ]
    return sorted(names, key=lambda n: n.full_name)


def get_topic_names_and_types(node: Node, *, include_hidden: bool = False) -> list[NamesAndTypes]:
    """Every topic with its types, sorted by name; hidden topics only on request."""
    return sorted(
        (
            NamesAndTypes(name, list(types))
            for name, types in node.get_topic_names_and_types()
            if include_hidden or not topic_or_service_is_hidden(name)
        ),
        key=lambda t: t.name,
    )


def expand_topic_name(node: Node, topic_name: str) -> str:
    """Resolve a relative topic name against the CLI node's namespace, validating it."""
    try:
        expanded = rcl_expand(topic_name, node.get_name(), node.get_namespace())
        validate_full_topic_name(expanded)
    except (ValueError, InvalidTopicNameException) as error:
        raise Ros2CliError(str(error)) from error
    return expanded


def get_topic_type(node: Node, topic_name: str) -> str | None:
    """The single type of a topic, None when no endpoint is known; error for several."""
    expanded = expand_topic_name(node, topic_name)
    for name, types in get_topic_names_and_types(node, include_hidden=True):
        if name == expanded:
            if len(types) > 1:
                raise Ros2CliError(
                    f"Cannot echo topic '{topic_name}', as it contains more than one type: "
                    f'[{", ".join(types)}]'
                )
            return types[0]
    return None


def require_node(
    node: Node, node_name: str, *, include_hidden: bool = False, message: str = 'Node not found'
) -> NodeName:
    """Return the named node (waiting for it to be discovered) or fail with ros2cli's message."""
    full_name = absolute_node_name(node_name)
    wait_until(node, node_exists(full_name, include_hidden=include_hidden))
    for candidate in get_node_names(node, include_hidden=include_hidden):
        if candidate.full_name == full_name:
            return candidate
    raise Ros2CliError(message)
