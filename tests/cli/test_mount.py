"""``--mount`` and the mounting's sources end to end: simulate teach writes it (/tf_static,
camera.yaml), build-memory reads it and the memory keeps it; bad mountings are one line, exit 2."""

from __future__ import annotations

import base64
import json
from pathlib import Path

import numpy as np
import pytest
from cli_asserts import assert_one_line_error
from mcap.reader import make_reader
from typer.testing import CliRunner

from tests.io.bag_logs import ROS2, teach_frames, teach_messages, write_bag
from tests.io.mcap_logs import foxglove_protobuf
from visnav_cli.camera.mounting import R_LEVEL, MountedCamera, Mounting
from visnav_cli.camera.unified import UnifiedCamera
from visnav_cli.cli.main import app
from visnav_cli.frames import matrix_to_quaternion, quaternion_to_matrix
from visnav_cli.io import mcap_write as mw
from visnav_cli.io import ros_msgs
from visnav_cli.io.camera_files import kalibr_text, parse_camera, read_camera, write_camera
from visnav_cli.io.mcap_read import iter_messages
from visnav_cli.io.mcap_summary import list_topics, read_attachments
from visnav_cli.io.memory_file import open_teach_log, read_memory, teach_log_mounting
from visnav_cli.sim.teach import SIM_EPOCH_NS

runner = CliRunner()
PITCHED = Mounting.from_rpy_deg(0.0, 8.0, 3.0)


def _teach(tmp_path: Path, camera: Path, path: Path, *extra: str, out: str = "teach.mcap"):
    args = ["simulate", "teach", "--world", "room", "--path", str(path), "--camera", str(camera)]
    return runner.invoke(app, [*args, "--fps", "5", "-o", str(tmp_path / out), *extra])


def test_teach_writes_the_mounting_and_the_memory_keeps_it(tmp_path, small_camera, short_path):
    assert _teach(tmp_path, small_camera, short_path, "--mount", "0,8,3").exit_code == 0
    log = tmp_path / "teach.mcap"
    logged = teach_log_mounting(open_teach_log(log))
    assert logged is not None and np.allclose(logged.rotation, PITCHED.rotation, atol=1e-12)
    assert logged.t_base_cam == (0.0, 0.0, 1.0)  # the simulated camera's height, on the axis
    camera_yaml = parse_camera(read_attachments(log)["camera.yaml"].decode(), "camera.yaml")
    assert isinstance(camera_yaml, MountedCamera) and np.allclose(camera_yaml.mounting.rotation, PITCHED.rotation)

    memory = tmp_path / "memory.mcap"
    assert runner.invoke(app, ["build-memory", str(log), "-o", str(memory)]).exit_code == 0
    assert runner.invoke(app, ["profile", str(memory)]).exit_code == 0  # rewrites the memory
    camera = read_memory(memory).camera
    assert isinstance(camera, MountedCamera) and np.allclose(camera.mounting.rotation, PITCHED.rotation, atol=1e-12)
    assert camera.lens == read_camera(small_camera)
    # a replay renders through it and says so in its /tf_static
    run = tmp_path / "run.mcap"
    assert runner.invoke(app, ["replay", str(memory), "--record-images", "-o", str(run)]).exit_code in (0, 3)
    (tf,) = [m.msg for m in iter_messages(run, ["/tf_static"])]
    q = tf.transforms[0].transform.rotation
    assert np.allclose(quaternion_to_matrix([q.x, q.y, q.z, q.w]), PITCHED.rotation, atol=1e-12)

    # --mount wins over the log's /tf_static; a level mounting leaves the lens alone
    level = tmp_path / "level.mcap"
    assert runner.invoke(app, ["build-memory", str(log), "--mount", "0,0,0", "-o", str(level)]).exit_code == 0
    assert read_memory(level).camera == read_camera(small_camera)
    assert "/tf_static" in list_topics(memory) and "/tf_static" not in list_topics(level)


def test_a_level_teach_is_unchanged_by_the_mounting_code(tmp_path, small_camera, short_path):
    # the level camera's /tf_static rotation is the fixed optical turn, to the bit
    assert _teach(tmp_path, small_camera, short_path).exit_code == 0
    (tf,) = [m.msg for m in iter_messages(tmp_path / "teach.mcap", ["/tf_static"])]
    q = next(t.transform.rotation for t in tf.transforms if t.child_frame_id == "camera_optical")
    assert (q.x, q.y, q.z, q.w) == (-0.5, 0.5, -0.5, 0.5)


