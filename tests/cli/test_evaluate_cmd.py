"""``visnav evaluate``: a corridor repeated 0.25 m to the right and to the left of its teach run,
evaluated open loop (the issue's scenario), its outputs, the report's figures and one-line errors."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pytest
from cli_asserts import assert_one_line_error
from typer.testing import CliRunner

from tests.io.bag_logs import teach_frames, teach_messages, write_bag, write_euroc, write_folder
from tests.io.video_files import write_mkv, write_video
from visnav_cli.camera.unified import UnifiedCamera
from visnav_cli.cli.main import app
from visnav_cli.evaluation.open_loop_file import read_evaluation
from visnav_cli.evaluation.report import FIGURES, OPEN_LOOP_FIGURES
from visnav_cli.evaluation.run_file import read_run
from visnav_cli.frames import paper2ros_xy, yaw_to_quaternion
from visnav_cli.io.camera_files import read_camera, write_camera
from visnav_cli.io.memory_file import open_teach_log

runner = CliRunner()

#: The corridor's start: its first straight and an S-bend (6.2 m).
CORRIDOR = (
    "name: corridor-start\nstart: [0.0, 0.0, 0.0]\nsmoothing_m: 0.25\nsegments:\n"
    "  - {kind: straight, length_m: 2.0}\n  - {kind: arc, radius_m: 3.0, angle_deg: 40}\n"
    "  - {kind: arc, radius_m: 3.0, angle_deg: -40}\n"
)


def visnav(*args: object):
    return runner.invoke(app, [str(a) for a in args])


def half_fisheye() -> UnifiedCamera:
    """The bundled fisheye at half its resolution (374x240): the same lens, four times fewer pixels."""
    c = read_camera("fisheye-748x480")
    return UnifiedCamera(
        374, 240, c.xi, c.fx / 2, c.fy / 2, (c.cx + 0.5) / 2 - 0.5, (c.cy + 0.5) / 2 - 0.5, 0.0, c.k1, c.k2, c.p1, c.p2
    )


@pytest.fixture(scope="module")
def corridor(tmp_path_factory) -> dict[str, Path]:
    """The teach log and memory of the corridor's start, and repeat logs 0.25 m right and left."""
    folder = tmp_path_factory.mktemp("corridor")
    camera, path = folder / "camera.yaml", folder / "path.yaml"
    write_camera(half_fisheye(), camera)
    path.write_text(CORRIDOR)
    logs = {"teach": ("0,0", 0), "right": ("-0.25,0", 1), "left": ("0.25,0", 2)}
    for name, (offset, seed) in logs.items():
        out = folder / f"{name}.mcap"
        result = visnav(
            "simulate", "teach", "--world", "corridor", "--path", path, "--camera", camera,
            f"--offset={offset}", "--seed", seed, "-o", out,
        )  # fmt: skip
        assert result.exit_code == 0, result.output
    result = visnav("build-memory", folder / "teach.mcap", "-o", folder / "memory.mcap")
    assert result.exit_code == 0, result.output
    return {name: folder / f"{name}.mcap" for name in (*logs, "memory")} | {"camera": camera, "path": path}


@pytest.fixture(scope="module")
def evaluated(corridor) -> dict[str, tuple[Path, object]]:
    """Each repeat log evaluated with rt+: the evaluation file and the command's result."""
    out = {}
    for side in ("right", "left"):
        path = corridor["memory"].with_name(f"eval-{side}.mcap")
        out[side] = path, visnav("evaluate", corridor["memory"], corridor[side], "--controller", "rt+", "-o", path)
    return out


