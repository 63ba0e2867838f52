"""An undeclared mounting seen in the consecutive keys' geometry (issue 30 item 6)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from visnav_cli.camera.mounting import Mounting, mount
from visnav_cli.io.camera_files import read_camera
from visnav_cli.memory.mount_check import estimate_mount, undeclared_mount
from visnav_cli.memory.visual_memory import VisualMemory
from visnav_cli.sim.paths import PathSpec, Segment, build_path
from visnav_cli.sim.points import points_memory
from visnav_cli.sim.world import WorldSpec
from visnav_cli.sim.worldgen import with_landmarks_around_path
from visnav_cli.vision.perception import Frontend

pytestmark = pytest.mark.numeric  # the eight-point estimator's SVDs (LAPACK)

PATH = build_path(
    PathSpec(
        start=(0.0, 0.0, 0.0),
        segments=(
            Segment(kind="straight", length_m=4.0),
            Segment(kind="arc", radius_m=2.0, angle_deg=60.0),
            Segment(kind="straight", length_m=3.0),
        ),
    )
)
WORLD = with_landmarks_around_path(WorldSpec(name="pts", seed=3, ceiling_height_m=3.0), PATH)
LENS = read_camera("fisheye-748x480")


def _taught_through(mounting: Mounting, declared: bool) -> VisualMemory:
    """A points memory seen through the mounted camera; ``declared`` False lifts its key points
    through the bare lens, as a memory built without --mount would."""
    memory = points_memory(WORLD, PATH, mount(LENS, mounting), 0.5, 0.3, np.random.default_rng(1))
    if declared:
        return memory
    frontend = Frontend(LENS, memory.frontend)
    keys = tuple(replace(k, view=frontend.view_from_points(k.view.uv_px, k.view.ids)) for k in memory.keys)
    return VisualMemory(LENS, memory.mode, keys, memory.frontend)


@pytest.mark.parametrize(("pitch", "yaw"), [(8.0, 3.0), (-8.0, -3.0), (20.0, 15.0), (-20.0, -15.0)])
def test_the_tilt_is_measured_with_its_sign(pitch: float, yaw: float) -> None:
    found = undeclared_mount(_taught_through(Mounting.from_rpy_deg(0.0, pitch, yaw), False), np.random.default_rng(0))
    assert found is not None and found.n_pairs >= 10
    # 0.3 px of noise on 0.5 m baselines, the medians of 13 eight-point fits: measured at most
    # 0.11 deg off on these four mountings, so 0.25 deg (the tolerance of the fit). Inverting
    # the forward axis approximately (pitch asin(-e_y), yaw atan2(e_x, e_z)) is 0.74 deg off in
    # pitch and 0.89 deg in yaw at (20, 15): this bound catches it.
    assert found.pitch_deg == pytest.approx(pitch, abs=0.25)
    assert found.yaw_deg == pytest.approx(yaw, abs=0.25)
    roll, pitch_1, yaw_1 = (float(v) for v in found.mount_text.split(","))  # the --mount it suggests
    assert (roll, pitch_1, yaw_1) == tuple(round(v, 1) + 0.0 for v in (found.roll_deg, found.pitch_deg, found.yaw_deg))
    assert found.n_turning >= 3 and abs(found.roll_deg) < 0.25  # no roll, seen on the bend


@pytest.mark.parametrize(
    ("roll", "pitch", "yaw"), [(5.0, 0.0, 0.0), (-5.0, 0.0, 0.0), (4.0, 8.0, 3.0), (-10.0, -20.0, 15.0)]
)
def test_a_roll_is_measured_on_the_bend_with_its_sign(roll: float, pitch: float, yaw: float) -> None:
    """The bend's rotation axis is the robot's vertical: its tilt about the optical axis is the
    roll (from 4 pairs that turn, measured 0.08 deg off at most, 0.23 at (-10, -20, 15): 0.25
    deg, the fit's tolerance); the straights' pitch and yaw, turned back by it, carry the roll's
    error too (0.28 deg in yaw at (-10, -20, 15)): 0.5 deg."""
    found = undeclared_mount(_taught_through(Mounting.from_rpy_deg(roll, pitch, yaw), False), np.random.default_rng(0))
    assert found is not None and found.n_turning >= 3
    assert found.roll_deg == pytest.approx(roll, abs=0.25)
    assert found.pitch_deg == pytest.approx(pitch, abs=0.5) and found.yaw_deg == pytest.approx(yaw, abs=0.5)


def test_a_level_or_declared_camera_gives_no_warning() -> None:
    assert (
        undeclared_mount(_taught_through(Mounting.from_rpy_deg(0.0, 0.0, 0.0), False), np.random.default_rng(0)) is None
    )
    declared = _taught_through(Mounting.from_rpy_deg(0.0, 8.0, 3.0), True)
    found = estimate_mount(declared, np.random.default_rng(0))
    assert found is not None and abs(found.pitch_deg) < 0.5 and abs(found.yaw_deg) < 0.5
    assert undeclared_mount(declared, np.random.default_rng(0)) is None