def test_simulate_memory_projects_through_the_mount(tmp_path, short_path):
    def points(*extra: str) -> MountedCamera | object:
        out = tmp_path / f"points{len(extra)}.mcap"
        args = ["simulate", "memory", "--world", "room", "--path", str(short_path), "--camera", "paper-sim"]
        assert runner.invoke(app, [*args, "--spacing", "0.5", "-o", str(out), *extra]).exit_code == 0
        return read_memory(out)

    level, pitched = points(), points("--mount", "0,8,3")
    assert isinstance(pitched.camera, MountedCamera) and not isinstance(level.camera, MountedCamera)
    # the same landmarks, elsewhere in the image, the same bearings in the level frame
    shared = np.intersect1d(level.keys[0].view.ids, pitched.keys[0].view.ids)
    assert len(shared) > 20
    rows_l = np.searchsorted(level.keys[0].view.ids, shared)
    rows_p = np.searchsorted(pitched.keys[0].view.ids, shared)
    assert np.abs(level.keys[0].view.uv_px[rows_l] - pitched.keys[0].view.uv_px[rows_p]).max() > 5.0
    assert np.allclose(level.keys[0].view.bearings[rows_l], pitched.keys[0].view.bearings[rows_p], atol=1e-9)


def test_bad_mount_option(tmp_path, small_camera, short_path):
    result = _teach(tmp_path, small_camera, short_path, "--mount", "10,down")
    assert_one_line_error(result, "--mount must be ROLL,PITCH,YAW", tmp_path / "teach.mcap")


def test_a_camera_file_mounting_that_is_no_rotation(tmp_path, short_path):
    camera = tmp_path / "cam.yaml"
    camera.write_text(
        "cam0:\n  camera_model: omni\n  intrinsics: [1.2, 90.0, 90.0, 79.5, 59.5]\n  resolution: [160, 120]\n"
        "  T_base_cam: [[0, 0, 1, 0], [-1, 0, 0, 0], [0, -2, 0, 1], [0, 0, 0, 1]]\n"
    )
    result = _teach(tmp_path, camera, short_path)
    assert_one_line_error(result, "is not a rotation matrix", tmp_path / "teach.mcap")


def test_mount_imu_without_t_cam_imu(tmp_path, small_camera, short_path):
    result = _teach(tmp_path, small_camera, short_path, "--mount", "imu")
    assert_one_line_error(result, "--mount imu needs the camera file's T_cam_imu", tmp_path / "teach.mcap")


def test_a_log_whose_tf_static_misses_the_camera(tmp_path, small_camera, short_path):
    # a robot's /tf_static that has base_link but no chain to the images' frame
    assert _teach(tmp_path, small_camera, short_path).exit_code == 0
    frames = teach_frames(tmp_path / "teach.mcap")
    log = tmp_path / "robot.mcap"
    with mw.Ros2McapWriter(log) as out:
        out.attach("camera.yaml", kalibr_text(read_camera(small_camera)).encode(), "application/yaml", SIM_EPOCH_NS)
        static = [("base_link", "lidar", (0.0, 0.0, 0.3), np.array([0.0, 0.0, 0.0, 1.0]))]
        out.write("/tf_static", ros_msgs.TF_MESSAGE, mw.tf_message(SIM_EPOCH_NS, static), SIM_EPOCH_NS)
        for t, _, gray in frames:
            msg = mw.compressed_image(t, mw.encode_gray(gray, "png"), "png")
            out.write("/camera/image/compressed", ros_msgs.COMPRESSED_IMAGE, msg, t)
    memory = tmp_path / "memory.mcap"
    # build-memory: exit 2, with the fix
    result = runner.invoke(app, ["build-memory", str(log), "-o", str(memory)])
    assert_one_line_error(
        result, "no transform chain (/tf_static, FrameTransforms) reaches the images' frame 'camera_optical'", memory
    )
    assert "pass --mount ROLL,PITCH,YAW, or --camera with a file whose T_base_cam mounts it" in result.stderr
    # --mount is the way round it, and so is a camera file with T_base_cam
    result = runner.invoke(app, ["build-memory", str(log), "--mount", "0,8,3", "-o", str(memory)])
    assert result.exit_code == 0, result.output
    camera = read_memory(memory).camera
    assert isinstance(camera, MountedCamera) and np.allclose(camera.mounting.rotation, PITCHED.rotation, atol=1e-12)
    mounted = tmp_path / "mounted.yaml"
    mounted.write_text(kalibr_text(MountedCamera(read_camera(small_camera), PITCHED)))
    result = runner.invoke(app, ["build-memory", str(log), "--camera", str(mounted), "-o", str(memory)])
    assert result.exit_code == 0, result.output
    assert np.allclose(read_memory(memory).camera.mounting.rotation, PITCHED.rotation, atol=1e-12)
    # evaluate: a warning, the evaluation goes on with the memory's mounting
    result = runner.invoke(app, ["evaluate", str(memory), str(log), "-o", str(tmp_path / "e.mcap")])
    assert result.exit_code in (0, 3), result.output
    assert (
        "no transform chain (/tf_static, FrameTransforms) reaches the images' frame 'camera_optical'" in result.stderr
    )
    assert "evaluated with the memory's mounting" in result.stderr and (tmp_path / "e.mcap").exists()


