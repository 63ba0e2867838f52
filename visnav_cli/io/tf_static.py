"""The camera's mounting in a log's ``/tf_static``: base_link (or base_footprint) to the images'
``header.frame_id``, composing a chain of static transforms, and the transform visnav writes.

A Foxglove log says the same with ``foxglove.FrameTransform`` or ``foxglove.FrameTransforms``
messages (``parent_frame_id``, ``child_frame_id``, ``translation``, ``rotation``) on any topic,
and the images' ``frame_id``; those are read as ``/tf_static`` is.

A log whose ``/tf_static`` names no base frame, or whose images are stamped in a base frame
itself, says nothing about the camera (None: the mounting comes from elsewhere); one that names a
base frame but no chain from it reaches the images' frame is an error, since the robot it
describes does not carry that camera.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Iterable, Iterator, Mapping
from typing import Any

import numpy as np

from visnav_cli.camera.mounting import Mounting
from visnav_cli.errors import CameraError, McapError, VisnavWarning
from visnav_cli.frames import matrix_to_quaternion, quaternion_to_matrix
from visnav_cli.io import mcap_write as mw

TF_STATIC_TOPIC = "/tf_static"
#: Foxglove's schemas of transforms, read wherever they are (Foxglove has no static topic).
FOXGLOVE_TRANSFORMS = ("foxglove.FrameTransform", "foxglove.FrameTransforms")
#: The robot frames a mounting is taken from, in order of preference (REP-105).
BASE_FRAMES = ("base_link", "base_footprint")
#: The frame of the images visnav writes.
CAMERA_FRAME = "camera_optical"


def mounting_transform(mounting: Mounting, translation_m: tuple[float, float, float]) -> mw.Transform:
    """The ``/tf_static`` entry base_link -> camera_optical of ``mounting``, at ``translation_m``."""
    return ("base_link", CAMERA_FRAME, translation_m, matrix_to_quaternion(mounting.rotation))


def _edges(messages: Iterable[Any]) -> dict[str, tuple[str, np.ndarray, np.ndarray]]:
    """child frame -> (parent frame, R_parent_child, t_parent_child m) of TFMessages and of
    Foxglove's FrameTransform(s); the last transform of each frame wins."""
    edges = {}
    for msg in messages:
        try:
            for tf in msg.transforms if hasattr(msg, "transforms") else (msg,):  # (FrameTransform: one)
                if hasattr(tf, "parent_frame_id"):  # Foxglove's FrameTransform
                    parent, t, q = tf.parent_frame_id, tf.translation, tf.rotation
                else:  # geometry_msgs/TransformStamped
                    parent, t, q = tf.header.frame_id, tf.transform.translation, tf.transform.rotation
                rotation = quaternion_to_matrix([q.x, q.y, q.z, q.w])
                edges[str(tf.child_frame_id).lstrip("/")] = (
                    str(parent).lstrip("/"),
                    rotation,
                    np.array([t.x, t.y, t.z], dtype=float),
                )
        except (AttributeError, TypeError, ValueError, ZeroDivisionError, FloatingPointError):
            raise CameraError(
                "a transform of the log's /tf_static or FrameTransforms does not read (a damaged log?)"
            ) from None
    return edges


def mounting_from_tf(messages: Iterable[Any], frame_id: str, source: str) -> Mounting | None:
    """The mounting of the images' ``frame_id`` under the base frame, from TFMessages or
    Foxglove's FrameTransform(s) (read once, as they come).

    Returns None when no transform names a base frame, and (with a :class:`VisnavWarning`) when
    ``frame_id`` is a base frame itself (no camera frame: the log does not say how the camera is
    mounted). Raises CameraError when a transform names a base frame but no chain of them reaches
    ``frame_id``, or when the composed rotation is not a rotation."""
    edges = _edges(messages)
    frames = {parent for parent, _, _ in edges.values()} | set(edges)
    if not frames & set(BASE_FRAMES):
        return None
    frame = frame_id.lstrip("/")
    if frame in BASE_FRAMES:
        warnings.warn(
            f"{source}: the images are stamped in the robot's frame {frame!r}, not a camera frame: "
            "its transforms do not say how the camera is mounted",
            VisnavWarning,
            stacklevel=2,
        )
        return None
    rotation, translation, seen = np.eye(3), np.zeros(3), {frame}
    while frame not in BASE_FRAMES:
        if frame not in edges:
            raise CameraError(
                f"{source}: no transform chain (/tf_static, FrameTransforms) reaches the images' frame "
                f"{frame_id!r} from {' or '.join(BASE_FRAMES)}"
            )
        parent, r, t = edges[frame]
        rotation, translation = r @ rotation, r @ translation + t
        if parent in seen:
            raise CameraError(f"{source}: the transforms have a loop at frame {parent!r}")
        seen.add(parent)
        frame = parent
    return Mounting.from_matrix(rotation, translation)


def log_mounting(
    types: Mapping[str, str],
    messages: Callable[[list[str]], Iterator[tuple[str, Any]]],
    image_topic: str,
    source: str,
) -> Mounting | None:
    """The mounting a log's ``/tf_static`` (or Foxglove's transforms) gives its images
    (:func:`mounting_from_tf`, the frame of the first image message): ``types`` the log's topics
    -> their message types, ``messages(topics)`` its decoded ``(topic, message)`` (an MCAP log's
    or a bag's); None without transforms."""
    topics = [t for t, msgtype in types.items() if t == TF_STATIC_TOPIC or msgtype in FOXGLOVE_TRANSFORMS]
    if not topics:
        return None
    try:
        first = next((msg for _, msg in messages([image_topic])), None)
    except McapError:  # images whose schema does not decode here: no frame to read
        return None
    frame_id = getattr(getattr(first, "header", first), "frame_id", None)  # ROS: header.frame_id
    if not isinstance(frame_id, str) or not frame_id:
        return None
    try:  # a transforms topic that does not decode (another encoding, a broken schema) is a broken chain
        return mounting_from_tf((msg for _, msg in messages(topics)), frame_id, source)
    except McapError as error:
        raise CameraError(f"{source}: the transforms do not read ({error})") from None
