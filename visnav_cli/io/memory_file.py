"""The visual memory as a ROS 2 MCAP file, its profile as CSV / YAML, and teach logs as frames.

A memory file is an ordinary ROS 2 log (profile ``ros2``, ``ros2msg`` schemas, CDR), so
``ros2 bag``, rosbags and Foxglove read it. Per key image, stamped with the key's stamp:

==============================  ==================================  ===========================
topic                           type                                content
==============================  ==================================  ===========================
``/visnav/key_image/compressed`` sensor_msgs/msg/CompressedImage    the key image, lossless png
                                                                    (images mode)
``/visnav/key_features``        visnav/msg/KeyFeatures              key index, shared matches,
                                                                    feature pixels u[], v[],
                                                                    landmark ids[] (points mode)
``/visnav/key_pose``            geometry_msgs/msg/PoseStamped       odometry pose (frame odom)
``/ground_truth/key_pose``      geometry_msgs/msg/PoseStamped       SIMULATOR TRUTH (frame map)
``/visnav/key_profile``         visnav/msg/KeyProfile               e_m, v, omega_bar, tau, k_c, parallax_m
==============================  ==================================  ===========================

and once: ``/camera/camera_info`` (the camera's lens, any model, see :mod:`.mcap_write`),
``/tf_static`` base_link -> camera_optical when the camera is mounted other than level
(:mod:`.tf_static`; the memory's keys were lifted through that mounting), and
``/visnav/key_poses`` / ``/ground_truth/key_poses`` (PoseArray of every key, for Foxglove).
Metadata ``visnav`` (kind memory, mode, format), ``visnav_frontend`` (the feature and
geometry settings, YAML), ``visnav_build`` (how it was built), ``visnav_profile`` (the
profile's parameters, YAML); the source log's attachments are copied.

Feature descriptors are not stored: on reading, the key views are recomputed from the
stored png images under the stored settings (deterministic) and checked against the stored
pixels.
"""

from __future__ import annotations

import csv
import io
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, cast

import cv2
import numpy as np
import yaml

from visnav_cli import __version__
from visnav_cli.camera.mounting import Mounting, mount, unmounted
from visnav_cli.control.profile import Profile, ProfileConfig
from visnav_cli.errors import McapError, MemoryBuildError, OutputError, VisnavError
from visnav_cli.frames import paper2ros_xy, quaternion_to_yaw, ros2paper_xy
from visnav_cli.io import mcap_write as mw
from visnav_cli.io import ros_msgs
from visnav_cli.io.atomic import atomic_path, check_output_path
from visnav_cli.io.config import T, build, parse_yaml, to_plain
from visnav_cli.io.image_logs import ImageSource, camera_attachment, camera_info_topic, open_image_source
from visnav_cli.io.mcap_read import POSE_READERS, PoseRow, camera_from_camera_info, iter_images, iter_messages
from visnav_cli.io.mcap_records import ReadStats, check_mcap_file
from visnav_cli.io.mcap_summary import (
    list_image_topics,
    list_topics,
    read_attachments,
    read_metadata,
    select_image_topic,
    summarize,
)
from visnav_cli.io.tf_static import CAMERA_FRAME, TF_STATIC_TOPIC, log_mounting, mounting_from_tf, mounting_transform
from visnav_cli.memory.build import PoseTable
from visnav_cli.memory.visual_memory import Frame, KeyImage, Mode, VisualMemory
from visnav_cli.prefetch import prefetched
from visnav_cli.vision.perception import Frontend, FrontendConfig

KEY_IMAGE_TOPIC = "/visnav/key_image/compressed"
KEY_FEATURES_TOPIC = "/visnav/key_features"
KEY_POSE_TOPIC = "/visnav/key_pose"
KEY_POSES_TOPIC = "/visnav/key_poses"
TRUE_KEY_POSE_TOPIC = "/ground_truth/key_pose"
TRUE_KEY_POSES_TOPIC = "/ground_truth/key_poses"
KEY_PROFILE_TOPIC = "/visnav/key_profile"
CAMERA_INFO_TOPIC = "/camera/camera_info"
#: Teach-log topics of the odometry and of the simulator's truth (:mod:`.teach_log`).
ODOM_TOPIC = "/odom"
TRUTH_TOPIC = "/ground_truth/pose"

