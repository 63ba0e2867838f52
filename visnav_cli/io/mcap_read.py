"""Read MCAP logs: images (ROS 2 and Foxglove), ROS 2 messages, attachments, metadata, a summary.

Images come from ``sensor_msgs/msg/CompressedImage`` (jpeg, png) and ``sensor_msgs/msg/Image``
(mono8, bgr8, rgb8) in CDR, and from ``foxglove.CompressedImage`` / ``foxglove.RawImage``
in JSON or protobuf (protobuf needs the ``protobuf`` package); all are returned as uint8
gray (H, W).

:func:`summarize` reads the summary section and the chunks' message indexes (no message is
decompressed); it scans the file linearly only when it has no usable summary, and says so.
Messages are read linearly, in file (recording) order, so that a truncated or damaged file
still gives everything before the damage: reading stops there and the reason is kept in a
:class:`ReadStats` the caller passes in (and prints; nothing is printed here). A frame that
cannot be decoded is skipped and counted. :class:`~visnav_cli.errors.McapError` is raised
for a path that is not a readable MCAP file, and when nothing usable remains.
"""

from __future__ import annotations

import base64
import json
import os
import struct
from collections.abc import Callable, Collection, Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from types import SimpleNamespace
from typing import Any, BinaryIO, cast

import cv2
import numpy as np
import zstandard
from mcap.exceptions import McapError as McapLibError
from mcap.reader import SeekingReader
from mcap.records import Attachment, Channel, Header, McapRecord, Message, Metadata, Schema
from mcap.stream_reader import StreamReader
from mcap.summary import Summary
from mcap_ros2.decoder import DecoderFactory

from visnav_cli.camera.unified import UnifiedCamera
from visnav_cli.errors import CameraError, McapError
from visnav_cli.io.ros_msgs import COMPRESSED_IMAGE, IMAGE

MAGIC = b"\x89MCAP0\r\n"
_NS = 1_000_000_000
FOXGLOVE_COMPRESSED_IMAGE = "foxglove.CompressedImage"
FOXGLOVE_RAW_IMAGE = "foxglove.RawImage"
IMAGE_TYPES = (COMPRESSED_IMAGE, IMAGE, FOXGLOVE_COMPRESSED_IMAGE, FOXGLOVE_RAW_IMAGE)
_COMPRESSED_TYPES = (COMPRESSED_IMAGE, FOXGLOVE_COMPRESSED_IMAGE)
_COMPRESSED_FORMATS = ("jpeg", "jpg", "png")
#: raw encoding -> (bytes per pixel, cv2 conversion to gray or None)
_RAW_ENCODINGS = {"mono8": (1, None), "bgr8": (3, cv2.COLOR_BGR2GRAY), "rgb8": (3, cv2.COLOR_RGB2GRAY)}
#: What a damaged or truncated file raises inside mcap's record parser and its decompressors
#: (MemoryError: a damaged size field asking a decompressor for more than there is memory).
_DAMAGE = (McapLibError, struct.error, ValueError, RuntimeError, OverflowError, MemoryError, zstandard.ZstdError)
#: What one undecodable message raises in the CDR, JSON, base64 and protobuf decoders.
_CORRUPT = (ValueError, TypeError, AttributeError, IndexError, KeyError, struct.error)


@dataclass
class ReadStats:
    """Filled while reading: decoded and skipped messages, and why reading stopped early."""

    decoded: int = 0
    skipped: int = 0
    damage: str | None = None

    def problems(self) -> list[str]:
        """What was wrong with the file (empty when it was read whole and every message decoded)."""
        return ([self.damage] if self.damage else []) + (
            [f"{self.skipped} undecodable message(s)"] if self.skipped else []
        )

    def warnings(self) -> list[str]:
        """Warning lines for a reader that uses what it could read."""
        lines = [f"{self.damage}; using what precedes it"] if self.damage else []
        if self.skipped:
            lines.append(f"skipped {self.skipped} undecodable message(s), used {self.decoded}")
        return lines


@dataclass(frozen=True)
class ImageFrame:
    """One image: ``stamp_ns`` is the header's capture stamp (the log time when it is zero)."""

    stamp_ns: int
    log_time_ns: int
    topic: str
    gray: np.ndarray  # (H, W) uint8


