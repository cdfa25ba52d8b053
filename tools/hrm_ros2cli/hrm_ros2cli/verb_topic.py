"""`ros2 topic list|info|type|echo|hz|pub` with ros2cli's options and output format."""

import argparse
import time
from collections.abc import Callable
from typing import Any

import rclpy
import yaml
from rclpy.clock import Clock, ClockType
from rclpy.duration import Duration
from rclpy.event_handler import SubscriptionEventCallbacks, UnsupportedEventTypeError
from rclpy.node import Node
from rclpy.qos import QoSPresetProfiles, QoSReliabilityPolicy, qos_profile_sensor_data
from rclpy.task import Future

from hrm_ros2cli import message_yaml, qos_options
from hrm_ros2cli.errors import Ros2CliError
from hrm_ros2cli.graph import (
    CliNode,
    add_node_arguments,
    get_topic_names_and_types,
    get_topic_type,
    topic_published,
    wait_until,
)
from hrm_ros2cli.rate_stats import DEFAULT_WINDOW_SIZE, RateMonitor
from hrm_ros2cli.type_lookup import get_message_class

DEFAULT_TRUNCATE_LENGTH = 128
ACK_TIMEOUT_S = 2.0
_WAIT_POLL_S = 0.1


def _unsigned_int(text: str) -> int:
    value = int(text)
    if value < 0:
        raise argparse.ArgumentTypeError('value must be non-negative integer')
    return value


