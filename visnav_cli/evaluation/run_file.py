"""A replay run as a ROS 2 MCAP file (:func:`write_run`, :func:`read_run`) and its summary as JSON.

The run file is an ordinary ROS 2 log (profile ``ros2``, ``ros2msg`` schemas, CDR), so
``ros2 bag``, rosbags and Foxglove read it. Per control step, stamped with the step's stamp:

============================  ==============================  ===================================
topic                         type                            content
============================  ==============================  ===================================
``/robot/pose``               geometry_msgs/msg/PoseStamped   true pose (SIMULATOR TRUTH), map
``/tf``                       tf2_msgs/msg/TFMessage          map -> base_link from the true pose
``/cmd_vel``                  geometry_msgs/msg/Twist         the command (v, omega)
``/visnav/state``             visnav/msg/State                the true pose (map) and the step's
                                                              row of the StepTable
``/camera/image/compressed``  sensor_msgs/msg/CompressedImage the rendered view (jpeg; only when
                                                              recorded)
``/camera/camera_info``       sensor_msgs/msg/CameraInfo      the camera, with each recorded view
============================  ==============================  ===================================

and once, at the first stamp: ``/taught_path`` (nav_msgs/msg/Path), ``/visnav/key_poses``
(geometry_msgs/msg/PoseArray), ``/visnav/keys`` (visnav/msg/KeyPoses) and ``/tf_static``
(base_link -> camera_optical: the given camera's mounting at the replay's camera height, when
the settings hold it and a camera is given); at
the last stamp ``/robot/path`` (nav_msgs/msg/Path, the replayed trajectory, each pose at its
step). Metadata ``visnav``
(kind run, format), ``visnav_run`` (the replay's settings) and ``visnav_summary`` (every field
of the RunSummary as a string, floats as ``repr``).

Every pose is in the REP-103 ``map`` frame (:mod:`visnav_cli.frames`) except ``/visnav/keys``,
which keeps the key poses in the paper's frame (x_m, z_m, phi_rad). The visnav types carry
exact values :func:`read_run` reads back (a heading does not survive a quaternion bit for bit,
nor an unwrapped heading at all; map x = z and map y = -x are exact), so that
``read_run(write_run(run))`` equals ``run``. Output is byte for byte deterministic.
"""

from __future__ import annotations

import json
import math
import typing
from collections.abc import Mapping, Sequence
from dataclasses import MISSING, dataclass, fields
from pathlib import Path

import numpy as np

from visnav_cli import __version__
from visnav_cli.camera.model import CentralCamera
from visnav_cli.camera.mounting import mounting_of
from visnav_cli.errors import McapError
from visnav_cli.evaluation.run import RunResult, RunSummary, StepTable
from visnav_cli.frames import paper2ros_xy, ros2paper_xy, yaw_to_quaternion
from visnav_cli.io import mcap_write as mw
from visnav_cli.io import ros_msgs
from visnav_cli.io.atomic import atomic_path
from visnav_cli.io.mcap_read import iter_messages
from visnav_cli.io.mcap_records import ReadStats
from visnav_cli.io.mcap_summary import read_metadata
from visnav_cli.io.tf_static import TF_STATIC_TOPIC, mounting_transform

if typing.TYPE_CHECKING:
    from _typeshed import DataclassInstance

POSE_TOPIC = "/robot/pose"
TF_TOPIC = "/tf"
CMD_TOPIC = "/cmd_vel"
STATE_TOPIC = "/visnav/state"
IMAGE_TOPIC = "/camera/image/compressed"
CAMERA_INFO_TOPIC = "/camera/camera_info"
TAUGHT_PATH_TOPIC = "/taught_path"
ROBOT_PATH_TOPIC = "/robot/path"
KEY_POSES_TOPIC = "/visnav/key_poses"
KEYS_TOPIC = "/visnav/keys"
#: 2: /visnav/state carries the pose in the REP-103 map frame (1: the paper frame); 3: and ``recovered``, ``relocalised``.
FORMAT_VERSION = "3"

