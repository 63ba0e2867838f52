"""``visnav build-memory`` on every input layout: the same frames of one teach run written as
rosbag2 (mcap and sqlite3 storage, a folder, its .mcap file or a bare .db3), ROS 1 bags, EuRoC /
TUM-VI folders, a plain folder of images and videos, raw in every encoding or compressed jpeg / png,
give the memory the MCAP original gives: the same keys for lossless images (FFV1 in Matroska among
the videos), within one key for jpeg and within two for the lossy videos (MJPG in AVI, MPEG-4 in MP4
and QuickTime)."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from cli_asserts import assert_one_line_error
from typer.testing import CliRunner

from tests.io.bag_logs import camera_info_message, teach_frames, teach_messages, write_bag, write_euroc, write_folder
from tests.io.video_files import write_mkv, write_video
from visnav_cli.camera.kannala_brandt import KannalaBrandtCamera
from visnav_cli.camera.unified import UnifiedCamera
from visnav_cli.cli.main import app
from visnav_cli.io.camera_files import write_camera
from visnav_cli.io.memory_file import read_memory
from visnav_cli.io.ros_msgs import CAMERA_INFO
from visnav_cli.io.video import decoded_frames
from visnav_cli.memory.visual_memory import VisualMemory

NS = 1_000_000_000
FPS = 5


def run(*args: object):
    return CliRunner().invoke(app, [str(a) for a in args])


class Teach:
    """One short teach run through a small camera and its memory, made once."""

    def __init__(self, root: Path) -> None:
        self.root = root
        self.camera = root / "camera.yaml"
        write_camera(UnifiedCamera(160, 120, 1.2, 90.0, 90.0, 79.5, 59.5), self.camera)
        path = root / "short.yaml"
        path.write_text(
            "name: short\nstart: [0.0, -1.0, 0.0]\nsegments:\n"
            "  - {kind: straight, length_m: 0.8}\n  - {kind: arc, radius_m: 1.5, angle_deg: 25}\n"
        )
        self.log = root / "teach.mcap"
        self.args = ("simulate", "teach", "--world", "room", "--path", path, "--camera", self.camera, "--fps", FPS)
        assert run(*self.args, "-o", self.log).exit_code == 0
        self.frames = teach_frames(self.log)
        self.messages = teach_messages(self.log)
        self.memory = self.build(self.log)

    def build(self, log: Path, *extra: object) -> VisualMemory:
        out = self.root / f"memory-{log.name}.mcap"
        result = run("build-memory", log, "-o", out, "--min-shared", 40, *extra)
        assert result.exit_code == 0, result.output
        assert result.stderr == ""
        return read_memory(out)

    def key_frames(self, memory: VisualMemory, by_index: bool = False) -> list[int]:
        """The frame index of each key (from its stamp; ``by_index``: stamps are index / fps)."""
        if by_index:
            return [round(int(s) * FPS / NS) for s in memory.stamps_ns]
        stamps = [t for t, _, _ in self.frames]
        return [stamps.index(int(s)) for s in memory.stamps_ns]


@pytest.fixture(scope="module")
def teach(tmp_path_factory) -> Teach:
    return Teach(tmp_path_factory.mktemp("teach"))


def _bag(kind: str, encoding: str, poses: bool = True, **options) -> Callable[[Teach, Path], Path]:
    def make(t: Teach, root: Path) -> Path:
        name = f"{kind}-{encoding}" + (".bag" if kind == "rosbag1" else "")
        return write_bag(root / name, t.frames, kind, encoding, t.messages if poses else (), **options)

    return make


def _inside(make: Callable[[Teach, Path], Path], suffix: str) -> Callable[[Teach, Path], Path]:
    """The storage file inside a rosbag2 folder (its .mcap or bare .db3)."""
    return lambda t, root: next(make(t, root).glob(f"*{suffix}"))


CAMERA = "the teach run's camera file"
#: name -> (make the input, extra options, lossless, carries the teach log's poses and camera_info)
LAYOUTS = {
    "rosbag2 mcap folder, mono8": (_bag("rosbag2-mcap", "mono8"), (), True, True),
    # read as an MCAP file: no camera.yaml attachment, so its camera comes from its CameraInfo
    "rosbag2 .mcap file, mono16 big-endian": (
        _inside(_bag("rosbag2-mcap", "mono16", big_endian=True), ".mcap"),
        (),
        True,
        True,
    ),
    "rosbag2 sqlite3 folder, png": (_bag("rosbag2-sqlite3", "png"), (), True, True),
    "bare .db3, bgr8": (_inside(_bag("rosbag2-sqlite3", "bgr8"), ".db3"), (), True, True),
    "ROS 1 bag, rgb8": (_bag("rosbag1", "rgb8"), (), True, True),
    "ROS 1 bag, rgba8": (_bag("rosbag1", "rgba8"), (), True, True),
    "rosbag2 mcap folder, bgra8": (_bag("rosbag2-mcap", "bgra8", poses=False), (), True, False),
    "ROS 1 bag, jpeg": (_bag("rosbag1", "jpeg", poses=False), (), False, False),
    "EuRoC folder, cam1 of two": (
        lambda t, root: write_euroc(root / "euroc", t.frames, ("cam0", "cam1")),
        ("--topic", "cam1"),
        True,
        False,
    ),
    "EuRoC mav0 folder": (lambda t, root: write_euroc(root / "euroc", t.frames) / "mav0", (), True, False),
    "plain folder of png": (lambda t, root: write_folder(root / "images", t.frames), ("--fps", FPS), True, False),
    "plain folder of jpg": (
        lambda t, root: write_folder(root / "images", t.frames, ".jpg"),
        ("--fps", FPS),
        False,
        False,
    ),
    **{
        f"video {suffix}": (
            lambda t, root, suffix=suffix: write_video(root / f"teach{suffix}", (g for _, _, g in t.frames), FPS),
            (),
            suffix == ".mkv",  # FFV1
            False,
        )
        for suffix in (".mkv", ".avi", ".mp4", ".mov")
    },
}


@pytest.mark.parametrize("name", LAYOUTS)
def test_every_layout_builds_the_same_memory(teach, tmp_path, name):
    make, extra, lossless, carries = LAYOUTS[name]
    log = make(teach, tmp_path)
    extra = tuple(teach.camera if option == CAMERA else option for option in extra)
    camera = () if carries or CAMERA in LAYOUTS[name][1] else ("--camera", teach.camera)  # else the CameraInfo's
    memory = teach.build(log, *camera, *extra)
    expected = teach.key_frames(teach.memory)
    got = teach.key_frames(memory, by_index="plain" in name or "video" in name)  # a video's times start at 0
    if lossless:
        assert got == expected
        for mine, theirs in zip(memory.keys, teach.memory.keys):
            np.testing.assert_array_equal(mine.view.uv_px, theirs.view.uv_px)
    else:
        assert abs(len(got) - len(expected)) <= (2 if "video" in name else 1), (got, expected)
    if carries:  # the odometry and truth tables of the bag's /odom and /ground_truth/pose
        np.testing.assert_array_equal(memory.poses("odom"), teach.memory.poses("odom"))
        np.testing.assert_array_equal(memory.poses("true"), teach.memory.poses("true"))
        assert memory.camera == teach.memory.camera
    else:
        assert memory.poses("odom") is None


def test_a_bag_without_camera_info_needs_camera(teach, tmp_path):
    log = _bag("rosbag1", "mono8", poses=False)(teach, tmp_path)
    result = run("build-memory", log, "-o", tmp_path / "m.mcap")
    assert_one_line_error(result, "has no camera.yaml attachment: pass --camera", tmp_path / "m.mcap")


@pytest.mark.parametrize("kind", ["rosbag1", "rosbag2-sqlite3"])
def test_a_bag_whose_camera_info_visnav_cannot_read_says_why(teach, tmp_path, kind):
    """A CameraInfo of a model visnav has no reader for (rational_polynomial, 8 coefficients) is named
    in the error, not taken for a bag without one."""
    info = camera_info_message(UnifiedCamera(160, 120, 0.0, 90.0, 90.0, 79.5, 59.5))
    info = dataclasses.replace(info, distortion_model="rational_polynomial", d=np.zeros(8))
    name = "b.bag" if kind == "rosbag1" else "b2"
    log = write_bag(tmp_path / name, teach.frames, kind, "mono8", [("/camera/camera_info", CAMERA_INFO, NS, info)])
    result = run("build-memory", log, "-o", tmp_path / "m.mcap")
    assert_one_line_error(
        result,
        "has no camera.yaml attachment; its CameraInfo on /camera/camera_info is no camera visnav reads "
        "(camera_info has distortion model 'rational_polynomial' with 8 coefficients;",
        tmp_path / "m.mcap",
    )
    assert "pass --camera" in result.stderr


def test_a_euroc_folder_of_two_cameras_needs_topic(teach, tmp_path):
    log = write_euroc(tmp_path / "euroc", teach.frames, ("cam0", "cam1"))
    result = run("build-memory", log, "-o", tmp_path / "m.mcap", "--camera", teach.camera)
    assert_one_line_error(result, "several image topics, choose one with --topic: cam0, cam1", tmp_path / "m.mcap")


@pytest.mark.parametrize("kind", ["rosbag1", "rosbag2-sqlite3"])
def test_a_bags_camera_info_gives_a_kannala_brandt_camera(tmp_path, kind):
    """A teach run through a Kannala-Brandt camera: its CameraInfo (``equidistant``, ROS 1's ``D``
    and ``K`` or ROS 2's ``d`` and ``k``) is the memory's camera, with no --camera."""
    camera = KannalaBrandtCamera(160, 120, 60.0, 60.0, 79.5, 59.5, 0.02, -0.01, 0.003, -0.0005)
    write_camera(camera, tmp_path / "kb.yaml")
    path = tmp_path / "short.yaml"
    path.write_text("name: short\nstart: [0.0, -1.0, 0.0]\nsegments:\n  - {kind: straight, length_m: 0.6}\n")
    log = tmp_path / "teach.mcap"
    args = ("simulate", "teach", "--world", "room", "--path", path, "--camera", tmp_path / "kb.yaml", "--fps", FPS)
    assert run(*args, "-o", log).exit_code == 0
    bag = write_bag(
        tmp_path / ("bag.bag" if kind == "rosbag1" else "bag"), teach_frames(log), kind, "mono8", teach_messages(log)
    )
    out = tmp_path / "memory.mcap"
    result = run("build-memory", bag, "-o", out, "--min-shared", 40)
    assert result.exit_code == 0, result.output
    assert read_memory(out).camera == camera


def test_a_bags_plumb_bob_camera_info_with_k3_gives_the_pinhole_camera(tmp_path):
    """A pinhole with k3 (no Kalibr file holds it: OpenCV YAML) through a bag's ``plumb_bob`` CameraInfo."""
    camera = UnifiedCamera(160, 120, 0.0, 70.0, 70.0, 79.5, 59.5, 0.0, -0.05, 0.01, 0.0, 0.0, k3=-0.002)
    write_camera(camera, tmp_path / "pinhole.yaml", "opencv")
    path = tmp_path / "short.yaml"
    path.write_text("name: short\nstart: [0.0, -1.0, 0.0]\nsegments:\n  - {kind: straight, length_m: 0.6}\n")
    log = tmp_path / "teach.mcap"
    args = ("simulate", "teach", "--world", "room", "--path", path, "--camera", tmp_path / "pinhole.yaml")
    assert run(*args, "--fps", FPS, "-o", log).exit_code == 0
    bag = write_bag(tmp_path / "bag", teach_frames(log), "rosbag2-sqlite3", "mono8", teach_messages(log))
    out = tmp_path / "memory.mcap"
    result = run("build-memory", bag, "-o", out, "--min-shared", 40)
    assert result.exit_code == 0, result.output
    assert read_memory(out).camera == camera


def test_a_variable_rate_video_keeps_its_times_in_the_memory(teach, tmp_path):
    """Two frames of every three (gaps of 0.2 and 0.4 s) in a Matroska file of their own times and in a
    EuRoC folder of the same stamps: the same keys, at the video's times (not index / frame rate)."""
    kept = [(t - teach.frames[0][0], t, g) for i, (t, _, g) in enumerate(teach.frames) if i % 3 != 2]
    video = write_mkv(tmp_path / "vfr.mkv", [t // 1000 for t, _, _ in kept], [g for _, _, g in kept], ".png")
    from_video = teach.build(video, "--camera", teach.camera)
    from_euroc = teach.build(write_euroc(tmp_path / "euroc", kept), "--camera", teach.camera)
    np.testing.assert_array_equal(from_video.stamps_ns, from_euroc.stamps_ns)
    assert set(from_video.stamps_ns.tolist()) <= {t for t, _, _ in kept}
    assert len(from_video) >= 3
    for mine, theirs in zip(from_video.keys, from_euroc.keys):
        np.testing.assert_array_equal(mine.view.uv_px, theirs.view.uv_px)


def test_start_and_end_build_the_memory_of_a_segment(teach, tmp_path):
    """--start 1 --end 3 of a 5 fps video: the memory of frames 5 to 14, as a folder of just those."""
    video = write_video(tmp_path / "teach.mkv", (g for _, _, g in teach.frames), FPS)
    memory = teach.build(video, "--camera", teach.camera, "--start", 1, "--end", 3)
    folder = write_folder(tmp_path / "part", teach.frames[5:15])
    part = teach.build(folder, "--camera", teach.camera, "--fps", FPS)
    assert [round(int(s) * FPS / NS) for s in memory.stamps_ns] == [
        5 + round(int(s) * FPS / NS) for s in part.stamps_ns
    ]
    assert memory.build["start_s"] == "1.0" and memory.build["end_s"] == "3.0"


def test_simulate_teach_writes_the_same_run_as_a_video(teach, tmp_path):
    """``simulate teach -o teach.mkv``: the images of its MCAP log (png, lossless), losslessly (FFV1),
    at their times from 0."""
    video, log = tmp_path / "teach.mkv", tmp_path / "png.mcap"
    assert run(*teach.args, "--image-encoding", "png", "-o", log).exit_code == 0
    result = run(*teach.args, "-o", video)
    assert result.exit_code == 0, result.output
    frames = teach_frames(log)
    assert f"wrote {video}: {len(frames)} images" in result.stdout
    got = list(decoded_frames(video))
    assert [t for t, _ in got] == [t - frames[0][0] for t, _, _ in frames]
    for (_, gray), (_, _, expected) in zip(got, frames, strict=True):
        np.testing.assert_array_equal(gray, expected)
