"""Read MCAP logs: images and messages (ROS 2, and Foxglove's JSON and protobuf).

Images come from ``sensor_msgs/msg/CompressedImage`` (jpeg, png) and ``sensor_msgs/msg/Image``
(mono8, 8UC1, mono16, bgr8, rgb8, bgra8, rgba8) in CDR, and from ``foxglove.CompressedImage`` / ``foxglove.RawImage``
in JSON or protobuf (protobuf needs the ``protobuf`` package); all are returned as uint8
gray (H, W).

Messages are read linearly (:mod:`visnav_cli.io.mcap_records`), in file (recording) order, so
that a truncated or damaged file still gives everything before the damage: reading stops there
and the reason is kept in a :class:`~visnav_cli.io.mcap_records.ReadStats` the caller passes in
(and prints; nothing is printed here). A frame that cannot be decoded is skipped and counted.
:class:`~visnav_cli.errors.McapError` is raised for a path that is not a readable MCAP file,
when nothing usable remains, and at the end of a file whose records disagree with its
statistics record. What a file holds (topics, attachments, metadata) is read from
its summary by :mod:`visnav_cli.io.mcap_summary`.
"""

from __future__ import annotations

import base64
import json
import struct
from collections.abc import Callable, Collection, Iterator
from dataclasses import dataclass
from pathlib import Path
from types import SimpleNamespace
from typing import Any, cast

import cv2
import numpy as np
from mcap.records import Channel, Schema
from mcap_ros2.decoder import DecoderFactory

from visnav_cli.camera.double_sphere import DoubleSphereCamera
from visnav_cli.camera.equirectangular import EquirectangularCamera
from visnav_cli.camera.eucm import EucmCamera
from visnav_cli.camera.kannala_brandt import KannalaBrandtCamera
from visnav_cli.camera.model import CentralCamera
from visnav_cli.camera.unified import UnifiedCamera
from visnav_cli.errors import CameraError, McapError
from visnav_cli.io.image_bytes import check_declared_size, decode_gray
from visnav_cli.io.mcap_records import (
    FOXGLOVE_COMPRESSED_IMAGE,
    IMAGE_TYPES,
    NS_PER_S,
    ReadStats,
    check_mcap_file,
    iter_raw_messages,
    list_channels,
)
from visnav_cli.io.mcap_summary import select_image_topic
from visnav_cli.io.ros_msgs import COMPRESSED_IMAGE, ODOMETRY, POSE_STAMPED, msgdef

_COMPRESSED_TYPES = (COMPRESSED_IMAGE, FOXGLOVE_COMPRESSED_IMAGE)
_COMPRESSED_FORMATS = ("jpeg", "jpg", "png")
#: raw encoding -> (channels, bytes per channel, cv2 conversion to gray or None)
_RAW_ENCODINGS = {
    "mono8": (1, 1, None),
    "bgr8": (3, 1, cv2.COLOR_BGR2GRAY),
    "rgb8": (3, 1, cv2.COLOR_RGB2GRAY),
    "8UC1": (1, 1, None),
    "mono16": (1, 2, None),
    "bgra8": (4, 1, cv2.COLOR_BGRA2GRAY),
    "rgba8": (4, 1, cv2.COLOR_RGBA2GRAY),
}
#: What one undecodable message raises in the CDR, JSON, base64 and protobuf decoders.
_CORRUPT = (ValueError, TypeError, AttributeError, IndexError, KeyError, struct.error)


@dataclass(frozen=True)
class ImageFrame:
    """One image: ``stamp_ns`` is the header's capture stamp (the log time when it is zero)."""

    stamp_ns: int
    log_time_ns: int
    topic: str
    gray: np.ndarray  # (H, W) uint8


@dataclass(frozen=True)
class Ros2Message:
    """A decoded message (ROS 2, or Foxglove's JSON or protobuf); ``msg`` has the type's fields as attributes."""

    topic: str
    msgtype: str
    log_time_ns: int
    publish_time_ns: int
    msg: Any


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


def _message_decoder(schema: Schema | None, channel: Channel) -> Callable[[bytes], Any]:
    """``data -> message`` of a channel: ROS 2 CDR, or JSON and protobuf as Foxglove's schemas
    (a JSON object's fields as attributes, a protobuf message of the channel's schema)."""
    encoding = channel.message_encoding
    if encoding == "cdr":
        return _ros2_decoder(schema, channel)
    if encoding == "json":
        return lambda data: json.loads(data, object_hook=lambda d: SimpleNamespace(**d))
    if encoding == "protobuf":
        if schema is None:
            raise McapError(f"{channel.topic}: protobuf messages without a schema cannot be decoded")
        cls = _protobuf_class(schema, channel.topic)
        from google.protobuf.message import DecodeError

        def parse(data: bytes) -> Any:
            try:
                return cls.FromString(data)
            except DecodeError as e:
                raise ValueError(str(e)) from None

        return parse
    raise McapError(f"{channel.topic}: {encoding!r} messages are not supported (cdr, json, protobuf)")


