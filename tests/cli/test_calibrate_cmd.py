"""``visnav calibrate`` and ``visnav simulate calibration`` as a user runs them."""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path

import cv2
import numpy as np
import pytest
from typer.testing import CliRunner

import visnav_cli.cli.calibrate_cmd  # noqa: F401  (registers the commands)
from tests.io.bag_logs import write_bag, write_euroc
from visnav_cli.cli.app import app
from visnav_cli.io.camera_files import read_camera, write_camera
from visnav_cli.io.mcap_write import Ros2McapWriter, mono8_image
from visnav_cli.io.ros_msgs import IMAGE

NS = 1_000_000_000
VIEWS = 8


def run(*args: str):
    return CliRunner().invoke(app, [str(a) for a in args])


@pytest.fixture(scope="module")
def views(tmp_path_factory) -> Path:
    """``simulate calibration`` of a half-size fisheye (374 x 240, fast): 8 views."""
    root = tmp_path_factory.mktemp("calib")
    full = read_camera("fisheye-748x480")
    half = dataclasses.replace(
        full, width=374, height=240, fx=full.fx / 2, fy=full.fy / 2, cx=full.cx / 2, cy=full.cy / 2
    )
    write_camera(half, root / "half.yaml")
    result = run("simulate", "calibration", "--camera", root / "half.yaml", "-o", root / "views", "--views", VIEWS)
    assert result.exit_code == 0, result.stderr
    return root / "views"


def assert_one_line_error(result, *fragments: str) -> None:
    assert result.exit_code == 2, result.stdout
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("visnav: error: "), result.stderr
    assert "Traceback" not in result.stderr
    for fragment in fragments:
        assert fragment in lines[0]


def test_simulate_writes_views_and_the_true_camera(views):
    names = sorted(p.name for p in views.iterdir())
    assert names == ["true-camera.yaml"] + [f"view_{i:02d}.png" for i in range(VIEWS)]
    truth = read_camera(views / "true-camera.yaml")
    assert (truth.width, truth.height) == (374, 240)
    image = cv2.imread(str(views / "view_00.png"), cv2.IMREAD_UNCHANGED)
    assert image.shape == (240, 374) and image.dtype == np.uint8


def test_calibrate_a_glob_writes_a_loadable_camera_and_a_coverage_map(views, tmp_path):
    out = tmp_path / "camera.yaml"
    result = run("calibrate", views / "view_*.png", "-o", out, "--pattern", "8x6", "--square", "0.117")
    assert result.exit_code == 0, result.stderr
    lines = result.stdout.splitlines()
    for i in range(VIEWS):  # one line per image, found or not
        assert sum(f"view_{i:02d}.png: " in line for line in lines) == 1
    assert "RMS reprojection error" in result.stdout and " xi " in result.stdout
    camera = read_camera(out)  # round trip through the loader every command uses
    truth = read_camera(views / "true-camera.yaml")
    assert camera.skew == 0.0 and (camera.width, camera.height) == (truth.width, truth.height)
    assert camera.cx == pytest.approx(truth.cx, rel=0.01) and camera.cy == pytest.approx(truth.cy, rel=0.01)
    coverage = cv2.imread(str(tmp_path / "camera.coverage.png"))
    assert coverage.shape[1:] == (374, 3) and coverage.shape[0] > 240  # the map under its caption
    assert sorted(p.name for p in tmp_path.iterdir()) == ["camera.coverage.png", "camera.yaml"]


def test_opencv_format_estimates_skew_and_loads(views, tmp_path):
    out = tmp_path / "camera.yaml"
    result = run("calibrate", *sorted(views.glob("*.png")), "-o", out, "--format", "opencv")
    assert result.exit_code == 0, result.stderr
    assert "!!opencv-matrix" in out.read_text()
    camera = read_camera(out)
    assert camera.skew != 0.0
    assert f"skew {camera.skew:.6g}" in result.stdout


