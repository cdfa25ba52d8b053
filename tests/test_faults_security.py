"""Tests of bench/faults_security.py: the security rows in a small configuration (20 attack
datagrams per command type, 2000 fuzz inputs per decoder), with the measured counts asserted,
and the bench's own ability to see a change, a crash and an invalid acceptance."""

from __future__ import annotations

import random
from types import ModuleType

import pytest

from hrm_msgs_py.protocol import udp
from hrm_msgs_py.udp_link import encode_datagram

PER_TYPE = 20
FUZZ_EXAMPLES = 2000
COMMAND_TYPES = 8


@pytest.fixture(scope='module')
def fs(bench_module) -> ModuleType:
    return bench_module('faults_security')


@pytest.fixture(scope='module')
def attacks(fs: ModuleType) -> list:
    return fs.measure_operator_attacks(PER_TYPE)


@pytest.fixture(scope='module')
def nodes(fs: ModuleType):
    return fs.measure_nodes()


def test_every_attack_is_refused_counted_and_changes_nothing(fs: ModuleType, attacks: list):
    """Each attack kind: 160 of 160 datagrams refused and counted by the notebook, its row
    holds, and the state and outputs are the unattacked twin's."""
    assert [m.kind.name for m in attacks] == [k.name for k in fs.ATTACK_KINDS]
    assert len(fs.COMMAND_TYPES) == COMMAND_TYPES
    sent = PER_TYPE * COMMAND_TYPES
    for m in attacks:
        assert m.state_at_attack == 'RUNNING'
        assert (
            m.session_sent,
            m.session_refused,
            m.session_counted,
            m.session_operator_datagrams,
        ) == (sent, sent, sent, sent), m.kind.name
        assert m.session_naks == (sent if m.kind.answered else 0), m.kind.name
        assert m.differences == (), m.kind.name
        assert fs.attack_row(m).holds, m.kind.name


def test_the_relay_refuses_the_estop_path_attacks(attacks: list):
    """The relay refuses and counts every attack datagram, by the error class that fits:
    a tag error for forged and wrong-key ones, a replay error for captured ESTOP and START."""
    by_kind = {m.kind.name: m for m in attacks}
    sent = PER_TYPE * COMMAND_TYPES
    for name in ('forged', 'wrong key'):
        assert by_kind[name].relay_errors == {'TagError': sent}
    replay = by_kind['replay']
    assert replay.relay_sent == replay.relay_refused == replay.relay_counted == 2 * PER_TYPE
    assert replay.relay_errors == {'ReplayError': 2 * PER_TYPE}
    assert by_kind['oversized'].relay_errors == {'LengthError': sent}
    truncated = by_kind['truncated']
    assert sum(truncated.relay_errors.values()) == truncated.relay_refused == sent
    assert set(truncated.relay_errors) <= {'CrcError', 'LengthError'}


def test_an_authentic_command_shows_as_a_change(fs: ModuleType):
    """Commands signed with the real key and fresh sequences (no attack at all) are accepted:
    the measurement says so and the row does not hold, so the comparison can fail."""

    def authentic(
        rng: random.Random, payload: udp.Payload, sender_id: int, sequence: int, stamp_ns: int
    ) -> bytes:
        return encode_datagram(
            payload, sender_id=sender_id, sequence=sequence, stamp_ns=stamp_ns, key=fs.OPERATOR_KEY
        )

    kind = fs.AttackKind('authentic', 'signed commands', 'tag_failures', True, authentic)
    (m,) = fs.measure_operator_attacks(1, kinds=[kind])
    assert m.session_refused < m.session_sent and m.relay_refused < m.relay_sent
    assert any('state' in d for d in m.differences), m.differences
    assert any(d.startswith('relay counters.') for d in m.differences), m.differences
    assert not fs.attack_row(m).holds