@pytest.fixture
def sharp_camera(tmp_path: Path) -> Path:
    """small_camera at twice the resolution (320x240, 0.3 deg per pixel): the mounting a memory's
    keys show is measured to a fraction of a pixel, and through 160x120 the yaw of a 5.5 m straight
    taught at 8 deg pitch and 3 deg yaw came out 2.1 to 3.8 deg over eight teach seeds (the first,
    this test's, at 2.1: 0.1 deg inside its bound), 2.7 to 3.2 here."""
    path = tmp_path / "sharp-camera.yaml"
    write_camera(UnifiedCamera(320, 240, 1.2, 180.0, 180.0, 159.5, 119.5), path)
    return path


def test_an_undeclared_tilt_is_warned_with_the_fix(tmp_path, sharp_camera):
    straight = tmp_path / "straight.yaml"
    straight.write_text("name: straight\nstart: [0.0, -3.0, 0.0]\nsegments:\n  - {kind: straight, length_m: 5.5}\n")
    assert _teach(tmp_path, sharp_camera, straight, "--mount", "0,8,3").exit_code == 0
    log, memory = tmp_path / "teach.mcap", tmp_path / "memory.mcap"
    # declared level: the keys say otherwise, and the line gives the --mount that fits
    result = runner.invoke(app, ["build-memory", str(log), "--mount", "0,0,0", "-o", str(memory)])
    assert result.exit_code == 0, result.output
    (line,) = [s for s in result.stderr.splitlines() if "the memory's mounting is level" in s]
    assert line.endswith("(and the same inputs)")
    suggested = line.split("rebuild with --mount ")[1].split(" ")[0]
    roll, pitch, yaw = (float(v) for v in suggested.split(","))
    assert roll == 0.0 and pitch == pytest.approx(8.0, abs=1.0) and yaw == pytest.approx(3.0, abs=1.0)
    assert "the camera (its roll unseen: no bend) looks" in line  # a straight shows no roll
    # the mounting from the log's /tf_static: no warning
    result = runner.invoke(app, ["build-memory", str(log), "-o", str(memory)])
    assert result.exit_code == 0 and "the memory's mounting is level" not in result.stderr


def test_an_undeclared_roll_shows_on_a_bend(tmp_path, sharp_camera):
    bend = tmp_path / "bend.yaml"
    bend.write_text(
        "name: bend\nstart: [0.0, -3.0, 0.0]\nsegments:\n  - {kind: straight, length_m: 3.5}\n"
        "  - {kind: arc, radius_m: 1.5, angle_deg: 60}\n  - {kind: straight, length_m: 1.0}\n"
    )
    assert _teach(tmp_path, sharp_camera, bend, "--mount", "6,8,3").exit_code == 0
    memory = tmp_path / "memory.mcap"
    result = runner.invoke(app, ["build-memory", str(tmp_path / "teach.mcap"), "--mount", "0,0,0", "-o", str(memory)])
    assert result.exit_code == 0, result.output
    (line,) = [s for s in result.stderr.splitlines() if "the memory's mounting is level" in s]
    assert "the camera is rolled " in line and "key pairs that turn" in line
    roll, pitch, yaw = (float(v) for v in line.split("rebuild with --mount ")[1].split(" ")[0].split(","))
    assert roll == pytest.approx(6.0, abs=1.0) and pitch == pytest.approx(8.0, abs=1.0)
    assert yaw == pytest.approx(3.0, abs=1.0)