def test_calibrate_reads_every_nth_image_of_an_mcap_log(views, tmp_path):
    log = tmp_path / "log.mcap"
    with Ros2McapWriter(log) as out:
        for i, path in enumerate(sorted(views.glob("*.png"))):
            for repeat in range(2):  # each view twice: --every 2 takes each once
                t = 100 * NS + (2 * i + repeat) * NS // 10
                out.write("/camera/image_raw", IMAGE, mono8_image(t, cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)), t)
    result = run("calibrate", "--mcap", log, "--topic", "/camera/image_raw", "--every", 2, "-o", tmp_path / "cam.yaml")
    assert result.exit_code == 0, result.stderr
    names = [line.split(": ")[0] for line in result.stdout.splitlines() if line.startswith(str(log))]
    assert names == [f"{log}#{2 * i}" for i in range(VIEWS)]
    read_camera(tmp_path / "cam.yaml")


def _view_frames(views: Path) -> list[tuple[int, int, np.ndarray]]:
    grays = [cv2.imread(str(path), cv2.IMREAD_GRAYSCALE) for path in sorted(views.glob("*.png"))]
    return [(100 * NS + i * NS // 10, 100 * NS + i * NS // 10, gray) for i, gray in enumerate(grays)]


def test_calibrate_reads_every_bag_layout_and_a_euroc_folder(views, tmp_path):
    frames = _view_frames(views)
    bag = write_bag(tmp_path / "views.bag", frames, "rosbag1", "rgb8", topic="/cam0/image_raw")
    rosbag2 = write_bag(tmp_path / "views-mcap", frames, "rosbag2-mcap", "png", topic="/cam0/image_raw")
    db3 = next(write_bag(tmp_path / "views-db3", frames, "rosbag2-sqlite3", "mono8").glob("*.db3"))
    euroc = write_euroc(tmp_path / "euroc", frames, ("cam0", "cam1"))
    files = sorted(views.glob("*.png"))[::2]
    assert run("calibrate", *files, "-o", tmp_path / "files.yaml").exit_code == 0
    for log, extra in ((bag, ()), (rosbag2, ()), (db3, ()), (euroc, ("--topic", "cam1"))):
        out = tmp_path / f"{log.stem}.yaml"
        result = run("calibrate", "--log", log, *extra, "--every", 2, "-o", out)
        assert result.exit_code == 0, result.stderr
        names = [line.split(": ")[0] for line in result.stdout.splitlines() if line.startswith(str(log))]
        assert names == [f"{log}#{i}" for i in range(0, VIEWS, 2)]
        assert read_camera(out) == read_camera(tmp_path / "files.yaml")  # the same images, the same camera


def test_calibrate_takes_a_plain_folder_as_images_not_as_a_log(views, tmp_path):
    out = tmp_path / "cam.yaml"
    assert_one_line_error(run("calibrate", "--mcap", views, "-o", out), "is a folder of images: give them as IMAGES")
    assert not out.exists()


def test_calibrate_reads_a_video(views, tmp_path):
    video = tmp_path / "board.avi"
    writer = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"MJPG"), 5, (374, 240), isColor=False)
    for path in sorted(views.glob("*.png")):
        writer.write(cv2.imread(str(path), cv2.IMREAD_GRAYSCALE))
    writer.release()
    result = run("calibrate", video, "-o", tmp_path / "cam.yaml")
    assert result.exit_code == 0, result.stderr
    assert f"{video}#{VIEWS - 1}: " in result.stdout
    read_camera(tmp_path / "cam.yaml")


def _no_output(tmp_path: Path, out: Path) -> None:
    assert not out.exists() and not out.with_name(f"{out.stem}.coverage.png").exists()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no partial files


def test_a_glob_matching_nothing(tmp_path):
    out = tmp_path / "camera.yaml"
    assert_one_line_error(run("calibrate", tmp_path / "*.png", "-o", out), "no file matches")
    _no_output(tmp_path, out)


def test_no_readable_image(tmp_path):
    for name in ("a.png", "b.png"):
        (tmp_path / name).write_text("not an image")
    out = tmp_path / "camera.yaml"
    result = run("calibrate", tmp_path / "a.png", tmp_path / "b.png", "-o", out)
    assert_one_line_error(result, "no readable image", "2 inputs")
    _no_output(tmp_path, out)


