"""Tests of link_faults: rates, determinism, neighbour swaps, counted bit flips, validation."""

import math
import random

import pytest

from hrm_msgs_py.errors import ConfigError, CrcError
from hrm_msgs_py.link_faults import (
    MAX_FLIPPED_BITS,
    LinkFaultConfig,
    LinkFaultInjector,
)
from hrm_msgs_py.protocol.states import RigState
from hrm_msgs_py.protocol.udp import JointTelemetrySet
from hrm_msgs_py.udp_link import DatagramWriter, decode_datagram

LINK = '/hrm/udp/inspection_to_notebook'
N = 10_000
RATE = 0.2


def numbered(count: int) -> list[bytes]:
    """Distinct datagram-sized byte strings, each naming its index."""
    return [i.to_bytes(4, 'little') + bytes(40) for i in range(count)]


def run(injector: LinkFaultInjector, datagrams: list[bytes]) -> list[list[bytes]]:
    """What the receiver got after each datagram."""
    return [injector.apply(data) for data in datagrams]


def within_binomial(count: int, n: int, p: float) -> bool:
    """count is within 5 standard deviations of a binomial(n, p) mean."""
    return abs(count - n * p) <= 5 * math.sqrt(n * p * (1 - p))


@pytest.mark.parametrize(
    'field, counted',
    [
        ('loss_fraction', 'dropped'),
        ('duplicate_fraction', 'duplicated'),
        ('reorder_fraction', 'reordered'),
        ('corrupt_fraction', 'corrupted'),
    ],
)
def test_each_rate_hits_its_fraction_of_datagrams(field, counted):
    """Over 10^4 datagrams each fault alone hits 20 % of them (binomial bounds), no other."""
    injector = LinkFaultInjector(LINK, LinkFaultConfig(**{field: RATE}, seed=3))
    delivered = [d for out in run(injector, numbered(N)) for d in out]
    counts = vars(injector.counts)
    assert within_binomial(counts[counted], N, RATE), counts
    others = {'dropped', 'duplicated', 'reordered', 'corrupted'} - {counted}
    assert all(counts[name] == 0 for name in others), counts
    expected = N - counts['dropped'] + counts['duplicated'] - counts['held']
    assert len(delivered) == expected and counts['seen'] == N


def test_zero_rates_are_the_identity():
    """Without faults every datagram is handed over at once, unchanged, the same object."""
    injector = LinkFaultInjector(LINK, LinkFaultConfig(seed=9))
    datagrams = numbered(1000)
    for data, out in zip(datagrams, run(injector, datagrams), strict=True):
        assert len(out) == 1 and out[0] is data
    assert vars(injector.counts) == {
        'seen': 1000,
        'dropped': 0,
        'duplicated': 0,
        'reordered': 0,
        'corrupted': 0,
        'flipped_bits': 0,
        'held': 0,
    }


def test_same_seed_and_link_give_the_same_faults():
    """Two injectors with one seed and link do exactly the same; another seed or link differs."""
    config = LinkFaultConfig(0.1, 0.1, 0.1, 0.1, seed=42)
    datagrams = numbered(2000)
    first = run(LinkFaultInjector(LINK, config), datagrams)
    assert run(LinkFaultInjector(LINK, config), datagrams) == first
    other_seed = LinkFaultConfig(0.1, 0.1, 0.1, 0.1, seed=43)
    assert run(LinkFaultInjector(LINK, other_seed), datagrams) != first
    assert run(LinkFaultInjector('/hrm/udp/console_to_notebook', config), datagrams) != first


def test_rates_changed_later_keep_the_draws_of_the_earlier_datagrams():
    """The draws depend only on how many datagrams came: faults switched on after k datagrams
    fall where a run with them on from the start puts them."""
    config = LinkFaultConfig(loss_fraction=0.3, seed=5)
    datagrams = numbered(500)
    always = run(LinkFaultInjector(LINK, config), datagrams)
    later = LinkFaultInjector(LINK, LinkFaultConfig(seed=5))
    run(later, datagrams[:200])
    later.configure(config)
    assert run(later, datagrams[200:]) == always[200:]
    assert later.counts.seen == 500