def _image_decoder(schema: Schema, channel: Channel) -> Callable[[bytes], tuple[int, Any]]:
    """``data -> (stamp_ns, message)``; the message has the image fields as attributes."""
    decode = _message_decoder(schema, channel)
    encoding = channel.message_encoding

    def parse(data: bytes) -> tuple[int, Any]:
        m = decode(data)
        if encoding == "cdr":
            return m.header.stamp.sec * NS_PER_S + m.header.stamp.nanosec, m
        if encoding == "json":
            m.data = base64.b64decode(m.data, validate=True)
            return m.timestamp.sec * NS_PER_S + m.timestamp.nsec, m
        return m.timestamp.seconds * NS_PER_S + m.timestamp.nanos, m

    return parse


def _to_gray(m: Any, compressed: bool, topic: str) -> np.ndarray | None:
    """uint8 (H, W) of a decoded image message; None when its pixels cannot be decoded."""
    if compressed:
        if not any(f in m.format.lower() for f in _COMPRESSED_FORMATS):
            raise McapError(f"unsupported image format {m.format!r} on {topic} (supported: jpeg, png)")
        return decode_gray(m.data, f"an image on {topic}")
    if m.encoding not in _RAW_ENCODINGS:
        raise McapError(f"unsupported encoding {m.encoding!r} on {topic} (supported: {', '.join(_RAW_ENCODINGS)})")
    channels, depth, to_gray = _RAW_ENCODINGS[m.encoding]
    width, height, step = int(m.width), int(m.height), int(m.step)
    check_declared_size(width, height, f"an image on {topic}")
    if width <= 0 or height <= 0 or step < width * channels * depth or len(m.data) < step * height:
        return None
    rows = np.frombuffer(m.data, np.uint8, count=step * height).reshape(height, step)[:, : width * channels * depth]
    if depth == 2:  # mono16 to 8 bits as cv_bridge converts it: v / 256, rounded
        big_endian = bool(getattr(m, "is_bigendian", False))
        pixels = np.ascontiguousarray(rows).view(">u2" if big_endian else "<u2")
        return np.minimum(np.rint(pixels / 256.0), 255).astype(np.uint8)
    if to_gray is None:
        return rows.copy()
    return cv2.cvtColor(np.ascontiguousarray(rows).reshape(height, width, channels), to_gray)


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
    for schema, channel, message in iter_raw_messages(path, stats, {topic}):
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


#: A pose message read by :data:`POSE_READERS`: (stamp_ns, x_ros, y_ros, qx, qy, qz, qw).
PoseRow = tuple[int, float, float, float, float, float, float]


def _read_pose(data: bytes, strings: int, tail_bytes: int) -> PoseRow | None:
    """Header stamp and pose of a plain CDR message laid out as ``std_msgs/Header header``,
    ``strings - 1`` more strings, ``geometry_msgs/Pose pose`` and ``tail_bytes`` of float64 fields;
    None unless the message holds all of them (the schema's decoder then reads it, or fails)."""
    if len(data) < 12 or data[0] != 0 or data[1] not in (0, 1):  # CDR_BE or CDR_LE
        return None
    order = "<" if data[1] == 1 else ">"
    sec, nanosec = struct.unpack_from(order + "iI", data, 4)
    at = 12
    for _ in range(strings):  # uint32 length (the null included), aligned to 4 after the 4-byte header
        at += -(at - 4) % 4
        if at + 4 > len(data):
            return None
        (length,) = struct.unpack_from(order + "I", data, at)
        at += 4
        if length > 1:
            try:
                data[at : at + length - 1].decode("utf-8")
            except UnicodeDecodeError:
                return None
        at += length
    at += -(at - 4) % 8  # float64 aligned to 8
    if at + 56 + tail_bytes > len(data):
        return None
    px, py, _, qx, qy, qz, qw = struct.unpack_from(order + "7d", data, at)
    return sec * NS_PER_S + nanosec, px, py, qx, qy, qz, qw


#: Readers of the stamp and pose of PoseStamped and Odometry (header, child_frame_id, pose with
#: its covariance, twist with its covariance) for :func:`iter_messages`, 20 times faster than the
#: schema's decoder; used for channels whose schema is visnav's own definition of the type.
POSE_READERS: dict[str, Callable[[bytes], PoseRow | None]] = {
    POSE_STAMPED: lambda data: _read_pose(data, 1, 0),
    ODOMETRY: lambda data: _read_pose(data, 2, 8 * (36 + 6 + 36)),
}


