"""One teach log's frames written into every input layout with the real writers: rosbag2 (mcap and
sqlite3 storage, rosbags' writer), ROS 1 bags (rosbags' writer), EuRoC / TUM-VI folders and plain
folders of images (cv2.imwrite); raw images in any encoding, or compressed jpeg / png."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import cv2
import numpy as np
from mcap.reader import make_reader
from rosbags.rosbag1 import Writer as Writer1
from rosbags.rosbag2 import StoragePlugin
from rosbags.rosbag2 import Writer as Writer2
from rosbags.typesys import Stores, get_typestore

from visnav_cli.io.mcap_read import iter_images
from visnav_cli.io.mcap_write import camera_info

ROS2 = get_typestore(Stores.ROS2_HUMBLE)
ROS1 = get_typestore(Stores.ROS1_NOETIC)
IMAGE = "sensor_msgs/msg/Image"
COMPRESSED = "sensor_msgs/msg/CompressedImage"
#: The teach log's topics copied into a bag besides its images.
COPIED = ("/odom", "/ground_truth/pose", "/camera/camera_info")
#: encoding -> (channels, dtype) of the raw pixels written from a gray image
RAW = {"mono8": (1, np.uint8), "mono16": (1, np.uint16), "rgb8": (3, np.uint8), "bgr8": (3, np.uint8)}
RAW |= {"rgba8": (4, np.uint8), "bgra8": (4, np.uint8), "8UC1": (1, np.uint8)}


def teach_messages(teach: Path) -> list[tuple[str, str, int, Any]]:
    """(topic, msgtype, log time ns, rosbags ROS 2 message) of the teach log's copied topics."""
    out = []
    with open(teach, "rb") as stream:
        for schema, channel, message in make_reader(stream).iter_messages(topics=list(COPIED)):
            out.append((channel.topic, schema.name, message.log_time, ROS2.deserialize_cdr(message.data, schema.name)))
    return out


