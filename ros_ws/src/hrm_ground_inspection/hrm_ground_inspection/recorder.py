"""MCAP rosbag2 recorder core (no rclpy): serialized CDR messages in, a Jazzy bag folder out.

Bag layout (what `ros2 bag record -s mcap` writes on Jazzy, rosbag2 metadata version 9):

    <bag_dir>/metadata.yaml        rosbag2_bagfile_information (written at open, on every
                                   `flush` and on close, atomically by rename)
    <bag_dir>/<bag_dir name>_0.mcap  profile 'ros2'; one schema per type (encoding 'ros2msg',
                                   the full definition text incl. dependent types), one channel
                                   per topic (message encoding 'cdr', metadata
                                   offered_qos_profiles + topic_type_hash); chunked, uncompressed

Messages are the serialized CDR bytes as the middleware delivers them (4-byte encapsulation
header included), stamped log_time = publish_time = the caller's receive time (the recorder node
passes its node clock, i.e. simulated time when use_sim_time is set).

Crash safety: a chunk is closed and written out (and the stream flushed to the OS) as soon as it
holds `chunk_bytes` of messages, and on every `flush`; a writer killed with SIGKILL therefore loses
at most the open chunk. Such a file has no footer or summary; `recover_bag` rebuilds an indexed
file from every complete chunk and rewrites metadata.yaml with the true counts.
"""

from __future__ import annotations

import io
import os
import struct
import tempfile
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import yaml
from mcap.data_stream import ReadDataStream
from mcap.exceptions import McapError
from mcap.opcode import Opcode
from mcap.records import Channel, Chunk, Message, Schema
from mcap.stream_reader import breakup_chunk
from mcap.writer import CompressionType, Writer

from hrm_ground_inspection.errors import RecorderError, UnknownRecordTopicError
from hrm_ground_inspection.msg_definitions import message_definition, type_hash
from hrm_msgs_py.topics import QosSpec

METADATA_VERSION = 9
ROS_DISTRO = 'jazzy'
LIBRARY = 'hrm_ground_inspection recorder (mcap-python)'
_INFINITE_TIME = {'sec': 9223372036, 'nsec': 854775807}
_MCAP_MAGIC = b'\x89MCAP0\r\n'
_RECORD_OVERHEAD_BYTES = 31
"""Bytes a message record adds to its data inside a chunk (opcode, length, header fields)."""


def qos_profiles(qos: QosSpec) -> list[dict]:
    """offered_qos_profiles entry of a topic, as rosbag2 Jazzy writes it (string enum names)."""
    return [
        {
            'history': 'keep_last',
            'depth': qos.depth,
            'reliability': 'reliable' if qos.reliable else 'best_effort',
            'durability': 'transient_local' if qos.transient_local else 'volatile',
            'deadline': dict(_INFINITE_TIME),
            'lifespan': dict(_INFINITE_TIME),
            'liveliness': 'automatic',
            'liveliness_lease_duration': dict(_INFINITE_TIME),
            'avoid_ros_namespace_conventions': False,
        }
    ]


@dataclass(frozen=True)
class RecordedTopic:
    """A topic to record: name, ROS type ('pkg/msg/Type') and the QoS its publishers offer."""

    name: str
    type_name: str
    qos: QosSpec


@dataclass
class _TopicStats:
    topic: RecordedTopic
    channel_id: int
    type_hash: str
    qos_yaml: str
    count: int = 0


@dataclass
class BagStats:
    """Running totals of a bag (messages, payload bytes, chunks written, time span in ns)."""

    messages: int = 0
    bytes: int = 0
    chunks: int = 0
    start_ns: int | None = None
    end_ns: int | None = None
    per_topic: dict[str, int] = field(default_factory=dict)


