"""The teach run: control steps at a fixed period, frames at the camera rate, seeded."""

from __future__ import annotations

import numpy as np
import pytest

from visnav_cli.camera.unified import UnifiedCamera
from visnav_cli.errors import ConfigError
from visnav_cli.frames import offset_pose
from visnav_cli.io.config import load, resolve_preset
from visnav_cli.sim.paths import PathSpec, Segment, build_path
from visnav_cli.sim.teach import CONTROL_PERIOD_NS, SIM_EPOCH_NS, TeachConfig, simulate_teach
from visnav_cli.sim.world import WorldSpec

CAMERA = UnifiedCamera(120, 90, 1.2, 70.0, 70.0, 59.5, 44.5)


@pytest.fixture(scope="module")
def room():
    return load(WorldSpec, resolve_preset("room", "worlds"))


def short_path():
    return build_path(PathSpec(start=(0.0, -1.0, 0.0), segments=(Segment("straight", length_m=0.6),)))


def run(room, seed=0, **kwargs):
    return list(simulate_teach(room, short_path(), CAMERA, TeachConfig(**kwargs), np.random.default_rng(seed)))


def test_frames_at_the_camera_rate_and_steps_at_the_control_period(room):
    steps = run(room, fps=5.0)
    stamps = np.array([s.stamp_ns for s in steps])
    assert np.all(np.diff(stamps) == CONTROL_PERIOD_NS)
    frame_stamps = np.array([s.stamp_ns for s in steps if s.gray is not None])
    assert frame_stamps[0] == SIM_EPOCH_NS and np.all(np.diff(frame_stamps) == 200_000_000)
    assert all(s.gray.shape == (90, 120) and s.gray.dtype == np.uint8 for s in steps if s.gray is not None)
    end = steps[-1]
    assert end.s_m == pytest.approx(0.6, abs=0.03) and end.applied == (0.0, 0.0)


def test_same_seed_same_bytes_and_image_noise_does_not_move_the_robot(room):
    a, b = run(room, seed=3), run(room, seed=3)
    assert all(np.array_equal(x.gray, y.gray) for x, y in zip(a, b) if x.gray is not None)
    clean = run(room, seed=3, image_noise_std=0.0)
    assert [s.pose_true for s in clean] == [s.pose_true for s in a]
    frames = [(x.gray, y.gray) for x, y in zip(a, clean) if x.gray is not None]
    assert any(not np.array_equal(x, y) for x, y in frames)
    other = run(room, seed=4)
    assert [s.pose_true for s in other] != [s.pose_true for s in a]


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"fps": 0.0}, "fps must be in"),
        ({"fps": 100.0}, "fps must be in"),
        ({"speed_mps": -0.1}, "speed must be > 0"),
        ({"image_noise_std": -1.0}, "noise must be >= 0"),
        ({"gain": 0.0}, "gain > 0"),
        ({"offset": (0.1, float("nan"))}, "offset must be two finite numbers"),
        ({"offset": (0.1,)}, "offset must be two finite numbers"),
    ],
)
def test_bad_teach_settings(kwargs, message):
    with pytest.raises(ConfigError, match=message):
        TeachConfig(**kwargs)


def test_an_offset_moves_every_pose_rigidly_and_the_images_with_it(room):
    on, off = run(room, seed=5), run(room, seed=5, offset=(0.25, -10.0))
    assert len(on) == len(off)
    for a, b in zip(on, off):
        assert b.pose_true == offset_pose(a.pose_true, 0.25, -10.0)
        assert b.odom_pose == offset_pose(a.odom_pose, 0.25, -10.0)
        assert (a.s_m, a.cmd, a.applied, a.stamp_ns) == (b.s_m, b.cmd, b.applied, b.stamp_ns)  # the driver's
    images = [(a.gray, b.gray) for a, b in zip(on, off) if a.gray is not None]
    assert all(not np.array_equal(a, b) for a, b in images)  # seen from beside the path
