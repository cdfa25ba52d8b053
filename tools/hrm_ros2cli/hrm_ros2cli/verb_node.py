"""`ros2 node list|info` with ros2cli's output format."""

import argparse
import sys
from collections.abc import Callable

from rclpy.action import (
    get_action_client_names_and_types_by_node,
    get_action_server_names_and_types_by_node,
)
from rclpy.node import Node
from rclpy.topic_or_service_is_hidden import topic_or_service_is_hidden

from hrm_ros2cli.graph import (
    CliNode,
    NamesAndTypes,
    add_node_arguments,
    get_node_names,
    node_exists,
    wait_until,
)

_NONUNIQUE_WARNING = (
    'There are {num_nodes} nodes in the graph with the exact name '
    '"{node_name}". You are seeing information about only one of them.'
)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The `ros2 node` verbs."""
    verbs = parser.add_subparsers(dest='verb', metavar='verb', required=True)
    p = verbs.add_parser('list', help='Output a list of available nodes')
    add_node_arguments(p)
    p.add_argument('-a', '--all', action='store_true', help='Display all nodes even hidden ones')
    p.add_argument(
        '-c',
        '--count-nodes',
        action='store_true',
        help='Only display the number of nodes discovered',
    )
    p.set_defaults(verb_main=main_list)
    p = verbs.add_parser('info', help='Output information about a node')
    add_node_arguments(p)
    p.add_argument('node_name', help='Node name to request information')
    p.add_argument(
        '--include-hidden',
        action='store_true',
        help='Display hidden topics, services, and actions as well',
    )
    p.set_defaults(verb_main=main_info)


def main(args: argparse.Namespace) -> int | str | None:
    """Dispatch to the selected verb."""
    return args.verb_main(args)


def main_list(args: argparse.Namespace) -> None:
    """`ros2 node list`: sorted full names, hidden nodes with -a; the CLI's own node never."""
    with CliNode(args) as node:
        names = get_node_names(node, include_hidden=args.all)
    if args.count_nodes:
        print(len(names))
    elif names:
        print(*(n.full_name for n in names), sep='\n')


def _by_node(
    query: Callable[[str, str], list[tuple[str, list[str]]]],
    name: str,
    namespace: str,
    include_hidden: bool,
) -> list[NamesAndTypes]:
    return [
        NamesAndTypes(n, list(t))
        for n, t in query(name, namespace)
        if include_hidden or not topic_or_service_is_hidden(n)
    ]


def _print_section(title: str, entries: list[NamesAndTypes]) -> None:
    print(f'  {title}:')
    print(*[f'    {e.name}: {", ".join(e.types)}' for e in entries], sep='\n')


def main_info(args: argparse.Namespace) -> str | None:
    """`ros2 node info`: the node's endpoints in ros2cli's six sections."""
    with CliNode(args, wait_for_discovery=False) as node:
        wait_until(node, node_exists(args.node_name, include_hidden=args.include_hidden))
        matches = [
            n
            for n in get_node_names(node, include_hidden=args.include_hidden)
            if n.full_name == args.node_name
        ]
        if not matches:
            return f"Unable to find node '{args.node_name}'"
        if len(matches) > 1:
            print(
                _NONUNIQUE_WARNING.format(num_nodes=len(matches), node_name=args.node_name),
                file=sys.stderr,
            )
        target = matches[0]
        hidden = args.include_hidden
        print(args.node_name)
        sections: list[tuple[str, Callable[[Node, str, str], list]]] = [
            ('Subscribers', lambda n, a, b: n.get_subscriber_names_and_types_by_node(a, b)),
            ('Publishers', lambda n, a, b: n.get_publisher_names_and_types_by_node(a, b)),
            ('Service Servers', lambda n, a, b: n.get_service_names_and_types_by_node(a, b)),
            ('Service Clients', lambda n, a, b: n.get_client_names_and_types_by_node(a, b)),
            ('Action Servers', get_action_server_names_and_types_by_node),
            ('Action Clients', get_action_client_names_and_types_by_node),
        ]
        for title, query in sections:
            entries = _by_node(
                lambda a, b, q=query: q(node, a, b), target.name, target.namespace, hidden
            )
            _print_section(title, entries)
    return None