@pytest.mark.parametrize("side, sign", [("right", -1.0), ("left", 1.0)])
def test_a_repeat_beside_the_path_steers_toward_it_on_the_right_keys(evaluated, side, sign):
    out, result = evaluated[side]
    assert result.exit_code == 0, result.output
    summary = json.loads(out.with_suffix(".json").read_text())
    assert summary["pose_source"] == "/ground_truth/pose" and summary["controller"] == "rt+"
    assert summary["n_frames"] == 88 and summary["n_posed"] == summary["n_evaluated"] >= 80
    assert summary["lateral_mean_m"] == pytest.approx(0.25, abs=0.01)
    # the criteria: omega toward the path in >= 80 % of the frames more than 1 m from the start
    # (by its sign, and against the bend as well), the key within one of the nearest by pose in >= 95 %
    assert summary["toward_counted"] >= 60
    assert summary["toward_share"] >= 0.8 and summary["toward_share_bend"] >= 0.8
    assert summary["key_within_one_share"] >= 0.95
    record, (read_summary, metrics) = read_run(out), read_evaluation(out)
    assert len(record.steps) == read_summary.n_evaluated == summary["n_evaluated"]
    assert np.all(np.sign(metrics.lateral_m) == sign)
    assert record.settings["repeat_log"] == f"{side}.mcap" and record.settings["path"] == "corridor-start"
    assert "omega toward the path" in result.stdout and "key vs nearest by pose" in result.stdout


def write_tum(path: Path, log: Path, shift_ns: int = 0) -> Path:
    """The log's /ground_truth/pose as a TUM file, its stamps less ``shift_ns``."""
    stamps, poses = open_teach_log(log).truth
    x_ros, y_ros = paper2ros_xy(poses[:, 0], poses[:, 1])
    q = yaw_to_quaternion(poses[:, 2])
    path.write_text(
        "# stamp_s tx ty tz qx qy qz qw\n"
        + "".join(
            f"{t // 10**9}.{t % 10**9:09d} {x!r} {y!r} 0.0 {' '.join(map(repr, qq.tolist()))}\n"
            for t, x, y, qq in zip((stamps - shift_ns).tolist(), x_ros.tolist(), y_ros.tolist(), q)
        )
    )
    return path


def test_the_poses_from_a_tum_file_and_the_report(tmp_path, corridor, evaluated):
    tum = write_tum(tmp_path / "right-poses.txt", corridor["right"])
    by_file = tmp_path / "file.mcap"
    result = visnav("evaluate", corridor["memory"], corridor["right"], "--poses", tum, "-o", by_file)
    assert result.exit_code == 0, result.output
    truth = evaluated["right"][0]
    a, b = (json.loads(p.with_suffix(".json").read_text()) for p in (truth, by_file))
    assert b.pop("pose_source") == "right-poses.txt" and a.pop("pose_source") == "/ground_truth/pose"
    assert a == b
    result = visnav("report", evaluated["left"][0], truth, "-o", tmp_path / "figures")
    assert result.exit_code == 0, result.output
    assert sorted(p.name for p in (tmp_path / "figures").iterdir()) == sorted(FIGURES + OPEN_LOOP_FIGURES)


def test_poses_that_miss_the_images_are_said_so(tmp_path, corridor):
    tum = tmp_path / "early.txt"
    tum.write_text("1.0 0 0 0 0 0 0 1\n2.0 1 0 0 0 0 0 1\n")  # 1970: long before the log
    out = tmp_path / "eval.mcap"
    result = visnav("evaluate", corridor["memory"], corridor["right"], "--poses", tum, "-o", out)
    assert result.exit_code == 0, result.output
    assert "the poses of early.txt cover none of the evaluated images' stamps" in result.stderr
    assert json.loads(out.with_suffix(".json").read_text())["n_posed"] == 0