def test_a_rosbag2_logs_tf_static_is_read(tmp_path, small_camera, short_path):
    # the teach log's images and /tf_static in a rosbag2 folder (rosbags' writer): the same mounting
    assert _teach(tmp_path, small_camera, short_path, "--mount", "0,8,3").exit_code == 0
    log = tmp_path / "teach.mcap"
    with open(log, "rb") as stream:
        statics = [
            ("/tf_static", s.name, m.log_time, ROS2.deserialize_cdr(m.data, s.name))
            for s, _, m in make_reader(stream).iter_messages(topics=["/tf_static"])
        ]
    bag = write_bag(
        tmp_path / "bag", teach_frames(log)[:3], "rosbag2-sqlite3", "mono8", [*teach_messages(log), *statics]
    )
    logged = teach_log_mounting(open_teach_log(bag))
    assert logged is not None and np.allclose(logged.rotation, PITCHED.rotation, atol=1e-12)


def test_evaluate_warns_when_the_repeat_is_mounted_otherwise(tmp_path, small_camera, short_path):
    assert _teach(tmp_path, small_camera, short_path, "--mount", "0,8,3").exit_code == 0
    memory = tmp_path / "memory.mcap"
    assert runner.invoke(app, ["build-memory", str(tmp_path / "teach.mcap"), "-o", str(memory)]).exit_code == 0
    for mount, warned in (("0,8,3", False), ("0,0,0", True)):
        assert _teach(tmp_path, small_camera, short_path, "--mount", mount, out="repeat.mcap").exit_code == 0
        result = runner.invoke(
            app, ["evaluate", str(memory), str(tmp_path / "repeat.mcap"), "-o", str(tmp_path / "e.mcap")]
        )
        assert result.exit_code in (0, 3), result.output
        line = "repeat.mcap's transforms mount the camera at 0,0,0 (roll, pitch, yaw deg) but"
        assert (line in result.stderr) == warned, result.stderr
        assert "was built at 0,8,3: evaluated with the memory's mounting" in result.stderr or not warned


def test_a_video_teach_warns_of_what_it_cannot_hold(tmp_path, small_camera, short_path):
    # a video has no /tf_static, no camera.yaml and its own codec: one line for each that is lost
    result = _teach(tmp_path, small_camera, short_path, "--mount", "0,8,3", "--image-encoding", "png", out="t.mkv")
    assert result.exit_code == 0, result.output
    lines = [s for s in result.stderr.splitlines() if s.startswith("visnav: warning:")]
    assert len(lines) == 2, result.stderr
    assert "the camera's mounting is not in it; build its memory with --mount 0,8,3" in lines[0]
    assert "--image-encoding png does not apply to a video" in lines[1]
    result = _teach(tmp_path, small_camera, short_path, out="level.mkv")
    assert result.exit_code == 0 and "visnav: warning:" not in result.stderr