def _metadata_document(
    file_name: str,
    topics: Sequence[tuple[RecordedTopic, str, int]],
    start_ns: int | None,
    end_ns: int | None,
    custom_data: dict[str, str],
) -> dict:
    """rosbag2_bagfile_information of a one-file bag; topics as (topic, type hash, count)."""
    total = sum(count for _topic, _hash, count in topics)
    start = start_ns if start_ns is not None else 0
    duration = (end_ns - start_ns) if start_ns is not None and end_ns is not None else 0
    return {
        'rosbag2_bagfile_information': {
            'version': METADATA_VERSION,
            'storage_identifier': 'mcap',
            'duration': {'nanoseconds': duration},
            'starting_time': {'nanoseconds_since_epoch': start},
            'message_count': total,
            'topics_with_message_count': [
                {
                    'topic_metadata': {
                        'name': topic.name,
                        'type': topic.type_name,
                        'serialization_format': 'cdr',
                        'offered_qos_profiles': qos_profiles(topic.qos),
                        'type_description_hash': digest,
                    },
                    'message_count': count,
                }
                for topic, digest, count in topics
            ],
            'compression_format': '',
            'compression_mode': '',
            'relative_file_paths': [file_name],
            'files': [
                {
                    'path': file_name,
                    'starting_time': {'nanoseconds_since_epoch': start},
                    'duration': {'nanoseconds': duration},
                    'message_count': total,
                }
            ],
            'custom_data': dict(custom_data) or None,
            'ros_distro': ROS_DISTRO,
        }
    }


_YAML_DUMPER = getattr(yaml, 'CSafeDumper', yaml.SafeDumper)
"""libyaml's emitter when PyYAML has it: the metadata is rewritten on every flush (~5x faster,
the same text)."""


def _dump_yaml(document: object) -> str:
    return yaml.dump(document, Dumper=_YAML_DUMPER, sort_keys=False)


def _write_yaml_atomic(path: Path, document: dict) -> None:
    """Write YAML through a temporary file and rename, so a reader never sees half a file."""
    fd, tmp = tempfile.mkstemp(prefix='.metadata.', suffix='.yaml', dir=path.parent)
    with os.fdopen(fd, 'w', encoding='utf-8') as handle:
        handle.write(_dump_yaml(document))
    os.chmod(tmp, 0o644)
    os.replace(tmp, path)


def mcap_file_name(bag_dir: Path) -> str:
    """Name of the one storage file of a bag folder: '<folder name>_0.mcap'."""
    return f'{bag_dir.name}_0.mcap'


