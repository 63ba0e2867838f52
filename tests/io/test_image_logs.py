"""Image logs in the layouts besides our MCAP: rosbag2 and ROS 1 bags (written by rosbags'
writers), EuRoC / TUM-VI folders and plain folders of images."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest
from rosbags.rosbag2 import Writer

from tests.io.bag_logs import ROS2, camera_info_message, image_message, write_bag, write_euroc, write_folder
from tests.io.mcap_logs import encode, textured
from visnav_cli.camera.kannala_brandt import KannalaBrandtCamera
from visnav_cli.camera.unified import UnifiedCamera
from visnav_cli.errors import ConfigError, McapError
from visnav_cli.io.camera_files import parse_camera
from visnav_cli.io.image_logs import iter_log_images, open_image_source
from visnav_cli.io.mcap_records import ReadStats
from visnav_cli.io.mcap_write import Ros2McapWriter, mono8_image
from visnav_cli.io.ros_msgs import IMAGE

NS = 1_000_000_000
GRAYS = [textured(seed, (30, 40)) for seed in range(4)]
FRAMES = [(NS + i * NS // 4, 2 * NS + i, gray) for i, gray in enumerate(GRAYS)]  # header stamps, bag times


def _read(path: Path, topic: str | None = None, fps: float | None = None) -> tuple[list, ReadStats]:
    stats = ReadStats()
    count, frames = iter_log_images(path, topic, stats, fps)
    out = list(frames)
    assert stats.damage or count == len(out) + stats.skipped  # the count is what the bag lists
    return out, stats


@pytest.mark.parametrize(("kind", "name"), [("rosbag2-mcap", "b2"), ("rosbag2-sqlite3", "b2"), ("rosbag1", "b.bag")])
@pytest.mark.parametrize("encoding", ["mono8", "png"])
def test_bags_give_their_frames_with_header_stamps(tmp_path, kind, name, encoding):
    path = write_bag(tmp_path / name, FRAMES, kind, encoding)
    source = open_image_source(path)
    assert source is not None and source.layout == ("rosbag1" if kind == "rosbag1" else "rosbag2")
    frames, stats = _read(path)
    assert [f.stamp_ns for f in frames] == [t for t, _, _ in FRAMES]
    assert [f.log_time_ns for f in frames] == [t for _, t, _ in FRAMES]
    for frame, gray in zip(frames, GRAYS):
        np.testing.assert_array_equal(frame.gray, gray)
    assert stats.decoded == 4 and not stats.problems()


def test_a_bare_db3_and_a_zero_header_stamp(tmp_path):
    frames = [(0, NS // 2, GRAYS[0]), *FRAMES[1:]]  # stamp 0: the bag time
    db3 = next(write_bag(tmp_path / "b2", frames, "rosbag2-sqlite3", "jpeg").glob("*.db3"))
    assert open_image_source(db3).layout == "db3"
    got, _ = _read(db3)
    assert [f.stamp_ns for f in got] == [NS // 2, *(t for t, _, _ in FRAMES[1:])]


def test_topic_picks_one_of_several_and_the_error_lists_them(tmp_path):
    path = tmp_path / "two.bag"
    write_bag(path, FRAMES, "rosbag1", "mono8", topic="/left/image_raw")
    assert [f.topic for f in _read(path, "/left/image_raw")[0]] == ["/left/image_raw"] * 4
    with pytest.raises(McapError, match="has no image topic /right"):
        open_image_source(path, "/right")
    bag = tmp_path / "b2"  # two image topics
    with Writer(bag, version=9) as writer:
        for topic in ("/b", "/a"):
            conn = writer.add_connection(topic, IMAGE, typestore=ROS2)
            writer.write(conn, 1, ROS2.serialize_cdr(image_message(ROS2, 1, GRAYS[0], "mono8"), IMAGE))
    with pytest.raises(McapError, match="several image topics, choose one with --topic: /a, /b"):
        open_image_source(bag)
    assert open_image_source(bag, "/b").topic == "/b"


def test_an_mcap_file_and_a_missing_path_are_left_to_the_mcap_reader(tmp_path):
    with Ros2McapWriter(tmp_path / "log.mcap") as out:
        out.write("/cam", IMAGE, mono8_image(1, GRAYS[0]), 1)
    assert open_image_source(tmp_path / "log.mcap") is None
    assert open_image_source(tmp_path / "missing.bag") is None
    frames, _ = _read(tmp_path / "log.mcap")
    assert [f.stamp_ns for f in frames] == [1]


def test_a_bag_without_images_an_unknown_encoding_and_an_undecodable_frame(tmp_path):
    odom_only = tmp_path / "odom"
    with Writer(odom_only, version=9) as writer:
        writer.add_connection("/odom", "nav_msgs/msg/Odometry", typestore=ROS2)
    with pytest.raises(McapError, match="odom has no image topic"):
        open_image_source(odom_only)
    bag = tmp_path / "mixed"
    with Writer(bag, version=9) as writer:
        conn = writer.add_connection("/cam", "sensor_msgs/msg/CompressedImage", typestore=ROS2)
        for i, gray in enumerate(GRAYS):
            msg = image_message(ROS2, (i + 1) * NS, gray, "png")
            if i == 1:
                msg.data = np.frombuffer(b"not a png", np.uint8)
            writer.write(conn, (i + 1) * NS, ROS2.serialize_cdr(msg, conn.msgtype))
    frames, stats = _read(bag)
    assert len(frames) == 3 and stats.skipped == 1
    raw = tmp_path / "raw"
    with Writer(raw, version=9) as writer:
        conn = writer.add_connection("/cam", IMAGE, typestore=ROS2)
        msg = image_message(ROS2, NS, GRAYS[0], "mono8")
        msg.encoding = "yuv422"
        writer.write(conn, NS, ROS2.serialize_cdr(msg, IMAGE))
    with pytest.raises(McapError, match="unsupported encoding 'yuv422' on /cam.*mono16.*rgba8"):
        _read(raw)


def test_a_damaged_bag_is_one_line(tmp_path):
    bag = write_bag(tmp_path / "b.bag", FRAMES, "rosbag1", "mono8")
    (tmp_path / "cut.bag").write_bytes(bag.read_bytes()[: bag.stat().st_size // 2])
    (tmp_path / "text.bag").write_text("not a bag\n")
    for path in (tmp_path / "cut.bag", tmp_path / "text.bag"):
        with pytest.raises(McapError, match="is not a readable bag") as error:
            _read(path)
        assert "\n" not in str(error.value)


def test_a_euroc_folder_gives_the_csv_stamps(tmp_path):
    root = write_euroc(tmp_path / "euroc", FRAMES, ("cam0", "cam1"))
    for path in (root, root / "mav0"):
        frames, _ = _read(path, "cam1")
        assert [f.stamp_ns for f in frames] == [t for t, _, _ in FRAMES]
        assert [f.topic for f in frames] == ["cam1"] * 4
        np.testing.assert_array_equal(frames[2].gray, GRAYS[2])
    with pytest.raises(McapError, match="several image topics, choose one with --topic: cam0, cam1"):
        open_image_source(root)
    with pytest.raises(McapError, match="has no image topic cam2"):
        open_image_source(root, "cam2")


@pytest.mark.parametrize(
    ("csv", "message"),
    [
        ("#timestamp [ns],filename\n1000,missing.png\n", "data.csv line 2 names missing.png, which is not in"),
        ("#timestamp [ns],filename\n1000;a.png\n", "data.csv line 2: expected 'stamp_ns,filename'"),
        ("-5,a.png\n", "data.csv line 1: expected 'stamp_ns,filename'"),
        ("#timestamp [ns],filename\n\n", "data.csv lists no image"),
        (b"\xff\xfe\x00", "cannot read"),
    ],
)
def test_a_bad_data_csv_is_one_line(tmp_path, csv, message):
    root = write_euroc(tmp_path / "euroc", FRAMES[:1])
    (root / "mav0" / "cam0" / "data" / "a.png").write_bytes(encode(GRAYS[0], ".png"))
    target = root / "mav0" / "cam0" / "data.csv"
    target.write_bytes(csv) if isinstance(csv, bytes) else target.write_text(csv)
    with pytest.raises(McapError, match=message):
        open_image_source(root)


def test_a_plain_folder_needs_fps_and_is_read_in_name_order(tmp_path):
    root = write_folder(tmp_path / "images", FRAMES)
    (root / "notes.txt").write_text("not an image")
    (root / "frame_0002.png").write_bytes(b"damaged")  # skipped and counted
    with pytest.raises(ConfigError, match="is a folder of 4 images without stamps: give --fps"):
        open_image_source(root)
    frames, stats = _read(root, fps=3.0)
    assert [f.stamp_ns for f in frames] == [0, 333_333_333, 1_000_000_000]  # index / fps in int ns
    np.testing.assert_array_equal(frames[2].gray, GRAYS[3])
    assert stats.skipped == 1
    with pytest.raises(ConfigError, match="no topics to choose from"):
        open_image_source(root, "cam0", 3.0)


@pytest.mark.parametrize("fps", [0.0, -1.0, float("nan"), float("inf")])
def test_fps_must_be_positive(tmp_path, fps):
    with pytest.raises(ConfigError, match="--fps must be a positive number"):
        open_image_source(write_folder(tmp_path / "images", FRAMES), fps=fps)


def test_fps_is_only_for_a_plain_folder(tmp_path):
    log = tmp_path / "log.mcap"
    with Ros2McapWriter(log) as out:
        out.write("/cam", IMAGE, mono8_image(1, GRAYS[0]), 1)
    for path in (log, write_euroc(tmp_path / "euroc", FRAMES)):
        with pytest.raises(ConfigError, match="--fps is for a plain folder of images"):
            open_image_source(path, fps=5.0)


def test_an_empty_folder_is_one_line(tmp_path):
    with pytest.raises(McapError, match="is a directory with no bag"):
        open_image_source(tmp_path)


def test_a_folder_image_declaring_an_absurd_size_is_refused(tmp_path):
    root = write_folder(tmp_path / "images", FRAMES[:1])
    (root / "frame_0001.png").write_bytes(encode(np.zeros((1, 70_000), np.uint8), ".png"))
    with pytest.raises(McapError, match="frame_0001.png declares a 70000x1 image"):
        _read(root, fps=5.0)


def test_damage_inside_a_sqlite3_bag_keeps_the_frames_before_it(tmp_path):
    frames = [(NS * (i + 1), NS * (i + 1), textured(i, (30, 40))) for i in range(6)]
    bag = write_bag(tmp_path / "b2", frames, "rosbag2-sqlite3", "png")
    db3 = next(bag.glob("*.db3"))
    data = bytearray(db3.read_bytes())
    page = data.find(encode(frames[3][2], ".png")) // 4096 * 4096  # the 4 KiB page holding frame 3
    data[page + 11] ^= 0xFF  # its second cell pointer (SQLite's b-tree leaf header is 8 bytes)
    db3.write_bytes(bytes(data))
    got, stats = _read(bag)
    assert [f.stamp_ns for f in got] == [t for t, _, _ in frames[:4]]
    assert stats.warnings() == [
        f"{bag} is damaged after 4 message(s) (database disk image is malformed); using what precedes it"
    ]


def test_a_bag_of_undecodable_frames_only_is_one_line(tmp_path):
    def damage(index, msg):
        msg.data = np.frombuffer(b"not a png", np.uint8)

    bag = write_bag(tmp_path / "b.bag", FRAMES, "rosbag1", "png", edit=damage)
    with pytest.raises(
        McapError, match=r"no readable image on /camera/image in .*b\.bag \(4 undecodable message\(s\)\)"
    ):
        _read(bag)


@pytest.mark.parametrize("kind", ["rosbag2-mcap", "rosbag1"])
def test_a_stereo_bag_gives_each_image_topic_its_own_camera_info(tmp_path, kind):
    """Each image topic takes the CameraInfo beside it (``/right/image_raw`` -> ``/right/camera_info``),
    not the first CameraInfo topic of the bag."""
    left = KannalaBrandtCamera(40, 30, 20.0, 20.0, 19.5, 14.5, 0.01)
    right = KannalaBrandtCamera(40, 30, 22.0, 22.0, 19.0, 15.0, -0.02)
    info = "sensor_msgs/msg/CameraInfo"
    messages = [("/left/camera_info", info, NS, camera_info_message(left))]
    messages.append(("/right/camera_info", info, NS, camera_info_message(right)))
    path = write_bag(
        tmp_path / ("b.bag" if kind == "rosbag1" else "b2"), FRAMES, kind, "mono8", messages,
        topic=("/left/image_raw", "/right/image_raw"),
    )  # fmt: skip
    for topic, camera in (("/left/image_raw", left), ("/right/image_raw", right)):
        source = open_image_source(path, topic)
        assert source is not None
        assert parse_camera(source.attachments["camera.yaml"].decode(), "bag") == camera, topic


def test_a_plain_folder_of_unpadded_numbers_is_read_in_their_order(tmp_path):
    """``frame_2.png`` comes before ``frame_10.png`` (the numbers in the names compare as numbers)."""
    root = tmp_path / "images"
    root.mkdir()
    for i in range(12):
        cv2.imwrite(str(root / f"frame_{i}.png"), np.full((8, 8), 10 * i, np.uint8))
    frames, _ = _read(root, fps=1.0)
    assert [int(f.gray[0, 0]) for f in frames] == [10 * i for i in range(12)]


@pytest.mark.parametrize(
    "camera",
    [
        UnifiedCamera(40, 30, 0.0, 30.0, 30.0, 19.5, 14.5, 0.0, -0.2, 0.05, 0.001, -0.001, k3=-0.01),  # plumb_bob
        UnifiedCamera(40, 30, 1.1, 30.0, 30.0, 19.5, 14.5, 0.5, -0.2, 0.05),  # mei_unified with skew
    ],
)
def test_a_bags_camera_info_gives_a_camera_kalibr_cannot_hold(tmp_path, camera):
    """A pinhole's k3 and a skew have no place in a Kalibr camchain: the camera is kept as OpenCV YAML."""
    info = [("/camera/camera_info", "sensor_msgs/msg/CameraInfo", NS, camera_info_message(camera))]
    source = open_image_source(write_bag(tmp_path / "b2", FRAMES, "rosbag2-sqlite3", "mono8", info))
    assert source is not None and source.camera_note == ""
    assert parse_camera(source.attachments["camera.yaml"].decode(), "bag") == camera
