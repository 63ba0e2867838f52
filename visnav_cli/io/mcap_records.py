"""MCAP at the record level: one linear pass over a file's records or its messages, stopping at
damage and saying so in a :class:`ReadStats`, and checking what it read against the file's
statistics record; whether a summary section holds every channel and schema; and the image
message types visnav reads."""

from __future__ import annotations

import os
import struct
from collections.abc import Collection, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import BinaryIO

import zstandard
from mcap.exceptions import McapError as McapLibError
from mcap.reader import SeekingReader
from mcap.records import Attachment, Channel, Header, McapRecord, Message, Metadata, Schema, Statistics
from mcap.stream_reader import StreamReader
from mcap.summary import Summary

from visnav_cli.errors import McapError
from visnav_cli.io.ros_msgs import COMPRESSED_IMAGE, IMAGE

MAGIC = b"\x89MCAP0\r\n"
NS_PER_S = 1_000_000_000
FOXGLOVE_COMPRESSED_IMAGE = "foxglove.CompressedImage"
FOXGLOVE_RAW_IMAGE = "foxglove.RawImage"
IMAGE_TYPES = (COMPRESSED_IMAGE, IMAGE, FOXGLOVE_COMPRESSED_IMAGE, FOXGLOVE_RAW_IMAGE)
#: What a damaged or truncated file raises inside mcap's record parser and its decompressors
#: (MemoryError: a damaged size field asking a decompressor for more than there is memory).
DAMAGE = (McapLibError, struct.error, ValueError, RuntimeError, OverflowError, MemoryError, zstandard.ZstdError)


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


#: What a command that takes MCAP files says of a bag.
_BAG_HINT = "build-memory, calibrate --log and evaluate read bags; this command reads MCAP files"


def check_mcap_file(path: Path) -> Path:
    """Fail with one line unless ``path`` is a non-empty file starting with the MCAP magic."""
    path = Path(path)
    if path.is_dir():
        if (path / "metadata.yaml").is_file():
            raise McapError(f"{path} is a rosbag2 bag, expected an MCAP file ({_BAG_HINT})")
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
        bag = {".bag": "a ROS 1 bag", ".db3": "a rosbag2 sqlite3 file"}.get(path.suffix)
        raise McapError(f"{path} is not an MCAP file" + (f" but {bag} ({_BAG_HINT})" if bag else ""))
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


@dataclass
class _Tally:
    """What a linear pass met: messages per channel, attachments, metadata, the statistics record."""

    messages: dict[int, int] = field(default_factory=dict)
    attachments: int = 0
    metadata: int = 0
    statistics: Statistics | None = None

    def add(self, record: McapRecord) -> None:
        if isinstance(record, Message):
            self.messages[record.channel_id] = self.messages.get(record.channel_id, 0) + 1
        elif isinstance(record, Attachment):
            self.attachments += 1
        elif isinstance(record, Metadata):
            self.metadata += 1
        elif isinstance(record, Statistics):
            self.statistics = record

    def disagreement(self, messages_seen: bool) -> str | None:
        """How the records read disagree with the statistics record (None: they agree, or there is
        none); messages only when ``messages_seen`` (a pass that left the chunks closed saw none)."""
        s = self.statistics
        if s is None:
            return None
        found = [("attachment", s.attachment_count, self.attachments), ("metadata", s.metadata_count, self.metadata)]
        if messages_seen:
            found.insert(0, ("message", s.message_count, sum(self.messages.values())))
        for kind, counted, read in found:
            if counted != read:
                return f"its statistics record counts {counted} {kind} record(s), the file holds {read}"
        per_channel = {i: n for i, n in s.channel_message_counts.items() if n}
        if messages_seen and per_channel and per_channel != self.messages:
            wrong = min(set(per_channel.items()) ^ set(self.messages.items()))[0]
            return (
                f"its statistics record counts {per_channel.get(wrong, 0)} message(s) on channel {wrong}, "
                f"the file holds {self.messages.get(wrong, 0)}"
            )
        return None


def iter_records(path: Path, stats: ReadStats, emit_chunks: bool = False) -> Iterator[McapRecord]:
    """The file's records in order, the header first; stops at damage, noting it in ``stats``.

    A file read to its end is checked against its statistics record (the messages too unless
    ``emit_chunks``): McapError when they disagree, a file inconsistent with itself (cut, spliced
    or written by a faulty writer), whose records cannot be trusted to be all there are."""
    tally = _Tally()
    with open(check_mcap_file(path), "rb") as stream:
        # the stubs list concrete stream classes; StreamReader only calls read(n) on a file-like object
        stream_records = StreamReader(_Bounded(stream), emit_chunks=emit_chunks, validate_crcs=True).records  # type: ignore[arg-type]
        first = True
        while True:
            try:
                record = next(stream_records)
            except StopIteration:
                break
            except DAMAGE as e:
                reason = f"{type(e).__name__}: {e}" if str(e) else type(e).__name__
                if first:
                    raise McapError(f"{path} is not a readable MCAP file ({reason})") from None
                stats.damage = f"{path} is truncated or damaged near byte {stream.tell()} ({reason})"
                return
            if first and not isinstance(record, Header):
                raise McapError(f"{path} is not a readable MCAP file (no header record)")
            first = False
            tally.add(record)
            yield record
    disagreement = tally.disagreement(messages_seen=not emit_chunks)
    if disagreement:
        raise McapError(f"{path} is inconsistent: {disagreement}")


def iter_raw_messages(
    path: Path, stats: ReadStats, topics: Collection[str] | None = None, attachments: dict[str, bytes] | None = None
) -> Iterator[tuple[Schema | None, Channel, Message]]:
    """The messages of ``topics`` (all: None) with their schema and channel, in file order;
    ``attachments``, when given, is filled with the attachments met on the way."""
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    for record in iter_records(path, stats):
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


def summary_gap(summary: Summary) -> str | None:
    """Why the summary's channel and schema records may not be all of the file's (None: they are,
    as its statistics and its chunks' message indexes attest). A writer may repeat none of them
    (mcap's ``repeat_channels``, ``repeat_schemas``): they are then only in the data section."""
    s = summary.statistics
    if s is None:
        return "it has no statistics record"
    if len(summary.channels) < s.channel_count:
        if not summary.channels:
            return "its summary repeats no channel records"
        return f"its summary repeats {len(summary.channels)} of its {s.channel_count} channel records"
    used = set(s.channel_message_counts).union(*(c.message_index_offsets for c in summary.chunk_indexes))
    if not used <= summary.channels.keys():
        return f"its summary lacks the channel record of channel {min(used - summary.channels.keys())}"
    for channel in summary.channels.values():
        if channel.schema_id and channel.schema_id not in summary.schemas:
            if not summary.schemas:
                return "its summary repeats no schema records"
            return f"its summary lacks the schema record of {channel.topic}"
    return None


def list_channels(path: Path) -> list[tuple[Channel, Schema | None]]:
    """Every channel with its schema: from the summary section when it holds them all
    (:func:`summary_gap`), else by a linear pass."""
    with open(check_mcap_file(path), "rb") as stream:
        try:
            summary = SeekingReader(stream).get_summary()
        except (*DAMAGE, OSError):
            summary = None
    if summary is not None and summary_gap(summary) is None:
        schemas, channels = summary.schemas, summary.channels
    else:
        schemas, channels = {}, {}
        for record in iter_records(path, ReadStats()):
            if isinstance(record, Schema):
                schemas[record.id] = record
            elif isinstance(record, Channel):
                channels[record.id] = record
    return [(channels[i], schemas.get(channels[i].schema_id)) for i in sorted(channels)]
