"""The --qos-* options of `ros2 topic echo/pub` and ros2cli's choice of a compatible QoS.

An echo that asks for exactly what every discovered publisher offers receives from all of
them, including transient-local topics such as /robot_description.
"""

import argparse
from collections.abc import Sequence

from rclpy.duration import Duration
from rclpy.qos import (
    QoSDurabilityPolicy,
    QoSHistoryPolicy,
    QoSLivelinessPolicy,
    QoSPresetProfiles,
    QoSProfile,
    QoSReliabilityPolicy,
)
from rclpy.topic_endpoint_info import TopicEndpointInfo


def add_qos_arguments(parser: argparse.ArgumentParser, verb: str, default_profile: str) -> None:
    """Add ros2cli's --qos-profile/-depth/-history/-reliability/-durability/-liveliness."""
    parser.add_argument(
        '--qos-profile',
        choices=QoSPresetProfiles.short_keys(),
        default=default_profile,
        help=f'Quality of service preset profile to {verb} with (default: {default_profile})',
    )
    parser.add_argument(
        '--qos-depth',
        metavar='N',
        type=int,
        help=f'Queue size setting to {verb} with (overrides depth value of --qos-profile)',
    )
    parser.add_argument(
        '--qos-history',
        choices=QoSHistoryPolicy.short_keys(),
        help=f'History of samples setting to {verb} with (overrides --qos-profile)',
    )
    parser.add_argument(
        '--qos-reliability',
        choices=QoSReliabilityPolicy.short_keys(),
        help=f'Reliability setting to {verb} with (default: compatible with running endpoints)',
    )
    parser.add_argument(
        '--qos-durability',
        choices=QoSDurabilityPolicy.short_keys(),
        help=f'Durability setting to {verb} with (default: compatible with running endpoints)',
    )
    parser.add_argument(
        '--qos-liveliness',
        choices=QoSLivelinessPolicy.short_keys(),
        help=f'Liveliness setting to {verb} with (overrides --qos-profile)',
    )
    parser.add_argument(
        '--qos-liveliness-lease-duration-seconds',
        type=float,
        help=f'Liveliness lease duration to {verb} with, in [s] (overrides --qos-profile)',
    )


def qos_overridden(args: argparse.Namespace) -> bool:
    """True when the user set any single QoS policy on the command line."""
    return any(
        getattr(args, name) is not None
        for name in (
            'qos_reliability',
            'qos_durability',
            'qos_depth',
            'qos_history',
            'qos_liveliness',
            'qos_liveliness_lease_duration_seconds',
        )
    )


def profile_from_args(args: argparse.Namespace) -> QoSProfile:
    """The preset named by --qos-profile with every --qos-* override applied."""
    profile = QoSPresetProfiles.get_from_short_key(args.qos_profile)
    if args.qos_history:
        profile.history = QoSHistoryPolicy.get_from_short_key(args.qos_history)
    if args.qos_durability:
        profile.durability = QoSDurabilityPolicy.get_from_short_key(args.qos_durability)
    if args.qos_reliability:
        profile.reliability = QoSReliabilityPolicy.get_from_short_key(args.qos_reliability)
    if args.qos_liveliness:
        profile.liveliness = QoSLivelinessPolicy.get_from_short_key(args.qos_liveliness)
    lease_s = args.qos_liveliness_lease_duration_seconds
    if lease_s is not None and lease_s >= 0:
        profile.liveliness_lease_duration = Duration(seconds=lease_s)
    if args.qos_depth is not None and args.qos_depth >= 0:
        profile.depth = args.qos_depth
    elif profile.durability == QoSDurabilityPolicy.TRANSIENT_LOCAL and profile.depth == 0:
        profile.depth = 1
    return profile


def compatible_subscription_qos(
    base: QoSProfile, publishers: Sequence[TopicEndpointInfo]
) -> tuple[QoSProfile, list[str]]:
    """Match reliability and durability to the publishers, as ros2cli's echo does.

    Returns the profile and the warnings ros2cli prints when publishers disagree.
    """
    warnings: list[str] = []
    if not publishers:
        return base, warnings
    reliable = sum(p.qos_profile.reliability == QoSReliabilityPolicy.RELIABLE for p in publishers)
    latched = sum(
        p.qos_profile.durability == QoSDurabilityPolicy.TRANSIENT_LOCAL for p in publishers
    )
    if reliable == len(publishers):
        base.reliability = QoSReliabilityPolicy.RELIABLE
    else:
        if reliable:
            warnings.append(
                'Some, but not all, publishers are offering QoSReliabilityPolicy.RELIABLE. '
                'Falling back to QoSReliabilityPolicy.BEST_EFFORT as it will connect to all '
                'publishers'
            )
        base.reliability = QoSReliabilityPolicy.BEST_EFFORT
    if latched == len(publishers):
        base.durability = QoSDurabilityPolicy.TRANSIENT_LOCAL
    else:
        if latched:
            warnings.append(
                'Some, but not all, publishers are offering '
                'QoSDurabilityPolicy.TRANSIENT_LOCAL. Falling back to '
                'QoSDurabilityPolicy.VOLATILE as it will connect to all publishers'
            )
        base.durability = QoSDurabilityPolicy.VOLATILE
    return base, warnings
