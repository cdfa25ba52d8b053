"""Compare two recorded bags message by message (`compare_bags BAG_A BAG_B`): the lockstep check.

Two runs of one scenario under lockstep simulated time must record the same links: per topic,
the same number of messages, each with the same simulated stamp (log_time) and the same
serialized bytes, in the same order. Pure Python (mcap, no rclpy); the bags are read as the
recorder writes them (recorder.read_messages, so an unfinished bag of a crashed run reads too).

Exit status of the command: 0 identical, 1 different (the first difference of each topic is
printed), 2 a bag could not be read.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

from hrm_ground_inspection.errors import RecorderError
from hrm_ground_inspection.recorder import bag_messages


@dataclass(frozen=True)
class TopicDifference:
    """Where one topic of two bags first differs."""

    topic: str
    index: int  # message index within the topic (-1: the topic is in one bag only)
    detail: str


def topic_streams(
    bag_dir: Path, topics: Iterable[str] | None = None
) -> dict[str, list[tuple[int, bytes]]]:
    """topic -> [(log_time_ns, serialized bytes)] in recorded order."""
    wanted = set(topics) if topics is not None else None
    streams: dict[str, list[tuple[int, bytes]]] = {}
    for topic, log_time_ns, data in bag_messages(bag_dir):
        if wanted is None or topic in wanted:
            streams.setdefault(topic, []).append((log_time_ns, data))
    return streams


def compare_streams(
    a: dict[str, list[tuple[int, bytes]]], b: dict[str, list[tuple[int, bytes]]]
) -> list[TopicDifference]:
    """The first difference of every topic that differs (empty: identical)."""
    differences = []
    for topic in sorted(a.keys() | b.keys()):
        if topic not in a or topic not in b:
            differences.append(
                TopicDifference(topic, -1, 'only in ' + ('A' if topic in a else 'B'))
            )
            continue
        first, second = a[topic], b[topic]
        for index, ((t_a, d_a), (t_b, d_b)) in enumerate(zip(first, second, strict=False)):
            if t_a != t_b or d_a != d_b:
                what = (
                    f'stamp {t_a} ns vs {t_b} ns'
                    if t_a != t_b
                    else f'payload differs at byte {_first_byte_difference(d_a, d_b)} '
                    f'({len(d_a)} vs {len(d_b)} bytes)'
                )
                differences.append(TopicDifference(topic, index, f'message {index}: {what}'))
                break
        else:
            if len(first) != len(second):
                differences.append(
                    TopicDifference(
                        topic,
                        min(len(first), len(second)),
                        f'{len(first)} vs {len(second)} messages',
                    )
                )
    return differences


def _first_byte_difference(a: bytes, b: bytes) -> int:
    return next(
        (i for i, (x, y) in enumerate(zip(a, b, strict=False)) if x != y), min(len(a), len(b))
    )


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of `compare_bags` (see the module docstring)."""
    parser = argparse.ArgumentParser(prog='compare_bags', description=__doc__.split('\n\n')[0])
    parser.add_argument('bag_a', type=Path)
    parser.add_argument('bag_b', type=Path)
    parser.add_argument(
        '--topic',
        action='append',
        default=None,
        help='compare only this topic (repeatable; default: every topic)',
    )
    args = parser.parse_args(argv)
    try:
        a = topic_streams(args.bag_a, args.topic)
        b = topic_streams(args.bag_b, args.topic)
    except (RecorderError, OSError) as error:
        print(f'compare_bags: {error}', file=sys.stderr)
        return 2
    differences = compare_streams(a, b)
    for topic in sorted(a.keys() | b.keys()):
        count = len(a.get(topic, ()))
        mark = next((d.detail for d in differences if d.topic == topic), 'identical')
        print(f'{topic}: {count} / {len(b.get(topic, ()))} messages: {mark}')
    print('identical' if not differences else f'{len(differences)} topics differ')
    return 0 if not differences else 1


if __name__ == '__main__':
    sys.exit(main())