KEY_FEATURES = "visnav/msg/KeyFeatures"
KEY_PROFILE = "visnav/msg/KeyProfile"
ros_msgs.register_msg(
    KEY_FEATURES,
    "std_msgs/Header header\nuint32 key_index\nint32 shared\nfloat64[] u\nfloat64[] v\nint64[] ids\n",
)
ros_msgs.register_msg(
    KEY_PROFILE,
    "std_msgs/Header header\nuint32 key_index\nfloat64 e_m\nfloat64 v\nfloat64 omega_bar\nfloat64 tau\nfloat64 k_c\nfloat64 parallax_m\n",
)
FORMAT_VERSION = "1"
PROFILE_COLUMNS = ("key", "stamp_ns", "e_m", "v", "omega_bar", "tau", "k_c", "parallax_m")


def _flow_yaml(obj: object) -> str:
    """One-line YAML of a dataclass (exact floats), for a metadata value."""
    return yaml.safe_dump(to_plain(obj), default_flow_style=True, sort_keys=False, width=10**6).strip()


def _media_type(name: str) -> str:
    return "application/yaml" if name.endswith((".yaml", ".yml")) else "application/octet-stream"


# --------------------------------------------------------------------------- writing


def write_memory(memory: VisualMemory, path: Path) -> None:
    """Write ``memory`` to ``path`` atomically (an existing file is replaced only on success)."""
    stamps = memory.stamps_ns
    odom, truth = memory.poses("odom"), memory.poses("true")
    first = int(stamps[0])
    with mw.Ros2McapWriter(path) as out:
        for name, data in sorted(memory.attachments.items()):
            out.attach(name, data, _media_type(name), first)
        out.metadata(
            "visnav",
            {
                "kind": "memory",
                "format": FORMAT_VERSION,
                "mode": memory.mode,
                "keys": str(len(memory)),
                "visnav_version": __version__,
            },
        )
        out.metadata("visnav_frontend", {"config": _flow_yaml(memory.frontend)})
        out.metadata("visnav_build", dict(memory.build))
        if memory.profile_config is not None:
            out.metadata("visnav_profile", {"config": _flow_yaml(memory.profile_config)})
        out.write(CAMERA_INFO_TOPIC, ros_msgs.CAMERA_INFO, mw.camera_info(first, memory.camera), first)
        mounting = unmounted(memory.camera)[1]
        if mounting is not None:
            static = [mounting_transform(mounting, mounting.t_base_cam)]
            out.write(TF_STATIC_TOPIC, ros_msgs.TF_MESSAGE, mw.tf_message(first, static), first)
        for key in memory.keys:
            t = key.stamp_ns
            if key.gray is not None:
                png = mw.encode_gray(key.gray, "png")
                out.write(KEY_IMAGE_TOPIC, ros_msgs.COMPRESSED_IMAGE, mw.compressed_image(t, png, "png"), t)
            view = key.view
            out.write(
                KEY_FEATURES_TOPIC,
                KEY_FEATURES,
                {
                    "header": mw.header(t, CAMERA_FRAME),
                    "key_index": key.index,
                    "shared": key.shared,
                    "u": view.uv_px[:, 0].tolist(),
                    "v": view.uv_px[:, 1].tolist(),
                    "ids": [] if view.ids is None else view.ids.tolist(),
                },
                t,
            )
            pose_topics = ((KEY_POSE_TOPIC, key.odom_pose, "odom"), (TRUE_KEY_POSE_TOPIC, key.true_pose, "map"))
            for topic, pose, frame_id in pose_topics:
                if pose is not None:
                    x_ros, y_ros = paper2ros_xy(pose[0], pose[1])
                    out.write(topic, ros_msgs.POSE_STAMPED, mw.pose_stamped(t, x_ros, y_ros, pose[2], frame_id), t)
            if memory.profile is not None:
                p, i = memory.profile, key.index
                out.write(
                    KEY_PROFILE_TOPIC,
                    KEY_PROFILE,
                    {
                        "header": mw.header(t, CAMERA_FRAME),
                        "key_index": i,
                        **{name: float(getattr(p, name)[i]) for name in PROFILE_COLUMNS[2:]},
                    },
                    t,
                )
        for topic, poses, frame_id in ((KEY_POSES_TOPIC, odom, "odom"), (TRUE_KEY_POSES_TOPIC, truth, "map")):
            if poses is not None:
                x_ros, y_ros = paper2ros_xy(poses[:, 0], poses[:, 1])
                t = int(stamps[-1])
                out.write(topic, ros_msgs.POSE_ARRAY, mw.pose_array(t, x_ros, y_ros, poses[:, 2], frame_id), t)