def _positive_float(text: str) -> float:
    value = float(text)
    if value <= 0:
        raise argparse.ArgumentTypeError('value must be positive')
    return value


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The `ros2 topic` verbs."""
    verbs = parser.add_subparsers(dest='verb', metavar='verb', required=True)

    p = verbs.add_parser('list', help='Output a list of available topics')
    add_node_arguments(p)
    p.add_argument(
        '-t', '--show-types', action='store_true', help='Additionally show the topic type'
    )
    p.add_argument(
        '-c',
        '--count-topics',
        action='store_true',
        help='Only display the number of topics discovered',
    )
    p.add_argument(
        '--include-hidden-topics', action='store_true', help='Consider hidden topics as well'
    )
    p.add_argument(
        '-v', '--verbose', action='store_true', help='List full details about each topic'
    )
    p.set_defaults(verb_main=main_list)

    p = verbs.add_parser('info', help='Print information about a topic')
    add_node_arguments(p)
    p.add_argument('topic_name', help="Name of the ROS topic to get info (e.g. '/chatter')")
    p.add_argument(
        '-v',
        '--verbose',
        action='store_true',
        help='Prints detailed information like the node name, node namespace, '
        'topic type, GUID and QoS Profile of the publishers and subscribers',
    )
    p.set_defaults(verb_main=main_info)

    p = verbs.add_parser('type', help="Print a topic's type")
    add_node_arguments(p)
    p.add_argument('topic_name', help="Name of the ROS topic to get type (e.g. '/chatter')")
    p.set_defaults(verb_main=main_type)

    p = verbs.add_parser('echo', help='Output messages from a topic')
    add_node_arguments(p)
    p.add_argument('topic_name', help="Name of the ROS topic to listen to (e.g. '/chatter')")
    p.add_argument(
        'message_type', nargs='?', help="Type of the ROS message (e.g. 'std_msgs/msg/String')"
    )
    qos_options.add_qos_arguments(p, 'subscribe', 'sensor_data')
    p.add_argument(
        '--csv', action='store_true', help='Output all recursive fields separated by commas'
    )
    p.add_argument(
        '--field',
        type=str,
        default=None,
        help="Echo a selected field of a message. Use '.' to select sub-fields.",
    )
    p.add_argument(
        '--full-length',
        '-f',
        action='store_true',
        help="Output all elements for arrays, bytes and strings longer than '--truncate-length'",
    )
    p.add_argument(
        '--truncate-length',
        '-l',
        type=_unsigned_int,
        default=DEFAULT_TRUNCATE_LENGTH,
        help='The length to truncate arrays, bytes, and string to (default: %(default)s)',
    )
    p.add_argument('--no-arr', action='store_true', help="Don't print array fields of messages")
    p.add_argument('--no-str', action='store_true', help="Don't print string fields of messages")
    p.add_argument(
        '--flow-style',
        action='store_true',
        help='Print collections in the flow style (not available with csv format)',
    )
    p.add_argument(
        '--no-lost-messages', action='store_true', help="Don't report when a message is lost"
    )
    p.add_argument(
        '--once', action='store_true', help='Print the first message received and then exit.'
    )
    p.add_argument(
        '--timeout',
        metavar='N',
        type=_positive_float,
        default=None,
        help='Set a timeout in seconds for waiting',
    )
    p.set_defaults(verb_main=main_echo)

    p = verbs.add_parser('hz', help='Print the average publishing rate to screen')
    add_node_arguments(p)
    p.add_argument('topic_name', help="Name of the ROS topic to listen to (e.g. '/chatter')")
    p.add_argument(
        '--window',
        '-w',
        dest='window_size',
        type=_unsigned_int,
        default=DEFAULT_WINDOW_SIZE,
        metavar='WINDOW',
        help='window size, in # of messages, for calculating rate (default: %(default)s)',
    )
    p.add_argument(
        '--filter',
        dest='filter_expr',
        default=None,
        metavar='EXPR',
        help='only measure messages matching the specified Python expression',
    )
    p.add_argument(
        '--wall-time',
        dest='use_wtime',
        action='store_true',
        help='calculates rate using wall time which can be helpful when clock is '
        'not published during simulation',
    )
    p.set_defaults(verb_main=main_hz)

    p = verbs.add_parser('pub', help='Publish a message to a topic')
    p.add_argument('topic_name', help="Name of the ROS topic to publish to (e.g. '/chatter')")
    p.add_argument('message_type', help="Type of the ROS message (e.g. 'std_msgs/String')")
    p.add_argument(
        'values',
        nargs='?',
        default='{}',
        help="Values to fill the message with in YAML format (e.g. 'data: Hello "
        "World'), otherwise the message will be published with default values",
    )
    p.add_argument(
        '-r',
        '--rate',
        metavar='N',
        type=_positive_float,
        default=1.0,
        help='Publishing rate in Hz (default: 1)',
    )
    p.add_argument(
        '-p',
        '--print',
        metavar='N',
        type=int,
        default=1,
        help='Only print every N-th published message (default: 1)',
    )
    group = p.add_mutually_exclusive_group()
    group.add_argument('-1', '--once', action='store_true', help='Publish one message and exit')
    group.add_argument(
        '-t',
        '--times',
        type=_unsigned_int,
        default=0,
        help='Publish this number of times and then exit',
    )
    p.add_argument(
        '-w',
        '--wait-matching-subscriptions',
        type=_unsigned_int,
        default=None,
        help='Wait until finding the specified number of matching subscriptions. '
        'Defaults to 1 when using "-1"/"--once"/"--times", otherwise 0.',
    )
    p.add_argument(
        '--max-wait-time-secs',
        type=_positive_float,
        default=None,
        help='Maximum wait time in seconds for --wait-matching-subscriptions '
        '(default: wait endlessly)',
    )
    p.add_argument(
        '--keep-alive',
        metavar='N',
        type=_positive_float,
        default=0.1,
        help='Keep publishing node alive for N seconds after the last msg (default: 0.1)',
    )
    p.add_argument('-n', '--node-name', help='Name of the created publishing node')
    qos_options.add_qos_arguments(p, 'publish', 'default')
    add_node_arguments(p)
    p.set_defaults(verb_main=main_pub)


def main(args: argparse.Namespace) -> int | str | None:
    """Dispatch to the selected verb."""
    return args.verb_main(args)


def main_list(args: argparse.Namespace) -> None:
    """`ros2 topic list`: one topic per line, sorted, `-t` adds `[type]`."""
    with CliNode(args) as node:
        topics = get_topic_names_and_types(node, include_hidden=args.include_hidden_topics)
        counts = [
            (t, node.count_publishers(t.name), node.count_subscribers(t.name)) for t in topics
        ]
    if args.count_topics:
        print(len(topics))
    elif args.verbose:
        for is_pub in (True, False):
            print('\n' + ('Published' if is_pub else 'Subscribed') + ' topics:')
            for topic, pubs, subs in counts:
                count = pubs if is_pub else subs
                if count:
                    noun = ('publisher' if is_pub else 'subscriber') + ('s' if count > 1 else '')
                    print(f' * {topic.name} [{", ".join(topic.types)}] {count} {noun}')
    else:
        for topic in topics:
            print(f'{topic.name} [{", ".join(topic.types)}]' if args.show_types else topic.name)


def main_info(args: argparse.Namespace) -> str | None:
    """`ros2 topic info`: type and endpoint counts, `-v` the endpoint blocks rclpy formats."""
    with CliNode(args, wait_for_discovery=False) as node:
        wait_until(
            node,
            lambda n: any(
                t.name == args.topic_name
                for t in get_topic_names_and_types(n, include_hidden=True)
            ),
        )
        for name, types in get_topic_names_and_types(node, include_hidden=True):  # noqa: B007
            if name == args.topic_name:
                break
        else:
            return f"Unknown topic '{args.topic_name}'"
        line_end = '\n\n' if args.verbose else '\n'
        print(f'Type: {types[0] if len(types) == 1 else types}', end=line_end)
        print(f'Publisher count: {node.count_publishers(name)}', end=line_end)
        if args.verbose:
            for info in node.get_publishers_info_by_topic(name):
                print(info, end=line_end)
        print(f'Subscription count: {node.count_subscribers(name)}', end=line_end)
        if args.verbose:
            for info in node.get_subscriptions_info_by_topic(name):
                print(info, end=line_end)
    return None


def main_type(args: argparse.Namespace) -> int | None:
    """`ros2 topic type`: the topic's types, one a line; exit 1 for an unknown topic."""
    with CliNode(args, wait_for_discovery=False) as node:
        wait_until(
            node,
            lambda n: (
                n.count_publishers(args.topic_name) > 0 or n.count_subscribers(args.topic_name) > 0
            ),
        )
        for name, types in get_topic_names_and_types(node, include_hidden=True):
            if name == args.topic_name:
                print(*types, sep='\n')
                return None
    return 1