@dataclass(frozen=True)
class Ros2Message:
    """A decoded ROS 2 message; ``msg`` has the type's fields as attributes."""

    topic: str
    msgtype: str
    log_time_ns: int
    publish_time_ns: int
    msg: Any


@dataclass(frozen=True)
class TopicSummary:
    topic: str
    msgtype: str  # schema name, "" for a channel without schema
    encoding: str  # message encoding: cdr, json, protobuf, ...
    count: int
    first_ns: int | None  # log times
    last_ns: int | None

    @property
    def rate_hz(self) -> float | None:
        """Mean message rate, (count - 1) / (last - first); None for fewer than two stamps."""
        if self.count < 2 or self.first_ns is None or self.last_ns is None or self.last_ns <= self.first_ns:
            return None
        return (self.count - 1) * _NS / (self.last_ns - self.first_ns)


@dataclass(frozen=True)
class AttachmentInfo:
    name: str
    media_type: str
    size: int  # bytes
    log_time_ns: int


@dataclass(frozen=True)
class McapSummary:
    """What ``visnav inspect`` shows; ``damage`` says why reading stopped early (None: read to the
    end), ``scanned`` why the file was read linearly instead of from its index (None: indexed)."""

    profile: str
    library: str
    topics: tuple[TopicSummary, ...]
    attachments: tuple[AttachmentInfo, ...]
    metadata: Mapping[str, Mapping[str, str]]
    damage: str | None
    scanned: str | None = None

    @property
    def message_count(self) -> int:
        return sum(t.count for t in self.topics)

    @property
    def start_ns(self) -> int | None:
        return min((t.first_ns for t in self.topics if t.first_ns is not None), default=None)

    @property
    def end_ns(self) -> int | None:
        return max((t.last_ns for t in self.topics if t.last_ns is not None), default=None)

    @property
    def duration_ns(self) -> int:
        return 0 if self.start_ns is None or self.end_ns is None else self.end_ns - self.start_ns


# --- low level: one linear pass over the records ----------------------------------------
def check_mcap_file(path: Path) -> Path:
    """Fail with one line unless ``path`` is a non-empty file starting with the MCAP magic."""
    path = Path(path)
    if path.is_dir():
        raise McapError(f"{path} is a directory, expected an MCAP file")
    try:
        with open(path, "rb") as stream:
            magic = stream.read(len(MAGIC))
    except FileNotFoundError:
        raise McapError(f"no such file: {path}") from None
    except OSError as e:
        raise McapError(f"cannot read {path}: {e.strerror or e}") from None
    if not magic:
        raise McapError(f"{path} is empty")
    if magic != MAGIC:
        raise McapError(f"{path} is not an MCAP file")
    return path


class _Bounded:
    """A file as mcap's record parser reads it: ``read(n)`` never asks for more than the bytes
    left, so a damaged length field reads short (the parser's end of file: damage) instead of
    allocating ``n`` bytes first."""

    def __init__(self, stream: BinaryIO) -> None:
        self._stream = stream
        self._left = os.fstat(stream.fileno()).st_size - stream.tell()

    def read(self, n: int = -1) -> bytes:
        data = self._stream.read(self._left if n < 0 else min(n, self._left))
        self._left -= len(data)
        return data


def _records(path: Path, stats: ReadStats, emit_chunks: bool = False) -> Iterator[McapRecord]:
    """The file's records in order, the header first; stops at damage, noting it in ``stats``."""
    with open(check_mcap_file(path), "rb") as stream:
        # the stubs list concrete stream classes; StreamReader only calls read(n) on a file-like object
        records = StreamReader(_Bounded(stream), emit_chunks=emit_chunks, validate_crcs=True).records  # type: ignore[arg-type]
        first = True
        while True:
            try:
                record = next(records)
            except StopIteration:
                return
            except _DAMAGE as e:
                reason = f"{type(e).__name__}: {e}" if str(e) else type(e).__name__
                if first:
                    raise McapError(f"{path} is not a readable MCAP file ({reason})") from None
                stats.damage = f"{path} is truncated or damaged near byte {stream.tell()} ({reason})"
                return
            if first and not isinstance(record, Header):
                raise McapError(f"{path} is not a readable MCAP file (no header record)")
            first = False
            yield record


