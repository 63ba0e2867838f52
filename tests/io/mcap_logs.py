"""Small MCAP logs for the reading tests, written in tmp_path: images of every encoding, plain
messages, long logs to cut and damage."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import cv2
import numpy as np
from mcap.reader import make_reader
from mcap.writer import Writer as McapWriter

from visnav_cli.io.mcap_read import iter_images
from visnav_cli.io.mcap_records import ReadStats
from visnav_cli.io.mcap_write import Ros2McapWriter, header, mono8_image, odometry
from visnav_cli.io.ros_msgs import IMAGE, ODOMETRY

NS = 1_000_000_000


def textured(seed: int, shape: tuple[int, int] = (48, 64)) -> np.ndarray:
    """A gray image with smooth structure and noise (compresses like a photo)."""
    rng = np.random.default_rng(seed)
    v, u = np.mgrid[0 : shape[0], 0 : shape[1]]
    smooth = 120 + 80 * np.sin(u / 7.0 + seed) * np.cos(v / 5.0)
    return np.clip(smooth + rng.normal(0, 10, shape), 0, 255).astype(np.uint8)


def encode(gray: np.ndarray, ext: str) -> bytes:
    return cv2.imencode(ext, gray)[1].tobytes()


def raw_image(stamp_ns: int, pixels: np.ndarray, encoding: str, step: int | None = None) -> dict:
    """A ``sensor_msgs/msg/Image`` dict of (H, W) or (H, W, C) uint8 pixels, rows padded to ``step``."""
    height, width = pixels.shape[:2]
    row_bytes = pixels.reshape(height, -1)
    step = row_bytes.shape[1] if step is None else step
    padded = np.zeros((height, step), np.uint8)
    padded[:, : row_bytes.shape[1]] = row_bytes
    return {
        "header": header(stamp_ns, "camera_optical"),
        "height": height,
        "width": width,
        "encoding": encoding,
        "step": step,
        "data": padded.tobytes(),
    }


def foxglove_protobuf() -> tuple[bytes, Any]:
    """A FileDescriptorSet of Foxglove's ``CompressedImage``, ``FrameTransform`` and
    ``FrameTransforms`` (fields as Foxglove's schemas number them) and ``name -> message class``."""
    from google.protobuf import descriptor_pb2, descriptor_pool, message_factory, timestamp_pb2

    timestamp_file = descriptor_pb2.FileDescriptorProto()
    timestamp_pb2.DESCRIPTOR.CopyToProto(timestamp_file)
    file = descriptor_pb2.FileDescriptorProto(
        name="foxglove/schemas.proto",
        package="foxglove",
        syntax="proto3",
        dependency=["google/protobuf/timestamp.proto"],
    )
    f = descriptor_pb2.FieldDescriptorProto
    stamp = (f.TYPE_MESSAGE, ".google.protobuf.Timestamp")
    messages = {
        "CompressedImage": [("timestamp", *stamp), ("data", f.TYPE_BYTES), ("format", f.TYPE_STRING)]
        + [("frame_id", f.TYPE_STRING)],
        "Vector3": [(axis, f.TYPE_DOUBLE) for axis in "xyz"],
        "Quaternion": [(axis, f.TYPE_DOUBLE) for axis in "xyzw"],
        "FrameTransform": [("timestamp", *stamp), ("parent_frame_id", f.TYPE_STRING), ("child_frame_id", f.TYPE_STRING)]
        + [("translation", f.TYPE_MESSAGE, ".foxglove.Vector3"), ("rotation", f.TYPE_MESSAGE, ".foxglove.Quaternion")],
    }
    for name, fields in messages.items():
        message = file.message_type.add(name=name)
        for number, (field, kind, *type_name) in enumerate(fields, 1):
            message.field.add(name=field, number=number, type=kind, type_name=type_name[0] if type_name else None)
    transforms = file.message_type.add(name="FrameTransforms")
    transforms.field.add(
        name="transforms", number=1, type=f.TYPE_MESSAGE, type_name=".foxglove.FrameTransform", label=f.LABEL_REPEATED
    )
    file_set = descriptor_pb2.FileDescriptorSet(file=[timestamp_file, file])
    pool = descriptor_pool.DescriptorPool()
    for each in file_set.file:
        pool.Add(each)
    names = [*messages, "FrameTransforms"]
    return file_set.SerializeToString(), {
        n: message_factory.GetMessageClass(pool.FindMessageTypeByName(f"foxglove.{n}")) for n in names
    }


def write_images(path: Path, topic: str, frames: list[tuple[str, dict]]) -> Path:
    """Frames (msgtype, msg) at log times 1 s, 2 s, ..."""
    with Ros2McapWriter(path) as out:
        for i, (msgtype, msg) in enumerate(frames):
            out.write(topic, msgtype, msg, (i + 1) * NS)
    return path


def write_plain(
    path: Path,
    topic: str,
    schema: tuple[str, str, bytes] | None,
    message_encoding: str,
    payloads: list[bytes],
    profile: str = "",
) -> Path:
    """An MCAP written with the plain mcap writer (any encoding; ``schema`` None: schema id 0):
    payloads at log times 1 s, 2 s, ..."""
    with open(path, "wb") as stream:
        writer = McapWriter(stream)
        writer.start(profile=profile, library="test")
        schema_id = 0 if schema is None else writer.register_schema(*schema)
        channel = writer.register_channel(topic, message_encoding, schema_id)
        for i, payload in enumerate(payloads):
            writer.add_message(channel, (i + 1) * NS, payload, (i + 1) * NS)
        writer.finish()
    return path


def cdr_payloads(tmp_path: Path, msgtype: str, msgs: list[dict]) -> list[bytes]:
    """CDR bytes of ``msgs`` as the ROS 2 writer encodes them."""
    path = tmp_path / "payloads.mcap"
    with Ros2McapWriter(path) as out:
        for msg in msgs:
            out.write("/x", msgtype, msg, 0)
    with open(path, "rb") as stream:
        return [m.data for _, _, m in make_reader(stream).iter_messages()]


def images(path: Path, topic: str | None = None) -> tuple[list, ReadStats]:
    stats = ReadStats()
    return list(iter_images(path, topic, stats)), stats


def write_long_log(path: Path, n: int = 12) -> list[np.ndarray]:
    """Large raw frames so that the log spans several 1 MiB chunks; plus odometry, an attachment, metadata."""
    rng = np.random.default_rng(0)
    grays = [rng.integers(0, 256, (512, 512), dtype=np.uint8) for _ in range(n)]
    with Ros2McapWriter(path) as out:
        out.metadata("run", {"seed": "0"})
        for i, gray in enumerate(grays):
            out.write("/cam", IMAGE, mono8_image(i * NS, gray), i * NS)
            out.write("/odom", ODOMETRY, odometry(i * NS, float(i), 0.0, 0.0, 1.0, 0.0), i * NS)
        out.attach("notes.txt", b"hello", "text/plain", 0)
    return grays