class BagRecorder:
    """Writes one rosbag2 MCAP bag; `write` takes serialized CDR bytes and a receive time."""

    def __init__(
        self,
        bag_dir: str | os.PathLike[str],
        topics: Sequence[RecordedTopic],
        chunk_bytes: int = 32 * 1024,
        custom_data: dict[str, str] | None = None,
    ) -> None:
        self.bag_dir = Path(bag_dir)
        if not 1024 <= chunk_bytes <= 64 * 1024 * 1024:
            raise RecorderError(
                str(self.bag_dir), f'chunk_bytes {chunk_bytes} outside 1 KiB .. 64 MiB'
            )
        names = [topic.name for topic in topics]
        if not topics or len(set(names)) != len(names):
            raise RecorderError(str(self.bag_dir), f'topics must be non-empty and unique: {names}')
        if self.bag_dir.exists() and any(self.bag_dir.iterdir()):
            raise RecorderError(str(self.bag_dir), 'folder exists and is not empty')
        self.bag_dir.mkdir(parents=True, exist_ok=True)
        self.chunk_bytes = chunk_bytes
        self.custom_data = dict(custom_data or {})
        self.file_name = mcap_file_name(self.bag_dir)
        self.mcap_path = self.bag_dir / self.file_name
        self.metadata_path = self.bag_dir / 'metadata.yaml'
        self.stats = BagStats()
        self._stream = open(self.mcap_path, 'wb')  # noqa: SIM115 (closed in close())
        self._writer = Writer(self._stream, chunk_size=2**62, compression=CompressionType.NONE)
        self._writer.start(profile='ros2', library=LIBRARY)
        self._topics: dict[str, _TopicStats] = {}
        schema_ids: dict[str, int] = {}
        for topic in topics:
            if topic.type_name not in schema_ids:
                schema_ids[topic.type_name] = self._writer.register_schema(
                    topic.type_name, 'ros2msg', message_definition(topic.type_name).encode('utf-8')
                )
            digest = type_hash(topic.type_name)
            qos_yaml = _dump_yaml(qos_profiles(topic.qos))
            channel_id = self._writer.register_channel(
                topic.name,
                'cdr',
                schema_ids[topic.type_name],
                {'offered_qos_profiles': qos_yaml, 'topic_type_hash': digest},
            )
            self._topics[topic.name] = _TopicStats(topic, channel_id, digest, qos_yaml)
            self.stats.per_topic[topic.name] = 0
        self._open_chunk_bytes = 0
        self._closed = False
        self._write_metadata()

    @property
    def open_chunk_bytes(self) -> int:
        """Bytes of messages in the chunk not yet written out (what a crash now would lose)."""
        return self._open_chunk_bytes

    @property
    def topics(self) -> tuple[str, ...]:
        """Names of the recorded topics."""
        return tuple(self._topics)

    def write(self, topic: str, data: bytes, log_time_ns: int) -> None:
        """Append one serialized message received at `log_time_ns`."""
        if self._closed:
            raise RecorderError(str(self.bag_dir), 'write after close')
        entry = self._topics.get(topic)
        if entry is None:
            raise UnknownRecordTopicError(str(self.bag_dir), topic, self.topics)
        stamp = max(0, int(log_time_ns))
        self._writer.add_message(
            entry.channel_id, stamp, bytes(data), stamp, sequence=entry.count & 0xFFFFFFFF
        )
        entry.count += 1
        stats = self.stats
        stats.messages += 1
        stats.bytes += len(data)
        stats.per_topic[topic] = entry.count
        stats.start_ns = stamp if stats.start_ns is None else min(stats.start_ns, stamp)
        stats.end_ns = stamp if stats.end_ns is None else max(stats.end_ns, stamp)
        self._open_chunk_bytes += len(data) + _RECORD_OVERHEAD_BYTES
        if self._open_chunk_bytes >= self.chunk_bytes:
            self._close_chunk()

    def _close_chunk(self) -> None:
        if self._open_chunk_bytes:
            self._writer.flush()
            self.stats.chunks += 1
            self._open_chunk_bytes = 0

    def flush(self) -> None:
        """Write out the open chunk and rewrite metadata.yaml (call it periodically)."""
        if not self._closed:
            self._close_chunk()
            self._write_metadata()

    def close(self) -> None:
        """Finish the MCAP file (summary, indexes, footer) and write the final metadata."""
        if self._closed:
            return
        self._close_chunk()
        self._writer.add_metadata('rosbag2', {'serialized_metadata': _dump_yaml(self._metadata())})
        self._writer.finish()
        self._stream.close()
        self._closed = True
        self._write_metadata()

    def _metadata(self) -> dict:
        topics = [(entry.topic, entry.type_hash, entry.count) for entry in self._topics.values()]
        return _metadata_document(
            self.file_name, topics, self.stats.start_ns, self.stats.end_ns, self.custom_data
        )

    def _write_metadata(self) -> None:
        _write_yaml_atomic(self.metadata_path, self._metadata())


@dataclass(frozen=True)
class RecoveryReport:
    """What `recover_bag` found: messages and chunks kept, trailing bytes dropped."""

    recovered: bool
    messages: int
    chunks: int
    dropped_bytes: int


def _complete_records(data: bytes, start: int) -> Iterator[tuple[int, bytes, int]]:
    """(opcode, body, end offset) of every complete record from `start` (stops at truncation)."""
    offset = start
    while offset + 9 <= len(data):
        opcode, length = struct.unpack_from('<BQ', data, offset)
        end = offset + 9 + length
        if end > len(data):
            return
        yield opcode, data[offset + 9 : end], end
        offset = end


def _complete_chunks(data: bytes) -> Iterator[tuple[list | None, int]]:
    """(records of a complete, CRC-valid chunk or None for another record, end offset) of an
    MCAP file's bytes; stops at the first truncated or corrupt chunk."""
    for opcode, body, end in _complete_records(data, len(_MCAP_MAGIC)):
        if opcode != Opcode.CHUNK:
            yield None, end
            continue
        try:
            inner = breakup_chunk(Chunk.read(ReadDataStream(io.BytesIO(body))), validate_crc=True)
        except (McapError, ValueError, struct.error):
            return
        yield inner, end


