"""io/mcap_read.py: images (ROS 2 raw and compressed, Foxglove JSON and protobuf), ROS 2 messages
and the camera from CameraInfo."""

from __future__ import annotations

import base64
import json
import sys

import cv2
import numpy as np
import pytest

from tests.io.mcap_logs import (
    NS,
    cdr_payloads,
    encode,
    foxglove_protobuf,
    images,
    raw_image,
    textured,
    write_images,
    write_plain,
)
from visnav_cli.camera.kannala_brandt import KannalaBrandtCamera
from visnav_cli.camera.unified import UnifiedCamera
from visnav_cli.errors import CameraError, McapError
from visnav_cli.io.mcap_read import POSE_READERS, camera_from_camera_info, iter_messages
from visnav_cli.io.mcap_records import ReadStats
from visnav_cli.io.mcap_write import Ros2McapWriter, compressed_image, mono8_image, odometry, pose_stamped, twist
from visnav_cli.io.ros_msgs import COMPRESSED_IMAGE, IMAGE, ODOMETRY, POSE_STAMPED, TWIST, msgdef


@pytest.mark.parametrize("ext, fmt", [(".jpg", "jpeg"), (".png", "png")])
def test_ros2_compressed_images(tmp_path, ext, fmt):
    grays = [textured(i) for i in range(3)]
    data = [encode(g, ext) for g in grays]
    stamps = [5 * NS + 7, 6 * NS + 7, 0]  # the last header has no stamp: the log time stands in
    path = write_images(
        tmp_path / "c.mcap",
        "/cam/compressed",
        [(COMPRESSED_IMAGE, compressed_image(t, d, fmt)) for t, d in zip(stamps, data)],
    )
    frames, stats = images(path)
    assert [f.stamp_ns for f in frames] == [5 * NS + 7, 6 * NS + 7, 3 * NS]
    assert [f.log_time_ns for f in frames] == [NS, 2 * NS, 3 * NS]
    assert {f.topic for f in frames} == {"/cam/compressed"}
    for frame, d, gray in zip(frames, data, grays):
        assert frame.gray.dtype == np.uint8 and frame.gray.shape == (48, 64)
        np.testing.assert_array_equal(frame.gray, cv2.imdecode(np.frombuffer(d, np.uint8), cv2.IMREAD_GRAYSCALE))
        if fmt == "png":
            np.testing.assert_array_equal(frame.gray, gray)
    assert (stats.decoded, stats.skipped, stats.damage, stats.warnings()) == (3, 0, None, [])


def test_ros2_raw_images_mono8_bgr8_rgb8(tmp_path):
    rng = np.random.default_rng(3)
    bgr = rng.integers(0, 256, (20, 30, 3), dtype=np.uint8)
    gray = textured(4, (20, 30))
    frames_in = [
        (IMAGE, mono8_image(1, gray)),
        (IMAGE, raw_image(2, gray, "mono8", step=32)),  # padded rows
        (IMAGE, raw_image(3, bgr, "bgr8")),
        (IMAGE, raw_image(4, bgr[:, :, ::-1], "rgb8", step=96)),
    ]
    frames, _ = images(write_images(tmp_path / "raw.mcap", "/cam/raw", frames_in))
    expected_color = cv2.cvtColor(bgr, cv2.COLOR_BGR2GRAY)
    assert [f.stamp_ns for f in frames] == [1, 2, 3, 4]
    for frame, expected in zip(frames, [gray, gray, expected_color, expected_color]):
        np.testing.assert_array_equal(frame.gray, expected)


def test_ros2_raw_images_mono16_8uc1_rgba8_bgra8(tmp_path):
    gray = textured(5, (20, 30))
    wide = gray.astype(np.uint16) * 256 + 200  # 8 bits as cv_bridge makes them: v / 256, rounded up here
    rgba = np.dstack([gray, gray, gray, np.full_like(gray, 255)])
    little = wide.astype("<u2").view(np.uint8).reshape(20, 30, 2)
    big = {**raw_image(3, wide.astype(">u2").view(np.uint8).reshape(20, 30, 2), "mono16"), "is_bigendian": 1}
    frames_in = [
        (IMAGE, raw_image(1, gray, "8UC1")),
        (IMAGE, raw_image(2, little, "mono16", step=64)),
        (IMAGE, big),
        (IMAGE, raw_image(4, rgba, "rgba8")),
        (IMAGE, raw_image(5, rgba, "bgra8")),
    ]
    frames, _ = images(write_images(tmp_path / "raw.mcap", "/cam/raw", frames_in))
    expected = [gray, np.minimum(gray.astype(int) + 1, 255), np.minimum(gray.astype(int) + 1, 255), gray, gray]
    assert [f.stamp_ns for f in frames] == [1, 2, 3, 4, 5]
    for frame, want in zip(frames, expected):
        np.testing.assert_array_equal(frame.gray, want)


