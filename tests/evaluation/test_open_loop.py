"""The open-loop evaluation's core: its pose metrics on synthetic steps, an evaluation of a
small images memory on its own teach run and beside it, and what it refuses."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from visnav_cli.camera.unified import UnifiedCamera
from visnav_cli.control.supervisor import ControllerConfig
from visnav_cli.errors import CameraError, ConfigError, McapError
from visnav_cli.evaluation import open_loop
from visnav_cli.evaluation.open_loop import evaluate_frames, pose_metrics, track_along
from visnav_cli.evaluation.run import StepTable
from visnav_cli.io.camera_files import read_camera
from visnav_cli.io.config import load, resolve_preset
from visnav_cli.memory.build import KEY_SHARE_RATIO, build_memory
from visnav_cli.memory.visual_memory import Frame
from visnav_cli.sim.paths import PathSpec, Segment, build_path
from visnav_cli.sim.points import points_memory
from visnav_cli.sim.teach import TeachConfig, simulate_teach
from visnav_cli.sim.world import WorldSpec
from visnav_cli.sim.worldgen import landmarks_around_path
from visnav_cli.vision.perception import FrontendConfig

pytestmark = pytest.mark.numeric  # an images memory evaluated: features, RANSAC, control

CAMERA = UnifiedCamera(192, 128, 1.5, 110.0, 110.0, 95.5, 63.5)
PATH = build_path(
    PathSpec(start=(0.0, -1.0, 0.0), segments=(Segment("straight", length_m=1.6), Segment("arc", 1.5, 1.5, 25.0)))
)


def steps_at(xz: np.ndarray, omega: np.ndarray, key_index: np.ndarray, v: float = 0.3) -> StepTable:
    """A StepTable of positions (T, 2) heading along +z, with these commands and target keys."""
    n = len(xz)
    rows = [
        {
            "stamp_ns": k * 250_000_000,
            "pose_true": (xz[k, 0], xz[k, 1], 0.0),
            "v": v,
            "omega": omega[k],
            "key_index": key_index[k],
            **dict.fromkeys(("e_c", "e_d", "tracking_error", "omega_t", "omega_bar"), 0.0),
            **dict.fromkeys(("image_error_px", "derotated_error_rad", "parallax_rad"), 0.0),
            "n_inliers": 50,
            "guard": False,
            "switched": False,
            "usable": True,
            "recovered": False,
            "relocalised": False,
        }
        for k in range(n)
    ]
    return StepTable.from_rows(rows)


def test_pose_metrics_on_a_straight_beside_the_path():
    straight = build_path(PathSpec(start=(0.0, 0.0, 0.0), segments=(Segment("straight", length_m=4.0),)))
    keys = np.array([[0.0, z, 0.0] for z in range(5)])
    z = np.arange(0.02, 4.0, 0.1)  # no ties halfway between keys
    xz = np.stack([np.full(z.size, -0.3), z], axis=1)  # 0.3 m to the left (-x at phi = 0)
    xz[5] = np.nan  # a frame without a pose
    omega = np.where(z < 2.0, -0.2, 0.2)  # toward the path (right) first, then away
    metrics = pose_metrics(steps_at(xz, omega, np.minimum(np.floor(z) + 1, 4).astype(int)), straight, keys)
    known = np.isfinite(metrics.lateral_m)
    assert np.count_nonzero(~known) == 1 and metrics.nearest_key[5] == -1 and not metrics.counted[5]
    np.testing.assert_allclose(metrics.lateral_m[known], 0.3, atol=1e-9)
    np.testing.assert_allclose(metrics.s_m[known], z[known], atol=1e-3)
    np.testing.assert_array_equal(metrics.nearest_key[known], np.round(z[known] + 1e-9).astype(int))
    np.testing.assert_array_equal(metrics.counted, known & (z > 1.0 + 1e-9))
    np.testing.assert_array_equal(metrics.toward, metrics.counted & (z < 2.0))
    np.testing.assert_array_equal(metrics.toward_bend, metrics.toward)  # no bend: the same test


def test_on_a_bend_the_sign_test_and_the_test_against_the_bend_differ():
    arc = build_path(PathSpec(start=(0.0, 0.0, 0.0), segments=(Segment("arc", radius_m=2.0, angle_deg=90.0),)))
    s = np.linspace(0.1, 3.0, 12)
    inside = arc.poses_at(s)  # 0.25 m to the left, inside the left bend
    xz = inside[:, :2] - 0.25 * np.stack([np.cos(inside[:, 2]), np.sin(inside[:, 2])], axis=1)
    keys = arc.poses_at(np.arange(0.0, 3.2, 0.5))
    # turning left at 0.1 rad/s while the path's parallel there bends at 0.3 / (2 - 0.25) = 0.17 rad/s: toward
    metrics = pose_metrics(steps_at(xz, np.full(s.size, 0.1), np.ones(s.size, dtype=int)), arc, keys)
    np.testing.assert_allclose(metrics.lateral_m, 0.25, atol=1e-3)
    np.testing.assert_allclose(metrics.s_m, s, atol=1e-3)
    np.testing.assert_array_equal(metrics.counted, s > 1.1)  # more than 1 m from the first frame
    assert np.array_equal(metrics.toward_bend, metrics.counted) and not np.any(metrics.toward)  # omega > 0, left of it
    metrics = pose_metrics(steps_at(xz, np.full(s.size, 0.3), np.ones(s.size, dtype=int)), arc, keys)
    assert not np.any(metrics.toward_bend)  # bending more than the parallel: away


def test_tracking_along_a_loop_starts_at_its_beginning():
    loop = build_path(PathSpec(start=(0.0, 0.0, 0.0), segments=(Segment("arc", radius_m=1.0, angle_deg=360.0),)))
    s, lateral = track_along(loop, loop.poses_at(np.linspace(0.0, 6.0, 60))[:, :2])
    np.testing.assert_allclose(s, np.linspace(0.0, 6.0, 60), atol=2e-3)
    np.testing.assert_allclose(lateral, 0.0, atol=1e-6)


@pytest.fixture(scope="module")
def room():
    return load(WorldSpec, resolve_preset("room", "worlds"))


def teach_run(room, offset=(0.0, 0.0), seed=0):
    """Frames (every image) and the truth table of a run along PATH at 5 fps."""
    steps = list(simulate_teach(room, PATH, CAMERA, TeachConfig(fps=5.0, offset=offset), np.random.default_rng(seed)))
    frames = [Frame(s.stamp_ns, s.gray) for s in steps if s.gray is not None]
    truth = (np.array([s.stamp_ns for s in steps], dtype=np.int64), np.array([s.pose_true for s in steps]))
    return frames, truth


@pytest.fixture(scope="module")
def taught(room):
    frames, truth = teach_run(room)
    memory = build_memory(
        frames, CAMERA, FrontendConfig(), 80, np.random.default_rng(0), truth=truth, share_ratio=KEY_SHARE_RATIO
    )
    return memory, frames, truth


def test_its_own_teach_run_is_on_the_path_and_on_the_keys(taught):
    memory, frames, truth = taught
    result = evaluate_frames(memory, frames, ControllerConfig(), np.random.default_rng(1), truth, path=PATH)
    s, steps, metrics = result.summary, result.run.steps, result.metrics
    assert metrics is not None and s.pose_source == "" and s.n_posed == s.n_evaluated == len(steps)
    assert s.period_s == 0.2 and result.run.settings["controller.control_period_s"] == "0.2"
    assert s.first_key == 1 and s.status in ("completed", "ended") and s.keys_reached >= len(memory) - 1
    assert s.lateral_max_m < 0.02 and s.key_within_one_share >= 0.95
    np.testing.assert_array_equal(steps.stamp_ns, [f.stamp_ns for f in frames[: len(steps)]])
    np.testing.assert_array_equal(steps.pose_true, truth[1][np.searchsorted(truth[0], steps.stamp_ns)])
    again = evaluate_frames(memory, frames, ControllerConfig(), np.random.default_rng(1), truth, path=PATH)
    assert again.run.steps.equals(steps)  # the same draws, the same evaluation


def test_beside_the_path_the_offset_is_measured_and_nothing_moves(room, taught):
    memory = taught[0]
    frames, truth = teach_run(room, offset=(-0.15, 0.0), seed=1)
    result = evaluate_frames(memory, frames, ControllerConfig(kind="rt"), np.random.default_rng(0), truth)
    metrics = result.metrics
    assert metrics is not None and result.run.settings["path"] == "key poses"  # no path given: the keys' polyline
    np.testing.assert_allclose(metrics.lateral_m, -0.15, atol=0.03)
    steps = result.run.steps  # each frame with the log's pose at its stamp (the truth has a row there)
    np.testing.assert_array_equal(steps.pose_true, truth[1][np.searchsorted(truth[0], steps.stamp_ns)])
    without = evaluate_frames(memory, frames, ControllerConfig(kind="rt"), np.random.default_rng(0))
    assert without.metrics is None and math.isnan(without.summary.toward_share)
    assert without.run.steps.equals(
        replace(result.run.steps, pose_true=without.run.steps.pose_true)
    )  # poses never fed back
    assert np.all(np.isnan(without.run.steps.pose_true))


def test_what_an_open_loop_refuses(taught):
    memory, frames, _ = taught
    rng = np.random.default_rng(0)
    with pytest.raises(ConfigError, match="distance 'oracle'"):
        evaluate_frames(memory, frames, ControllerConfig(distance="oracle"), rng)
    with pytest.raises(McapError, match="at least 2 images, the log has 1"):
        evaluate_frames(memory, frames[:1], ControllerConfig(), rng)
    with pytest.raises(McapError, match=r"stamps do not increase \(image 2\)"):
        evaluate_frames(memory, [frames[0], frames[1], frames[1], *frames[3:]], ControllerConfig(), rng)
    late = [*frames[:12], replace(frames[12], stamp_ns=frames[11].stamp_ns), *frames[13:]]
    with pytest.raises(McapError, match=r"stamps do not increase \(image 12\)"):
        evaluate_frames(memory, late, ControllerConfig(), rng)
    small = [Frame(f.stamp_ns, f.gray[:60, :80]) for f in frames]
    with pytest.raises(CameraError, match="image 0 is 80x60, the memory.s camera 192x128"):
        evaluate_frames(memory, small, ControllerConfig(), rng)


def test_a_points_memory_has_no_images_to_compare():
    world = WorldSpec("p", 0, 2.6, landmarks=tuple(map(tuple, landmarks_around_path(PATH, np.random.default_rng(0)))))
    memory = points_memory(world, PATH, read_camera("paper-sim"), 0.5, 0.0, np.random.default_rng(0))
    with pytest.raises(ConfigError, match="points-mode memory has no key images"):
        evaluate_frames(memory, [], ControllerConfig(), np.random.default_rng(0))


def test_frames_without_a_measurement_coast_on_the_logs_odometry(taught):
    """Four blank frames (no features): the controller coasts through them. On the log's wheel
    odometry it carries the geometry by what the robot did; without one, by its own commands,
    which in an open loop did not move the robot: the commands differ from the first frame that
    coasts on, and not before."""
    memory, frames, truth = taught
    blank = [Frame(f.stamp_ns, np.full_like(f.gray, 128)) if 8 <= k < 12 else f for k, f in enumerate(frames)]
    turned = (truth[0], truth[1] + np.outer(np.arange(len(truth[0])), [0.0, 0.0, 0.01]))  # an odometry that turns
    config = ControllerConfig()
    on_odometry = evaluate_frames(memory, blank, config, np.random.default_rng(1), odometry=truth).run.steps
    on_turning = evaluate_frames(memory, blank, config, np.random.default_rng(1), odometry=turned).run.steps
    on_commands = evaluate_frames(memory, blank, config, np.random.default_rng(1)).run.steps
    assert not np.any(on_odometry.usable[8:12])
    blind = int(np.argmin(on_commands.usable))  # the first frame that coasts (the gap, or one before it)
    assert 0 < blind <= 8
    # until then the frames are the same and so are the commands; coasting, they differ
    np.testing.assert_array_equal(on_odometry.omega[:blind], on_commands.omega[:blind])
    np.testing.assert_array_equal(on_odometry.omega[:blind], on_turning.omega[:blind])
    assert not np.array_equal(on_odometry.omega[blind:12], on_commands.omega[blind:12])
    assert not np.array_equal(on_odometry.omega[blind:12], on_turning.omega[blind:12])
    # the odometry's step: the way along the start's heading and the turn
    step = open_loop.odometry_step(truth, int(truth[0][3]), int(truth[0][4]))
    (x0, z0, _), (x1, z1, _) = truth[1][3], truth[1][4]
    assert step is not None and step.ds_m == pytest.approx(math.hypot(x1 - x0, z1 - z0), rel=1e-3)
    assert open_loop.odometry_step(truth, int(truth[0][0]) - 1, int(truth[0][1])) is None  # before its stamps
