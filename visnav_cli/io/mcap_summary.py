"""What an MCAP log holds, without decompressing a message: its topics with their counts and
times, attachments and metadata, from the summary section and the chunks' message indexes; a
file without a usable summary (none, or one that lacks channel or schema records, indexes, or
statistics to check them by) is scanned linearly, and :class:`McapSummary` says why."""

from __future__ import annotations

import struct
from collections.abc import Collection, Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from mcap.reader import SeekingReader
from mcap.records import Attachment, Channel, Header, Message, Metadata, Schema, Statistics
from mcap.summary import Summary

from visnav_cli.errors import McapError
from visnav_cli.io.mcap_records import (
    DAMAGE,
    IMAGE_TYPES,
    NS_PER_S,
    ReadStats,
    check_mcap_file,
    iter_records,
    list_channels,
    summary_gap,
)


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
        return (self.count - 1) * NS_PER_S / (self.last_ns - self.first_ns)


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


def list_topics(path: Path) -> dict[str, str]:
    """Topics of the log -> their message type ("" without a schema), sorted by topic; from the
    summary's channels (no message index is read), else by a linear pass."""
    return dict(sorted((ch.topic, schema.name if schema else "") for ch, schema in list_channels(path)))


def list_image_topics(path: Path) -> dict[str, str]:
    """Image topics of the log -> their message type, sorted by topic."""
    return {topic: msgtype for topic, msgtype in list_topics(path).items() if msgtype in IMAGE_TYPES}


def select_image_topic(path: Path, topic: str | None = None) -> str:
    """``topic`` if the log has it as an image topic; without one, the log's only image topic."""
    return choose_image_topic(path, topic, list_image_topics(path))


def choose_image_topic(path: Path, topic: str | None, candidates: Collection[str], option: str = "") -> str:
    """``topic`` if it is one of the image topics ``candidates`` of the log at ``path``; without one,
    the only candidate. McapError naming the candidates otherwise (``option``: how to choose, e.g.
    ``" with --topic"``)."""
    if topic is not None:
        if topic not in candidates:
            raise McapError(f"{path} has no image topic {topic} (image topics: {', '.join(candidates) or 'none'})")
        return topic
    if not candidates:
        raise McapError(f"{path} has no image topic (looked for {', '.join(IMAGE_TYPES)})")
    if len(candidates) > 1:
        raise McapError(f"{path} has several image topics, choose one{option}: {', '.join(candidates)}")
    return next(iter(candidates))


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
        except (*DAMAGE, OSError):
            return None


def _records_of(path: Path, kind: type[Attachment] | type[Metadata], stats: ReadStats | None) -> list[Any]:
    indexed = _indexed_records(path, kind)
    if indexed is not None:
        return indexed
    return [
        r for r in iter_records(path, ReadStats() if stats is None else stats, emit_chunks=True) if isinstance(r, kind)
    ]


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


def _counts_agree(counts: Mapping[int, int], statistics: Statistics, channels: Mapping[int, Channel]) -> bool:
    """Whether the message indexes' counts per channel are the statistics record's (when it has
    them: an empty map means none) and every counted channel has its record in the summary."""
    per_channel = {i: n for i, n in statistics.channel_message_counts.items() if n}
    return counts.keys() <= channels.keys() and (not per_channel or per_channel == counts)


def _indexed_summary(path: Path) -> McapSummary | str:
    """The summary from the file's summary section and its chunks' message indexes, or why it
    cannot be (no summary, no statistics, channel or schema records it does not repeat, no
    message indexes, an index that does not fit the file or disagrees with the statistics)."""
    size = path.stat().st_size
    with open(path, "rb") as stream:
        reader = SeekingReader(stream)
        try:
            header, summary = reader.get_header(), reader.get_summary()
            if summary is None:
                return "it has no summary section"
            if summary.statistics is None:
                return "it has no statistics record"
            gap = summary_gap(summary)
            if gap is not None:
                return gap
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
            if not _counts_agree(counts, summary.statistics, summary.channels):
                return "its message indexes disagree with its statistics on a channel's count"
            if not (_index_covers(summary, Attachment) and _index_covers(summary, Metadata)):
                return "its attachment or metadata index is incomplete"
            metadata = {r.name: dict(r.metadata) for r in reader.iter_metadata()}
        except (*DAMAGE, OSError):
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
    for record in iter_records(path, stats):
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