def test_reorder_swaps_neighbours_only():
    """A held datagram comes right after its successor: each swap exchanges two neighbours,
    nothing is lost, duplicated or moved further; at 0.5 every pair is swapped."""
    datagrams = numbered(N)
    injector = LinkFaultInjector(LINK, LinkFaultConfig(reorder_fraction=0.3, seed=1))
    delivered = [d for out in run(injector, datagrams) for d in out]
    order = [int.from_bytes(d[:4], 'little') for d in delivered]
    assert sorted(order) == list(range(len(order))) and len(order) >= N - 1
    swaps = [i for i in range(len(order) - 1) if order[i] > order[i + 1]]
    assert all(order[i] == order[i + 1] + 1 for i in swaps)
    assert len(swaps) == injector.counts.reordered - injector.counts.held
    every_pair = LinkFaultInjector(LINK, LinkFaultConfig(reorder_fraction=0.5))
    assert run(every_pair, numbered(4)) == [
        [],
        [datagrams[1], datagrams[0]],
        [],
        [datagrams[3], datagrams[2]],
    ]


def test_corruption_flips_exactly_the_counted_bits_and_crc_catches_every_one():
    """Each corrupted datagram differs from the sent one in 1-3 bits, their sum is the count;
    the CRC-32 check refuses every corrupted real datagram."""
    writer = DatagramWriter()
    sent = [
        writer.encode(
            JointTelemetrySet(0.05 * i, (0.1 * i,) * 7, (0.0,) * 7, (0,) * 7, RigState.RUN), i
        )
        for i in range(2000)
    ]
    injector = LinkFaultInjector(LINK, LinkFaultConfig(corrupt_fraction=0.5, seed=7))
    flipped, corrupted = 0, 0
    for data, [got] in zip(sent, run(injector, sent), strict=True):
        bits = sum(bin(a ^ b).count('1') for a, b in zip(data, got, strict=True))
        if bits:
            assert 1 <= bits <= MAX_FLIPPED_BITS
            flipped, corrupted = flipped + bits, corrupted + 1
            with pytest.raises(CrcError):
                decode_datagram(got)
    assert (corrupted, flipped) == (injector.counts.corrupted, injector.counts.flipped_bits)
    assert within_binomial(corrupted, len(sent), 0.5)


def test_held_datagram_without_successor_is_counted_as_held():
    """The last datagram held back stays held (and shown) until another one comes."""
    injector = LinkFaultInjector(LINK, LinkFaultConfig(reorder_fraction=0.5))
    assert injector.apply(b'one') == [] and injector.counts.held == 1
    injector.configure(LinkFaultConfig())
    assert injector.apply(b'two') == [b'two', b'one'] and injector.counts.held == 0


@pytest.mark.parametrize(
    'field, value',
    [
        ('loss_fraction', -0.1),
        ('loss_fraction', 1.5),
        ('duplicate_fraction', math.nan),
        ('corrupt_fraction', math.inf),
        ('corrupt_fraction', True),
        ('loss_fraction', '0.2'),
        ('reorder_fraction', 0.6),
        ('seed', -1),
        ('seed', 1.5),
        ('seed', False),
    ],
)
def test_bad_config_is_refused_naming_the_field(field, value):
    """A rate outside 0..1 (reorder 0..0.5), not a number, or a bad seed raises ConfigError."""
    with pytest.raises(ConfigError) as raised:
        LinkFaultConfig(**{field: value})
    assert raised.value.parameter == field


def test_random_stream_is_independent_of_the_global_generator():
    """Reseeding Python's global generator changes nothing (each injector has its own)."""
    config = LinkFaultConfig(loss_fraction=0.5, seed=11)
    random.seed(1)
    first = run(LinkFaultInjector(LINK, config), numbered(300))
    random.seed(2)
    assert run(LinkFaultInjector(LINK, config), numbered(300)) == first