STATE = "visnav/msg/State"
KEY_POSES = "visnav/msg/KeyPoses"
#: StepTable fields carried by visnav/msg/State, with their message types; before them the true pose in
#: the REP-103 map frame as /robot/pose has it (map_x_m, map_y_m; yaw_rad, continuous: the paper's
#: phi), exact in both frames (map_x_m = z_paper, map_y_m = -x_paper).
_STATE_FIELDS = {
    "key_index": "uint32",
    "e_c": "float64",
    "e_d": "float64",
    "tracking_error": "float64",
    "omega_t": "float64",
    "omega_bar": "float64",
    "v": "float64",
    "omega": "float64",
    "image_error_px": "float64",
    "derotated_error_rad": "float64",
    "parallax_rad": "float64",
    "n_inliers": "int32",
    "guard": "bool",
    "switched": "bool",
    "usable": "bool",
    "recovered": "bool",
    "relocalised": "bool",
}
_DTYPES = {"uint32": np.int64, "int32": np.int64, "float64": np.float64, "bool": np.bool_}
ros_msgs.register_msg(
    STATE,
    "std_msgs/Header header\nfloat64 map_x_m\nfloat64 map_y_m\nfloat64 yaw_rad\n"
    + "".join(f"{t} {name}\n" for name, t in _STATE_FIELDS.items()),
)
ros_msgs.register_msg(KEY_POSES, "std_msgs/Header header\nfloat64[] x_m\nfloat64[] z_m\nfloat64[] phi_rad\n")


def encode_image(gray: np.ndarray) -> bytes:
    """A rendered view (H, W) uint8 as JPEG bytes for :func:`write_run` (deterministic)."""
    return mw.encode_gray(gray, "jpeg")


# --------------------------------------------------------------------------- summary as strings


def summary_strings(summary: DataclassInstance) -> dict[str, str]:
    """Every field of ``summary`` as a string: floats by ``repr`` (exact), tuples comma-separated."""
    out = {}
    for f in fields(summary):
        value = getattr(summary, f.name)
        if isinstance(value, tuple):
            out[f.name] = ",".join(repr(float(v)) for v in value)
        elif isinstance(value, float):
            out[f.name] = repr(float(value))
        else:
            out[f.name] = str(value)
    return out


def parse_summary(values: dict[str, str], source: str, cls: type[typing.Any] = RunSummary) -> typing.Any:
    """Inverse of :func:`summary_strings` for a summary of class ``cls``; McapError when a field
    is missing or malformed."""
    hints = typing.get_type_hints(cls)
    kwargs: dict[str, typing.Any] = {}
    try:
        for f in fields(cls):
            if f.name not in values and f.default is not MISSING:  # written before the field existed
                continue
            text, tp = values[f.name], hints[f.name]
            if tp is float:
                kwargs[f.name] = float(text)
            elif tp is int:
                kwargs[f.name] = int(text)
            elif typing.get_origin(tp) is tuple:
                kwargs[f.name] = tuple(float(v) for v in text.split(",")) if text else ()
            else:
                kwargs[f.name] = text
    except (KeyError, ValueError) as e:
        raise McapError(f"{source}: unreadable run summary ({type(e).__name__}: {e})") from None
    return cls(**kwargs)


def write_summary_json(path: Path, summary: DataclassInstance, extra: Mapping[str, object] | None = None) -> None:
    """The summary (and the ``extra`` keys) as JSON, atomically: sorted keys, floats to 6
    significant digits, NaN as null."""

    def plain(value: object) -> object:
        if isinstance(value, tuple):
            return [plain(v) for v in value]
        if isinstance(value, float):
            return None if math.isnan(value) else float(f"{value:.6g}")
        return value

    values = {**(extra or {}), **{f.name: getattr(summary, f.name) for f in fields(summary)}}
    text = json.dumps({name: plain(value) for name, value in values.items()}, sort_keys=True, indent=2)
    with atomic_path(Path(path)) as tmp:
        tmp.write_text(text + "\n", encoding="utf-8")


# --------------------------------------------------------------------------- writing


def _headings(xz: np.ndarray) -> np.ndarray:
    """Heading phi (rad) along a polyline (P, 2) of paper (x, z), from its tangent (1)."""
    if len(xz) < 2:
        return np.zeros(len(xz))
    d = np.gradient(xz, axis=0)
    return typing.cast(np.ndarray, np.arctan2(-d[:, 0], d[:, 1]))


@dataclass(frozen=True)
class StepMessages:
    """One more message per step for :func:`write_run`: on ``topic``, of the registered type
    ``msgtype`` whose fields are a header (frame ``map``) and ``columns`` (name -> one value per
    step)."""

    topic: str
    msgtype: str
    columns: Mapping[str, list[typing.Any]]