def _resolve_message_class(node: Node, topic_name: str, type_name: str | None) -> Any:
    if type_name is not None:
        return get_message_class(type_name)
    discovered = get_topic_type(node, topic_name)
    if discovered is None:
        print(f'WARNING: topic [{topic_name}] does not appear to be published yet')
        raise Ros2CliError('Could not determine the type for the passed topic')
    return get_message_class(discovered)


def _select_field(msg: Any, field_path: list[str]) -> Any:
    selected = msg
    for name in field_path:
        try:
            selected = getattr(selected, name)
        except AttributeError as error:
            raise Ros2CliError(f"Invalid field '{'.'.join(field_path)}': {error}") from error
    return selected


def _message_lost(status: Any) -> None:
    print(
        'A message was lost!!!\n\ttotal count change:'
        f'{status.total_count_change}\n\ttotal count: {status.total_count}',
        end='---\n',
    )


def main_echo(args: argparse.Namespace) -> None:
    """`ros2 topic echo`: YAML documents separated by `---`, with a publisher-compatible QoS."""
    field_path = None
    if args.field is not None:
        field_path = [p for p in args.field.split('.') if p]
        if not field_path:
            raise Ros2CliError(f"Invalid field value '{args.field}'")
    truncate_length = None if args.full_length else args.truncate_length

    def on_message(msg: Any) -> None:
        selected = msg if field_path is None else _select_field(msg, field_path)
        if done is not None and args.once:
            done.set_result(True)
        if not hasattr(selected, '__slots__'):
            print(selected, end='\n---\n')
        elif args.csv:
            print(
                message_yaml.message_to_csv(
                    selected,
                    truncate_length=truncate_length,
                    no_arr=args.no_arr,
                    no_str=args.no_str,
                )
            )
        else:
            print(
                message_yaml.message_to_yaml(
                    selected,
                    truncate_length=truncate_length,
                    no_arr=args.no_arr,
                    no_str=args.no_str,
                    flow_style=args.flow_style,
                ),
                end='---\n',
            )

    done: Future | None = Future() if (args.once or args.timeout) else None
    with CliNode(args, wait_for_discovery=args.message_type is not None) as node:
        if args.message_type is None:
            wait_until(node, topic_published(args.topic_name))
        if qos_options.qos_overridden(args):
            qos = qos_options.profile_from_args(args)
        else:
            qos, warnings = qos_options.compatible_subscription_qos(
                QoSPresetProfiles.get_from_short_key(args.qos_profile),
                node.get_publishers_info_by_topic(args.topic_name),
            )
            for warning in warnings:
                print(warning)
        message_class = _resolve_message_class(node, args.topic_name, args.message_type)
        if args.timeout is not None:
            node.create_timer(args.timeout, lambda: done.done() or done.set_result(True))
        callbacks = (
            None
            if args.no_lost_messages
            else SubscriptionEventCallbacks(message_lost=_message_lost)
        )
        try:
            node.create_subscription(
                message_class, args.topic_name, on_message, qos, event_callbacks=callbacks
            )
        except UnsupportedEventTypeError:
            node.create_subscription(message_class, args.topic_name, on_message, qos)
        if done is not None:
            rclpy.spin_until_future_complete(node, done)
        else:
            rclpy.spin(node)