def test_a_repeat_in_another_place_loses_tracking(tmp_path, corridor):
    path = tmp_path / "room-path.yaml"
    path.write_text("start: [0.0, -1.0, 0.0]\nsegments:\n  - {kind: straight, length_m: 1.2}\n")
    log = tmp_path / "room.mcap"
    teach = visnav("simulate", "teach", "--world", "room", "--path", path, "--camera", corridor["camera"], "-o", log)
    assert teach.exit_code == 0, teach.output
    out = tmp_path / "eval.mcap"
    result = visnav("evaluate", corridor["memory"], log, "-o", out)
    assert result.exit_code == 3, result.output  # visnav would have stopped the robot
    summary = json.loads(out.with_suffix(".json").read_text())
    assert summary["status"] == "lost" and summary["end_reason"].startswith("tracking lost at key")
    assert summary["n_evaluated"] < summary["n_frames"]


def test_bad_input_is_one_line(tmp_path, corridor):
    memory, right = corridor["memory"], corridor["right"]
    out = tmp_path / "eval.mcap"
    assert_one_line_error(visnav("evaluate", memory, right, "-o", tmp_path / "eval.txt"), "must end in .mcap")
    assert_one_line_error(visnav("evaluate", memory, right, "-o", right), "would overwrite the input REPEAT_LOG", out)
    assert_one_line_error(visnav("evaluate", memory, memory, "-o", out), "is a visnav memory, not a teach log", out)
    assert_one_line_error(visnav("evaluate", right, right.with_name("left.mcap"), "-o", out), "not a memory", out)
    assert_one_line_error(
        visnav("evaluate", memory, right, "--controller", "pose", "-o", out), "--controller must be one of rt, rt+", out
    )
    bad = tmp_path / "bad.txt"
    bad.write_text("1 2 3\n")
    assert_one_line_error(
        visnav("evaluate", memory, right, "--poses", bad, "-o", out), "line 1: a TUM pose is 8 finite numbers", out
    )
    assert_one_line_error(
        visnav("evaluate", memory, right, "--poses", tmp_path / "none.txt", "-o", out), "cannot read the pose file", out
    )
    assert_one_line_error(
        visnav(
            "simulate", "teach", "--world", "corridor", "--path", corridor["path"], "--camera", corridor["camera"],
            "--offset", "0.25", "-o", tmp_path / "t.mcap",
        ),
        "--offset must be LEFT,DEG (metres, degrees)",
        tmp_path / "t.mcap",
    )  # fmt: skip


def test_a_log_of_another_camera_or_a_points_memory_is_refused(tmp_path, corridor, small_camera):
    path = tmp_path / "short.yaml"
    path.write_text("start: [0.0, 0.0, 0.0]\nsegments:\n  - {kind: straight, length_m: 0.5}\n")
    other = tmp_path / "other.mcap"
    assert (
        visnav(
            "simulate", "teach", "--world", "corridor", "--path", path, "--camera", small_camera, "-o", other
        ).exit_code
        == 0
    )
    out = tmp_path / "eval.mcap"
    assert_one_line_error(
        visnav("evaluate", corridor["memory"], other, "-o", out), "was recorded by another camera than", out
    )
    pinhole, log = tmp_path / "pinhole.yaml", tmp_path / "pinhole.mcap"  # the memory's size, other rays
    write_camera(UnifiedCamera(374, 240, 0.0, 150.0, 150.0, 186.5, 119.5), pinhole)
    made = visnav("simulate", "teach", "--world", "corridor", "--path", path, "--camera", pinhole, "-o", log)
    assert made.exit_code == 0, made.output
    result = visnav("evaluate", corridor["memory"], log, "-o", out)
    assert_one_line_error(result, "was recorded by another camera than", out)
    assert "(a camera that puts rays" in result.stderr and "px from where the memory's does" in result.stderr
    points = tmp_path / "points.mcap"
    made = visnav(
        "simulate", "memory", "--world", "corridor", "--path", corridor["path"], "--camera", "paper-sim", "-o", points
    )
    assert made.exit_code == 0, made.output
    assert_one_line_error(
        visnav("evaluate", points, corridor["right"], "-o", out), "points-mode memory has no key images", out
    )


