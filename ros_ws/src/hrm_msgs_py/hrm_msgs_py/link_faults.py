"""UDP link fault injection at the receiving end: loss, duplication, reordering, bit flips.

The emulated UDP links are reliable DDS topics (topics.py): they lose nothing by accident, so a
receiver's protections (CRC-32, HMAC tags, sequence checks) are exercised on purpose. A receiving
node hands each datagram of a link to its `LinkFaultInjector`; what `apply` returns is what the
receiver gets now, in order:

- **loss**: nothing (the datagram is counted as dropped);
- **duplication**: the datagram twice;
- **reordering**: nothing now; the datagram is held back and handed over right after the next
  datagram of the link (the two neighbours swapped). The datagram that overtakes a held one is
  not held itself, so at most every other datagram can be overtaken: the reorder fraction is at
  most 0.5, and a datagram that arrives while none is held is held with the probability
  r / (1 - r) that makes the overtaken fraction r. A held datagram with no successor stays held
  (`held` says so): on a link whose sender waits for an answer that is a loss;
- **corruption**: the datagram with 1 .. MAX_FLIPPED_BITS distinct random bits flipped. CRC-32
  has a Hamming distance of at least 4 for every length up to 91607 bits (Koopman), far above a
  1472-byte datagram, so every corrupted datagram must be refused by its receiver's CRC check.

Every datagram draws the same four random numbers whatever the rates, from a generator seeded
with the seed and the link's name (zlib.crc32, stable across runs): in lockstep the receiver sees
its datagrams in the same order in every run, so the faults fall on the same datagrams in every
run, also when the rates change at a known instant. Pure Python (no rclpy).
"""

from __future__ import annotations

import math
import random
import zlib
from dataclasses import dataclass, fields

from hrm_msgs_py.errors import ConfigError

MAX_FLIPPED_BITS = 3
"""Most bits flipped in one corrupted datagram (CRC-32 detects every error of up to 3 bits)."""
MAX_REORDER_FRACTION = 0.5
"""Most datagrams that can be overtaken by their successor: every other one."""


@dataclass(frozen=True)
class LinkFaultConfig:
    """Fault rates of one link, each the fraction [0, 1] of its datagrams hit, and the seed."""

    loss_fraction: float = 0.0
    duplicate_fraction: float = 0.0
    reorder_fraction: float = 0.0
    corrupt_fraction: float = 0.0
    seed: int = 0

    def __post_init__(self) -> None:
        for item in fields(self):
            value = getattr(self, item.name)
            if item.name == 'seed':
                if isinstance(value, bool) or not isinstance(value, int) or value < 0:
                    raise ConfigError('seed', value, 'an integer >= 0')
            elif (
                isinstance(value, bool)
                or not isinstance(value, int | float)
                or not math.isfinite(value)
                or not 0.0 <= value <= 1.0
            ):
                raise ConfigError(item.name, value, 'a fraction 0 .. 1')
        if self.reorder_fraction > MAX_REORDER_FRACTION:
            raise ConfigError(
                'reorder_fraction',
                self.reorder_fraction,
                f'a fraction 0 .. {MAX_REORDER_FRACTION} (a datagram that '
                f'overtakes a held one is not held itself)',
            )

    @property
    def active(self) -> bool:
        """Whether any fault is injected at all."""
        return any(
            (
                self.loss_fraction,
                self.duplicate_fraction,
                self.reorder_fraction,
                self.corrupt_fraction,
            )
        )

    def describe(self) -> str:
        """One line for /diagnostics: 'loss 0.2 duplicate 0 reorder 0 corrupt 0'."""
        return (
            f'loss {self.loss_fraction:g} duplicate {self.duplicate_fraction:g} '
            f'reorder {self.reorder_fraction:g} corrupt {self.corrupt_fraction:g}'
        )


@dataclass
class LinkFaultCounts:
    """What an injector did to a link's datagrams so far."""

    seen: int = 0
    dropped: int = 0
    duplicated: int = 0
    reordered: int = 0
    corrupted: int = 0
    flipped_bits: int = 0
    held: int = 0  # datagrams held back now (a duplicated one twice), waiting for the next

    def describe(self) -> str:
        """One line for /diagnostics: 'dropped 12 duplicated 0 ... of 60'."""
        return (
            f'dropped {self.dropped} duplicated {self.duplicated} reordered '
            f'{self.reordered} corrupted {self.corrupted} held {self.held} of {self.seen}'
        )


def link_seed(seed: int, link: str) -> int:
    """The generator seed of a link: the configured seed and the link's name (both kept)."""
    return (seed << 32) | zlib.crc32(link.encode())


class LinkFaultInjector:
    """Applies a LinkFaultConfig to the datagrams of one link (see the module docstring)."""

    def __init__(self, link: str, config: LinkFaultConfig | None = None) -> None:
        self.link = link
        self.config = config or LinkFaultConfig()
        self.counts = LinkFaultCounts()
        self._random = random.Random(link_seed(self.config.seed, link))
        self._held: list[bytes] = []

    def configure(self, config: LinkFaultConfig) -> None:
        """New rates from the next datagram on; a new seed restarts the generator. The counts
        and a held datagram stay."""
        if config.seed != self.config.seed:
            self._random = random.Random(link_seed(config.seed, self.link))
        self.config = config

    def apply(self, data: bytes) -> list[bytes]:
        """The datagrams to hand to the receiver now, in order, for one that arrived."""
        config, draw = self.config, self._random.random
        reorder = config.reorder_fraction
        lost, doubled, held, corrupt = (
            draw() < config.loss_fraction,
            draw() < config.duplicate_fraction,
            draw() < reorder / (1.0 - reorder),
            draw() < config.corrupt_fraction,
        )
        self.counts.seen += 1
        if lost:
            self.counts.dropped += 1
            copies: list[bytes] = []
        else:
            if corrupt and data:
                data = self._flip_bits(data)
            copies = [data, data] if doubled else [data]
            self.counts.duplicated += int(doubled)
        if self._held:
            copies, self._held = copies + self._held, []
        elif held and copies:
            copies, self._held = [], copies
            self.counts.reordered += 1
        self.counts.held = len(self._held)
        return copies

    def _flip_bits(self, data: bytes) -> bytes:
        bits = self._random.sample(
            range(len(data) * 8), min(self._random.randint(1, MAX_FLIPPED_BITS), len(data) * 8)
        )
        flipped = bytearray(data)
        for bit in bits:
            flipped[bit // 8] ^= 1 << (bit % 8)
        self.counts.corrupted += 1
        self.counts.flipped_bits += len(bits)
        return bytes(flipped)