def test_every_decoder_survives_the_fuzz(fs: ModuleType):
    """2000 inputs per decoder (100 of YAML text): only documented errors, nothing invalid
    accepted, every input counted as an error or a valid decode; each row holds."""
    targets = fs.fuzz_targets()
    assert len({t.name for t in targets}) == len(targets) >= 35
    for target in targets:
        inputs = FUZZ_EXAMPLES // target.share
        result = fs.run_fuzz(target, inputs)
        assert result.inputs == inputs
        assert not result.crashes, (target.name, result.first_crash)
        assert result.accepted_invalid == 0, (target.name, result.first_invalid)
        assert sum(result.documented_errors.values()) + result.accepted_valid == inputs
        assert fs.fuzz_row(result, target).holds


def test_datagram_fuzz_reaches_past_the_crc(fs: ModuleType):
    """The datagram fuzz gets inputs past the CRC: header, tag and payload errors are among
    its documented errors, and some mutated datagrams decode as valid encodings."""
    target = next(t for t in fs.fuzz_targets() if t.name.endswith('(with the key)'))
    result = fs.run_fuzz(target, FUZZ_EXAMPLES)
    assert {'CrcError', 'HeaderError', 'TagError', 'PayloadError', 'LengthError'} <= set(
        result.documented_errors
    )
    assert result.accepted_valid > 0


def test_the_fuzz_counts_crashes_and_invalid_acceptances(fs: ModuleType):
    """A decoder that raises an undocumented error on some inputs and accepts others it cannot
    re-encode: both are counted, the row does not hold and names the first of each."""

    def decode(data: bytes) -> bytes:
        if data[:1] == b'\x00':
            raise ValueError('not a documented error')
        return data[1:]

    target = fs.FuzzTarget(
        'broken',
        lambda rng: rng.randbytes(4),
        decode,
        lambda data, out: out == data,
        (KeyError,),
        'KeyError',
    )
    result = fs.run_fuzz(target, 2000)
    assert 0 < sum(result.crashes.values()) < 2000 and result.crashes.keys() == {'ValueError'}
    assert result.accepted_invalid == 2000 - sum(result.crashes.values())
    row = fs.fuzz_row(result, target)
    assert not row.holds and 'ValueError' in row.note and 'invalid inputs accepted' in row.note


def test_key_files_load_only_when_private(fs: ModuleType):
    """load_key loads a private (600, 400) file and a symlink to one, and refuses every group
    or world mode, a directory, a missing file, a short and a non-hex key."""
    cases = fs.measure_key_files()
    assert {c.name for c in cases if c.loaded} == {'mode 600', 'mode 400', 'symlink to mode 600'}
    assert len(cases) == 14 and all(c.loaded == c.must_load for c in cases)
    assert all(
        'chmod 600' in c.reason
        for c in cases
        if c.name.startswith('mode 6') and c.name != 'mode 600'
    )
    assert fs.key_file_row(cases).holds


def test_the_key_is_in_no_log_line(fs: ModuleType, nodes):
    """Both nodes, logging at debug level, handle every probe datagram (so their logs were
    read) and no log line holds the key in any encoding."""
    assert nodes.handled == fs.PROBE_REACTIONS
    assert nodes.log_lines > 100 and nodes.key_hits == ()
    assert fs.node_rows(nodes)[0].holds


def test_no_tcp_socket_listens_beyond_loopback(fs: ModuleType, nodes):
    """Every TCP listening socket of the two nodes binds loopback (there are none today), and
    the sockets found are the nodes' own: each node reads at least its two RTPS ports."""
    assert set(nodes.node_pids) == set(fs.NODES)
    assert all(s.loopback for s in nodes.tcp)
    assert fs.node_rows(nodes)[1].holds
    for node in fs.NODES:
        assert len([s for s in nodes.udp if s.node == node and s.receives]) >= 2, node


def test_every_receiving_udp_socket_binds_loopback(fs: ModuleType, nodes):
    """Every UDP socket the nodes read binds loopback (env.sh's fastdds_localhost.xml profile:
    UDPv4 alone, whitelisted to 127.0.0.1), each node reads some, and the UDP row
    holds."""
    receiving = [s for s in nodes.udp if s.receives]
    assert {s.node for s in receiving} == set(fs.NODES)
    assert all(s.loopback for s in receiving), fs.node_rows(nodes)[2].note
    assert fs.node_rows(nodes)[2].holds