def test_a_repeat_log_as_a_ros1_bag_evaluates_as_its_mcap(tmp_path, corridor, evaluated):
    """The right repeat's frames and topics written into a ROS 1 bag (rosbags' writer): the same
    evaluation as the MCAP log, its poses from the bag's /ground_truth/pose."""
    bag = write_bag(
        tmp_path / "right.bag", teach_frames(corridor["right"]), "rosbag1", "mono8", teach_messages(corridor["right"])
    )
    out = tmp_path / "eval-bag.mcap"
    result = visnav("evaluate", corridor["memory"], bag, "--controller", "rt+", "-o", out)
    assert result.exit_code == 0, result.output
    ours, theirs = (json.loads(p.with_suffix(".json").read_text()) for p in (out, evaluated["right"][0]))
    assert ours["pose_source"] == "/ground_truth/pose"
    for key in ("n_frames", "n_evaluated", "toward_share", "key_within_one_share", "lateral_mean_m"):
        assert ours[key] == theirs[key], key


def test_a_log_of_images_of_another_size_without_a_camera_is_refused(tmp_path, corridor):
    """A plain folder has no camera.yaml to compare: its images' size is checked against the memory's camera."""
    folder = tmp_path / "frames"
    folder.mkdir()
    for index in range(3):
        cv2.imwrite(str(folder / f"frame_{index}.png"), np.full((64, 96), 100, np.uint8))
    out = tmp_path / "eval.mcap"
    assert_one_line_error(
        visnav("evaluate", corridor["memory"], folder, "--fps", 4, "-o", out),
        "the log's image 0 is 96x64, the memory's camera 374x240: evaluate a log of the memory's camera",
        out,
        out.with_suffix(".json"),
    )


@pytest.mark.filterwarnings("error")  # matplotlib warned of a legend without entries, two lines on stderr
def test_a_repeat_without_poses_evaluates_and_reports_without_pose_metrics(tmp_path, corridor):
    """The right repeat's images as a plain folder (no poses, stamps from --fps): the keys and commands
    only, the pose figures null, and the report still draws the evaluation's figures."""
    folder = write_folder(tmp_path / "frames", teach_frames(corridor["right"]))
    out = tmp_path / "eval.mcap"
    result = visnav("evaluate", corridor["memory"], folder, "--fps", 4, "-o", out)
    assert result.exit_code == 0, result.output
    assert "none: no pose metrics" in result.output and "lateral offset" not in result.output
    summary = json.loads(out.with_suffix(".json").read_text())
    assert summary["pose_source"] == "" and summary["n_posed"] == 0 and summary["period_s"] == 0.25
    assert summary["lateral_rms_m"] is None and summary["toward_share"] is None and summary["keys_reached"] > 0
    assert read_evaluation(out)[1] is None  # no metrics, no /visnav/open_loop topic
    report = visnav("report", out, "-o", tmp_path / "figures")
    assert report.exit_code == 0, report.output
    assert all((tmp_path / "figures" / name).is_file() for name in (*FIGURES, *OPEN_LOOP_FIGURES))


