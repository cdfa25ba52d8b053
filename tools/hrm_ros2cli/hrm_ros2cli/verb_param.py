"""`ros2 param list|get|set` through the node's own parameter services.

The services are rcl_interfaces/srv/ListParameters, GetParameters and SetParameters under
`<node>/...`, the ones every rclpy/rclcpp node offers; nothing is cached or guessed.
"""

import argparse
import re
import sys
from typing import Any

import rclpy
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import DescribeParameters, GetParameters, ListParameters, SetParameters
from rclpy.node import Node
from rclpy.parameter import get_parameter_value

from hrm_ros2cli.errors import Ros2CliError
from hrm_ros2cli.graph import (
    CliNode,
    NodeName,
    absolute_node_name,
    add_node_arguments,
    get_node_names,
    require_node,
)

SERVICE_TIMEOUT_S = 5.0

_TYPE_NAMES = {
    ParameterType.PARAMETER_BOOL: 'boolean',
    ParameterType.PARAMETER_INTEGER: 'integer',
    ParameterType.PARAMETER_DOUBLE: 'double',
    ParameterType.PARAMETER_STRING: 'string',
    ParameterType.PARAMETER_BYTE_ARRAY: 'byte array',
    ParameterType.PARAMETER_BOOL_ARRAY: 'boolean array',
    ParameterType.PARAMETER_INTEGER_ARRAY: 'integer array',
    ParameterType.PARAMETER_DOUBLE_ARRAY: 'double array',
    ParameterType.PARAMETER_STRING_ARRAY: 'string array',
    ParameterType.PARAMETER_NOT_SET: 'not set',
}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The `ros2 param` verbs."""
    verbs = parser.add_subparsers(dest='verb', metavar='verb', required=True)
    p = verbs.add_parser('list', help='Output a list of available parameters')
    add_node_arguments(p)
    p.add_argument('node_name', nargs='?', help='Name of the ROS node')
    p.add_argument('--filter', help='Only parameters matching the regex expression are shown')
    p.add_argument(
        '--include-hidden-nodes', action='store_true', help='Consider hidden nodes as well'
    )
    p.add_argument(
        '--param-prefixes',
        nargs='+',
        default=[],
        help='Only list parameters with the provided prefixes',
    )
    p.add_argument(
        '--param-type', action='store_true', help='Print parameter types with parameter names'
    )
    p.set_defaults(verb_main=main_list)
    p = verbs.add_parser('get', help='Get parameter')
    add_node_arguments(p)
    p.add_argument('node_name', help='Name of the ROS node')
    p.add_argument(
        '--include-hidden-nodes', action='store_true', help='Consider hidden nodes as well'
    )
    p.add_argument('parameter_name', help='Name of the parameter')
    p.add_argument('--hide-type', action='store_true', help='Hide the type information')
    p.set_defaults(verb_main=main_get)
    p = verbs.add_parser('set', help='Set parameter')
    add_node_arguments(p)
    p.add_argument('node_name', help='Name of the ROS node')
    p.add_argument(
        '--include-hidden-nodes', action='store_true', help='Consider hidden nodes as well'
    )
    p.add_argument('parameter_name', help='Name of the parameter')
    p.add_argument('value', help='Value of the parameter')
    p.set_defaults(verb_main=main_set)


def main(args: argparse.Namespace) -> int | str | None:
    """Dispatch to the selected verb."""
    return args.verb_main(args)


def call_service(node: Node, service_type: Any, service_name: str, request: Any) -> Any:
    """Call a service of another node and return its response; fail on timeout or error."""
    client = node.create_client(service_type, service_name)
    try:
        if not client.wait_for_service(timeout_sec=SERVICE_TIMEOUT_S):
            raise Ros2CliError(f"Wait for service '{service_name}' timed out")
        future = client.call_async(request)
        rclpy.spin_until_future_complete(node, future, timeout_sec=SERVICE_TIMEOUT_S)
        if not future.done():
            raise Ros2CliError(f"Service call '{service_name}' timed out")
        response = future.result()
        if response is None:
            raise Ros2CliError(
                f"Exception while calling service '{service_name}': {future.exception()}"
            )
        return response
    finally:
        node.destroy_client(client)


def parameter_label_and_value(value: ParameterValue) -> tuple[str, Any]:
    """ros2cli's label ('Integer value is:') and the printable value of a ParameterValue."""
    kinds = {
        ParameterType.PARAMETER_BOOL: ('Boolean value is:', value.bool_value),
        ParameterType.PARAMETER_INTEGER: ('Integer value is:', value.integer_value),
        ParameterType.PARAMETER_DOUBLE: ('Double value is:', value.double_value),
        ParameterType.PARAMETER_STRING: ('String value is:', value.string_value),
        ParameterType.PARAMETER_BYTE_ARRAY: ('Byte values are:', value.byte_array_value),
        ParameterType.PARAMETER_BOOL_ARRAY: ('Boolean values are:', value.bool_array_value),
        ParameterType.PARAMETER_INTEGER_ARRAY: (
            'Integer values are:',
            value.integer_array_value.tolist(),
        ),
        ParameterType.PARAMETER_DOUBLE_ARRAY: (
            'Double values are:',
            value.double_array_value.tolist(),
        ),
        ParameterType.PARAMETER_STRING_ARRAY: ('String values are:', value.string_array_value),
        ParameterType.PARAMETER_NOT_SET: ('Parameter not set.', None),
    }
    if value.type not in kinds:
        raise Ros2CliError(f"Unknown parameter type '{value.type}'")
    return kinds[value.type]


