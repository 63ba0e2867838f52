"""MCAP at the record level: one linear pass over a file's records or its messages, stopping at
damage and saying so in a :class:`ReadStats`, and the image message types visnav reads."""

from __future__ import annotations

import os
import struct
from collections.abc import Collection, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import BinaryIO

import zstandard
from mcap.exceptions import McapError as McapLibError
from mcap.reader import SeekingReader
from mcap.records import Attachment, Channel, Header, McapRecord, Message, Schema
from mcap.stream_reader import StreamReader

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


def iter_records(path: Path, stats: ReadStats, emit_chunks: bool = False) -> Iterator[McapRecord]:
    """The file's records in order, the header first; stops at damage, noting it in ``stats``."""
    with open(check_mcap_file(path), "rb") as stream:
        # the stubs list concrete stream classes; StreamReader only calls read(n) on a file-like object
        stream_records = StreamReader(_Bounded(stream), emit_chunks=emit_chunks, validate_crcs=True).records  # type: ignore[arg-type]
        first = True
        while True:
            try:
                record = next(stream_records)
            except StopIteration:
                return
            except DAMAGE as e:
                reason = f"{type(e).__name__}: {e}" if str(e) else type(e).__name__
                if first:
                    raise McapError(f"{path} is not a readable MCAP file ({reason})") from None
                stats.damage = f"{path} is truncated or damaged near byte {stream.tell()} ({reason})"
                return
            if first and not isinstance(record, Header):
                raise McapError(f"{path} is not a readable MCAP file (no header record)")
            first = False
            yield record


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


def list_channels(path: Path) -> list[tuple[Channel, Schema | None]]:
    """Every channel with its schema: from the summary section, or by a linear pass without one."""
    with open(check_mcap_file(path), "rb") as stream:
        try:
            summary = SeekingReader(stream).get_summary()
        except (*DAMAGE, OSError):
            summary = None
    if summary is not None and summary.channels:
        schemas, channels = summary.schemas, summary.channels
    else:
        schemas, channels = {}, {}
        for record in iter_records(path, ReadStats()):
            if isinstance(record, Schema):
                schemas[record.id] = record
            elif isinstance(record, Channel):
                channels[record.id] = record
    return [(channels[i], schemas.get(channels[i].schema_id)) for i in sorted(channels)]