def _messages(
    path: Path, stats: ReadStats, topics: Collection[str] | None = None, attachments: dict[str, bytes] | None = None
) -> Iterator[tuple[Schema | None, Channel, Message]]:
    """The messages of ``topics`` (all: None) with their schema and channel, in file order;
    ``attachments``, when given, is filled with the attachments met on the way."""
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    for record in _records(path, stats):
        if isinstance(record, Schema):
            schemas[record.id] = record
        elif isinstance(record, Channel):
            channels[record.id] = record
        elif isinstance(record, Message):
            channel = channels.get(record.channel_id)
            if channel is not None and (topics is None or channel.topic in topics):
                yield schemas.get(channel.schema_id), channel, record
        elif isinstance(record, Attachment) and attachments is not None:
            attachments[record.name] = record.data


def _channels(path: Path) -> list[tuple[Channel, Schema | None]]:
    """Every channel with its schema: from the summary section, or by a linear pass without one."""
    with open(check_mcap_file(path), "rb") as stream:
        try:
            summary = SeekingReader(stream).get_summary()
        except (*_DAMAGE, OSError):
            summary = None
    if summary is not None and summary.channels:
        schemas, channels = summary.schemas, summary.channels
    else:
        schemas, channels = {}, {}
        for record in _records(path, ReadStats()):
            if isinstance(record, Schema):
                schemas[record.id] = record
            elif isinstance(record, Channel):
                channels[record.id] = record
    return [(channels[i], schemas.get(channels[i].schema_id)) for i in sorted(channels)]


# --- decoding ---------------------------------------------------------------------------
def _ros2_decoder(schema: Schema | None, channel: Channel) -> Callable[[bytes], Any]:
    try:
        decoder = DecoderFactory().decoder_for(channel.message_encoding, schema)
    except Exception as e:  # the vendored rosidl parser raises classes of its own
        raise McapError(f"cannot parse the message definition of {channel.topic}: {e}") from None
    if decoder is None:
        kind = f"{schema.encoding!r} schema {schema.name!r}" if schema else "no schema"
        raise McapError(
            f"{channel.topic} is not ROS 2 (cdr messages, ros2msg schema): {channel.message_encoding!r}, {kind}"
        )
    return decoder


def _protobuf_class(schema: Schema, topic: str) -> Any:
    try:
        from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
    except ImportError:
        raise McapError(f"{topic} is protobuf-encoded: install the 'protobuf' package to read it") from None
    try:
        pool = descriptor_pool.DescriptorPool()
        for file in descriptor_pb2.FileDescriptorSet.FromString(schema.data).file:
            pool.Add(file)
        return message_factory.GetMessageClass(pool.FindMessageTypeByName(schema.name))
    except Exception as e:  # protobuf's DecodeError and descriptor errors share no base class
        raise McapError(f"cannot parse the protobuf schema of {topic}: {e}") from None


def _image_decoder(schema: Schema, channel: Channel) -> Callable[[bytes], tuple[int, Any]]:
    """``data -> (stamp_ns, message)``; the message has the image fields as attributes."""
    encoding = channel.message_encoding
    if encoding == "cdr":
        decode = _ros2_decoder(schema, channel)

        def parse(data: bytes) -> tuple[int, Any]:
            m = decode(data)
            return m.header.stamp.sec * _NS + m.header.stamp.nanosec, m

    elif encoding == "json":

        def parse(data: bytes) -> tuple[int, Any]:
            m = json.loads(data, object_hook=lambda d: SimpleNamespace(**d))
            m.data = base64.b64decode(m.data, validate=True)
            return m.timestamp.sec * _NS + m.timestamp.nsec, m

    elif encoding == "protobuf":
        cls = _protobuf_class(schema, channel.topic)
        from google.protobuf.message import DecodeError

        def parse(data: bytes) -> tuple[int, Any]:
            try:
                m = cls.FromString(data)
            except DecodeError as e:
                raise ValueError(str(e)) from None
            return m.timestamp.seconds * _NS + m.timestamp.nanos, m

    else:
        raise McapError(f"{channel.topic}: {encoding!r} messages are not supported (cdr, json, protobuf)")
    return parse


