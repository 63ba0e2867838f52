"""The run MCAP and its JSON summary: exact round trip, independent readers, determinism, errors."""

from __future__ import annotations

import json
import math
from dataclasses import replace

import numpy as np
import pytest
from rosbags.highlevel import AnyReader

from visnav_cli.camera.unified import UnifiedCamera
from visnav_cli.errors import McapError, OutputError
from visnav_cli.evaluation.run import RunResult, RunSummary, StepTable
from visnav_cli.evaluation.run_file import (
    encode_image,
    parse_summary,
    read_run,
    summary_strings,
    write_run,
    write_summary_json,
)
from visnav_cli.io.mcap_write import Ros2McapWriter, twist
from visnav_cli.io.ros_msgs import TWIST


def make_run(n_steps: int = 40, seed: int = 0) -> RunResult:
    """A synthetic run with NaNs, an unwrapped heading beyond pi and every flag."""
    rng = np.random.default_rng(seed)
    rows = []
    for k in range(n_steps):
        usable = k % 7 != 3
        nan_or = (lambda v: float(v)) if usable else (lambda v: math.nan)
        rows.append(
            {
                "stamp_ns": k * 100_000_000,
                "pose_true": (float(rng.normal()), 0.1 * k, 0.2 * k - 1.0),
                "v": float(rng.uniform(0.2, 0.4)),
                "omega": float(rng.normal(0, 0.1)),
                "key_index": 1 + k // 10,
                "e_c": nan_or(rng.normal()),
                "e_d": nan_or(rng.normal()),
                "tracking_error": nan_or(rng.normal()),
                "omega_t": nan_or(rng.normal()),
                "omega_bar": float(rng.normal()),
                "image_error_px": nan_or(rng.uniform(0, 9)),
                "derotated_error_rad": nan_or(rng.uniform(0, 0.1)),
                "parallax_rad": nan_or(rng.uniform(0, 0.2)),
                "n_inliers": int(rng.integers(0, 90)) if usable else 0,
                "guard": k % 10 > 7,
                "switched": k % 10 == 9,
                "usable": usable,
                "recovered": False,
                "relocalised": False,
            }
        )
    summary = RunSummary(
        status="lost",
        keys_reached=4,
        n_keys=6,
        lateral_mean_m=0.012345678901,
        lateral_rms_m=1 / 3,
        lateral_max_m=0.0456,
        key_passage_error_m=(0.0, 1e-9, -0.02, math.nan, math.nan, math.nan),
        max_domega_switch=2e-17,
        max_domega_elsewhere=0.25,
        max_abs_omega=0.7,
        duration_s=3.9,
        controller="rt+",
        mode="points",
        seed=seed,
    )
    s = np.linspace(0, 5, 101)
    taught = np.stack([np.sin(s) - 0.3, s], axis=1)
    keys = np.stack([np.zeros(6), np.arange(6.0), np.array([0.0, 0.5, 3.5, 7.0, -4.0, 1e-3])], axis=1)
    settings = {"controller.kind": "rt+", "seed": str(seed), "start": "none", "camera_height_m": "0.3"}
    return RunResult(StepTable.from_rows(rows), summary, taught, keys, settings)


def assert_runs_equal(a: RunResult, b: RunResult) -> None:
    assert a.steps.equals(b.steps)
    for name in ("stamp_ns", "key_index", "n_inliers", "guard"):
        assert getattr(a.steps, name).dtype == getattr(b.steps, name).dtype, name
    assert repr(a.summary) == repr(b.summary)  # repr: exact floats, and NaN equal to NaN
    assert np.array_equal(a.taught_xz, b.taught_xz) and np.array_equal(a.key_poses_true, b.key_poses_true)
    assert a.settings == b.settings


def test_round_trip_is_exact(tmp_path):
    run = make_run()
    write_run(tmp_path / "run.mcap", run)
    assert_runs_equal(read_run(tmp_path / "run.mcap"), run)


def test_round_trip_with_images_and_a_different_run(tmp_path):
    run = make_run(7, seed=3)
    images = [(int(t), encode_image(np.full((12, 16), 10 * i, np.uint8))) for i, t in enumerate(run.steps.stamp_ns)]
    write_run(tmp_path / "run.mcap", run, images)
    back = read_run(tmp_path / "run.mcap")
    assert_runs_equal(back, run)
    assert not back.steps.equals(make_run().steps)  # equality is not vacuous