def _foxglove_log(path: Path, frames, camera_text: str, encoding: str, static: list[tuple]) -> Path:
    """A Foxglove log as Foxglove's own writers make it: foxglove.CompressedImage in ``frame_id``
    "cam", the transforms ``static`` as one foxglove.FrameTransforms on /tf (protobuf) or one
    foxglove.FrameTransform each on /tf_static (JSON), and a dynamic odom -> base_link before them."""
    from mcap.writer import Writer

    with open(path, "wb") as stream:
        out = Writer(stream)
        out.start(library="test")
        out.add_attachment(SIM_EPOCH_NS, SIM_EPOCH_NS, "camera.yaml", "application/yaml", camera_text.encode())
        moving = ("odom", "base_link", (2.0, 1.0, 0.0), np.array([0.0, 0.0, 0.6, 0.8]))
        if encoding == "protobuf":
            schema_data, classes = foxglove_protobuf()

            def channel(topic: str, name: str) -> int:
                return out.register_channel(
                    topic, "protobuf", out.register_schema(f"foxglove.{name}", "protobuf", schema_data)
                )

            def transform(parent, child, xyz, q):
                return classes["FrameTransform"](
                    parent_frame_id=parent,
                    child_frame_id=child,
                    translation=dict(zip("xyz", xyz)),
                    rotation=dict(zip("xyzw", q)),
                )

            tf, images = channel("/tf", "FrameTransforms"), channel("/camera", "CompressedImage")
            for each in ([moving], static):
                msg = classes["FrameTransforms"](transforms=[transform(*t) for t in each])
                out.add_message(tf, SIM_EPOCH_NS, msg.SerializeToString(), SIM_EPOCH_NS)
            for t, _, gray in frames:
                msg = classes["CompressedImage"](frame_id="cam", format="png", data=mw.encode_gray(gray, "png"))
                msg.timestamp.seconds, msg.timestamp.nanos = divmod(t, 1_000_000_000)
                out.add_message(images, t, msg.SerializeToString(), t)
        else:

            def channel(topic: str, name: str) -> int:
                return out.register_channel(topic, "json", out.register_schema(f"foxglove.{name}", "jsonschema", b"{}"))

            tf, images = channel("/tf_static", "FrameTransform"), channel("/camera", "CompressedImage")
            for parent, child, xyz, q in [moving, *static]:
                msg = {"parent_frame_id": parent, "child_frame_id": child, "translation": dict(zip("xyz", xyz))}
                msg["rotation"] = dict(zip("xyzw", map(float, q)))
                out.add_message(tf, SIM_EPOCH_NS, json.dumps(msg).encode(), SIM_EPOCH_NS)
            for t, _, gray in frames:
                sec, nsec = divmod(t, 1_000_000_000)
                data = base64.b64encode(mw.encode_gray(gray, "png")).decode()
                msg = {"timestamp": {"sec": sec, "nsec": nsec}, "frame_id": "cam", "format": "png", "data": data}
                out.add_message(images, t, json.dumps(msg).encode(), t)
        out.finish()
    return path


@pytest.mark.parametrize("encoding", ["protobuf", "json"])
def test_a_foxglove_log_mounts_the_camera_by_its_frame_transforms(tmp_path, small_camera, short_path, encoding):
    if encoding == "protobuf":
        pytest.importorskip("google.protobuf")
    assert _teach(tmp_path, small_camera, short_path, "--mount", "0,8,3").exit_code == 0
    frames = teach_frames(tmp_path / "teach.mcap")
    lens_text = kalibr_text(read_camera(small_camera))
    # base_link -> camera_mount -> cam: a pitched bracket, then the yaw of the lens on it
    bracket = Mounting.from_rpy_deg(0.0, 8.0, 0.0).rotation @ R_LEVEL.T  # Ry(8 deg), base frame to base frame
    on_bracket = bracket.T @ PITCHED.rotation
    static = [
        ("base_link", "camera_mount", (0.1, 0.0, 0.9), matrix_to_quaternion(bracket)),
        ("camera_mount", "cam", (0.0, 0.0, 0.1), matrix_to_quaternion(on_bracket)),
    ]
    log = _foxglove_log(tmp_path / f"fox-{encoding}.mcap", frames, lens_text, encoding, static)
    logged = teach_log_mounting(open_teach_log(log))
    assert logged is not None and np.allclose(logged.rotation, PITCHED.rotation, atol=1e-12)
    assert np.allclose(logged.t_base_cam, bracket @ [0.0, 0.0, 0.1] + [0.1, 0.0, 0.9], atol=1e-12)
    memory = tmp_path / "memory.mcap"
    result = runner.invoke(app, ["build-memory", str(log), "-o", str(memory)])
    assert result.exit_code == 0, result.output
    camera = read_memory(memory).camera
    assert isinstance(camera, MountedCamera) and np.allclose(camera.mounting.rotation, PITCHED.rotation, atol=1e-12)
    # transforms that never reach the images' frame: one line, exit 2, as a ROS log's
    log = _foxglove_log(tmp_path / "lost.mcap", frames, lens_text, encoding, static[:1])
    result = runner.invoke(app, ["build-memory", str(log), "-o", str(tmp_path / "lost-memory.mcap")])
    assert_one_line_error(
        result,
        "no transform chain (/tf_static, FrameTransforms) reaches the images' frame 'cam'",
        tmp_path / "lost-memory.mcap",
    )