# --------------------------------------------------------------------------- reading


def _pose(msg: Any) -> tuple[float, float, float]:
    """Paper pose (x, z, phi) of a decoded geometry_msgs/msg/Pose."""
    x, z = ros2paper_xy(msg.position.x, msg.position.y)
    q = msg.orientation
    return float(x), float(z), float(quaternion_to_yaw(np.array([q.x, q.y, q.z, q.w])))


def _stamp_ns(header: Any) -> int:
    return cast(int, header.stamp.sec * 1_000_000_000 + header.stamp.nanosec)


#: Per-key topics of a memory, in the order :func:`read_memory` reads them.
_KEY_TOPICS = (KEY_FEATURES_TOPIC, KEY_IMAGE_TOPIC, KEY_POSE_TOPIC, TRUE_KEY_POSE_TOPIC, KEY_PROFILE_TOPIC)


def _memory_settings(
    path: Path, metadata: dict[str, dict[str, str]]
) -> tuple[str, FrontendConfig, ProfileConfig | None]:
    """The memory's mode, front-end configuration and profile configuration from its metadata."""
    meta = metadata.get("visnav", {})
    if meta.get("kind") == "run":
        raise MemoryBuildError(f"{path} is a visnav run, not a memory: draw it with 'visnav report {path}'")
    if meta.get("kind") != "memory" and list_image_topics(path):
        raise MemoryBuildError(
            f"{path} is a log of images, not a memory: build one with 'visnav build-memory {path} -o MEMORY.mcap'"
        )
    if meta.get("kind") != "memory":
        raise MemoryBuildError(f"{path} is not a visnav memory (no 'visnav' metadata of kind memory)")
    if meta.get("format") != FORMAT_VERSION:
        raise MemoryBuildError(
            f"{path} is a memory of format {meta.get('format')!r}; this visnav reads {FORMAT_VERSION}"
        )

    def config(cls: type[T], name: str) -> T:
        return build(cls, parse_yaml(metadata[name]["config"], f"{path} {name}"), name)

    try:
        frontend = config(FrontendConfig, "visnav_frontend")
        profile_config = config(ProfileConfig, "visnav_profile") if "visnav_profile" in metadata else None
    except (KeyError, VisnavError) as e:
        raise MemoryBuildError(f"{path}: unreadable memory settings ({e})") from None
    return meta.get("mode", ""), frontend, profile_config