def test_a_repeat_video_evaluates_as_its_frames(tmp_path, corridor):
    """The right repeat's frames as a lossless video (FFV1 in Matroska, 4 fps) evaluate as the same frames
    in a folder at --fps 4; two frames of every three in a variable-rate Matroska file of their own times
    as in a EuRoC folder of those stamps (the controller's period from their intervals, not 0.25 s)."""
    frames = teach_frames(corridor["right"])
    video = write_video(tmp_path / "right.mkv", (g for _, _, g in frames), 4.0)
    folder = write_folder(tmp_path / "frames", frames)
    kept = [(t - frames[0][0], t, g) for i, (t, _, g) in enumerate(frames) if i % 3 != 2]
    vfr = write_mkv(tmp_path / "vfr.mkv", [t // 1000 for t, _, _ in kept], [g for _, _, g in kept], ".png")
    euroc = write_euroc(tmp_path / "euroc", kept)
    runs = {}
    for name, log, extra in [
        ("video", video, ()),
        ("folder", folder, ("--fps", 4)),
        ("vfr", vfr, ()),
        ("euroc", euroc, ()),
    ]:
        out = tmp_path / f"eval-{name}.mcap"
        result = visnav("evaluate", corridor["memory"], log, *extra, "-o", out)
        assert result.exit_code == 0, result.output
        runs[name] = json.loads(out.with_suffix(".json").read_text()), read_run(out).steps
    for a, b in (("video", "folder"), ("vfr", "euroc")):
        (summary_a, steps_a), (summary_b, steps_b) = runs[a], runs[b]
        np.testing.assert_array_equal(steps_a.stamp_ns, steps_b.stamp_ns)
        np.testing.assert_array_equal(steps_a.key_index, steps_b.key_index)
        np.testing.assert_array_equal(steps_a.omega, steps_b.omega)
        assert summary_a["n_frames"] == summary_b["n_frames"] and summary_a["keys_reached"] == summary_b["keys_reached"]
    assert runs["vfr"][0]["n_frames"] == len(kept) and runs["video"][0]["period_s"] == 0.25
    assert runs["vfr"][0]["period_s"] == runs["euroc"][0]["period_s"] > 0.25  # from gaps of 0.25 and 0.5 s
    assert runs["video"][0]["keys_reached"] > 0


def test_a_repeat_video_with_its_poses_evaluates_as_its_mcap(tmp_path, corridor, evaluated):
    """The right repeat's decoded frames as a lossless video and its truth as a TUM file in the video's
    time (the stamps less the first frame's): the MCAP log's evaluation."""
    frames = teach_frames(corridor["right"])
    video = write_video(tmp_path / "right.mkv", (g for _, _, g in frames), 4.0)
    tum = write_tum(tmp_path / "poses.txt", corridor["right"], shift_ns=frames[0][0])
    out = tmp_path / "eval.mcap"
    result = visnav("evaluate", corridor["memory"], video, "--poses", tum, "-o", out)
    assert result.exit_code == 0, result.output
    ours, theirs = (json.loads(p.with_suffix(".json").read_text()) for p in (out, evaluated["right"][0]))
    assert ours.pop("pose_source") == "poses.txt" and theirs.pop("pose_source") == "/ground_truth/pose"
    # the poses interpolated at stamps near 0 rather than near 1.77e18 ns: the offsets agree to 1e-5 m
    assert ours == pytest.approx(theirs, abs=1e-5)


def test_a_segment_of_a_repeat_video(tmp_path, corridor):
    """--start 5: the evaluation starts on the frame at 5 s (frame 20 at 4 fps), its first key found from it."""
    frames = teach_frames(corridor["right"])
    video = write_video(tmp_path / "right.mkv", (g for _, _, g in frames), 4.0)
    out = tmp_path / "eval.mcap"
    result = visnav("evaluate", corridor["memory"], video, "--start", 5, "--end", 15, "-o", out)
    assert result.exit_code == 0, result.output
    steps = read_run(out).steps
    assert steps.stamp_ns[0] == 5 * 10**9 and steps.stamp_ns[-1] < 15 * 10**9
    assert json.loads(out.with_suffix(".json").read_text())["n_frames"] == 40
    assert_one_line_error(
        visnav("evaluate", corridor["memory"], video, "--start", 30, "--end", 40, "-o", tmp_path / "e2.mcap"),
        "right.mkv has no frame between --start 30 s and --end 40 s: its 88 frames run from 0.000 s to 21.750 s",
        tmp_path / "e2.mcap",
    )
    assert_one_line_error(
        visnav("evaluate", corridor["memory"], corridor["right"], "--start", 1, "-o", tmp_path / "e3.mcap"),
        "--start and --end cut a video; ",
        tmp_path / "e3.mcap",
    )
