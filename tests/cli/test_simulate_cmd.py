"""``visnav simulate teach``: a ROS 2 MCAP that independent tools read; one-line errors."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from rosbags.highlevel import AnyReader
from typer.testing import CliRunner

from visnav_cli.cli.main import app
from visnav_cli.io.camera_files import read_camera
from visnav_cli.io.mcap_read import camera_from_camera_info, iter_images
from visnav_cli.io.mcap_summary import read_attachments, read_metadata
from visnav_cli.sim.teach import SIM_EPOCH_NS

runner = CliRunner()


def teach(tmp_path: Path, camera: Path, path: Path, *extra: str, out: str = "teach.mcap"):
    args = [
        "simulate",
        "teach",
        "--world",
        "room",
        "--path",
        str(path),
        "--camera",
        str(camera),
        "-o",
        str(tmp_path / out),
        "--fps",
        "5",
        *extra,
    ]
    return runner.invoke(app, args)


@pytest.fixture
def log(tmp_path, small_camera, short_path):
    result = teach(tmp_path, small_camera, short_path)
    assert result.exit_code == 0, result.output
    return tmp_path / "teach.mcap"


def test_teach_log_is_read_by_rosbags(log, small_camera):
    counts: dict[str, int] = {}
    with AnyReader([log]) as reader:
        assert {c.topic: c.msgtype for c in reader.connections} == {
            "/camera/image/compressed": "sensor_msgs/msg/CompressedImage",
            "/camera/camera_info": "sensor_msgs/msg/CameraInfo",
            "/odom": "nav_msgs/msg/Odometry",
            "/ground_truth/pose": "geometry_msgs/msg/PoseStamped",
            "/cmd_vel": "geometry_msgs/msg/Twist",
            "/tf": "tf2_msgs/msg/TFMessage",
            "/tf_static": "tf2_msgs/msg/TFMessage",
        }
        first_pose = None
        for connection, timestamp, raw in reader.messages():
            msg = reader.deserialize(raw, connection.msgtype)
            counts[connection.topic] = counts.get(connection.topic, 0) + 1
            assert timestamp >= SIM_EPOCH_NS  # every message on the 2026 epoch, /tf_static too
            if hasattr(msg, "header"):
                assert msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec == timestamp  # simulated clock
            if connection.topic == "/ground_truth/pose" and first_pose is None:
                first_pose = msg.pose.position
            if connection.topic == "/camera/camera_info":
                camera_info = msg
    assert counts["/camera/image/compressed"] == counts["/camera/camera_info"] >= 5
    assert counts["/odom"] == counts["/ground_truth/pose"] == counts["/cmd_vel"] == counts["/tf"]
    # The short path starts at x = 0, z = -1 (paper frame): x_ros = z = -1, y_ros = -x = 0.
    assert (first_pose.x, first_pose.y) == pytest.approx((-1.0, 0.0))
    assert camera_from_camera_info(camera_info) == read_camera(small_camera)


def test_log_is_self_contained_and_deterministic(tmp_path, log, small_camera, short_path):
    attachments = read_attachments(log)
    assert sorted(attachments) == ["camera.yaml", "path.yaml", "world.yaml"]
    assert attachments["path.yaml"].decode() == short_path.read_text()
    assert read_metadata(log)["visnav"]["seed"] == "0"
    assert teach(tmp_path, small_camera, short_path, out="again.mcap").exit_code == 0
    assert (tmp_path / "again.mcap").read_bytes() == log.read_bytes()


@pytest.mark.parametrize("encoding, topic", [("png", "/camera/image/compressed"), ("mono8", "/camera/image_raw")])
def test_lossless_encodings_keep_the_rendered_pixels(tmp_path, small_camera, short_path, log, encoding, topic):
    result = teach(tmp_path, small_camera, short_path, "--image-encoding", encoding, out=f"{encoding}.mcap")
    assert result.exit_code == 0, result.output
    frames = list(iter_images(tmp_path / f"{encoding}.mcap"))
    assert {f.topic for f in frames} == {topic}
    jpeg = list(iter_images(log))
    assert len(frames) == len(jpeg)
    # The JPEG frames of the same run differ from the lossless ones, but only slightly.
    difference = np.abs(frames[2].gray.astype(int) - jpeg[2].gray.astype(int))
    assert 0 < difference.mean() < 4


@pytest.mark.parametrize(
    "change, message",
    [
        (lambda p: p.unlink(), "path file not found"),
        (lambda p: p.write_text("start: [0, 0\n"), "invalid YAML at line"),
        (lambda p: p.write_text("start: [0, 0, 0]\nsegmnts: []\n"), "unknown key 'segmnts'"),
        (
            lambda p: p.write_text("segments:\n  - {kind: straight, length_m: long}\n"),
            r"segments\[0\].length_m: expected a number",
        ),
        (lambda p: p.write_text("segments:\n  - {kind: straight, length_m: -1}\n"), "length_m > 0"),
    ],
)
def test_bad_path_file_is_one_line_and_leaves_no_output(tmp_path, small_camera, short_path, change, message):
    change(short_path)
    result = teach(tmp_path, small_camera, short_path)
    assert result.exit_code == 2
    lines = result.stderr.strip().splitlines()
    assert (
        len(lines) == 1 and lines[0].startswith("visnav: error:") and message.split("'")[0].split("\\")[0] in lines[0]
    )
    assert not (tmp_path / "teach.mcap").exists()


def test_bad_camera_world_and_options(tmp_path, small_camera, short_path):
    args = ["simulate", "teach", "--path", str(short_path), "-o", str(tmp_path / "t.mcap")]
    result = runner.invoke(app, [*args, "--world", "nowhere", "--camera", str(small_camera)])
    assert result.exit_code == 2 and "no world file or preset named 'nowhere'" in result.stderr
    result = runner.invoke(app, [*args, "--world", "room", "--camera", str(tmp_path / "missing.yaml")])
    assert result.exit_code == 2 and "camera file not found" in result.stderr
    result = runner.invoke(app, [*args, "--world", "room", "--camera", str(small_camera), "--fps", "0"])
    assert result.exit_code == 2 and "fps must be in" in result.stderr
    result = runner.invoke(
        app, [*args[:-1], str(tmp_path / "no" / "t.mcap"), "--world", "room", "--camera", str(small_camera)]
    )
    assert result.exit_code == 2 and "output folder does not exist" in result.stderr
    assert not list(tmp_path.glob("*.mcap"))


def test_existing_output_survives_a_failed_run(tmp_path, small_camera, short_path, log):
    before = log.read_bytes()
    short_path.write_text("segments: []\n")
    assert teach(tmp_path, small_camera, short_path).exit_code == 2
    assert log.read_bytes() == before