def _header(store: Any, stamp_ns: int) -> Any:
    t = store.types
    time = t["builtin_interfaces/msg/Time"](sec=stamp_ns // 10**9, nanosec=stamp_ns % 10**9)
    if store is ROS1:
        return t["std_msgs/msg/Header"](seq=0, stamp=time, frame_id="camera_optical")
    return t["std_msgs/msg/Header"](stamp=time, frame_id="camera_optical")


def image_message(store: Any, stamp_ns: int, gray: np.ndarray, encoding: str, big_endian: bool = False) -> Any:
    """A sensor_msgs Image (raw ``encoding``) or CompressedImage (``jpeg`` / ``png``) of ``gray``."""
    t = store.types
    if encoding in ("jpeg", "png"):
        data = cv2.imencode("." + encoding, gray)[1].reshape(-1)
        return t[COMPRESSED](header=_header(store, stamp_ns), format=encoding, data=data)
    channels, dtype = RAW[encoding]
    pixels = np.repeat(gray[:, :, None], channels, axis=2).astype(dtype)
    if channels == 4:
        pixels[:, :, 3] = 255
    if dtype == np.uint16:
        pixels = pixels * 256 + 77  # the low byte is what the 8-bit conversion drops
        pixels = pixels.astype(">u2" if big_endian else "<u2")
    data = np.frombuffer(pixels.tobytes(), np.uint8)
    height, width = gray.shape
    return t[IMAGE](
        header=_header(store, stamp_ns),
        height=height,
        width=width,
        encoding=encoding,
        is_bigendian=int(big_endian),
        step=width * channels * pixels.dtype.itemsize,
        data=data,
    )


def camera_info_message(camera: Any) -> Any:
    """A rosbags ROS 2 ``sensor_msgs/msg/CameraInfo`` of ``camera`` (the layout visnav writes)."""
    t, info = ROS2.types, camera_info(10**9, camera)
    return t["sensor_msgs/msg/CameraInfo"](
        header=t["std_msgs/msg/Header"](stamp=t["builtin_interfaces/msg/Time"](sec=1, nanosec=0), frame_id="cam"),
        height=info["height"],
        width=info["width"],
        distortion_model=info["distortion_model"],
        d=np.array(info["d"]),
        k=np.array(info["k"]),
        r=np.array(info["r"]),
        p=np.array(info["p"]),
        binning_x=0,
        binning_y=0,
        roi=t["sensor_msgs/msg/RegionOfInterest"](x_offset=0, y_offset=0, height=0, width=0, do_rectify=False),
    )


def to_ros1(msg: Any) -> Any:
    """A rosbags ROS 2 message as the ROS 1 type of the same name (a header gets seq 0)."""
    cls = ROS1.types[msg.__msgtype__]
    values = {}
    for f in dataclasses.fields(cls):  # ROS 1 names are ROS 2's, some in capitals (CameraInfo's D, K)
        value = 0 if f.name == "seq" else getattr(msg, f.name.lower())
        values[f.name] = to_ros1(value) if dataclasses.is_dataclass(value) else value
    return cls(**values)


Frames = list[tuple[int, int, np.ndarray]]


def teach_frames(teach: Path) -> Frames:
    """(stamp_ns, log time ns, gray) of a teach log's images."""
    return [(f.stamp_ns, f.log_time_ns, f.gray) for f in iter_images(teach)]


def write_bag(
    path: Path,
    frames: Frames,
    kind: str,
    encoding: str,
    messages: Sequence[tuple[str, str, int, Any]] = (),
    topic: str | tuple[str, ...] = "/camera/image",
    big_endian: bool = False,
    edit: Callable[[int, Any], None] | None = None,
) -> Path:
    """``frames`` (as ``encoding``, on ``topic`` or on each of several) and ``messages``
    (:func:`teach_messages`) in a bag: ``kind`` is ``rosbag2-mcap``, ``rosbag2-sqlite3`` (folders)
    or ``rosbag1`` (a .bag file). ``edit(index, message)`` may change each image message first."""
    store = ROS1 if kind == "rosbag1" else ROS2
    msgtype = COMPRESSED if encoding in ("jpeg", "png") else IMAGE
    if kind == "rosbag1":
        writer: Any = Writer1(path)
    else:
        plugin = StoragePlugin.MCAP if kind == "rosbag2-mcap" else StoragePlugin.SQLITE3
        writer = Writer2(path, version=9, storage_plugin=plugin)
    with writer:
        image_conns = [writer.add_connection(t, msgtype, typestore=store) for t in _names(topic)]
        types = {t: mtype for t, mtype, _, _ in messages}
        conns = {t: writer.add_connection(t, mtype, typestore=store) for t, mtype in types.items()}
        rows = []
        for index, (stamp_ns, log_ns, gray) in enumerate(frames):
            msg = image_message(store, stamp_ns, gray, encoding, big_endian)
            if edit is not None:
                edit(index, msg)
            rows += [(log_ns, conn, msg) for conn in image_conns]
        rows += [(log_ns, conns[t], to_ros1(msg) if store is ROS1 else msg) for t, _, log_ns, msg in messages]
        for log_ns, conn, msg in sorted(rows, key=lambda r: r[0]):
            data = store.serialize_ros1(msg, conn.msgtype) if store is ROS1 else store.serialize_cdr(msg, conn.msgtype)
            writer.write(conn, log_ns, data)
    return path


def _names(topic: str | tuple[str, ...]) -> tuple[str, ...]:
    return (topic,) if isinstance(topic, str) else topic


def write_euroc(root: Path, frames: Frames, cameras: tuple[str, ...] = ("cam0",)) -> Path:
    """A EuRoC / TUM-VI folder: ``root/mav0/camN/data/<stamp_ns>.png`` and ``data.csv``, per camera."""
    for camera in cameras:
        data = root / "mav0" / camera / "data"
        data.mkdir(parents=True)
        lines = ["#timestamp [ns],filename"]
        for stamp_ns, _, gray in frames:
            cv2.imwrite(str(data / f"{stamp_ns}.png"), gray)
            lines.append(f"{stamp_ns},{stamp_ns}.png")
        (data.parent / "data.csv").write_text("\n".join(lines) + "\n")
    return root


def write_folder(root: Path, frames: Frames, ext: str = ".png") -> Path:
    """A plain folder of the frames, ``frame_0000.png`` ... in recording order."""
    root.mkdir(parents=True)
    for i, (_, _, gray) in enumerate(frames):
        cv2.imwrite(str(root / f"frame_{i:04d}{ext}"), gray)
    return root
