"""The camera mounting: its sign conventions, the virtual level camera, level = no change."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from visnav_cli.camera.mounting import (
    LEVEL,
    R_LEVEL,
    MountedCamera,
    Mounting,
    looks_vertically,
    mount,
    mounting_of,
    unmounted,
)
from visnav_cli.camera.unified import UnifiedCamera
from visnav_cli.errors import CameraError

LENS = UnifiedCamera(748, 480, 1.5, 525.0, 525.0, 373.5, 239.5)
angles = st.floats(-170.0, 170.0)


def _pixel_of_base_point(mounting: Mounting, p_base: tuple[float, float, float]) -> np.ndarray:
    """Where the mounted camera images a point given in the robot's base frame (REP-103)."""
    p_level = R_LEVEL.T @ np.array(p_base, dtype=float)  # the virtual level camera's frame
    uv_px, valid = MountedCamera(LENS, mounting).project(p_level[None])
    assert valid.all()
    return uv_px[0]


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_positive_pitch_looks_down(sign: float) -> None:
    # a camera pitched down sees a point straight ahead at its own height above the image centre
    u, v = _pixel_of_base_point(Mounting.from_rpy_deg(0.0, sign * 10.0, 0.0), (5.0, 0.0, 0.0))
    assert (v < LENS.cy - 20) == (sign > 0)
    assert u == pytest.approx(LENS.cx, abs=1e-6)


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_positive_yaw_looks_left(sign: float) -> None:
    # a camera yawed left sees the point straight ahead right of the image centre
    u, v = _pixel_of_base_point(Mounting.from_rpy_deg(0.0, 0.0, sign * 10.0), (5.0, 0.0, 0.0))
    assert (u > LENS.cx + 20) == (sign > 0)
    assert v == pytest.approx(LENS.cy, abs=1e-6)


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_positive_roll_lowers_the_right_side(sign: float) -> None:
    # rolled by a positive angle about x forward (REP-103, y left up): the camera's right side
    # drops, so a level point ahead and to the right appears above the image's middle row
    u, v = _pixel_of_base_point(Mounting.from_rpy_deg(sign * 10.0, 0.0, 0.0), (5.0, -2.0, 0.0))
    assert u > LENS.cx
    assert (v < LENS.cy - 8) == (sign > 0)


def test_level_is_r_level_and_changes_nothing() -> None:
    assert np.array_equal(Mounting.from_rpy_deg(0.0, 0.0, 0.0).rotation, R_LEVEL)
    assert LEVEL.is_level and LEVEL.describe() == "0,0,0"
    assert mount(LENS, LEVEL) is LENS
    assert mount(LENS, Mounting.from_matrix(R_LEVEL, (0.1, 0.0, 1.0))) is LENS  # a translation alone: the lens
    assert mount(LENS, None) is LENS
    assert unmounted(LENS) == (LENS, None) and mounting_of(LENS) == LEVEL


@given(angles, st.floats(-80.0, 80.0), angles)
def test_rpy_round_trip(roll: float, pitch: float, yaw: float) -> None:
    m = Mounting.from_rpy_deg(roll, pitch, yaw)
    assert np.allclose(m.rpy_deg(), (roll, pitch, yaw), atol=1e-6)
    assert np.allclose(m.rotation.T @ m.rotation, np.eye(3), atol=1e-12)


@settings(deadline=None)
@given(angles, st.floats(-80.0, 80.0), angles)
def test_mounted_lift_inverts_project(roll: float, pitch: float, yaw: float) -> None:
    camera = mount(LENS, Mounting.from_rpy_deg(roll, pitch, yaw))
    uv_px = np.array([[373.5, 239.5], [100.0, 50.0], [700.0, 400.0]])
    bearings, valid = camera.lift(uv_px)
    assert valid.all()
    again, ok = camera.project(bearings * 3.0)
    assert ok.all()
    assert np.allclose(again, uv_px, atol=1e-6)  # the lens's own round trip, through a rotation
    # the level-frame bearing is the lens's rotated by R_LEVEL^T R_base_cam
    lens_bearings = LENS.lift(uv_px)[0]
    assert np.allclose(bearings, lens_bearings @ (R_LEVEL.T @ Mounting.from_rpy_deg(roll, pitch, yaw).rotation).T)


def test_mounted_camera_keeps_the_lens_pixels() -> None:
    camera = mount(LENS, Mounting.from_rpy_deg(0.0, 10.0, 3.0))
    assert np.array_equal(camera.valid_mask(), LENS.valid_mask())
    assert (camera.width, camera.height, camera.cx, camera.cy) == (LENS.width, LENS.height, LENS.cx, LENS.cy)
    assert camera.centre_pixel_rad == LENS.centre_pixel_rad
    assert mount(camera, Mounting.from_rpy_deg(0.0, 0.0, 5.0)) == mount(LENS, Mounting.from_rpy_deg(0.0, 0.0, 5.0))
    hash(camera)  # a value: the lifted-pixel cache keys on it


@pytest.mark.parametrize(
    ("rotation", "why"),
    [
        (np.diag([1.0, 1.0, 2.0]), "not a rotation matrix"),
        (np.diag([1.0, 1.0, -1.0]), "not a rotation matrix"),  # a reflection: det -1
        (np.full((3, 3), np.nan), "finite numbers"),
    ],
)
def test_not_a_rotation_is_refused(rotation: np.ndarray, why: str) -> None:
    with pytest.raises(CameraError, match=why):
        Mounting.from_matrix(rotation)


def test_a_rotation_of_another_shape_is_refused() -> None:
    with pytest.raises(CameraError, match="must be 3x3"):
        Mounting.from_matrix(np.eye(4))


def test_looks_vertically() -> None:
    assert looks_vertically(mount(LENS, Mounting.from_rpy_deg(0.0, 90.0, 0.0)))
    assert looks_vertically(mount(LENS, Mounting.from_rpy_deg(0.0, -65.0, 10.0)))
    assert not looks_vertically(mount(LENS, Mounting.from_rpy_deg(0.0, 55.0, 0.0)))
    assert not looks_vertically(LENS)