def write_run(
    path: Path,
    run: RunResult,
    images: Sequence[tuple[int, bytes]] | None = None,
    camera: CentralCamera | None = None,
    extra: StepMessages | None = None,
    extra_metadata: Mapping[str, Mapping[str, str]] | None = None,
) -> None:
    """Write ``run`` to ``path`` atomically; ``images`` are (stamp_ns, jpeg bytes) of the views
    (see :func:`encode_image`), written on ``/camera/image/compressed``, each with ``camera`` on
    ``/camera/camera_info`` when given (``camera``'s mounting is the run's /tf_static: none
    without it); ``extra`` messages beside every step's ``/visnav/state``,
    ``extra_metadata`` records after the run's own."""
    steps = run.steps
    by_stamp = dict(images or ())
    first = int(steps.stamp_ns[0]) if len(steps) else 0
    with mw.Ros2McapWriter(Path(path)) as out:
        out.metadata("visnav", {"kind": "run", "format": FORMAT_VERSION, "visnav_version": __version__})
        out.metadata("visnav_run", dict(run.settings))
        out.metadata("visnav_summary", summary_strings(run.summary))
        for name, values in (extra_metadata or {}).items():
            out.metadata(name, values)
        try:
            height_m = float(run.settings.get("camera_height_m", "nan"))
        except ValueError:  # "none", or not a number
            height_m = math.nan
        if camera is not None and math.isfinite(height_m):  # where the camera sits on the robot, for the 3D view
            static = [mounting_transform(mounting_of(camera), (0.0, 0.0, height_m))]
            out.write(TF_STATIC_TOPIC, ros_msgs.TF_MESSAGE, mw.tf_message(first, static), first)
        taught = np.asarray(run.taught_xz, dtype=float).reshape(-1, 2)
        x_ros: np.ndarray | float  # arrays, then one pose's floats
        y_ros: np.ndarray | float
        x_ros, y_ros = paper2ros_xy(taught[:, 0], taught[:, 1])
        out.write(TAUGHT_PATH_TOPIC, ros_msgs.PATH, mw.path_msg(first, x_ros, y_ros, _headings(taught)), first)
        keys = np.asarray(run.key_poses_true, dtype=float).reshape(-1, 3)
        x_ros, y_ros = paper2ros_xy(keys[:, 0], keys[:, 1])
        out.write(KEY_POSES_TOPIC, ros_msgs.POSE_ARRAY, mw.pose_array(first, x_ros, y_ros, keys[:, 2]), first)
        out.write(
            KEYS_TOPIC,
            KEY_POSES,
            {
                "header": mw.header(first, "map"),
                "x_m": keys[:, 0].tolist(),
                "z_m": keys[:, 1].tolist(),
                "phi_rad": keys[:, 2].tolist(),
            },
            first,
        )
        columns = {name: getattr(steps, name).tolist() for name in _STATE_FIELDS}
        for k, t in enumerate(steps.stamp_ns.tolist()):
            x, z, phi = (float(a) for a in steps.pose_true[k])
            x_ros, y_ros = paper2ros_xy(x, z)
            x_ros, y_ros = float(x_ros), float(y_ros)
            out.write(POSE_TOPIC, ros_msgs.POSE_STAMPED, mw.pose_stamped(t, x_ros, y_ros, phi), t)
            base = ("map", "base_link", (x_ros, y_ros, 0.0), yaw_to_quaternion(phi))
            out.write(TF_TOPIC, ros_msgs.TF_MESSAGE, mw.tf_message(t, [base]), t)
            out.write(CMD_TOPIC, ros_msgs.TWIST, mw.twist(columns["v"][k], columns["omega"][k]), t)
            state = {name: values[k] for name, values in columns.items()}
            out.write(
                STATE_TOPIC,
                STATE,
                {"header": mw.header(t, "map"), "map_x_m": x_ros, "map_y_m": y_ros, "yaw_rad": phi, **state},
                t,
            )
            if extra is not None:
                row = {name: values[k] for name, values in extra.columns.items()}
                out.write(extra.topic, extra.msgtype, {"header": mw.header(t, "map"), **row}, t)
            if t in by_stamp:
                out.write(IMAGE_TOPIC, ros_msgs.COMPRESSED_IMAGE, mw.compressed_image(t, by_stamp[t], "jpeg"), t)
                if camera is not None:
                    out.write(CAMERA_INFO_TOPIC, ros_msgs.CAMERA_INFO, mw.camera_info(t, camera), t)
        if len(steps):  # the replayed trajectory as one path, for the 3D view beside /taught_path
            last = int(steps.stamp_ns[-1])
            x_ros, y_ros = paper2ros_xy(steps.pose_true[:, 0], steps.pose_true[:, 1])
            out.write(
                ROBOT_PATH_TOPIC,
                ros_msgs.PATH,
                mw.path_msg(last, x_ros, y_ros, steps.pose_true[:, 2], stamps_ns=steps.stamp_ns),
                last,
            )