def test_every_message_decodes_with_rosbags(tmp_path):
    run = make_run(12)
    camera = UnifiedCamera(8, 8, 1.0, 4.0, 4.0, 3.5, 3.5)
    write_run(tmp_path / "run.mcap", run, [(0, encode_image(np.zeros((8, 8), np.uint8)))], camera)
    counts: dict[str, int] = {}
    with AnyReader([tmp_path / "run.mcap"]) as reader:
        types = {c.topic: c.msgtype for c in reader.connections}
        for connection, _, raw in reader.messages():
            msg = reader.deserialize(raw, connection.msgtype)
            counts[connection.topic] = counts.get(connection.topic, 0) + 1
            if connection.topic == "/visnav/state":
                k = counts["/visnav/state"] - 1
                assert msg.key_index == run.steps.key_index[k] and msg.n_inliers == run.steps.n_inliers[k]
                assert msg.switched == run.steps.switched[k]
                # the pose in the same REP-103 map frame as /robot/pose
                x, z, phi = run.steps.pose_true[k]
                assert (msg.header.frame_id, msg.map_x_m, msg.map_y_m, msg.yaw_rad) == ("map", z, -x, phi)
            if connection.topic == "/camera/camera_info":  # with the recorded view, of the same camera
                assert (msg.width, msg.height, msg.header.stamp.nanosec, msg.k[0]) == (8, 8, 0, 4.0)
            if connection.topic == "/robot/pose":  # REP-103: x_ros = z, y_ros = -x
                k = counts["/robot/pose"] - 1
                assert msg.pose.position.x == run.steps.pose_true[k, 1]
                assert msg.pose.position.y == -run.steps.pose_true[k, 0]
            if connection.topic == "/robot/path":  # the replayed trajectory, each pose at its step
                assert [p.pose.position.x for p in msg.poses] == run.steps.pose_true[:, 1].tolist()
                assert [p.header.stamp.nanosec for p in msg.poses] == (run.steps.stamp_ns % 10**9).tolist()
            if connection.topic == "/tf_static":  # the camera on the robot, at the replay's height
                (tf,) = msg.transforms
                assert (tf.header.frame_id, tf.child_frame_id, tf.transform.translation.z) == (
                    "base_link",
                    "camera_optical",
                    0.3,
                )
    assert types["/visnav/state"] == "visnav/msg/State" and types["/taught_path"] == "nav_msgs/msg/Path"
    assert types["/visnav/key_poses"] == "geometry_msgs/msg/PoseArray" and types["/tf"] == "tf2_msgs/msg/TFMessage"
    assert counts == {
        "/robot/pose": 12,
        "/tf": 12,
        "/cmd_vel": 12,
        "/visnav/state": 12,
        "/taught_path": 1,
        "/robot/path": 1,
        "/tf_static": 1,
        "/visnav/key_poses": 1,
        "/visnav/keys": 1,
        "/camera/image/compressed": 1,
        "/camera/camera_info": 1,
    }


@pytest.mark.parametrize("height", ["none", "nan", "low"])
def test_a_run_without_a_camera_height_has_no_tf_static(tmp_path, height):
    run = make_run(5)
    write_run(tmp_path / "run.mcap", replace(run, settings={**run.settings, "camera_height_m": height}))
    with AnyReader([tmp_path / "run.mcap"]) as reader:
        assert "/tf_static" not in {c.topic for c in reader.connections}


def test_writing_is_deterministic(tmp_path):
    for name in ("a", "b"):
        write_run(tmp_path / f"{name}.mcap", make_run())
        write_summary_json(tmp_path / f"{name}.json", make_run().summary)
    assert (tmp_path / "a.mcap").read_bytes() == (tmp_path / "b.mcap").read_bytes()
    assert (tmp_path / "a.json").read_bytes() == (tmp_path / "b.json").read_bytes()


def test_summary_json(tmp_path):
    write_summary_json(tmp_path / "run.json", make_run().summary)
    text = (tmp_path / "run.json").read_text()
    data = json.loads(text)
    assert list(data) == sorted(data) and data["status"] == "lost" and data["seed"] == 0
    assert data["lateral_mean_m"] == 0.0123457 and data["lateral_rms_m"] == 0.333333
    assert data["key_passage_error_m"][:4] == [0.0, 1e-9, -0.02, None] and "NaN" not in text


def test_a_summary_written_before_a_field_existed_reads_with_its_default():
    """Runs written by an older visnav lack the newer summary fields (end_reason, warning)."""
    summary = replace(make_run().summary, end_reason="tracking lost at key 3", warning="")
    values = summary_strings(summary)
    assert summary_strings(parse_summary(values, "run.mcap")) == values  # NaN != NaN: compare as written
    del values["end_reason"], values["warning"]
    assert summary_strings(parse_summary(values, "run.mcap")) == summary_strings(replace(summary, end_reason=""))
    del values["status"]  # a field without a default is still required
    with pytest.raises(McapError, match="unreadable run summary"):
        parse_summary(values, "run.mcap")


def test_reading_something_else_is_one_error(tmp_path):
    other = tmp_path / "other.mcap"
    with Ros2McapWriter(other) as out:
        out.write("/cmd_vel", TWIST, twist(0.1, 0.0), 0)
    with pytest.raises(McapError, match="not a visnav run"):
        read_run(other)
    with Ros2McapWriter(other) as out:  # a run of the format before /visnav/state moved to the map frame
        out.metadata("visnav", {"kind": "run", "format": "1"})
    with pytest.raises(McapError, match="is a run of format '1'; this visnav reads 3 \\(replay it again\\)"):
        read_run(other)
    with pytest.raises(McapError):
        read_run(tmp_path / "missing.mcap")


@pytest.mark.parametrize("kept", [0.05, 0.5, 0.99])
def test_a_truncated_run_is_refused_as_damaged(tmp_path, kept):
    """Wherever the cut, the error says the run is damaged (not that a topic is missing)."""
    write_run(tmp_path / "run.mcap", make_run(200))
    data = (tmp_path / "run.mcap").read_bytes()
    (tmp_path / "cut.mcap").write_bytes(data[: int(len(data) * kept)])
    with pytest.raises(McapError, match=r"cut\.mcap is a damaged run \(.*is truncated or damaged near byte \d+"):
        read_run(tmp_path / "cut.mcap")


def test_unwritable_outputs_are_one_error(tmp_path):
    with pytest.raises(OutputError):
        write_run(tmp_path / "no" / "run.mcap", make_run())
    with pytest.raises(OutputError):
        write_summary_json(tmp_path / "no" / "run.json", make_run().summary)
    assert list(tmp_path.iterdir()) == []