def _to_gray(m: Any, compressed: bool, topic: str) -> np.ndarray | None:
    """uint8 (H, W) of a decoded image message; None when its pixels cannot be decoded."""
    if compressed:
        if not any(f in m.format.lower() for f in _COMPRESSED_FORMATS):
            raise McapError(f"unsupported image format {m.format!r} on {topic} (supported: jpeg, png)")
        buffer = np.frombuffer(m.data, np.uint8)
        return cv2.imdecode(buffer, cv2.IMREAD_GRAYSCALE) if buffer.size else None
    if m.encoding not in _RAW_ENCODINGS:
        raise McapError(f"unsupported encoding {m.encoding!r} on {topic} (supported: {', '.join(_RAW_ENCODINGS)})")
    channels, to_gray = _RAW_ENCODINGS[m.encoding]
    width, height, step = int(m.width), int(m.height), int(m.step)
    if width <= 0 or height <= 0 or step < width * channels or len(m.data) < step * height:
        return None
    rows = np.frombuffer(m.data, np.uint8, count=step * height).reshape(height, step)[:, : width * channels]
    if to_gray is None:
        return rows.copy()
    return cv2.cvtColor(np.ascontiguousarray(rows).reshape(height, width, channels), to_gray)


# --- public API -------------------------------------------------------------------------
def list_topics(path: Path) -> dict[str, str]:
    """Topics of the log -> their message type ("" without a schema), sorted by topic; from the
    summary's channels (no message index is read), else by a linear pass."""
    return dict(sorted((ch.topic, schema.name if schema else "") for ch, schema in _channels(path)))


def list_image_topics(path: Path) -> dict[str, str]:
    """Image topics of the log -> their message type, sorted by topic."""
    return {topic: msgtype for topic, msgtype in list_topics(path).items() if msgtype in IMAGE_TYPES}


def select_image_topic(path: Path, topic: str | None = None) -> str:
    """``topic`` if the log has it as an image topic; without one, the log's only image topic."""
    candidates = list_image_topics(path)
    if topic is not None:
        if topic not in candidates:
            raise McapError(f"{path} has no image topic {topic} (image topics: {', '.join(candidates) or 'none'})")
        return topic
    if not candidates:
        raise McapError(f"{path} has no image topic (looked for {', '.join(IMAGE_TYPES)})")
    if len(candidates) > 1:
        raise McapError(f"{path} has several image topics, choose one: {', '.join(candidates)}")
    return next(iter(candidates))


def iter_images(path: Path, topic: str | None = None, stats: ReadStats | None = None) -> Iterator[ImageFrame]:
    """Gray images of ``topic`` (or of the only image topic) in file order.

    The topic is checked now; decoding happens while iterating. Undecodable frames are
    skipped and counted in ``stats``; McapError when not one frame could be decoded.
    """
    path = check_mcap_file(path)
    topic = select_image_topic(path, topic)
    return _iter_images(path, topic, ReadStats() if stats is None else stats)


def _iter_images(path: Path, topic: str, stats: ReadStats) -> Iterator[ImageFrame]:
    decoders: dict[int, Callable[[bytes], tuple[int, Any]]] = {}
    for schema, channel, message in _messages(path, stats, {topic}):
        if schema is None or schema.name not in IMAGE_TYPES:
            continue
        if channel.id not in decoders:
            decoders[channel.id] = _image_decoder(schema, channel)
        try:
            stamp_ns, m = decoders[channel.id](message.data)
            gray = _to_gray(m, schema.name in _COMPRESSED_TYPES, topic)
        except _CORRUPT:
            gray = None
        if gray is None:
            stats.skipped += 1
            continue
        stats.decoded += 1
        yield ImageFrame(stamp_ns or message.log_time, message.log_time, topic, gray)
    if stats.decoded == 0:
        problems = stats.problems()
        raise McapError(f"no readable image on {topic} in {path}" + (f" ({'; '.join(problems)})" if problems else ""))


def iter_messages(
    path: Path, topics: Collection[str], stats: ReadStats | None = None, attachments: dict[str, bytes] | None = None
) -> Iterator[Ros2Message]:
    """Decoded ROS 2 messages of ``topics`` in file order (topics are checked now);
    ``attachments``, when given, is filled with the log's attachments in the same pass."""
    path = check_mcap_file(path)
    available = {ch.topic: (ch, schema) for ch, schema in _channels(path)}
    missing = sorted(set(topics) - set(available))
    if missing:
        raise McapError(f"{path} has no topic {missing[0]} (topics: {', '.join(sorted(available)) or 'none'})")
    for topic in topics:
        _ros2_decoder(available[topic][1], available[topic][0])
    return _iter_messages(path, set(topics), ReadStats() if stats is None else stats, attachments)