# --------------------------------------------------------------------------- reading


def _refuse_damage(path: Path, stats: ReadStats) -> None:
    """McapError when reading stopped at damage or skipped a message: a run is never used in part."""
    if stats.damage or stats.skipped:
        raise McapError(f"{path} is a damaged run ({'; '.join(stats.problems())})")


def _state_poses(states: list[typing.Any]) -> np.ndarray:
    """(N, 3) paper-frame true poses (x, z, phi) of /visnav/state messages (exact)."""
    xy_yaw = np.array([(s.map_x_m, s.map_y_m, s.yaw_rad) for s in states], dtype=float).reshape(-1, 3)
    x, z = ros2paper_xy(xy_yaw[:, 0], xy_yaw[:, 1])
    return np.stack([x, z, xy_yaw[:, 2]], axis=1)


def read_run(path: Path) -> RunResult:
    """Read a run written by :func:`write_run`.

    Raises McapError when the file is not a readable MCAP, not a visnav run, of another
    format, damaged or incomplete.
    """
    path = Path(path)
    stats = ReadStats()
    metadata = read_metadata(path, stats)
    meta = metadata.get("visnav", {})
    if meta.get("kind") != "run":
        raise McapError(f"{path} is not a visnav run (no 'visnav' metadata of kind run)")
    if meta.get("format") != FORMAT_VERSION:
        raise McapError(
            f"{path} is a run of format {meta.get('format')!r}; this visnav reads {FORMAT_VERSION} (replay it again)"
        )
    _refuse_damage(path, stats)  # the metadata pass read the whole file: a cut one lacks topics, say why
    if "visnav_summary" not in metadata or "visnav_run" not in metadata:
        raise McapError(f"{path} is an incomplete run (no summary or settings)")
    summary: RunSummary = parse_summary(metadata["visnav_summary"], str(path))
    by_topic: dict[str, list[typing.Any]] = {STATE_TOPIC: [], TAUGHT_PATH_TOPIC: [], KEYS_TOPIC: []}
    for m in iter_messages(path, list(by_topic), stats):
        by_topic[m.topic].append(m.msg)
    _refuse_damage(path, stats)
    states = by_topic[STATE_TOPIC]
    if len(by_topic[TAUGHT_PATH_TOPIC]) != 1 or len(by_topic[KEYS_TOPIC]) != 1:
        raise McapError(f"{path} is an incomplete run (taught path or key poses missing)")
    columns: dict[str, np.ndarray] = {
        name: np.array([getattr(s, name) for s in states], dtype=_DTYPES[t]) for name, t in _STATE_FIELDS.items()
    }
    steps = StepTable(
        stamp_ns=np.array(
            [s.header.stamp.sec * 1_000_000_000 + s.header.stamp.nanosec for s in states], dtype=np.int64
        ),
        pose_true=_state_poses(states),
        **columns,
    )
    poses = by_topic[TAUGHT_PATH_TOPIC][0].poses
    taught_x, taught_z = ros2paper_xy(
        np.array([p.pose.position.x for p in poses], dtype=float),
        np.array([p.pose.position.y for p in poses], dtype=float),
    )
    keys = by_topic[KEYS_TOPIC][0]
    key_poses = np.stack(
        [np.asarray(keys.x_m, dtype=float), np.asarray(keys.z_m, dtype=float), np.asarray(keys.phi_rad, dtype=float)],
        axis=1,
    )
    return RunResult(steps, summary, np.stack([taught_x, taught_z], axis=1), key_poses, dict(metadata["visnav_run"]))