def read_memory(path: Path) -> VisualMemory:
    """Read a memory written by :func:`write_memory`.

    Raises MemoryBuildError when the file is not a visnav memory, is damaged or incomplete
    (a memory is never used in part), or its key images no longer give the stored features.
    """
    path = Path(path)
    stats = ReadStats()
    metadata = read_metadata(path, stats)
    mode, frontend_config, profile_config = _memory_settings(path, metadata)
    present = list_topics(path)
    by_topic: dict[str, list[Any]] = {t: [] for t in (CAMERA_INFO_TOPIC, TF_STATIC_TOPIC, *_KEY_TOPICS)}
    attachments: dict[str, bytes] = {}
    for m in iter_messages(path, [t for t in by_topic if t in present], stats, attachments):  # the one pass
        by_topic[m.topic].append(m.msg)
    if stats.damage or stats.skipped:
        raise MemoryBuildError(f"{path} is a damaged memory ({'; '.join(stats.problems())}): build it again")
    features = by_topic[KEY_FEATURES_TOPIC]
    if not by_topic[CAMERA_INFO_TOPIC] or not features:
        raise MemoryBuildError(f"{path} is an incomplete memory (no camera or no key features)")
    for topic in _KEY_TOPICS:
        if by_topic[topic] and len(by_topic[topic]) != len(features):
            raise MemoryBuildError(
                f"{path} is an incomplete memory ({len(by_topic[topic])} messages on {topic} for {len(features)} keys)"
            )
    images_ok = (mode == "images") == bool(by_topic[KEY_IMAGE_TOPIC])
    if not images_ok or (profile_config is None) == bool(by_topic[KEY_PROFILE_TOPIC]):
        raise MemoryBuildError(f"{path} is an incomplete memory (key images or profile missing)")
    # The messages decoded; in a damaged file whose damage no CRC caught (an unchunked one), they
    # may still lack fields or hold values no memory has.
    try:
        mounting = mounting_from_tf(by_topic[TF_STATIC_TOPIC], CAMERA_FRAME, str(path))
        camera = mount(camera_from_camera_info(by_topic[CAMERA_INFO_TOPIC][0]), mounting)
        frontend = Frontend(camera, frontend_config)
        images, odom, truth = (by_topic[t] or [None] * len(features) for t in _KEY_TOPICS[1:4])
        keys = []
        for f, image, odom_pose, true_pose in zip(features, images, odom, truth):
            uv_px = np.column_stack([np.asarray(f.u, dtype=float), np.asarray(f.v, dtype=float)])
            gray = None
            if image is None:
                view = frontend.view_from_points(uv_px, np.asarray(f.ids, dtype=np.int64))
            else:
                gray = cv2.imdecode(np.frombuffer(image.data, np.uint8), cv2.IMREAD_UNCHANGED)
                if gray is None:
                    raise MemoryBuildError(
                        f"{path} is a damaged memory (key {f.key_index}'s image cannot be decoded): build it again"
                    )
                view = frontend.view_from_image(gray)
                if not np.array_equal(view.uv_px, uv_px):
                    raise MemoryBuildError(
                        f"{path}: key {f.key_index}'s image no longer gives its stored features "
                        "(built by another version?): build it again"
                    )
            keys.append(
                KeyImage(
                    int(f.key_index),
                    _stamp_ns(f.header),
                    view,
                    gray,
                    None if odom_pose is None else _pose(odom_pose.pose),
                    None if true_pose is None else _pose(true_pose.pose),
                    int(f.shared),
                )
            )
        profile = None
        if profile_config is not None:
            rows = by_topic[KEY_PROFILE_TOPIC]
            profile = Profile(*(np.array([getattr(r, c, np.nan) for r in rows]) for c in PROFILE_COLUMNS[2:]))
    except (AttributeError, TypeError, ValueError, IndexError, cv2.error) as e:
        raise MemoryBuildError(
            f"{path} is a damaged memory (its key messages do not make keys: {type(e).__name__}): build it again"
        ) from None
    return VisualMemory(
        camera,
        cast(Mode, mode),  # VisualMemory checks it
        tuple(keys),
        frontend_config,
        metadata.get("visnav_build", {}),
        profile,
        profile_config,
        attachments,
    )


# --------------------------------------------------------------------------- profile table


def check_profile_path(path: Path) -> Path:
    """The profile table's path, checked: writable, ending in .csv, .yaml or .yml."""
    path = check_output_path(Path(path))
    if path.suffix.lower() not in (".csv", ".yaml", ".yml"):
        raise OutputError(f"the profile table must be .csv, .yaml or .yml, got {path.name}")
    return path


