"""The memory MCAP: round trip, determinism, independent readers, damage; the profile table."""

from __future__ import annotations

import csv
from dataclasses import replace
from pathlib import Path

import cv2
import numpy as np
import pytest
import yaml
from rosbags.highlevel import AnyReader

from visnav_cli.camera.unified import UnifiedCamera
from visnav_cli.control.profile import ProfileConfig
from visnav_cli.errors import MemoryBuildError, OutputError
from visnav_cli.io.camera_files import read_camera
from visnav_cli.io.config import load, resolve_preset
from visnav_cli.io.mcap_write import Ros2McapWriter, twist
from visnav_cli.io.memory_file import (
    KEY_FEATURES,
    KEY_PROFILE,
    read_memory,
    write_memory,
    write_profile_table,
)
from visnav_cli.io.ros_msgs import TWIST
from visnav_cli.memory.profiling import profile_memory
from visnav_cli.memory.visual_memory import KeyImage, VisualMemory
from visnav_cli.sim.paths import PathSpec, Segment, build_path
from visnav_cli.sim.points import points_memory
from visnav_cli.sim.render import Renderer
from visnav_cli.sim.world import WorldSpec
from visnav_cli.vision.features import FeatureConfig
from visnav_cli.vision.perception import Frontend, FrontendConfig

SMALL = UnifiedCamera(160, 120, 1.2, 90.0, 90.0, 79.5, 59.5, k1=-0.05, p2=0.001)


@pytest.fixture(scope="module")
def images_memory() -> VisualMemory:
    """Three rendered keys in the room world, ORB features, with odometry, truth and a profile.

    The headings pass pi, where ROS quaternions wrap them."""
    renderer = Renderer(load(WorldSpec, resolve_preset("room", "worlds")), SMALL)
    config = FrontendConfig(features=FeatureConfig(kind="orb"), estimator="eight-point", n_hypotheses=50)
    frontend = Frontend(SMALL, config)
    rng = np.random.default_rng(0)
    keys = []
    for i, pose in enumerate([(0.0, 0.3, 3.0), (0.05, 0.0, 3.1), (0.15, -0.3, 3.3)]):
        gray = renderer.render(pose, 1.0, 1.0, rng)
        odom = (pose[0] + 0.01, pose[1] - 0.02, pose[2] + 0.003)
        keys.append(
            KeyImage(
                i, 1_700_000_000_000_000_000 + i * 333_333_333, frontend.view_from_image(gray), gray, odom, pose, 40 + i
            )
        )
    memory = VisualMemory(
        SMALL,
        "images",
        tuple(keys),
        config,
        {"source": "test.mcap", "min_shared": "40"},
        attachments={"world.yaml": b"name: room\n", "notes.bin": b"\x00\x01"},
    )
    return profile_memory(memory, ProfileConfig(d_min=0.3), frontend, np.random.default_rng(1))


@pytest.fixture(scope="module")
def points_memory_() -> VisualMemory:
    rng = np.random.default_rng(2)
    points = np.column_stack([rng.uniform(-4, 4, 300), -rng.uniform(0.1, 2.5, 300), rng.uniform(1, 8, 300)])
    world = WorldSpec(name="pts", seed=0, ceiling_height_m=3.0, landmarks=tuple(map(tuple, points)))
    path = build_path(PathSpec(start=(0.0, 0.0, 200.0), segments=(Segment("arc", radius_m=3.0, angle_deg=-40.0),)))
    return points_memory(world, path, read_camera("paper-sim"), 0.6, 0.5, np.random.default_rng(3))


def wrapped(a: float) -> float:
    return float(np.angle(np.exp(1j * a)))


def assert_same_memory(a: VisualMemory, b: VisualMemory) -> None:
    """Equal in every field; poses through ROS quaternions keep their heading modulo 2 pi."""
    assert (a.camera, a.mode, a.frontend, a.profile_config) == (b.camera, b.mode, b.frontend, b.profile_config)
    assert dict(a.build) == dict(b.build) and dict(a.attachments) == dict(b.attachments)
    if a.profile is None:
        assert b.profile is None
    else:
        for name in ("e_m", "v", "omega_bar", "tau", "k_c"):
            np.testing.assert_array_equal(getattr(a.profile, name), getattr(b.profile, name))
    assert len(a) == len(b)
    for x, y in zip(a.keys, b.keys):
        assert (x.index, x.stamp_ns, x.shared) == (y.index, y.stamp_ns, y.shared)
        for p, q in ((x.odom_pose, y.odom_pose), (x.true_pose, y.true_pose)):
            assert (p is None) == (q is None)
            if p is not None:
                assert q[:2] == p[:2] and wrapped(q[2] - p[2]) == pytest.approx(0.0, abs=1e-12)
                assert -np.pi < q[2] <= np.pi
        np.testing.assert_array_equal(x.view.uv_px, y.view.uv_px)
        np.testing.assert_array_equal(x.view.bearings, y.view.bearings)
        if x.gray is None:
            assert y.gray is None and y.view.features is None
            np.testing.assert_array_equal(x.view.ids, y.view.ids)
        else:
            np.testing.assert_array_equal(x.gray, y.gray)
            np.testing.assert_array_equal(x.view.features.descriptors, y.view.features.descriptors)
            np.testing.assert_array_equal(x.view.features.scores, y.view.features.scores)


@pytest.mark.parametrize("which", ["images_memory", "points_memory_"])
def test_round_trip_is_identical_and_deterministic(tmp_path, request, which):
    memory = request.getfixturevalue(which)
    first, second = tmp_path / "a.mcap", tmp_path / "b.mcap"
    write_memory(memory, first)
    write_memory(memory, second)
    assert first.read_bytes() == second.read_bytes()
    assert_same_memory(memory, read_memory(first))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.mcap", "b.mcap"]