def _filter_function(expression: str | None) -> Callable[[Any], bool] | None:
    if not expression:
        return None
    code = compile(expression, '<filter>', 'eval')
    return lambda m: bool(eval(code, {}, {'m': m}))


def main_hz(args: argparse.Namespace) -> None:
    """`ros2 topic hz`: an `average rate` report about once a second until interrupted."""
    accept = _filter_function(args.filter_expr)
    monitor = RateMonitor(max(args.window_size, 1))
    wall_clock = Clock(clock_type=ClockType.SYSTEM_TIME)
    with CliNode(args) as node:
        message_type = get_topic_type(node, args.topic_name)
        if message_type is None:
            print(f'WARNING: topic [{args.topic_name}] does not appear to be published yet')
        while message_type is None and rclpy.ok():
            rclpy.spin_once(node, timeout_sec=_WAIT_POLL_S)
            message_type = get_topic_type(node, args.topic_name)
        clock = wall_clock if args.use_wtime else node.get_clock()

        def on_message(msg: Any) -> None:
            if accept is not None and not accept(msg):
                return
            monitor.add(clock.now().nanoseconds)
            if monitor.time_reset:
                print('time has reset, resetting counters')

        node.create_subscription(
            get_message_class(message_type), args.topic_name, on_message, qos_profile_sensor_data
        )
        while rclpy.ok():
            rclpy.spin_once(node, timeout_sec=_WAIT_POLL_S)
            stats = monitor.report()
            if stats is not None:
                print(stats.format())


def main_pub(args: argparse.Namespace) -> str | None:
    """`ros2 topic pub`: wait for subscribers if asked, then publish at --rate."""
    qos = qos_options.profile_from_args(args)
    times = 1 if args.once else args.times
    if args.wait_matching_subscriptions is None and args.max_wait_time_secs is not None:
        return '--max-wait-time-secs option is only effective with --wait-matching-subscriptions'
    wait_for = args.wait_matching_subscriptions
    if wait_for is None:
        wait_for = int(times != 0)
    message_class = get_message_class(args.message_type)
    try:
        values = yaml.safe_load(args.values)
    except yaml.YAMLError as error:
        return f'The passed value is not valid YAML: {error}'
    if not isinstance(values, dict):
        return 'The passed value needs to be a dictionary in YAML format'
    msg = message_class()
    stamp_setters = message_yaml.set_message_fields(
        msg, values, expand_header_auto=True, expand_time_now=True
    )
    with CliNode(args, node_name=args.node_name) as node:
        publisher = node.create_publisher(message_class, args.topic_name, qos)
        waited_s = 0.0
        ticks = 0
        while publisher.get_subscription_count() < wait_for:
            if ticks % 10 == 0:
                print(f'Waiting for at least {wait_for} matching subscription(s)...')
            if args.max_wait_time_secs is not None and waited_s >= args.max_wait_time_secs:
                return (
                    f'Timed out waiting for subscribers: Expected {wait_for} subcribers '
                    f'but only got {publisher.get_subscription_count()} subscribers'
                )
            ticks += 1
            time.sleep(_WAIT_POLL_S)
            waited_s += _WAIT_POLL_S
        print('publisher: beginning loop')
        count = 0

        def publish_once() -> None:
            nonlocal count
            stamp = node.get_clock().now().to_msg()
            for setter in stamp_setters:
                setter(stamp)
            count += 1
            if args.print and count % args.print == 0:
                print(f'publishing #{count}: {msg!r}\n')
            publisher.publish(msg)

        publish_once()
        if times != 1:
            timer = node.create_timer(1.0 / args.rate, publish_once)
            while (times == 0 or count < times) and rclpy.ok():
                rclpy.spin_once(node)
            node.destroy_timer(timer)
        if qos.reliability == QoSReliabilityPolicy.RELIABLE:
            # a subscriber that matched us a moment ago may not know us yet: wait for its ack
            publisher.wait_for_all_acked(Duration(seconds=ACK_TIMEOUT_S))
        time.sleep(args.keep_alive)  # let the last message reach the wire, as ros2cli does
    return None
