"""Reading images, ROS 2 messages, attachments, metadata and summaries from MCAP logs."""

from __future__ import annotations

import base64
import json
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest
from mcap.reader import make_reader
from mcap.records import Footer
from mcap.stream_reader import StreamReader
from mcap.writer import IndexType
from mcap.writer import Writer as McapWriter

from visnav_cli.errors import CameraError, McapError
from visnav_cli.io.mcap_read import camera_from_camera_info, iter_images, iter_messages
from visnav_cli.io.mcap_records import ReadStats
from visnav_cli.io.mcap_summary import list_image_topics, read_attachments, read_metadata, select_image_topic, summarize
from visnav_cli.io.mcap_write import Ros2McapWriter, compressed_image, header, mono8_image, odometry, twist
from visnav_cli.io.ros_msgs import COMPRESSED_IMAGE, IMAGE, ODOMETRY, TWIST, msgdef

NS = 1_000_000_000


def textured(seed: int, shape: tuple[int, int] = (48, 64)) -> np.ndarray:
    """A gray image with smooth structure and noise (compresses like a photo)."""
    rng = np.random.default_rng(seed)
    v, u = np.mgrid[0 : shape[0], 0 : shape[1]]
    smooth = 120 + 80 * np.sin(u / 7.0 + seed) * np.cos(v / 5.0)
    return np.clip(smooth + rng.normal(0, 10, shape), 0, 255).astype(np.uint8)


def encode(gray: np.ndarray, ext: str) -> bytes:
    return cv2.imencode(ext, gray)[1].tobytes()


def raw_image(stamp_ns: int, pixels: np.ndarray, encoding: str, step: int | None = None) -> dict:
    """A ``sensor_msgs/msg/Image`` dict of (H, W) or (H, W, C) uint8 pixels, rows padded to ``step``."""
    height, width = pixels.shape[:2]
    row_bytes = pixels.reshape(height, -1)
    step = row_bytes.shape[1] if step is None else step
    padded = np.zeros((height, step), np.uint8)
    padded[:, : row_bytes.shape[1]] = row_bytes
    return {
        "header": header(stamp_ns, "camera_optical"),
        "height": height,
        "width": width,
        "encoding": encoding,
        "step": step,
        "data": padded.tobytes(),
    }


def write_images(path: Path, topic: str, frames: list[tuple[str, dict]]) -> Path:
    """Frames (msgtype, msg) at log times 1 s, 2 s, ..."""
    with Ros2McapWriter(path) as out:
        for i, (msgtype, msg) in enumerate(frames):
            out.write(topic, msgtype, msg, (i + 1) * NS)
    return path


def write_plain(
    path: Path,
    topic: str,
    schema: tuple[str, str, bytes],
    message_encoding: str,
    payloads: list[bytes],
    profile: str = "",
) -> Path:
    """An MCAP written with the plain mcap writer (any encoding): payloads at log times 1 s, 2 s, ..."""
    with open(path, "wb") as stream:
        writer = McapWriter(stream)
        writer.start(profile=profile, library="test")
        channel = writer.register_channel(topic, message_encoding, writer.register_schema(*schema))
        for i, payload in enumerate(payloads):
            writer.add_message(channel, (i + 1) * NS, payload, (i + 1) * NS)
        writer.finish()
    return path


def cdr_payloads(tmp_path: Path, msgtype: str, msgs: list[dict]) -> list[bytes]:
    """CDR bytes of ``msgs`` as the ROS 2 writer encodes them."""
    path = tmp_path / "payloads.mcap"
    with Ros2McapWriter(path) as out:
        for msg in msgs:
            out.write("/x", msgtype, msg, 0)
    with open(path, "rb") as stream:
        return [m.data for _, _, m in make_reader(stream).iter_messages()]


def images(path: Path, topic: str | None = None) -> tuple[list, ReadStats]:
    stats = ReadStats()
    return list(iter_images(path, topic, stats)), stats


# --- ROS 2 images ----------------------------------------------------------------------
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


@pytest.mark.parametrize(
    ("msgtype", "msg", "message"),
    [
        (IMAGE, raw_image(1, np.zeros((4, 4, 2), np.uint8), "mono16"), "unsupported encoding 'mono16'"),
        (IMAGE, raw_image(1, np.zeros((4, 4, 3), np.uint8), "yuv422"), "unsupported encoding 'yuv422'"),
        (COMPRESSED_IMAGE, {"format": "tiff", "data": b"II*\x00"}, "unsupported image format 'tiff'"),
    ],
)
def test_unsupported_image_encoding(tmp_path, msgtype, msg, message):
    path = write_images(tmp_path / "u.mcap", "/cam", [(msgtype, msg)])
    with pytest.raises(McapError, match=message):
        images(path)


