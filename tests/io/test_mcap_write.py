"""The ROS 2 MCAP writer, read back by independent readers (rosbags, the plain mcap reader)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import cv2
import numpy as np
import pytest
from mcap.reader import make_reader
from rosbags.highlevel import AnyReader
from rosbags.typesys import TypesysError

from visnav_cli.camera.double_sphere import DoubleSphereCamera
from visnav_cli.camera.equirectangular import EquirectangularCamera
from visnav_cli.camera.eucm import EucmCamera
from visnav_cli.camera.kannala_brandt import KannalaBrandtCamera
from visnav_cli.camera.unified import UnifiedCamera
from visnav_cli.errors import OutputError
from visnav_cli.frames import quaternion_to_yaw
from visnav_cli.io.camera_files import read_camera
from visnav_cli.io.mcap_read import camera_from_camera_info, iter_messages
from visnav_cli.io.mcap_write import (
    Ros2McapWriter,
    camera_info,
    compressed_image,
    mono8_image,
    odometry,
    path_msg,
    pose_array,
    pose_stamped,
    twist,
)
from visnav_cli.io.ros_msgs import (
    CAMERA_INFO,
    COMPRESSED_IMAGE,
    IMAGE,
    ODOMETRY,
    PATH,
    POSE_ARRAY,
    POSE_STAMPED,
    TWIST,
    msgdef,
    register_msg,
)

SKEWED = UnifiedCamera(
    320, 240, xi=1.2, fx=210.5, fy=209.25, cx=161.5, cy=119.75, skew=0.5, k1=-0.1, k2=0.02, p1=1e-3, p2=-2e-3
)


def gray_image(seed: int, shape: tuple[int, int] = (30, 40)) -> np.ndarray:
    return np.random.default_rng(seed).integers(0, 256, shape, dtype=np.uint8)


def rosbags_read(path: Path) -> tuple[dict[str, str], dict[str, list[tuple[int, Any]]]]:
    """(topic -> type, topic -> [(log_time_ns, message)]), every message deserialised by rosbags."""
    messages: dict[str, list[tuple[int, Any]]] = {}
    with AnyReader([path]) as reader:
        for connection, log_time_ns, raw in reader.messages():
            messages.setdefault(connection.topic, []).append((log_time_ns, reader.deserialize(raw, connection.msgtype)))
        types = {c.topic: c.msgtype for c in reader.connections}
    return types, messages


def stamp_ns(header) -> int:
    return header.stamp.sec * 1_000_000_000 + header.stamp.nanosec


def yaw_of(orientation) -> float:
    return float(quaternion_to_yaw([orientation.x, orientation.y, orientation.z, orientation.w]))


def write_sample(path: Path) -> None:
    """One message of every builder, plus an attachment and metadata; all values known."""
    gray = gray_image(1)
    png = cv2.imencode(".png", gray)[1].tobytes()
    with Ros2McapWriter(path) as out:
        for i in range(3):
            t = 1_700_000_000_000_000_000 + i * 100_000_000
            out.write("/camera/image/compressed", COMPRESSED_IMAGE, compressed_image(t, png, "png"), t)
            out.write("/camera/image_raw", IMAGE, mono8_image(t, gray), t)
            out.write("/camera/camera_info", CAMERA_INFO, camera_info(t, SKEWED), t)
            out.write("/odom", ODOMETRY, odometry(t, 1.0 + i, -2.0, 0.25 * i, 0.3, -0.1), t, publish_time_ns=t + 5)
        out.write("/pose", POSE_STAMPED, pose_stamped(7, -5.0, -5.0, 0.0), 7)
        out.write("/cmd_vel", TWIST, twist(0.2, 0.05), 8)
        out.write("/path", PATH, path_msg(9, [0.0, 1.0, 2.0], [0.0, 0.5, 1.5], [0.0, 0.4, 0.8], stamps_ns=[1, 2, 3]), 9)
        out.write("/keys", POSE_ARRAY, pose_array(10, [3.0, 4.0], [1.0, -1.0], [1.0, -2.0]), 10)
        out.attach("camera.yaml", b"camera_model: omni\n", "text/yaml", 11)
        out.metadata("run", {"seed": "0", "mode": "test"})


def test_every_message_reads_back_with_rosbags(tmp_path):
    path = tmp_path / "sample.mcap"
    write_sample(path)
    types, msgs = rosbags_read(path)
    assert types == {
        "/camera/image/compressed": COMPRESSED_IMAGE,
        "/camera/image_raw": IMAGE,
        "/camera/camera_info": CAMERA_INFO,
        "/odom": ODOMETRY,
        "/pose": POSE_STAMPED,
        "/cmd_vel": TWIST,
        "/path": PATH,
        "/keys": POSE_ARRAY,
    }
    t0 = 1_700_000_000_000_000_000
    gray = gray_image(1)

    compressed = msgs["/camera/image/compressed"]
    assert [t for t, _ in compressed] == [t0, t0 + 100_000_000, t0 + 200_000_000]
    for t, m in compressed:
        assert stamp_ns(m.header) == t and m.header.frame_id == "camera_optical" and m.format == "png"
        np.testing.assert_array_equal(cv2.imdecode(m.data, cv2.IMREAD_UNCHANGED), gray)

    for t, m in msgs["/camera/image_raw"]:
        assert stamp_ns(m.header) == t
        assert (m.height, m.width, m.step, m.encoding, m.is_bigendian) == (30, 40, 40, "mono8", 0)
        np.testing.assert_array_equal(m.data.reshape(30, 40), gray)

    for _, m in msgs["/camera/camera_info"]:
        assert m.distortion_model == "mei_unified" and (m.width, m.height) == (320, 240)
        np.testing.assert_array_equal(m.d, [-0.1, 0.02, 1e-3, -2e-3, 1.2])
        np.testing.assert_array_equal(m.k, [210.5, 0.5, 161.5, 0, 209.25, 119.75, 0, 0, 1])
        np.testing.assert_array_equal(m.p, [210.5, 0.5, 161.5, 0, 0, 209.25, 119.75, 0, 0, 0, 1, 0])
        np.testing.assert_array_equal(m.r, np.eye(3).ravel())

    for i, (t, m) in enumerate(msgs["/odom"]):
        assert stamp_ns(m.header) == t and m.header.frame_id == "map" and m.child_frame_id == "base_link"
        p = m.pose.pose.position
        assert (p.x, p.y, p.z) == (1.0 + i, -2.0, 0.0)
        assert yaw_of(m.pose.pose.orientation) == pytest.approx(0.25 * i, abs=1e-12)
        assert (m.twist.twist.linear.x, m.twist.twist.angular.z) == (0.3, -0.1)
        assert not m.pose.covariance.any() and not m.twist.covariance.any()

    [(_, pose)] = msgs["/pose"]
    assert stamp_ns(pose.header) == 7 and pose.header.frame_id == "map"
    assert (pose.pose.position.x, pose.pose.position.y) == (-5.0, -5.0) and yaw_of(pose.pose.orientation) == 0.0

    [(_, cmd)] = msgs["/cmd_vel"]
    assert (cmd.linear.x, cmd.linear.y, cmd.angular.x, cmd.angular.z) == (0.2, 0.0, 0.0, 0.05)

    [(_, path_ros)] = msgs["/path"]
    assert stamp_ns(path_ros.header) == 9
    assert [stamp_ns(p.header) for p in path_ros.poses] == [1, 2, 3]
    assert [(p.pose.position.x, p.pose.position.y) for p in path_ros.poses] == [(0.0, 0.0), (1.0, 0.5), (2.0, 1.5)]
    np.testing.assert_allclose([yaw_of(p.pose.orientation) for p in path_ros.poses], [0.0, 0.4, 0.8])

    [(_, keys)] = msgs["/keys"]
    assert [(p.position.x, p.position.y) for p in keys.poses] == [(3.0, 1.0), (4.0, -1.0)]
    np.testing.assert_allclose([yaw_of(p.orientation) for p in keys.poses], [1.0, -2.0])


def test_file_layout_is_ros2_profile_with_ros2msg_schemas(tmp_path):
    path = tmp_path / "sample.mcap"
    write_sample(path)
    with open(path, "rb") as stream:
        reader = make_reader(stream)
        assert reader.get_header().profile == "ros2"
        summary = reader.get_summary()
        assert {s.encoding for s in summary.schemas.values()} == {"ros2msg"}
        assert {c.message_encoding for c in summary.channels.values()} == {"cdr"}
        for schema in summary.schemas.values():
            assert schema.data.decode() == msgdef(schema.name)
        odom = [m for _, c, m in reader.iter_messages(topics=["/odom"])]
        assert [m.publish_time - m.log_time for m in odom] == [5, 5, 5]
        attachments = list(reader.iter_attachments())
        metadata = list(reader.iter_metadata())
    assert [(a.name, a.media_type, a.data, a.log_time, a.create_time) for a in attachments] == [
        ("camera.yaml", "text/yaml", b"camera_model: omni\n", 11, 0)
    ]
    assert [(m.name, m.metadata) for m in metadata] == [("run", {"seed": "0", "mode": "test"})]


def test_schema_text_lists_dependencies():
    text = msgdef(ODOMETRY)
    assert text.startswith("std_msgs/Header header\n")
    for dependency in ("std_msgs/Header", "builtin_interfaces/Time", "geometry_msgs/Quaternion", "geometry_msgs/Twist"):
        assert f"{'=' * 80}\nMSG: {dependency}\n" in text


@pytest.mark.parametrize(
    "camera, model",
    [
        (SKEWED, "mei_unified"),
        (read_camera("paper-sim"), "mei_unified"),
        (read_camera("fisheye-748x480"), "mei_unified"),
        (UnifiedCamera(640, 480, 0.0, 400.0, 401.0, 320.0, 240.0, 0.0, -0.2, 0.05, 0.001, -0.002, 0.01), "plumb_bob"),
        (KannalaBrandtCamera(748, 480, 250.1, 249.8, 374.2, 239.6, 0.021, -0.0043, 0.0011, -0.00013), "equidistant"),
        (DoubleSphereCamera(748, 480, 230.5, 230.1, 374.0, 239.0, -0.21, 0.58), "double_sphere"),
        (EucmCamera(748, 480, 240.2, 240.0, 374.0, 239.0, 0.61, 1.07), "extended_unified"),
        (EquirectangularCamera(1920, 960), "equirectangular"),
    ],
)
def test_camera_info_round_trip(tmp_path, camera, model):
    path = tmp_path / "info.mcap"
    with Ros2McapWriter(path) as out:
        out.write("/camera_info", CAMERA_INFO, camera_info(0, camera), 0)
    [ours] = [m.msg for m in iter_messages(path, ["/camera_info"])]
    [(_, theirs)] = rosbags_read(path)[1]["/camera_info"]
    assert theirs.distortion_model == model
    assert camera_from_camera_info(ours) == camera
    assert camera_from_camera_info(theirs) == camera


def test_output_is_byte_deterministic(tmp_path):
    write_sample(tmp_path / "a.mcap")
    write_sample(tmp_path / "b.mcap")
    assert (tmp_path / "a.mcap").read_bytes() == (tmp_path / "b.mcap").read_bytes()


def test_exception_inside_the_writer_leaves_no_file(tmp_path):
    path = tmp_path / "out.mcap"
    with pytest.raises(RuntimeError, match="boom"), Ros2McapWriter(path) as out:
        out.write("/cmd_vel", TWIST, twist(1.0, 0.0), 0)
        raise RuntimeError("boom")
    assert list(tmp_path.iterdir()) == []


def test_exception_inside_the_writer_keeps_the_old_file(tmp_path):
    path = tmp_path / "out.mcap"
    write_sample(path)
    before = path.read_bytes()
    with pytest.raises(ValueError), Ros2McapWriter(path) as out:
        out.write("/cmd_vel", TWIST, {"linaer": {"x": 1.0}}, 0)
    assert path.read_bytes() == before
    assert list(tmp_path.iterdir()) == [path]


def test_output_folder_must_exist(tmp_path):
    with pytest.raises(OutputError, match="does not exist"):
        Ros2McapWriter(tmp_path / "missing" / "out.mcap")


@pytest.mark.parametrize(
    ("msgtype", "msg", "bad"),
    [
        (TWIST, {"linaer": {"x": 1.0}}, "linaer"),
        (ODOMETRY, {"header": {"stamp": {"sec": 1, "nsec": 2}}}, "nsec"),
        (PATH, {"poses": [{"pose": {"position": {"x": 1.0}}}, {"pose": {"positon": {}}}]}, "positon"),
    ],
)
def test_misspelt_fields_are_refused(tmp_path, msgtype, msg, bad):
    with pytest.raises(ValueError, match=bad), Ros2McapWriter(tmp_path / "out.mcap") as out:
        out.write("/x", msgtype, msg, 0)


def test_one_type_per_topic(tmp_path):
    with (
        pytest.raises(ValueError, match="carries geometry_msgs/msg/Twist"),
        Ros2McapWriter(tmp_path / "out.mcap") as out,
    ):
        out.write("/x", TWIST, twist(1.0, 0.0), 0)
        out.write("/x", POSE_STAMPED, pose_stamped(0, 0.0, 0.0, 0.0), 1)


def test_metadata_values_must_be_strings(tmp_path):
    with pytest.raises(TypeError, match="must be str"), Ros2McapWriter(tmp_path / "out.mcap") as out:
        out.metadata("run", {"seed": 0})  # type: ignore[dict-item]


def test_builders_refuse_what_they_cannot_encode():
    with pytest.raises(ValueError, match="'jpeg' or 'png'"):
        compressed_image(0, b"", "bmp")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="uint8"):
        mono8_image(0, np.zeros((4, 4), dtype=np.float32))
    with pytest.raises(ValueError, match="uint8"):
        mono8_image(0, np.zeros((4, 4, 3), dtype=np.uint8))


def test_custom_message_type_reads_back_with_rosbags(tmp_path):
    text = "uint8 MODE_TEACH=1\nstd_msgs/Header header\nfloat64 d_signed\nuint8 mode\ngeometry_msgs/Pose[] keys\n"
    register_msg("visnav_test/msg/Probe", text)
    register_msg("visnav_test/msg/Probe", text)  # the same definition again is a no-op
    path = tmp_path / "custom.mcap"
    keys = pose_array(0, [1.0, 2.0], [3.0, 4.0], [0.0, 0.5])["poses"]
    with Ros2McapWriter(path) as out:
        out.write(
            "/probe",
            "visnav_test/msg/Probe",
            {"header": {"frame_id": "map"}, "d_signed": -0.75, "mode": 1, "keys": keys},
            3,
        )
    [(t, m)] = rosbags_read(path)[1]["/probe"]
    assert t == 3 and m.header.frame_id == "map" and m.d_signed == -0.75 and m.mode == m.MODE_TEACH == 1
    assert [(k.position.x, k.position.y) for k in m.keys] == [(1.0, 3.0), (2.0, 4.0)]


def test_custom_message_with_unknown_field_type_is_refused():
    with pytest.raises(TypesysError, match="unknown"):
        register_msg("visnav_test/msg/Broken", "nonexistent_msgs/Thing thing\n")
    with pytest.raises(TypesysError, match="different definition"):
        register_msg("std_msgs/msg/Header", "float64 x\n")