def _iter_messages(
    path: Path, topics: set[str], stats: ReadStats, attachments: dict[str, bytes] | None
) -> Iterator[Ros2Message]:
    decoders: dict[int, Callable[[bytes], Any]] = {}
    for schema, channel, message in _messages(path, stats, topics, attachments):
        if channel.id not in decoders:
            decoders[channel.id] = _ros2_decoder(schema, channel)
        try:
            msg = decoders[channel.id](message.data)
        except _CORRUPT:
            stats.skipped += 1
            continue
        stats.decoded += 1
        # not None: the channel's decoder was made from its schema (_ros2_decoder refuses None)
        yield Ros2Message(channel.topic, cast(Schema, schema).name, message.log_time, message.publish_time, msg)


def _index_covers(summary: Summary, kind: type[Attachment] | type[Metadata]) -> bool:
    """Whether the summary's index of attachments or metadata lists every one its statistics count."""
    stats = summary.statistics
    if stats is None:
        return False
    if kind is Attachment:
        return stats.attachment_count == len(summary.attachment_indexes)
    return stats.metadata_count == len(summary.metadata_indexes)


def _indexed_records(path: Path, kind: type[Attachment] | type[Metadata]) -> list[Any] | None:
    """The file's attachment or metadata records through the summary's index; None when it has
    no index that covers them all, or a damaged one (a linear pass then finds and notes it)."""
    with open(check_mcap_file(path), "rb") as stream:
        reader = SeekingReader(stream)
        try:
            summary = reader.get_summary()
            if summary is None or not _index_covers(summary, kind):
                return None
            return list(reader.iter_attachments() if kind is Attachment else reader.iter_metadata())
        except (*_DAMAGE, OSError):
            return None


def _records_of(path: Path, kind: type[Attachment] | type[Metadata], stats: ReadStats | None) -> list[Any]:
    indexed = _indexed_records(path, kind)
    if indexed is not None:
        return indexed
    return [r for r in _records(path, ReadStats() if stats is None else stats, emit_chunks=True) if isinstance(r, kind)]


def read_attachments(path: Path, stats: ReadStats | None = None) -> dict[str, bytes]:
    """Attachment name -> content (a later attachment of the same name wins), through the
    summary's index, or by a linear pass when the file has none that covers them all."""
    return {r.name: r.data for r in _records_of(path, Attachment, stats)}


def read_metadata(path: Path, stats: ReadStats | None = None) -> dict[str, dict[str, str]]:
    """Metadata name -> its string mapping (a later record of the same name wins), as
    :func:`read_attachments` finds them."""
    return {r.name: dict(r.metadata) for r in _records_of(path, Metadata, stats)}


def _topic_summaries(
    channels: Mapping[int, Channel],
    schemas: Mapping[int, Schema],
    counts: Mapping[int, int],
    spans: Mapping[int, tuple[int, int]],
) -> tuple[TopicSummary, ...]:
    topics = []
    for i, ch in sorted(channels.items(), key=lambda item: (item[1].topic, item[0])):
        schema = schemas.get(ch.schema_id)
        first, last = spans.get(i, (None, None))
        topics.append(
            TopicSummary(ch.topic, schema.name if schema else "", ch.message_encoding, counts.get(i, 0), first, last)
        )
    return tuple(topics)


def _count(
    counts: dict[int, int], spans: dict[int, tuple[int, int]], channel_id: int, n: int, first: int, last: int
) -> None:
    """Add ``n`` messages logged from ``first`` to ``last`` (ns) to a channel's count and span."""
    if n:
        counts[channel_id] = counts.get(channel_id, 0) + n
        low, high = spans.get(channel_id, (first, last))
        spans[channel_id] = (min(low, first), max(high, last))


_MESSAGE_INDEX_OPCODE = 0x07


def _message_indexes(block: bytes) -> Iterator[tuple[int, int, int, int]]:
    """``(channel_id, count, first, last log time)`` of each Message Index record in ``block``
    (the records after a chunk: opcode u8, length u64, channel u16, (log time, offset) u64 pairs)."""
    pos = 0
    while pos < len(block):
        opcode, length = struct.unpack_from("<BQ", block, pos)
        if opcode == _MESSAGE_INDEX_OPCODE:
            channel_id, size = struct.unpack_from("<HI", block, pos + 9)
            if size:
                stamps = struct.unpack_from(f"<{size // 8}Q", block, pos + 15)[0::2]
                yield channel_id, len(stamps), min(stamps), max(stamps)
        pos += 9 + length