# --- topic selection -------------------------------------------------------------------
def test_topic_selection(tmp_path):
    path = tmp_path / "two.mcap"
    with Ros2McapWriter(path) as out:
        out.write("/left", IMAGE, mono8_image(1, textured(1)), 1)
        out.write("/right", COMPRESSED_IMAGE, compressed_image(2, encode(textured(2), ".png"), "png"), 2)
        out.write("/cmd_vel", TWIST, twist(0.1, 0.0), 3)
    assert list_image_topics(path) == {"/left": IMAGE, "/right": COMPRESSED_IMAGE}
    with pytest.raises(McapError, match="several image topics, choose one: /left, /right"):
        iter_images(path)  # raised before iterating
    assert select_image_topic(path, "/right") == "/right"
    frames, _ = images(path, "/right")
    assert [f.topic for f in frames] == ["/right"]
    np.testing.assert_array_equal(frames[0].gray, textured(2))
    with pytest.raises(McapError, match=r"no image topic /cmd_vel \(image topics: /left, /right\)"):
        iter_images(path, "/cmd_vel")


def test_no_image_topic(tmp_path):
    path = tmp_path / "none.mcap"
    with Ros2McapWriter(path) as out:
        out.write("/cmd_vel", TWIST, twist(0.1, 0.0), 3)
    assert list_image_topics(path) == {}
    with pytest.raises(McapError, match="has no image topic"):
        iter_images(path)


# --- Foxglove schemas ------------------------------------------------------------------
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


def foxglove_protobuf_schema():
    """FileDescriptorSet of foxglove.CompressedImage (as Foxglove's schemas define it) and its class."""
    from google.protobuf import descriptor_pb2, descriptor_pool, message_factory, timestamp_pb2

    timestamp_file = descriptor_pb2.FileDescriptorProto()
    timestamp_pb2.DESCRIPTOR.CopyToProto(timestamp_file)
    image_file = descriptor_pb2.FileDescriptorProto(
        name="foxglove/CompressedImage.proto",
        package="foxglove",
        syntax="proto3",
        dependency=["google/protobuf/timestamp.proto"],
    )
    fields = descriptor_pb2.FieldDescriptorProto
    message = image_file.message_type.add(name="CompressedImage")
    message.field.add(name="timestamp", number=1, type=fields.TYPE_MESSAGE, type_name=".google.protobuf.Timestamp")
    message.field.add(name="frame_id", number=4, type=fields.TYPE_STRING)
    message.field.add(name="data", number=2, type=fields.TYPE_BYTES)
    message.field.add(name="format", number=3, type=fields.TYPE_STRING)
    file_set = descriptor_pb2.FileDescriptorSet(file=[timestamp_file, image_file])
    pool = descriptor_pool.DescriptorPool()
    for file in file_set.file:
        pool.Add(file)
    return file_set.SerializeToString(), message_factory.GetMessageClass(
        pool.FindMessageTypeByName("foxglove.CompressedImage")
    )


def test_foxglove_protobuf_images(tmp_path):
    pytest.importorskip("google.protobuf")
    schema, image_class = foxglove_protobuf_schema()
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


# --- damaged frames and files ----------------------------------------------------------
def test_corrupt_frames_in_the_middle_are_skipped_and_counted(tmp_path):
    grays = [textured(i) for i in range(6)]
    frames_in = [(COMPRESSED_IMAGE, compressed_image(i + 1, encode(g, ".png"), "png")) for i, g in enumerate(grays)]
    frames_in[2] = (COMPRESSED_IMAGE, compressed_image(3, b"\x89PNG garbage", "png"))
    frames_in[3] = (COMPRESSED_IMAGE, compressed_image(4, b"", "png"))
    frames_in[4] = (IMAGE, raw_image(5, grays[4], "mono8"))  # on another topic below
    path = tmp_path / "corrupt.mcap"
    with Ros2McapWriter(path) as out:
        for i, (msgtype, msg) in enumerate(frames_in):
            out.write("/other" if msgtype == IMAGE else "/cam", msgtype, msg, (i + 1) * NS)
    frames, stats = images(path, "/cam")
    assert [f.stamp_ns for f in frames] == [1, 2, 6]
    np.testing.assert_array_equal(frames[2].gray, grays[5])
    assert (stats.decoded, stats.skipped) == (3, 2)
    assert stats.warnings() == ["skipped 2 undecodable message(s), used 3"]


