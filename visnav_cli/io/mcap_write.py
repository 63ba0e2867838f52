"""Write MCAP logs the way ``ros2 bag record`` does: profile ``ros2``, ``ros2msg`` schemas, CDR.

Every channel is a ROS 2 message (never JSON or protobuf: rosbags-based tools refuse mixed
files), so ``ros2 bag``, rosbags and Foxglove all read the output. Files are written
atomically (a failure leaves no partial file and keeps an existing one) and byte for byte
deterministic: no wall clock is read anywhere (the header names the mcap and
mcap-ros2-support versions; chunks are zstd-compressed by ``zstandard``, a dependency of
``mcap``; attachments carry ``create_time = 0``, "not available" in the MCAP spec).

Builders turn our values into message dicts. Poses are in ROS REP-103 ``map`` (x_ros, y_ros
in metres, yaw in rad; see :mod:`visnav_cli.frames`), stamps are int nanoseconds.

The unified camera in ``sensor_msgs/msg/CameraInfo``::

    distortion_model = "mei_unified"
    d = [k1, k2, p1, p2, xi]
    k = [fx, skew, cx, 0, fy, cy, 0, 0, 1]
    p = [fx, skew, cx, 0, 0, fy, cy, 0, 0, 0, 1, 0]
    r = identity, width and height in pixels

The other models keep ``k``, ``p`` and ``r`` (no skew) and name their ``d``: ``plumb_bob``
(ROS's pinhole, d = [k1, k2, p1, p2, k3]) for a pinhole with k3, ``equidistant`` (ROS's
Kannala-Brandt, d = [k1, k2, k3, k4]), and two names of ours where ROS has none:
``double_sphere`` (d = [xi, alpha]) and ``extended_unified`` (d = [alpha, beta]). An
equirectangular camera is ``equirectangular`` (ours too) with d = [] and the resolution; its
``k`` holds its pixels per radian ``W / (2 pi)``, ``H / pi`` and centre ``((W - 1) / 2, (H - 1) /
2)`` for information (a reader needs only the width and height).

(:func:`visnav_cli.io.mcap_read.camera_from_camera_info` is the inverse).
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Literal

import cv2
import numpy as np
import numpy.typing as npt
from mcap.records import Schema
from mcap_ros2.writer import Writer

from visnav_cli.camera.double_sphere import DoubleSphereCamera
from visnav_cli.camera.equirectangular import EquirectangularCamera
from visnav_cli.camera.eucm import EucmCamera
from visnav_cli.camera.kannala_brandt import KannalaBrandtCamera
from visnav_cli.camera.model import CentralCamera
from visnav_cli.camera.mounting import unmounted
from visnav_cli.camera.unified import UnifiedCamera
from visnav_cli.errors import OutputError
from visnav_cli.frames import yaw_to_quaternion
from visnav_cli.io.atomic import atomic_path, check_output_path
from visnav_cli.io.ros_msgs import check_fields, msgdef

Msg = dict[str, Any]
#: A scalar of a message builder: a float, or a 0-d array (e.g. from :func:`visnav_cli.frames.paper2ros_xy`).
Scalar = float | np.ndarray
#: A transform of :func:`tf_message`: (parent, child, translation xyz m, rotation xyzw).
Transform = tuple[str, str, tuple[Scalar, Scalar, Scalar], np.ndarray]


class _Writer(Writer):
    """mcap_ros2's writer that also takes messages already encoded as CDR (:mod:`.cdr`): their
    channels registered as ``write_message`` registers them, so the file is the same. (It uses
    the writer's ``_writer`` and ``_channel_ids``, as in mcap-ros2-support 0.6; a test
    writes one file both ways and compares them.)"""

    def write_encoded(self, topic: str, schema: Schema, data: bytes, log_time: int, publish_time: int) -> None:
        if topic not in self._channel_ids:
            self._channel_ids[topic] = self._writer.register_channel(
                topic=topic, message_encoding="cdr", schema_id=schema.id
            )
        self._writer.add_message(
            channel_id=self._channel_ids[topic], log_time=log_time, publish_time=publish_time, sequence=0, data=data
        )


class Ros2McapWriter:
    """``with Ros2McapWriter(path) as out: out.write("/odom", ODOMETRY, odometry(...), t_ns)``.

    The file appears at ``path`` only when the ``with`` block ends without an exception.
    """

    def __init__(self, path: Path) -> None:
        self.path = check_output_path(Path(path))

    def __enter__(self) -> Ros2McapWriter:
        self._session = self._open()
        return self._session.__enter__()

    def __exit__(self, *exc_info: Any) -> bool | None:
        return self._session.__exit__(*exc_info)

    @contextmanager
    def _open(self) -> Iterator[Ros2McapWriter]:
        with atomic_path(self.path) as tmp, open(tmp, "wb") as stream:
            self._writer = _Writer(stream)
            self._schemas: dict[str, Schema] = {}
            self._topic_types: dict[str, str] = {}
            yield self
            self._writer.finish()  # type: ignore[no-untyped-call]  # mcap_ros2 leaves finish() unannotated

    def write(
        self, topic: str, msgtype: str, msg: Mapping[str, Any], log_time_ns: int, publish_time_ns: int | None = None
    ) -> None:
        """Append ``msg`` (a dict of ``msgtype``'s fields) on ``topic``; one type per topic."""
        check_fields(msgtype, msg)
        log_time_ns = int(log_time_ns)
        publish_time_ns = log_time_ns if publish_time_ns is None else int(publish_time_ns)
        self._writer.write_message(
            topic, self._schema(topic, msgtype), msg, log_time=log_time_ns, publish_time=publish_time_ns
        )

    def write_cdr(self, topic: str, msgtype: str, data: bytes, log_time_ns: int) -> None:
        """Append a message already encoded (``data``, CDR bytes of ``msgtype``, e.g. from
        :mod:`.cdr`) on ``topic``, published at ``log_time_ns``: the file is the one
        :meth:`write` makes of the same message's dict."""
        log_time_ns = int(log_time_ns)
        self._writer.write_encoded(topic, self._schema(topic, msgtype), data, log_time_ns, log_time_ns)

    def _schema(self, topic: str, msgtype: str) -> Schema:
        """``msgtype``'s schema, registered at its first use; ValueError for a second type on ``topic``."""
        if self._topic_types.setdefault(topic, msgtype) != msgtype:
            raise ValueError(f"topic {topic} carries {self._topic_types[topic]}, not {msgtype}")
        if msgtype not in self._schemas:
            self._schemas[msgtype] = self._writer.register_msgdef(msgtype, msgdef(msgtype))
        return self._schemas[msgtype]

    def attach(self, name: str, data: bytes, media_type: str, log_time_ns: int) -> None:
        """Store a file (e.g. ``camera.yaml``, ``text/yaml``) in the log."""
        self._writer.add_attachment(0, int(log_time_ns), name, media_type, bytes(data))

    def metadata(self, name: str, values: Mapping[str, str]) -> None:
        """Store a named string -> string record (e.g. the run's configuration)."""
        if not all(isinstance(k, str) and isinstance(v, str) for k, v in values.items()):
            raise TypeError(f"metadata {name!r}: keys and values must be str")
        self._writer.add_metadata(name, dict(values))


# --- message builders -------------------------------------------------------------------
def stamp(stamp_ns: int) -> Msg:
    """``builtin_interfaces/msg/Time`` of int nanoseconds."""
    sec, nanosec = divmod(int(stamp_ns), 1_000_000_000)
    return {"sec": sec, "nanosec": nanosec}


def header(stamp_ns: int, frame_id: str) -> Msg:
    return {"stamp": stamp(stamp_ns), "frame_id": frame_id}


def _poses(x_ros: npt.ArrayLike, y_ros: npt.ArrayLike, yaw: npt.ArrayLike) -> list[Msg]:
    """``geometry_msgs/msg/Pose`` dicts on the floor (z_ros = 0) for broadcastable arrays."""
    x_ros, y_ros, yaw = (np.atleast_1d(a).astype(float) for a in np.broadcast_arrays(x_ros, y_ros, yaw))
    q = yaw_to_quaternion(yaw)
    return [
        {
            "position": {"x": float(x), "y": float(y), "z": 0.0},
            "orientation": {"x": float(qi[0]), "y": float(qi[1]), "z": float(qi[2]), "w": float(qi[3])},
        }
        for x, y, qi in zip(x_ros, y_ros, q)
    ]


def pose_stamped(stamp_ns: int, x_ros: Scalar, y_ros: Scalar, yaw: Scalar, frame_id: str = "map") -> Msg:
    return {"header": header(stamp_ns, frame_id), "pose": _poses(x_ros, y_ros, yaw)[0]}


def twist(v: float, omega: float) -> Msg:
    """``geometry_msgs/msg/Twist`` of forward speed ``v`` m/s and yaw rate ``omega`` rad/s (left > 0)."""
    return {"linear": {"x": float(v), "y": 0.0, "z": 0.0}, "angular": {"x": 0.0, "y": 0.0, "z": float(omega)}}


def odometry(
    stamp_ns: int,
    x_ros: Scalar,
    y_ros: Scalar,
    yaw: Scalar,
    v: float,
    omega: float,
    frame_id: str = "map",
    child_frame_id: str = "base_link",
) -> Msg:
    """``nav_msgs/msg/Odometry``: pose in ``frame_id``, twist in ``child_frame_id``; covariances zero."""
    return {
        "header": header(stamp_ns, frame_id),
        "child_frame_id": child_frame_id,
        "pose": {"pose": _poses(x_ros, y_ros, yaw)[0], "covariance": [0.0] * 36},
        "twist": {"twist": twist(v, omega), "covariance": [0.0] * 36},
    }


def path_msg(
    stamp_ns: int,
    x_ros: np.ndarray,
    y_ros: np.ndarray,
    yaw: np.ndarray,
    frame_id: str = "map",
    stamps_ns: np.ndarray | None = None,
) -> Msg:
    """``nav_msgs/msg/Path`` through N poses, arrays (N,); each pose stamped ``stamps_ns[i]`` or ``stamp_ns``."""
    poses = _poses(x_ros, y_ros, yaw)
    stamps = np.full(len(poses), stamp_ns) if stamps_ns is None else np.asarray(stamps_ns)
    return {
        "header": header(stamp_ns, frame_id),
        "poses": [{"header": header(t, frame_id), "pose": p} for t, p in zip(stamps, poses, strict=True)],
    }


def pose_array(stamp_ns: int, x_ros: np.ndarray, y_ros: np.ndarray, yaw: np.ndarray, frame_id: str = "map") -> Msg:
    """``geometry_msgs/msg/PoseArray`` of N poses, arrays (N,)."""
    return {"header": header(stamp_ns, frame_id), "poses": _poses(x_ros, y_ros, yaw)}


def tf_message(stamp_ns: int, transforms: Sequence[Transform]) -> Msg:
    """``tf2_msgs/msg/TFMessage`` of ``(parent, child, translation xyz m, rotation xyzw)`` tuples."""
    return {
        "transforms": [
            {
                "header": header(stamp_ns, parent),
                "child_frame_id": child,
                "transform": {
                    "translation": dict(zip("xyz", map(float, xyz))),
                    "rotation": dict(zip("xyzw", map(float, q))),
                },
            }
            for parent, child, xyz, q in transforms
        ]
    }


#: The quality of every JPEG visnav writes (teach logs, runs' recorded views).
JPEG_QUALITY = 90


def encode_gray(gray: np.ndarray, fmt: Literal["jpeg", "png"]) -> bytes:
    """A gray image (H, W) uint8 as JPEG (quality :data:`JPEG_QUALITY`) or PNG bytes (deterministic)."""
    ext, params = (".jpg", [cv2.IMWRITE_JPEG_QUALITY, JPEG_QUALITY]) if fmt == "jpeg" else (".png", [])
    ok, data = cv2.imencode(ext, gray, params)
    if not ok:  # pragma: no cover - OpenCV encodes any uint8 image
        raise OutputError(f"cannot encode an image as {fmt}")
    return data.tobytes()


def compressed_image(stamp_ns: int, data: bytes, fmt: Literal["jpeg", "png"], frame_id: str = "camera_optical") -> Msg:
    """``sensor_msgs/msg/CompressedImage`` of already encoded ``data``."""
    if fmt not in ("jpeg", "png"):
        raise ValueError(f"image format must be 'jpeg' or 'png', got {fmt!r}")
    return {"header": header(stamp_ns, frame_id), "format": fmt, "data": bytes(data)}


def mono8_image(stamp_ns: int, gray: np.ndarray, frame_id: str = "camera_optical") -> Msg:
    """``sensor_msgs/msg/Image`` (``mono8``) of a uint8 array (H, W)."""
    if gray.ndim != 2 or gray.dtype != np.uint8:
        raise ValueError(f"mono8 image must be a uint8 (H, W) array, got {gray.dtype} {gray.shape}")
    height, width = gray.shape
    return {
        "header": header(stamp_ns, frame_id),
        "height": height,
        "width": width,
        "encoding": "mono8",
        "is_bigendian": 0,
        "step": width,
        "data": np.ascontiguousarray(gray).tobytes(),
    }


def _distortion(camera: CentralCamera) -> tuple[str, list[float], np.ndarray]:
    """CameraInfo's ``distortion_model``, ``d`` and 3x3 ``K`` of the camera's lens (module
    docstring; a mounting goes to ``/tf_static``)."""
    c = unmounted(camera)[0]
    if isinstance(c, UnifiedCamera):
        if c.k3:
            return "plumb_bob", [c.k1, c.k2, c.p1, c.p2, c.k3], c.K
        return "mei_unified", [c.k1, c.k2, c.p1, c.p2, c.xi], c.K
    K = np.array([[c.fx, 0.0, c.cx], [0.0, c.fy, c.cy], [0.0, 0.0, 1.0]])  # type: ignore[attr-defined]
    if isinstance(c, KannalaBrandtCamera):
        return "equidistant", c.D.tolist(), K
    if isinstance(c, DoubleSphereCamera):
        return "double_sphere", [c.xi, c.alpha], K
    if isinstance(c, EucmCamera):
        return "extended_unified", [c.alpha, c.beta], K
    if isinstance(c, EquirectangularCamera):
        return "equirectangular", [], K
    raise TypeError(f"no CameraInfo layout for {type(c).__name__}")


def camera_info(stamp_ns: int, camera: CentralCamera, frame_id: str = "camera_optical") -> Msg:
    """``sensor_msgs/msg/CameraInfo`` of the camera (layouts in the module docstring)."""
    c = camera
    model, d, K = _distortion(c)
    return {
        "header": header(stamp_ns, frame_id),
        "height": int(c.height),
        "width": int(c.width),
        "distortion_model": model,
        "d": d,
        "k": K.ravel().tolist(),
        "r": np.eye(3).ravel().tolist(),
        "p": np.hstack([K, np.zeros((3, 1))]).ravel().tolist(),
    }