@pytest.mark.parametrize(
    ("msgtype", "msg", "message"),
    [
        (IMAGE, raw_image(1, np.zeros((4, 4, 2), np.uint8), "16UC1"), "unsupported encoding '16UC1'.*mono16"),
        (IMAGE, raw_image(1, np.zeros((4, 4, 3), np.uint8), "yuv422"), "unsupported encoding 'yuv422'"),
        (COMPRESSED_IMAGE, {"format": "tiff", "data": b"II*\x00"}, "unsupported image format 'tiff'"),
    ],
)
def test_unsupported_image_encoding(tmp_path, msgtype, msg, message):
    path = write_images(tmp_path / "u.mcap", "/cam", [(msgtype, msg)])
    with pytest.raises(McapError, match=message):
        images(path)


def foxglove_json(stamp_ns: int, **fields) -> bytes:
    fields["data"] = base64.b64encode(fields["data"]).decode()
    return json.dumps(
        {"timestamp": {"sec": stamp_ns // NS, "nsec": stamp_ns % NS}, "frame_id": "cam", **fields}
    ).encode()


def test_foxglove_json_images(tmp_path):
    schema = json.dumps({"type": "object", "title": "foxglove.CompressedImage"}).encode()
    grays = [textured(i) for i in range(2)]
    payloads = [foxglove_json(7 * NS + i, format="png", data=encode(g, ".png")) for i, g in enumerate(grays)]
    path = write_plain(
        tmp_path / "fc.mcap", "/fox", ("foxglove.CompressedImage", "jsonschema", schema), "json", payloads
    )
    frames, _ = images(path)
    assert [f.stamp_ns for f in frames] == [7 * NS, 7 * NS + 1]
    for frame, gray in zip(frames, grays):
        np.testing.assert_array_equal(frame.gray, gray)

    rgb = np.random.default_rng(5).integers(0, 256, (10, 12, 3), dtype=np.uint8)
    raw = [foxglove_json(3, width=12, height=10, encoding="rgb8", step=36, data=rgb.tobytes())]
    path = write_plain(tmp_path / "fr.mcap", "/fox_raw", ("foxglove.RawImage", "jsonschema", b"{}"), "json", raw)
    [frame], _ = images(path)
    assert frame.stamp_ns == 3
    np.testing.assert_array_equal(frame.gray, cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY))


def test_foxglove_protobuf_images(tmp_path):
    pytest.importorskip("google.protobuf")
    schema, classes = foxglove_protobuf()
    image_class = classes["CompressedImage"]
    grays = [textured(i) for i in range(3)]
    payloads = []
    for i, gray in enumerate(grays):
        m = image_class(frame_id="cam", format="png", data=encode(gray, ".png"))
        m.timestamp.seconds, m.timestamp.nanos = 4 + i, 9
        payloads.append(m.SerializeToString())
    payloads[1] = b"\xff\xff\xff"  # not a protobuf message: skipped
    path = write_plain(
        tmp_path / "pb.mcap", "/pb", ("foxglove.CompressedImage", "protobuf", schema), "protobuf", payloads
    )
    frames, stats = images(path)
    assert [f.stamp_ns for f in frames] == [4 * NS + 9, 6 * NS + 9]
    np.testing.assert_array_equal(frames[1].gray, grays[2])
    assert (stats.decoded, stats.skipped) == (2, 1)


def test_protobuf_without_the_protobuf_package(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "google.protobuf", None)  # import fails as if not installed
    path = write_plain(
        tmp_path / "pb.mcap", "/pb", ("foxglove.CompressedImage", "protobuf", b"\x00"), "protobuf", [b"x"]
    )
    with pytest.raises(McapError, match="install the 'protobuf' package"):
        images(path)


def test_unsupported_message_encoding(tmp_path):
    path = write_plain(tmp_path / "cbor.mcap", "/fox", ("foxglove.RawImage", "jsonschema", b"{}"), "cbor", [b"\xa0"])
    with pytest.raises(McapError, match="'cbor' messages are not supported"):
        images(path)


def test_iter_messages(tmp_path):
    path = tmp_path / "odom.mcap"
    with Ros2McapWriter(path) as out:
        for i in range(4):
            out.write("/odom", ODOMETRY, odometry(i, 0.5 * i, -1.0, 0.1, 0.2, 0.3), 10 + i, publish_time_ns=20 + i)
            out.write("/cmd_vel", TWIST, twist(0.2, 0.3), 10 + i)
    msgs = list(iter_messages(path, ["/odom"]))
    assert [(m.topic, m.msgtype, m.log_time_ns, m.publish_time_ns) for m in msgs] == [
        ("/odom", ODOMETRY, 10 + i, 20 + i) for i in range(4)
    ]
    assert [m.msg.pose.pose.position.x for m in msgs] == [0.0, 0.5, 1.0, 1.5]
    assert {m.msg.twist.twist.angular.z for m in msgs} == {0.3}
    assert len(list(iter_messages(path, ["/odom", "/cmd_vel"]))) == 8
    with pytest.raises(McapError, match=r"no topic /scan \(topics: /cmd_vel, /odom\)"):
        iter_messages(path, ["/scan"])


def test_iter_messages_reads_json_refuses_what_does_not_decode_and_skips_corrupt_ones(tmp_path):
    payloads = [b'{"frame_id": "cam", "width": 4}', b"{not json"]
    path = write_plain(tmp_path / "j.mcap", "/fox", ("foxglove.RawImage", "jsonschema", b"{}"), "json", payloads)
    stats = ReadStats()
    [m] = list(iter_messages(path, ["/fox"], stats))
    assert (m.msgtype, m.msg.frame_id, m.msg.width, stats.skipped) == ("foxglove.RawImage", "cam", 4, 1)
    path = write_plain(tmp_path / "n.mcap", "/plain", None, "json", [b'{"a": 1}'])  # JSON needs no schema
    assert [(m.msgtype, m.msg.a) for m in iter_messages(path, ["/plain"])] == [("", 1)]
    path = write_plain(tmp_path / "p.mcap", "/pb", None, "protobuf", [b""])
    with pytest.raises(McapError, match="/pb: protobuf messages without a schema cannot be decoded"):
        iter_messages(path, ["/pb"])
    path = write_plain(tmp_path / "c.mcap", "/fox", ("foxglove.RawImage", "jsonschema", b"{}"), "cbor", [b"\xa0"])
    with pytest.raises(McapError, match="'cbor' messages are not supported"):
        iter_messages(path, ["/fox"])
    path = write_plain(tmp_path / "s.mcap", "/odd", ("odd/Thing", "jsonschema", b"{}"), "cdr", [b"\x00\x01"])
    with pytest.raises(McapError, match="/odd is not ROS 2"):
        iter_messages(path, ["/odd"])
    payloads = cdr_payloads(tmp_path, TWIST, [twist(1.0, 0.0), twist(2.0, 0.0)])
    path = write_plain(
        tmp_path / "t.mcap",
        "/cmd_vel",
        (TWIST, "ros2msg", msgdef(TWIST).encode()),
        "cdr",
        [payloads[0], b"\x00\x01", payloads[1]],
        "ros2",
    )
    stats = ReadStats()
    assert [m.msg.linear.x for m in iter_messages(path, ["/cmd_vel"], stats)] == [1.0, 2.0]
    assert (stats.decoded, stats.skipped) == (2, 1)


def _camera_info(tmp_path, model, d, k=(100.0, 0.0, 32.0, 0.0, 101.0, 24.0, 0.0, 0.0, 1.0)):
    info = {"distortion_model": model, "d": list(d), "k": list(k), "width": 64, "height": 48}
    path = write_images(tmp_path / "ci.mcap", "/info", [("sensor_msgs/msg/CameraInfo", info)])
    [msg] = [m.msg for m in iter_messages(path, ["/info"])]
    return msg


def test_camera_info_of_ros_models(tmp_path):
    """ROS's own names, as a ROS driver writes them: plumb_bob (k1, k2, p1, p2, k3) and equidistant (k1..k4)."""
    d = [-0.2, 0.05, 0.001, -0.002, 0.01]
    assert camera_from_camera_info(_camera_info(tmp_path, "plumb_bob", d)) == UnifiedCamera(
        64, 48, 0.0, 100.0, 101.0, 32.0, 24.0, 0.0, *d
    )
    d = [0.02, -0.004, 0.001, -0.0001]
    assert camera_from_camera_info(_camera_info(tmp_path, "equidistant", d)) == KannalaBrandtCamera(
        64, 48, 100.0, 101.0, 32.0, 24.0, *d
    )


@pytest.mark.parametrize(
    "model, d, k, message",
    [
        (
            "rational_polynomial",
            [0.0] * 8,
            None,
            "'rational_polynomial' with 8 coefficients; expected 'mei_unified' with 5",
        ),
        ("plumb_bob", [0.0] * 4, None, "'plumb_bob' with 4 coefficients"),
        ("equidistant", [0.0] * 4, [100.0, 1.5, 32.0, 0.0, 100.0, 24.0, 0.0, 0.0, 1.0], "no skew, got k\\[1\\] = 1.5"),
        ("double_sphere", [2.0, 0.5], None, "double sphere needs xi in"),
    ],
)
def test_camera_info_that_we_cannot_use_is_refused(tmp_path, model, d, k, message):
    msg = _camera_info(tmp_path, model, d, *([k] if k else []))
    with pytest.raises(CameraError, match=message):
        camera_from_camera_info(msg)


def test_a_raw_image_declaring_an_absurd_size_is_refused_before_decoding(tmp_path):
    msg = {**raw_image(1, np.zeros((4, 4), np.uint8), "mono8"), "width": 100_000, "height": 100_000}
    path = write_images(tmp_path / "bomb.mcap", "/cam", [(IMAGE, msg)])
    with pytest.raises(McapError, match="an image on /cam declares a 100000x100000 image.*refused before decoding"):
        images(path)


@pytest.mark.parametrize("msgtype", [POSE_STAMPED, ODOMETRY])
def test_pose_readers_read_what_the_schema_decodes(tmp_path, msgtype):
    # frame ids of every length mod 8 move the pose's alignment; a cut message is left to the decoder
    names = ["", "m", "map", "odom_", "base_link", "é" * 3]
    msgs = [
        pose_stamped(i * NS + 3, 0.1 * i, -0.3 * i, 0.7 * i, name)
        if msgtype == POSE_STAMPED
        else odometry(i * NS + 3, 0.1 * i, -0.3 * i, 0.7 * i, 1.0, 0.5, name, names[-1 - i])
        for i, name in enumerate(names)
    ]
    payloads = cdr_payloads(tmp_path, msgtype, msgs)
    read = POSE_READERS[msgtype]
    for payload, msg in zip(payloads, msgs):
        pose = msg["pose"] if msgtype == POSE_STAMPED else msg["pose"]["pose"]
        p, q = pose["position"], pose["orientation"]
        stamp = msg["header"]["stamp"]
        assert read(payload) == (stamp["sec"] * NS + stamp["nanosec"], p["x"], p["y"], q["x"], q["y"], q["z"], q["w"])
        assert read(payload[:-1]) is None and read(payload[:10]) is None
    assert read(b"\x00\x02" + payloads[0][2:]) is None  # a parameter-list encapsulation
    path = write_plain(tmp_path / "p.mcap", "/p", (msgtype, "ros2msg", msgdef(msgtype).encode()), "cdr", payloads)
    fast = [m.msg for m in iter_messages(path, ["/p"], readers=POSE_READERS)]
    assert fast == [read(p) for p in payloads]
    # another schema text of the type (a comment more): decoded by the schema, not read
    other = (msgtype, "ros2msg", b"# recorded elsewhere\n" + msgdef(msgtype).encode())
    path = write_plain(tmp_path / "o.mcap", "/p", other, "cdr", payloads)
    decoded = [m.msg for m in iter_messages(path, ["/p"], readers=POSE_READERS)]
    assert not any(isinstance(m, tuple) for m in decoded)
    assert [m.header.stamp.nanosec for m in decoded] == [3] * len(names)