def test_corrupt_cdr_and_short_raw_frames_are_skipped(tmp_path):
    good = [mono8_image(i + 1, textured(i, (8, 10))) for i in range(3)]
    short = mono8_image(9, textured(9, (8, 10))) | {"height": 50}  # data shorter than step * height
    payloads = cdr_payloads(tmp_path, IMAGE, [good[0], short, good[1], good[2]])
    payloads[2] = payloads[2][:20]  # truncated CDR
    path = write_plain(
        tmp_path / "cdr.mcap", "/cam", (IMAGE, "ros2msg", msgdef(IMAGE).encode()), "cdr", payloads, "ros2"
    )
    frames, stats = images(path)
    assert [f.stamp_ns for f in frames] == [1, 3]
    assert (stats.decoded, stats.skipped) == (2, 2)


def test_only_corrupt_frames_is_an_error(tmp_path):
    path = write_images(tmp_path / "bad.mcap", "/cam", [(COMPRESSED_IMAGE, compressed_image(1, b"nope", "jpeg"))] * 2)
    with pytest.raises(McapError, match=r"no readable image on /cam .*\(2 undecodable message\(s\)\)"):
        images(path)


def write_long_log(path: Path, n: int = 12) -> list[np.ndarray]:
    """Large raw frames so that the log spans several 1 MiB chunks; plus odometry, an attachment, metadata."""
    rng = np.random.default_rng(0)
    grays = [rng.integers(0, 256, (512, 512), dtype=np.uint8) for _ in range(n)]
    with Ros2McapWriter(path) as out:
        out.metadata("run", {"seed": "0"})
        for i, gray in enumerate(grays):
            out.write("/cam", IMAGE, mono8_image(i * NS, gray), i * NS)
            out.write("/odom", ODOMETRY, odometry(i * NS, float(i), 0.0, 0.0, 1.0, 0.0), i * NS)
        out.attach("notes.txt", b"hello", "text/plain", 0)
    return grays


def test_truncated_file_gives_what_precedes_the_cut(tmp_path):
    full = tmp_path / "full.mcap"
    grays = write_long_log(full)
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(full.read_bytes()[: int(0.6 * full.stat().st_size)])
    assert list_image_topics(cut) == {"/cam": IMAGE}  # no summary section: found by a linear pass
    frames, stats = images(cut)
    assert 0 < len(frames) < len(grays)
    assert [f.stamp_ns for f in frames] == [i * NS for i in range(len(frames))]
    for frame, gray in zip(frames, grays):
        np.testing.assert_array_equal(frame.gray, gray)
    assert stats.damage is not None and "truncated or damaged" in stats.damage and "\n" not in stats.damage
    assert stats.warnings() == [f"{stats.damage}; using what precedes it"] and stats.problems() == [stats.damage]

    summary = summarize(cut)
    assert summary.damage is not None
    counts = {t.topic: t.count for t in summary.topics}
    assert counts["/cam"] == len(frames) and 0 < counts["/odom"] <= len(frames) + 1
    assert summary.metadata == {"run": {"seed": "0"}} and summary.attachments == ()