def _indexed_summary(path: Path) -> McapSummary | str:
    """The summary from the file's summary section and its chunks' message indexes, or why it
    cannot be (no summary, no message indexes, an index that does not fit the file)."""
    size = path.stat().st_size
    with open(path, "rb") as stream:
        reader = SeekingReader(stream)
        try:
            header, summary = reader.get_header(), reader.get_summary()
            if summary is None:
                return "it has no summary section"
            if summary.statistics is None:
                return "it has no statistics record"
            if not summary.chunk_indexes and summary.statistics.message_count:
                return "it has no chunk indexes"
            counts: dict[int, int] = {}
            spans: dict[int, tuple[int, int]] = {}
            for chunk in summary.chunk_indexes:
                start = chunk.chunk_start_offset + chunk.chunk_length
                if not chunk.message_index_offsets or start + chunk.message_index_length > size:
                    return "its chunks have no message indexes"
                stream.seek(start)
                for channel_id, n, first, last in _message_indexes(stream.read(chunk.message_index_length)):
                    _count(counts, spans, channel_id, n, first, last)
            indexed = sum(counts.values())
            if summary.statistics.message_count != indexed:
                return f"its message indexes hold {indexed} of its {summary.statistics.message_count} messages"
            if not (_index_covers(summary, Attachment) and _index_covers(summary, Metadata)):
                return "its attachment or metadata index is incomplete"
            metadata = {r.name: dict(r.metadata) for r in reader.iter_metadata()}
        except (*_DAMAGE, OSError):
            return "its summary section cannot be read"
    attachments = tuple(
        AttachmentInfo(a.name, a.media_type, a.data_size, a.log_time) for a in summary.attachment_indexes
    )
    return McapSummary(
        header.profile,
        header.library,
        _topic_summaries(summary.channels, summary.schemas, counts, spans),
        attachments,
        metadata,
        None,
    )


def summarize(path: Path) -> McapSummary:
    """Topics with counts and log-time spans, attachments, metadata: from the summary section and
    the message indexes, else from one linear pass (``scanned`` says why), truncation tolerated."""
    indexed = _indexed_summary(check_mcap_file(path))
    if isinstance(indexed, McapSummary):
        return indexed
    stats = ReadStats()
    header = Header(profile="", library="")
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    counts: dict[int, int] = {}
    spans: dict[int, tuple[int, int]] = {}
    attachments: list[AttachmentInfo] = []
    metadata: dict[str, dict[str, str]] = {}
    for record in _records(path, stats):
        if isinstance(record, Header):
            header = record
        elif isinstance(record, Schema):
            schemas[record.id] = record
        elif isinstance(record, Channel):
            channels[record.id] = record
        elif isinstance(record, Message):
            _count(counts, spans, record.channel_id, 1, record.log_time, record.log_time)
        elif isinstance(record, Attachment):
            attachments.append(AttachmentInfo(record.name, record.media_type, len(record.data), record.log_time))
        elif isinstance(record, Metadata):
            metadata[record.name] = dict(record.metadata)
    return McapSummary(
        header.profile,
        header.library,
        _topic_summaries(channels, schemas, counts, spans),
        tuple(attachments),
        metadata,
        stats.damage,
        f"read linearly: {indexed}",
    )


def camera_from_camera_info(msg: Any) -> UnifiedCamera:
    """The unified camera of a decoded ``sensor_msgs/msg/CameraInfo`` (layout: :mod:`visnav_cli.io.mcap_write`)."""
    d = [float(v) for v in msg.d]
    if msg.distortion_model != "mei_unified" or len(d) != 5:
        raise CameraError(
            f"camera_info has distortion model {msg.distortion_model!r} with {len(d)} coefficients; "
            "expected 'mei_unified' with d = [k1, k2, p1, p2, xi]"
        )
    k = [float(v) for v in msg.k]
    k1, k2, p1, p2, xi = d
    return UnifiedCamera(
        width=int(msg.width),
        height=int(msg.height),
        xi=xi,
        fx=k[0],
        fy=k[4],
        cx=k[2],
        cy=k[5],
        skew=k[1],
        k1=k1,
        k2=k2,
        p1=p1,
        p2=p2,
    )
