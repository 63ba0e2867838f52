"""Write a teach run as the MCAP log ``ros2 bag record`` would have made of a real robot.

Topics (stamps from the simulated clock, poses in REP-103 ``map``):

=============================  ==================================  =========================
topic                          type                                rate
=============================  ==================================  =========================
``/camera/image/compressed``   sensor_msgs/msg/CompressedImage     fps (jpeg or png)
``/camera/image_raw``          sensor_msgs/msg/Image (mono8)       fps (``mono8`` instead)
``/camera/camera_info``        sensor_msgs/msg/CameraInfo          fps (the camera model: see
                                                                   :mod:`.mcap_write`)
``/odom``                      nav_msgs/msg/Odometry               control rate, wheel odometry
``/ground_truth/pose``         geometry_msgs/msg/PoseStamped       control rate, simulator truth
``/cmd_vel``                   geometry_msgs/msg/Twist             control rate
``/tf``                        tf2_msgs/msg/TFMessage              control rate, odom -> base_link
``/tf_static``                 tf2_msgs/msg/TFMessage              once: map -> odom (identity:
                                                                   odometry starts at the true
                                                                   start pose), base_link ->
                                                                   camera_optical (the
                                                                   camera's mounting)
=============================  ==================================  =========================

Attachments ``world.yaml``, ``path.yaml`` and ``camera.yaml`` make the log self-contained;
the metadata record ``visnav`` holds the settings of the run.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Literal

import numpy as np

from visnav_cli.camera.model import CentralCamera
from visnav_cli.camera.mounting import mounting_of
from visnav_cli.frames import paper2ros_xy, yaw_to_quaternion
from visnav_cli.io import cdr, ros_msgs
from visnav_cli.io import mcap_write as mw
from visnav_cli.io.tf_static import TF_STATIC_TOPIC, mounting_transform
from visnav_cli.sim.teach import SIM_EPOCH_NS, TeachStep

ImageEncoding = Literal["jpeg", "png", "mono8"]
IMAGE_TOPICS = {"jpeg": "/camera/image/compressed", "png": "/camera/image/compressed", "mono8": "/camera/image_raw"}
YAML_MEDIA_TYPE = "application/yaml"
IDENTITY_XYZW = np.array([0.0, 0.0, 0.0, 1.0])


def write_teach_log(
    out_path: Path,
    steps: Iterable[TeachStep],
    camera: CentralCamera,
    camera_height_m: float,
    encoding: ImageEncoding,
    attachments: Mapping[str, str],
    metadata: Mapping[str, str],
) -> int:
    """Write the steps of a teach run to ``out_path`` atomically; returns the image count.

    ``attachments`` maps file names (``world.yaml`` ...) to their text.
    """
    image_topic = IMAGE_TOPICS[encoding]
    frames = 0
    with mw.Ros2McapWriter(out_path) as out:
        for name, text in attachments.items():
            out.attach(name, text.encode("utf-8"), YAML_MEDIA_TYPE, SIM_EPOCH_NS)
        out.metadata("visnav", metadata)
        static = [
            ("map", "odom", (0.0, 0.0, 0.0), IDENTITY_XYZW),
            mounting_transform(mounting_of(camera), (0.0, 0.0, camera_height_m)),  # the optical centre on the axis
        ]
        for k, step in enumerate(steps):
            t = step.stamp_ns
            if k == 0:  # at the log's first stamp, not at 1970
                out.write(TF_STATIC_TOPIC, ros_msgs.TF_MESSAGE, mw.tf_message(t, static), t)
            if step.gray is not None:
                if encoding == "mono8":
                    out.write(image_topic, ros_msgs.IMAGE, mw.mono8_image(t, step.gray), t)
                else:
                    msg = mw.compressed_image(t, mw.encode_gray(step.gray, encoding), encoding)
                    out.write(image_topic, ros_msgs.COMPRESSED_IMAGE, msg, t)
                out.write("/camera/camera_info", ros_msgs.CAMERA_INFO, mw.camera_info(t, camera), t)
                frames += 1
            # the control-rate messages (four a step) packed by .cdr: the same bytes as the builders' dicts
            x_ros, y_ros = paper2ros_xy(*step.odom_pose[:2])
            odom = cdr.odometry(t, x_ros, y_ros, step.odom_pose[2], *step.applied, frame_id="odom")
            out.write_cdr("/odom", ros_msgs.ODOMETRY, odom, t)
            base = ("odom", "base_link", (x_ros, y_ros, 0.0), yaw_to_quaternion(step.odom_pose[2]))
            out.write_cdr("/tf", ros_msgs.TF_MESSAGE, cdr.tf_message(t, [base]), t)
            x_ros, y_ros = paper2ros_xy(*step.pose_true[:2])
            truth = cdr.pose_stamped(t, x_ros, y_ros, step.pose_true[2])
            out.write_cdr("/ground_truth/pose", ros_msgs.POSE_STAMPED, truth, t)
            out.write_cdr("/cmd_vel", ros_msgs.TWIST, cdr.twist(*step.cmd), t)
    return frames