def test_independent_reader_deserialises_every_message(tmp_path, images_memory):
    path = tmp_path / "memory.mcap"
    write_memory(images_memory, path)
    counts: dict[str, int] = {}
    with AnyReader([path]) as reader:
        types = {c.topic: c.msgtype for c in reader.connections}
        for connection, timestamp, raw in reader.messages():
            msg = reader.deserialize(raw, connection.msgtype)
            counts[connection.topic] = counts.get(connection.topic, 0) + 1
            if connection.msgtype == KEY_FEATURES:
                key = images_memory.keys[msg.key_index]
                assert msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec == timestamp == key.stamp_ns
                np.testing.assert_array_equal(np.column_stack([msg.u, msg.v]), key.view.uv_px)
                assert len(msg.ids) == 0 and msg.shared == key.shared
            if connection.msgtype == KEY_PROFILE:
                assert msg.v == images_memory.profile.v[msg.key_index]
    assert types == {
        "/camera/camera_info": "sensor_msgs/msg/CameraInfo",
        "/visnav/key_image/compressed": "sensor_msgs/msg/CompressedImage",
        "/visnav/key_features": KEY_FEATURES,
        "/visnav/key_pose": "geometry_msgs/msg/PoseStamped",
        "/ground_truth/key_pose": "geometry_msgs/msg/PoseStamped",
        "/visnav/key_profile": KEY_PROFILE,
        "/visnav/key_poses": "geometry_msgs/msg/PoseArray",
        "/ground_truth/key_poses": "geometry_msgs/msg/PoseArray",
    }
    assert counts == {t: 1 if t.endswith(("camera_info", "key_poses")) else 3 for t in types}


def test_a_failed_write_keeps_the_existing_memory(tmp_path, images_memory):
    path = tmp_path / "memory.mcap"
    write_memory(images_memory, path)
    before = path.read_bytes()
    keys = list(images_memory.keys)
    keys[1] = replace(keys[1], gray=np.zeros((0, 0), np.uint8))  # no png of an empty image
    broken = VisualMemory(SMALL, "images", tuple(keys), images_memory.frontend)
    with pytest.raises(cv2.error):
        write_memory(broken, path)
    assert path.read_bytes() == before and [p.name for p in tmp_path.iterdir()] == ["memory.mcap"]


def test_what_is_not_a_whole_memory_is_refused(tmp_path, images_memory):
    other = tmp_path / "other.mcap"
    with Ros2McapWriter(other) as out:
        out.write("/cmd_vel", TWIST, twist(0.1, 0.0), 0)
    with pytest.raises(MemoryBuildError, match="is not a visnav memory"):
        read_memory(other)
    path = tmp_path / "memory.mcap"
    write_memory(images_memory, path)
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(path.read_bytes()[: path.stat().st_size * 2 // 3])
    with pytest.raises(MemoryBuildError, match="(damaged|incomplete) memory"):
        read_memory(cut)


def test_profile_table_csv_and_yaml(tmp_path, images_memory):
    p = images_memory.profile
    write_profile_table(images_memory, tmp_path / "profile.csv")
    with open(tmp_path / "profile.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert list(rows[0]) == ["key", "stamp_ns", "e_m", "v", "omega_bar", "tau", "k_c", "parallax_m"]
    assert [int(r["stamp_ns"]) for r in rows] == [k.stamp_ns for k in images_memory.keys]
    np.testing.assert_array_equal([float(r["omega_bar"]) for r in rows], p.omega_bar)  # exact: repr floats
    write_profile_table(images_memory, tmp_path / "profile.yaml")
    data = yaml.safe_load((tmp_path / "profile.yaml").read_text())
    assert data["profile_config"]["d_min"] == 0.3
    assert [row["k_c"] for row in data["keys"]] == p.k_c.tolist()
    with pytest.raises(OutputError, match="must be .csv, .yaml or .yml"):
        write_profile_table(images_memory, tmp_path / "profile.txt")
    unprofiled = VisualMemory(SMALL, "images", images_memory.keys, images_memory.frontend)
    with pytest.raises(MemoryBuildError, match="no profile yet"):
        write_profile_table(unprofiled, tmp_path / "p.csv")
    assert not (tmp_path / "profile.txt").exists() and not (tmp_path / "p.csv").exists()


def test_memories_of_other_formats_settings_or_features_are_refused(tmp_path, images_memory):
    def memory_metadata(path: Path, **records: dict[str, str]) -> Path:
        with Ros2McapWriter(path) as out:
            for name, values in records.items():
                out.metadata(name, values)
        return path

    newer = memory_metadata(tmp_path / "newer.mcap", visnav={"kind": "memory", "format": "2"})
    with pytest.raises(MemoryBuildError, match="is a memory of format '2'; this visnav reads 1"):
        read_memory(newer)
    bare = memory_metadata(tmp_path / "bare.mcap", visnav={"kind": "memory", "format": "1"})
    with pytest.raises(MemoryBuildError, match="unreadable memory settings"):
        read_memory(bare)
    empty = memory_metadata(
        tmp_path / "empty.mcap",
        visnav={"kind": "memory", "format": "1", "mode": "images"},
        visnav_frontend={"config": "{estimator: planar}"},
    )
    with pytest.raises(MemoryBuildError, match="incomplete memory \\(no camera or no key features\\)"):
        read_memory(empty)
    keys = list(images_memory.keys)
    keys[1] = replace(keys[1], view=keys[0].view)  # the features of another image
    swapped = tmp_path / "swapped.mcap"
    write_memory(VisualMemory(SMALL, "images", tuple(keys), images_memory.frontend), swapped)
    with pytest.raises(MemoryBuildError, match="key 1's image no longer gives its stored features"):
        read_memory(swapped)