def test_damaged_chunk_stops_reading_there(tmp_path):
    full = tmp_path / "full.mcap"
    grays = write_long_log(full)
    data = bytearray(full.read_bytes())
    data[len(data) // 2] ^= 0xFF  # inside the second chunk: its CRC no longer matches
    damaged = tmp_path / "damaged.mcap"
    damaged.write_bytes(bytes(data))
    frames, stats = images(damaged)
    assert 0 < len(frames) < len(grays) and stats.damage is not None
    np.testing.assert_array_equal(frames[-1].gray, grays[len(frames) - 1])


def test_summary_without_the_summary_section_matches_the_full_one(tmp_path):
    full = tmp_path / "full.mcap"
    write_long_log(full, n=3)
    with open(full, "rb") as stream:
        [footer] = [r for r in StreamReader(stream).records if isinstance(r, Footer)]
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(full.read_bytes()[: footer.summary_start])  # every record of the data section is there
    whole, partial = summarize(full), summarize(cut)
    assert whole.damage is None and partial.damage is not None
    assert whole.scanned is None and partial.scanned == "read linearly: its summary section cannot be read"
    assert partial.topics == whole.topics and partial.attachments == whole.attachments
    assert partial.metadata == whole.metadata


@pytest.mark.parametrize(
    ("index_types", "why"),
    [
        (IndexType.CHUNK | IndexType.ATTACHMENT | IndexType.METADATA, "its chunks have no message indexes"),
        (IndexType.NONE, "it has no chunk indexes"),
    ],
)
def test_a_summary_without_message_indexes_is_read_linearly_and_says_so(tmp_path, index_types, why):
    full = tmp_path / "full.mcap"
    write_long_log(full, n=3)
    plain = tmp_path / "plain.mcap"
    with open(full, "rb") as source, open(plain, "wb") as stream:
        reader = make_reader(source)
        writer = McapWriter(stream, index_types=index_types, chunk_size=4096)
        writer.start(profile="ros2", library="test")
        ids = {}
        for schema, channel, message in reader.iter_messages(log_time_order=False):
            if channel.id not in ids:
                ids[channel.id] = writer.register_channel(
                    channel.topic,
                    channel.message_encoding,
                    writer.register_schema(schema.name, schema.encoding, schema.data),
                )
            writer.add_message(ids[channel.id], message.log_time, message.data, message.publish_time)
        for m in reader.iter_metadata():
            writer.add_metadata(m.name, m.metadata)
        for a in reader.iter_attachments():
            writer.add_attachment(a.create_time, a.log_time, a.name, a.media_type, a.data)
        writer.finish()
    indexed, scanned = summarize(full), summarize(plain)
    assert indexed.scanned is None and scanned.scanned == f"read linearly: {why}" and scanned.damage is None
    assert scanned.topics == indexed.topics and scanned.metadata == indexed.metadata
    assert scanned.attachments == indexed.attachments


def test_summary_values(tmp_path):
    path = tmp_path / "s.mcap"
    with Ros2McapWriter(path) as out:
        for i in range(11):
            out.write("/cmd_vel", TWIST, twist(0.1, 0.0), 2 * NS + i * NS // 10)
        for i in range(3):
            out.write("/cam", IMAGE, mono8_image(0, textured(i, (4, 4))), 3 * NS + i * NS // 2)
        out.attach("camera.yaml", b"abcdef", "text/yaml", 5)
        out.metadata("run", {"a": "1", "b": "2"})
    s = summarize(path)
    assert (s.profile, s.damage, s.message_count) == ("ros2", None, 14)
    assert [(t.topic, t.msgtype, t.encoding, t.count) for t in s.topics] == [
        ("/cam", IMAGE, "cdr", 3),
        ("/cmd_vel", TWIST, "cdr", 11),
    ]
    assert s.topics[1].rate_hz == pytest.approx(10.0) and s.topics[0].rate_hz == pytest.approx(2.0)
    assert (s.start_ns, s.end_ns, s.duration_ns) == (2 * NS, 4 * NS, 2 * NS)
    assert [(a.name, a.media_type, a.size, a.log_time_ns) for a in s.attachments] == [
        ("camera.yaml", "text/yaml", 6, 5)
    ]
    assert s.metadata == {"run": {"a": "1", "b": "2"}}


@pytest.mark.parametrize(
    ("content", "message"),
    [
        (None, "no such file"),
        ("directory", "is a directory"),
        (b"", "is empty"),
        (b"hello\n", "is not an MCAP file"),
        (b"\x89MCAP0\r\n\x01\xff", "not a readable MCAP file"),
    ],
)
def test_not_an_mcap(tmp_path, content, message):
    path = tmp_path / "log.mcap"
    if content == "directory":
        path.mkdir()
    elif content is not None:
        path.write_bytes(content)
    for read in (iter_images, list_image_topics, summarize, read_attachments, read_metadata):
        with pytest.raises(McapError, match=message) as error:
            read(path)
        assert "\n" not in str(error.value)


# --- messages, attachments, metadata, camera info -----------------------------------------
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


def test_iter_messages_refuses_non_ros2_topics_and_skips_corrupt_ones(tmp_path):
    path = write_plain(tmp_path / "j.mcap", "/fox", ("foxglove.RawImage", "jsonschema", b"{}"), "json", [b"{}"])
    with pytest.raises(McapError, match="/fox is not ROS 2"):
        iter_messages(path, ["/fox"])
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


def test_attachments_and_metadata(tmp_path):
    path = tmp_path / "a.mcap"
    with Ros2McapWriter(path) as out:
        out.write("/cmd_vel", TWIST, twist(0.2, 0.3), 1)
        out.attach("camera.yaml", b"xi: 1.2\n", "text/yaml", 2)
        out.attach("memory.npz", bytes(range(256)), "application/octet-stream", 3)
        out.metadata("run", {"seed": "7"})
        out.metadata("versions", {"visnav": "0.1.0"})
    assert read_attachments(path) == {"camera.yaml": b"xi: 1.2\n", "memory.npz": bytes(range(256))}
    assert read_metadata(path) == {"run": {"seed": "7"}, "versions": {"visnav": "0.1.0"}}


def test_camera_info_with_another_model_is_refused(tmp_path):
    info = {"distortion_model": "plumb_bob", "d": [0.0] * 5, "k": [1.0] * 9, "width": 4, "height": 4}
    path = write_images(tmp_path / "ci.mcap", "/info", [("sensor_msgs/msg/CameraInfo", info)])
    [msg] = [m.msg for m in iter_messages(path, ["/info"])]
    with pytest.raises(CameraError, match="'plumb_bob'.*expected 'mei_unified'"):
        camera_from_camera_info(msg)