def write_profile_table(memory: VisualMemory, path: Path) -> None:
    """The profile as CSV (columns ``key, stamp_ns, e_m, v, omega_bar, tau, k_c, parallax_m``) or YAML
    (the profile's parameters and one mapping per key), by the file's extension."""
    path = check_profile_path(path)
    if memory.profile is None:
        raise MemoryBuildError("the memory has no profile yet")
    p = memory.profile
    rows = [
        {"key": i, "stamp_ns": int(t), **{c: float(getattr(p, c)[i]) for c in PROFILE_COLUMNS[2:]}}
        for i, t in enumerate(memory.stamps_ns)
    ]
    if path.suffix.lower() == ".csv":
        buffer = io.StringIO()
        writer = csv.DictWriter(buffer, PROFILE_COLUMNS, lineterminator="\n")
        writer.writeheader()
        writer.writerows({k: repr(v) if isinstance(v, float) else v for k, v in row.items()} for row in rows)
        text = buffer.getvalue()
    else:
        text = yaml.safe_dump({"profile_config": to_plain(memory.profile_config), "keys": rows}, sort_keys=False)
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")


# --------------------------------------------------------------------------- teach logs


@dataclass(frozen=True)
class TeachLog:
    """A teach log opened for :func:`teach_frames`: its image topic and image count, its
    attachments and metadata, its pose tables (stamps_ns (K,), poses (K, 3)) when it has them, and
    the opened log when it is not an MCAP file (``camera_note``: why its CameraInfo gives no camera)."""

    path: Path
    topic: str
    n_images: int
    attachments: dict[str, bytes]
    metadata: dict[str, dict[str, str]]
    odom: PoseTable | None
    truth: PoseTable | None
    source: ImageSource | None = None  # None: an MCAP file
    camera_note: str = ""


#: Pose topics of a teach log read with it, and their types.
_POSE_TOPICS = {ODOM_TOPIC: ros_msgs.ODOMETRY, TRUTH_TOPIC: ros_msgs.POSE_STAMPED}


def _mcap_messages(path: Path) -> Callable[[list[str]], Iterator[tuple[str, Any]]]:
    """``topics -> (topic, decoded message)`` of an MCAP log; damage is reported by the image pass.
    Pose messages of visnav's own schemas come as :data:`~visnav_cli.io.mcap_read.PoseRow`."""
    return lambda topics: ((m.topic, m.msg) for m in iter_messages(path, topics, ReadStats(), readers=POSE_READERS))


def _pose_row(topic: str, msg: Any) -> PoseRow:
    """The stamp and pose of a decoded Odometry (``/odom``) or PoseStamped message."""
    pose = msg.pose.pose if topic == ODOM_TOPIC else msg.pose
    p, q = pose.position, pose.orientation
    return _stamp_ns(msg.header), float(p.x), float(p.y), float(q.x), float(q.y), float(q.z), float(q.w)


def _pose_tables(
    types: dict[str, str], messages: Callable[[list[str]], Iterator[tuple[str, Any]]]
) -> dict[str, PoseTable]:
    """Topic -> (stamps_ns (K,), poses (K, 3), phi unwrapped) of the pose topics the log has
    with the expected type, in one pass of ``messages(topics)``, by header stamp."""
    topics = [t for t, msgtype in _POSE_TOPICS.items() if types.get(t) == msgtype]
    rows: dict[str, list[PoseRow]] = {t: [] for t in topics}
    for topic, msg in messages(topics) if topics else ():
        try:
            rows[topic].append(msg if isinstance(msg, tuple) else _pose_row(topic, msg))
        except (AttributeError, TypeError, ValueError):  # a damaged message that still decoded: skipped
            continue
    tables = {}
    for topic in topics:
        if rows[topic]:
            stamps = np.array([row[0] for row in rows[topic]], dtype=np.int64)
            values = np.array([row[1:] for row in rows[topic]], dtype=float)  # (K, 6) x_ros, y_ros, q xyzw
            x, z = ros2paper_xy(values[:, 0], values[:, 1])
            order = np.argsort(stamps, kind="stable")
            table = np.column_stack([x, z, quaternion_to_yaw(values[:, 2:])])[order]
            table[:, 2] = np.unwrap(table[:, 2])
            tables[topic] = (stamps[order], table)
    return tables