def bag_messages(bag_dir: str | os.PathLike[str]) -> Iterator[tuple[str, int, bytes]]:
    """(topic, log_time_ns, serialized bytes) of every message in the bag's complete chunks, in
    the order they were written (also for a bag whose writer died)."""
    bag_dir = Path(bag_dir)
    path = bag_dir / mcap_file_name(bag_dir)
    if not path.is_file():
        raise RecorderError(str(bag_dir), f'no storage file {path.name}')
    data = path.read_bytes()
    if not data.startswith(_MCAP_MAGIC):
        raise RecorderError(str(bag_dir), 'storage file does not start with the MCAP magic')
    topics: dict[int, str] = {}
    for inner, _ in _complete_chunks(data):
        for record in inner or ():
            if isinstance(record, Channel):
                topics[record.id] = record.topic
            elif isinstance(record, Message):
                yield topics.get(record.channel_id, ''), record.log_time, bytes(record.data)


def mcap_is_complete(path: str | os.PathLike[str]) -> bool:
    """True when the file ends with the MCAP footer magic (its writer closed it)."""
    with open(path, 'rb') as handle:
        handle.seek(0, os.SEEK_END)
        if handle.tell() < 2 * len(_MCAP_MAGIC):
            return False
        handle.seek(-len(_MCAP_MAGIC), os.SEEK_END)
        return handle.read() == _MCAP_MAGIC


def recover_bag(bag_dir: str | os.PathLike[str]) -> RecoveryReport:
    """Rebuild a bag whose writer died: keep every complete, CRC-valid chunk, index it anew.

    A bag whose MCAP file is complete is left alone (`recovered` False). Otherwise the file is
    rewritten (via a temporary file and rename) with the schemas, channels and messages of its
    complete chunks, and metadata.yaml with the true counts.
    """
    bag_dir = Path(bag_dir)
    path = bag_dir / mcap_file_name(bag_dir)
    if not path.is_file():
        raise RecorderError(str(bag_dir), f'no storage file {path.name}')
    if mcap_is_complete(path):
        return RecoveryReport(False, 0, 0, 0)
    data = path.read_bytes()
    if not data.startswith(_MCAP_MAGIC):
        raise RecorderError(str(bag_dir), 'storage file does not start with the MCAP magic')
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    messages: list[Message] = []
    chunks = 0
    kept_end = len(_MCAP_MAGIC)
    for inner, end in _complete_chunks(data):
        if inner is None:
            kept_end = end
            continue
        for record in inner:
            if isinstance(record, Schema):
                schemas[record.id] = record
            elif isinstance(record, Channel):
                channels[record.id] = record
            elif isinstance(record, Message):
                messages.append(record)
        chunks += 1
        kept_end = end
    fd, tmp = tempfile.mkstemp(prefix='.recover.', suffix='.mcap', dir=bag_dir)
    with os.fdopen(fd, 'wb') as stream:
        writer = Writer(stream, compression=CompressionType.NONE)
        writer.start(profile='ros2', library=LIBRARY)
        schema_ids = {
            sid: writer.register_schema(s.name, s.encoding, s.data)
            for sid, s in sorted(schemas.items())
        }
        channel_ids = {
            cid: writer.register_channel(
                c.topic, c.message_encoding, schema_ids.get(c.schema_id, 0), c.metadata
            )
            for cid, c in sorted(channels.items())
        }
        for message in messages:
            writer.add_message(
                channel_ids[message.channel_id],
                message.log_time,
                message.data,
                message.publish_time,
                message.sequence,
            )
        writer.finish()
    os.chmod(tmp, 0o644)
    os.replace(tmp, path)
    counts = {cid: 0 for cid in channels}
    for message in messages:
        counts[message.channel_id] += 1
    topics = []
    for cid, channel in sorted(channels.items()):
        qos_list = yaml.safe_load(channel.metadata.get('offered_qos_profiles', '')) or [{}]
        qos = qos_list[0]
        spec = QosSpec(
            depth=int(qos.get('depth', 0)),
            reliable=qos.get('reliability', 'reliable') == 'reliable',
            transient_local=qos.get('durability') == 'transient_local',
        )
        type_name = schemas[channel.schema_id].name if channel.schema_id in schemas else ''
        topics.append(
            (
                RecordedTopic(channel.topic, type_name, spec),
                channel.metadata.get('topic_type_hash', ''),
                counts[cid],
            )
        )
    times = [message.log_time for message in messages]
    document = _metadata_document(
        path.name,
        topics,
        min(times) if times else None,
        max(times) if times else None,
        {'recovered': 'true'},
    )
    _write_yaml_atomic(bag_dir / 'metadata.yaml', document)
    return RecoveryReport(True, len(messages), chunks, len(data) - kept_end)
