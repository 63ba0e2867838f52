"""ROS 2 message definitions as ``ros2 bag record`` stores them in MCAP.

A schema of encoding ``ros2msg`` is named by the full type (``sensor_msgs/msg/CameraInfo``)
and holds the type's .msg text followed by every type it uses, each after a line of 80 ``=``
and a ``MSG: pkg/Name`` line. The texts come from rosbags' ROS 2 Humble typestore (not
written by hand); project types such as ``visnav/msg/State`` are added with
:func:`register_msg` from their .msg text.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, cast

from rosbags.interfaces import Nodetype
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

COMPRESSED_IMAGE = "sensor_msgs/msg/CompressedImage"
IMAGE = "sensor_msgs/msg/Image"
CAMERA_INFO = "sensor_msgs/msg/CameraInfo"
ODOMETRY = "nav_msgs/msg/Odometry"
PATH = "nav_msgs/msg/Path"
POSE_STAMPED = "geometry_msgs/msg/PoseStamped"
POSE_ARRAY = "geometry_msgs/msg/PoseArray"
TWIST = "geometry_msgs/msg/Twist"
TF_MESSAGE = "tf2_msgs/msg/TFMessage"

_TYPESTORE = get_typestore(Stores.ROS2_HUMBLE)


def msgdef(msgtype: str) -> str:
    """The ``ros2msg`` schema text of ``msgtype`` (e.g. ``nav_msgs/msg/Odometry``) with its dependencies.

    Raises rosbags' ``TypesysError`` for an unknown type (a programming error).
    """
    return _TYPESTORE.generate_msgdef(msgtype, ros_version=2)[0]


def register_msg(msgtype: str, msg_text: str) -> None:
    """Add a custom type, e.g. ``register_msg("visnav/msg/State", "std_msgs/Header header\\n...")``.

    The types its fields use must be known (standard or registered before). Registering the
    same definition again is a no-op; a different definition under the same name raises
    ``TypesysError``.
    """
    _TYPESTORE.register(get_types_from_msg(msg_text, msgtype))
    msgdef(msgtype)  # fail now, not at the first write, when a field type is unknown


def check_fields(msgtype: str, msg: Mapping[str, Any]) -> None:
    """Raise ``ValueError`` when ``msg`` (nested dicts and lists) has a key ``msgtype`` lacks.

    Missing keys are allowed (they are written as zero / empty, as in ROS); a misspelt key
    would otherwise be dropped silently by the encoder.
    """
    fields = dict(_TYPESTORE.fielddefs[msgtype][1])
    unknown = sorted(set(msg) - set(fields))
    if unknown:
        raise ValueError(f"{msgtype} has no field {unknown[0]!r} (fields: {', '.join(fields)})")
    for name, value in msg.items():
        kind, args = fields[name]  # a tagged union: mypy does not narrow args by kind
        if kind == Nodetype.NAME:
            check_fields(cast(str, args), value)
        elif kind in (Nodetype.ARRAY, Nodetype.SEQUENCE) and args[0][0] == Nodetype.NAME:
            for item in value:
                check_fields(cast(str, args[0][1]), item)