def open_teach_log(
    path: Path,
    topic: str | None = None,
    fps: float | None = None,
    start_s: float | None = None,
    end_s: float | None = None,
) -> TeachLog:
    """Check a teach log and read what precedes the images: topic, counts, attachments, poses.

    The log is an MCAP file, or any layout of :mod:`.image_logs` (a rosbag2 folder or .db3, a
    ROS 1 bag, a EuRoC / TUM-VI folder, a plain folder of images with ``fps``, a video, cut to
    ``start_s`` .. ``end_s`` seconds of its own time when given). An MCAP file
    without a ``camera.yaml`` attachment (one ``ros2 bag record`` wrote) gets its camera from its
    CameraInfo as a bag does (:func:`~visnav_cli.io.image_logs.camera_info_topic`). Raises McapError
    when it is not readable, has no image topic, or several without ``topic``.
    """
    path = Path(path)
    source = open_image_source(path, topic, fps, start_s, end_s)
    if source is not None:
        tables = _pose_tables(source.types, source.messages) if source.types else {}
        return TeachLog(
            path,
            source.topic,
            source.n_images,
            source.attachments,
            {},
            tables.get(ODOM_TOPIC),
            tables.get(TRUTH_TOPIC),
            source,
            source.camera_note,
        )
    metadata = read_metadata(check_mcap_file(path), ReadStats())
    kind = metadata.get("visnav", {}).get("kind")
    if kind in ("memory", "run"):
        use = (
            "profile it with 'visnav profile' or replay it with 'visnav replay'"
            if kind == "memory"
            else ("draw it with 'visnav report'")
        )
        raise McapError(f"{path} is a visnav {kind}, not a teach log: {use}")
    topic = select_image_topic(path, topic)
    summary = summarize(path)
    types = {t.topic: t.msgtype for t in summary.topics}
    count = sum(t.count for t in summary.topics if t.topic == topic)
    tables = _pose_tables(types, _mcap_messages(path))
    attachments, note = read_attachments(path, ReadStats()), ""
    if "camera.yaml" not in attachments:  # a log ros2 bag record wrote: the camera of its CameraInfo
        camera, note = camera_attachment(_mcap_messages(path), camera_info_topic(topic, types))
        attachments |= camera
    return TeachLog(
        path, topic, count, attachments, metadata, tables.get(ODOM_TOPIC), tables.get(TRUTH_TOPIC), camera_note=note
    )


def teach_log_mounting(log: TeachLog) -> Mounting | None:
    """The camera's mounting in the teach log's ``/tf_static`` (an MCAP log's, Foxglove's
    transforms included, or a bag's; :func:`~visnav_cli.io.tf_static.log_mounting`); None when it
    has none or is a folder."""
    if log.source is None:
        topics: Mapping[str, str] = list_topics(log.path)
        messages = _mcap_messages(log.path)
    elif log.source.types:
        topics, messages = log.source.types, log.source.messages
    else:
        return None
    return log_mounting(topics, messages, log.topic, str(log.path))


def teach_frames(log: TeachLog, stats: ReadStats) -> Iterator[Frame]:
    """The log's images as :class:`~visnav_cli.memory.visual_memory.Frame`; undecodable images are skipped
    and counted in ``stats`` (complete once the iteration ends). An MCAP log and a video are read and their
    images decoded on a worker thread, a few frames ahead of the caller (:func:`~visnav_cli.prefetch.prefetched`)."""
    if log.source is None:
        images = prefetched(iter_images(log.path, log.topic, stats))
    elif log.source.layout == "video":  # decoded ahead as well (OpenCV's FFmpeg releases the GIL)
        images = prefetched(log.source.frames(stats))
    else:
        images = log.source.frames(stats)
    return (Frame(image.stamp_ns, image.gray) for image in images)