def iter_messages(
    path: Path,
    topics: Collection[str],
    stats: ReadStats | None = None,
    attachments: dict[str, bytes] | None = None,
    readers: dict[str, Callable[[bytes], Any]] | None = None,
) -> Iterator[Ros2Message]:
    """Decoded messages of ``topics`` in file order (topics are checked now): ROS 2 CDR, JSON
    (its fields as attributes; without a schema the type is "") and protobuf (the channel's
    schema), as Foxglove writes them (:func:`_message_decoder`);
    ``attachments``, when given, is filled with the log's attachments in the same pass.

    ``readers`` (message type -> ``data -> value or None``, e.g. :data:`POSE_READERS`) read the
    messages of channels whose schema is visnav's definition of their type: the message is then
    what the reader returns, decoded by the schema only where that is None."""
    path = check_mcap_file(path)
    available = {ch.topic: (ch, schema) for ch, schema in list_channels(path)}
    missing = sorted(set(topics) - set(available))
    if missing:
        raise McapError(f"{path} has no topic {missing[0]} (topics: {', '.join(sorted(available)) or 'none'})")
    for topic in topics:
        _message_decoder(available[topic][1], available[topic][0])
    return _iter_messages(path, set(topics), ReadStats() if stats is None else stats, attachments, readers or {})


def _iter_messages(
    path: Path,
    topics: set[str],
    stats: ReadStats,
    attachments: dict[str, bytes] | None,
    readers: dict[str, Callable[[bytes], Any]],
) -> Iterator[Ros2Message]:
    decoders: dict[int, Callable[[bytes], Any]] = {}
    fast: dict[int, Callable[[bytes], Any] | None] = {}
    for schema, channel, message in iter_raw_messages(path, stats, topics, attachments):
        if channel.id not in decoders:
            decoders[channel.id] = _message_decoder(schema, channel)
            ours = schema is not None and schema.name in readers and schema.data == msgdef(schema.name).encode()
            fast[channel.id] = readers[cast(Schema, schema).name] if ours else None
        read = fast[channel.id]
        msg = None if read is None else read(message.data)
        try:
            if msg is None:
                msg = decoders[channel.id](message.data)
        except _CORRUPT:
            stats.skipped += 1
            continue
        stats.decoded += 1
        name = schema.name if schema is not None else ""  # (JSON messages may come without one)
        yield Ros2Message(channel.topic, name, message.log_time, message.publish_time, msg)


#: CameraInfo's ``distortion_model`` -> the number of coefficients in ``d`` (layouts: :mod:`.mcap_write`).
_CAMERA_INFO_MODELS = {
    "mei_unified": 5,
    "plumb_bob": 5,
    "equidistant": 4,
    "double_sphere": 2,
    "extended_unified": 2,
    "equirectangular": 0,
}


def camera_from_camera_info(msg: Any) -> CentralCamera:
    """The camera of a decoded ``sensor_msgs/msg/CameraInfo`` (layouts: :mod:`visnav_cli.io.mcap_write`)."""
    d = [float(v) for v in msg.d]
    model = msg.distortion_model
    if _CAMERA_INFO_MODELS.get(model) != len(d):
        raise CameraError(
            f"camera_info has distortion model {model!r} with {len(d)} coefficients; expected "
            + ", ".join(f"{name!r} with {n}" for name, n in _CAMERA_INFO_MODELS.items())
        )
    k = [float(v) for v in msg.k]
    size, (fx, fy, cx, cy) = (int(msg.width), int(msg.height)), (k[0], k[4], k[2], k[5])
    if model == "equirectangular":
        return EquirectangularCamera(*size)  # k is derived from the resolution (mcap_write)
    if model != "mei_unified" and k[1] != 0.0:
        raise CameraError(f"camera_info: the {model!r} model has no skew, got k[1] = {k[1]:g}")
    if model == "mei_unified":
        k1, k2, p1, p2, xi = d
        return UnifiedCamera(*size, xi=xi, fx=fx, fy=fy, cx=cx, cy=cy, skew=k[1], k1=k1, k2=k2, p1=p1, p2=p2)
    if model == "plumb_bob":
        return UnifiedCamera(*size, 0.0, fx, fy, cx, cy, 0.0, *d)
    if model == "equidistant":
        return KannalaBrandtCamera(*size, fx, fy, cx, cy, *d)
    if model == "double_sphere":
        return DoubleSphereCamera(*size, fx, fy, cx, cy, *d)
    return EucmCamera(*size, fx, fy, cx, cy, *d)
