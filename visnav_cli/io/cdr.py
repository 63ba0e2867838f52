"""CDR bytes of the messages a teach log writes at the control rate, without a generic encoder.

A teach log holds about four control-rate messages per step (``/odom``, ``/tf``,
``/ground_truth/pose``, ``/cmd_vel``), 36k for the paper loop; mcap_ros2's dynamic encoder
walks each message's definition field by field, which cost a third of the log's time. These
functions pack the same fields with :mod:`struct` and give the same bytes as that encoder
given the dicts of :mod:`visnav_cli.io.mcap_write`'s builders of the same name (the tests
compare both on random values): little-endian CDR, a 4-byte encapsulation header, every
primitive aligned to its size counted from after the header, strings as a uint32 length
(NUL included), the text and a NUL, fixed arrays without a length, sequences with one.
"""

from __future__ import annotations

import struct
from collections.abc import Sequence

import numpy as np

from visnav_cli.frames import yaw_to_quaternion
from visnav_cli.io.mcap_write import Scalar, Transform

#: The encapsulation header: CDR little endian (kind 1, big-endian uint16), no options.
_HEADER = b"\x00\x01\x00\x00"
_U32 = struct.Struct("<I")
_STAMP = struct.Struct("<iI")
_COVARIANCE = bytes(36 * 8)  # float64[36] of zeros


def _align(buf: bytearray, size: int) -> None:
    buf += bytes(-(len(buf) - len(_HEADER)) % size)


def _string(buf: bytearray, text: str) -> None:
    data = text.encode("utf-8")
    _align(buf, 4)
    buf += _U32.pack(len(data) + 1)
    buf += data
    buf += b"\0"


def _std_header(buf: bytearray, stamp_ns: int, frame_id: str) -> None:
    """``std_msgs/msg/Header``: the stamp (int32 sec, uint32 nanosec), then the frame id."""
    _align(buf, 4)
    buf += _STAMP.pack(*divmod(int(stamp_ns), 1_000_000_000))
    _string(buf, frame_id)


def _doubles(buf: bytearray, *values: float) -> None:
    _align(buf, 8)
    buf += struct.pack(f"<{len(values)}d", *values)


def _pose(buf: bytearray, x_ros: Scalar, y_ros: Scalar, yaw: Scalar) -> None:
    """``geometry_msgs/msg/Pose`` on the floor, the quaternion computed as the builders do."""
    q = yaw_to_quaternion(np.atleast_1d(np.asarray(yaw, dtype=float)))[0]
    _doubles(buf, float(x_ros), float(y_ros), 0.0, *map(float, q))


def pose_stamped(stamp_ns: int, x_ros: Scalar, y_ros: Scalar, yaw: Scalar, frame_id: str = "map") -> bytes:
    """``geometry_msgs/msg/PoseStamped``, as :func:`visnav_cli.io.mcap_write.pose_stamped`."""
    buf = bytearray(_HEADER)
    _std_header(buf, stamp_ns, frame_id)
    _pose(buf, x_ros, y_ros, yaw)
    return bytes(buf)


def twist(v: float, omega: float) -> bytes:
    """``geometry_msgs/msg/Twist``, as :func:`visnav_cli.io.mcap_write.twist`."""
    buf = bytearray(_HEADER)
    _doubles(buf, float(v), 0.0, 0.0, 0.0, 0.0, float(omega))
    return bytes(buf)


def odometry(
    stamp_ns: int,
    x_ros: Scalar,
    y_ros: Scalar,
    yaw: Scalar,
    v: float,
    omega: float,
    frame_id: str = "map",
    child_frame_id: str = "base_link",
) -> bytes:
    """``nav_msgs/msg/Odometry``, as :func:`visnav_cli.io.mcap_write.odometry` (covariances zero)."""
    buf = bytearray(_HEADER)
    _std_header(buf, stamp_ns, frame_id)
    _string(buf, child_frame_id)
    _pose(buf, x_ros, y_ros, yaw)
    buf += _COVARIANCE  # (aligned: the pose ends on 8 bytes)
    _doubles(buf, float(v), 0.0, 0.0, 0.0, 0.0, float(omega))
    buf += _COVARIANCE
    return bytes(buf)


def tf_message(stamp_ns: int, transforms: Sequence[Transform]) -> bytes:
    """``tf2_msgs/msg/TFMessage``, as :func:`visnav_cli.io.mcap_write.tf_message`."""
    buf = bytearray(_HEADER)
    buf += _U32.pack(len(transforms))
    for parent, child, xyz, q in transforms:
        _std_header(buf, stamp_ns, parent)
        _string(buf, child)
        _doubles(buf, *map(float, xyz), *map(float, q))
    return bytes(buf)