def main_list(args: argparse.Namespace) -> None:
    """`ros2 param list [node]`: sorted names per node, indented by two spaces."""
    regex = re.compile(args.filter) if args.filter else None
    with CliNode(args, wait_for_discovery=not args.node_name) as node:
        if args.node_name:
            targets: list[NodeName] = [
                require_node(node, args.node_name, include_hidden=args.include_hidden_nodes)
            ]
        else:
            targets = get_node_names(node, include_hidden=args.include_hidden_nodes)
        for target in targets:
            request = ListParameters.Request(prefixes=args.param_prefixes)
            try:
                response = call_service(
                    node, ListParameters, f'{target.full_name}/list_parameters', request
                )
            except Ros2CliError as error:
                print(
                    f"Exception while calling service of node '{target.full_name}': {error}",
                    file=sys.stderr,
                )
                continue
            names = sorted(response.result.names)
            if regex is not None:
                names = [n for n in names if regex.match(n)]
            if not args.node_name and names:
                print(f'{target.full_name}:')
            types: dict[str, str] = {}
            if args.param_type and names:
                described = call_service(
                    node,
                    DescribeParameters,
                    f'{target.full_name}/describe_parameters',
                    DescribeParameters.Request(names=names),
                )
                types = {
                    d.name: _TYPE_NAMES.get(d.type, str(d.type)) for d in described.descriptors
                }
            for name in names:
                print(f'  {name} (type: {types[name]})' if args.param_type else f'  {name}')


def main_get(args: argparse.Namespace) -> str | None:
    """`ros2 param get`: 'Integer value is: 5' and the like."""
    with CliNode(args, wait_for_discovery=False) as node:
        target = require_node(node, args.node_name, include_hidden=args.include_hidden_nodes)
        response = call_service(
            node,
            GetParameters,
            f'{target.full_name}/get_parameters',
            GetParameters.Request(names=[args.parameter_name]),
        )
    if not response.values:
        return 'Parameter not set'
    label, value = parameter_label_and_value(response.values[0])
    if args.hide_type:
        print(value)
    elif value is None:
        print(label)
    else:
        print(label, value)
    return None


def main_set(args: argparse.Namespace) -> str | int | None:
    """`ros2 param set`: the value's type is guessed from YAML as ros2cli does."""
    parameter = Parameter(
        name=args.parameter_name, value=get_parameter_value(string_value=args.value)
    )
    with CliNode(args, wait_for_discovery=False) as node:
        target = require_node(
            node, absolute_node_name(args.node_name), include_hidden=args.include_hidden_nodes
        )
        response = call_service(
            node,
            SetParameters,
            f'{target.full_name}/set_parameters',
            SetParameters.Request(parameters=[parameter]),
        )
    result = response.results[0]
    if result.successful:
        print('Set parameter successful' + (f': {result.reason}' if result.reason else ''))
        return None
    print(
        'Setting parameter failed' + (f': {result.reason}' if result.reason else ''),
        file=sys.stderr,
    )
    return 1