def test_no_board_in_any_image_says_how_many_were_read_and_suggests_the_pattern(views, tmp_path):
    out = tmp_path / "camera.yaml"
    result = run("calibrate", views / "view_0[01].png", tmp_path / "missing*.png", "-o", out, "--pattern", "9x4")
    assert_one_line_error(result, "no file matches")
    result = run("calibrate", views / "view_0[01].png", "-o", out, "--pattern", "9x4")
    assert_one_line_error(result, "any of the 2 images read", "check --pattern")
    _no_output(tmp_path, out)


def test_fewer_than_three_usable_views(views, tmp_path):
    out = tmp_path / "camera.yaml"
    blank = tmp_path / "blank.png"
    cv2.imwrite(str(blank), np.full((240, 374), 128, np.uint8))
    result = run("calibrate", views / "view_00.png", blank, "-o", out)
    assert_one_line_error(result, "need at least 3 views")
    blank.unlink()
    _no_output(tmp_path, out)


@pytest.mark.parametrize(
    ("args", "fragment"),
    [
        (("--model", "kannala"), "unknown camera model 'kannala'"),
        (("--format", "yaml"), "unknown --format 'yaml'"),
        (("--pattern", "8by6"), "--pattern must be COLUMNSxROWS"),
        (("--pattern", "1x6"), "at least 2x2"),
        (("--square", "-1"), "square size must be a positive"),
        (("--every", "0"), "--every must be at least 1"),
        (("--topic", "/camera"), "--topic needs --mcap"),
    ],
)
def test_bad_options(views, tmp_path, args, fragment):
    out = tmp_path / "camera.yaml"
    assert_one_line_error(run("calibrate", views / "view_00.png", "-o", out, *args), fragment)
    _no_output(tmp_path, out)


def test_bad_inputs(tmp_path):
    out = tmp_path / "camera.yaml"
    assert_one_line_error(run("calibrate", "-o", out), "no input")
    assert_one_line_error(run("calibrate", tmp_path / "missing.png", "-o", out), "no such image or video")
    assert_one_line_error(run("calibrate", tmp_path, "-o", out), "is a directory")
    (tmp_path / "log.mcap").write_text("not mcap")
    assert_one_line_error(run("calibrate", "--mcap", tmp_path / "log.mcap", "-o", out), "not an MCAP file")
    result = run("calibrate", tmp_path / "log.mcap", "-o", tmp_path / "nowhere" / "c.yaml")
    assert_one_line_error(result, "does not exist")
    (tmp_path / "log.mcap").unlink()
    _no_output(tmp_path, out)


def test_simulate_refuses_a_non_empty_folder_and_bad_requests(tmp_path):
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "keep.txt").write_text("mine")
    result = run("simulate", "calibration", "--camera", "pinhole-640x480", "-o", tmp_path / "full")
    assert_one_line_error(result, "is not an empty folder")
    assert [p.name for p in (tmp_path / "full").iterdir()] == ["keep.txt"]
    result = run("simulate", "calibration", "--camera", "pinhole-640x480", "-o", tmp_path / "new", "--views", 0)
    assert_one_line_error(result, "at least 1")
    result = run("simulate", "calibration", "--camera", "no-such-camera", "-o", tmp_path / "new")
    assert_one_line_error(result, "no-such-camera")
    result = run("simulate", "calibration", "--camera", "pinhole-640x480", "-o", tmp_path / "no" / "new")
    assert_one_line_error(result, "output folder does not exist")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["full"]


def test_simulate_reports_a_folder_it_cannot_create(tmp_path):
    blocker = tmp_path / f".new.partial-{os.getpid()}"  # where the views would be staged
    blocker.write_text("in the way")
    result = run("simulate", "calibration", "--camera", "pinhole-640x480", "-o", tmp_path / "new", "--views", 1)
    assert_one_line_error(result, "cannot write")
    assert not (tmp_path / "new").exists()


def test_the_commands_spelled_out_models_and_formats_are_the_librarys():
    from typing import get_args

    from visnav_cli.camera.calibrate import MODELS
    from visnav_cli.cli.calibrate_cmd import FORMATS
    from visnav_cli.cli.calibrate_cmd import MODELS as CLI_MODELS
    from visnav_cli.io.camera_files import CameraFormat

    assert CLI_MODELS == MODELS
    assert get_args(CameraFormat) == FORMATS
