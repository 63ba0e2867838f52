"""The equirectangular model: its pixel convention, round trips over the whole sphere, the
seam behind the camera, the poles, validity and the mask."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from visnav_cli.camera.equirectangular import EquirectangularCamera
from visnav_cli.errors import CameraError

pytestmark = pytest.mark.numeric  # trigonometric round trips, compared to a few ulps of pi

CAMERA = EquirectangularCamera(64, 32)
ODD = EquirectangularCamera(45, 23)  # odd sizes: the principal point falls on a pixel centre


def ray(longitude: float, latitude: float) -> np.ndarray:
    """The unit bearing (x right, y down, z forward) of a longitude and latitude (rad)."""
    return np.array([np.cos(latitude) * np.sin(longitude), np.sin(latitude), np.cos(latitude) * np.cos(longitude)])


def test_pixel_convention():
    c = CAMERA
    assert (c.cx, c.cy) == (31.5, 15.5) and (ODD.cx, ODD.cy) == (22.0, 11.0)
    uv, valid = c.project(np.array([[0, 0, 1], [1, 0, 0], [-1, 0, 0], [0, 0, -1], [0, -1, 0], [0, 1, 0.0]]))
    assert valid.all()
    # ahead the principal point, right (longitude +pi/2) three quarters across, left one quarter,
    # behind on the seam's right edge, zenith on the top edge, nadir on the bottom edge
    np.testing.assert_allclose(
        uv, [[31.5, 15.5], [47.5, 15.5], [15.5, 15.5], [63.5, 15.5], [31.5, -0.5], [31.5, 31.5]], atol=1e-12
    )
    # the first pixel centre is half a pixel east of longitude -pi and half a pixel below the zenith
    bearing, _ = c.lift(np.array([[0.0, 0.0]]))
    np.testing.assert_allclose(bearing[0], ray(-np.pi + np.pi / 64, -np.pi / 2 + np.pi / 64), atol=1e-15)
    assert c.centre_pixel_rad == pytest.approx(2 * np.pi / 64, rel=1e-15)
    assert (c.fx, c.fy) == (64 / (2 * np.pi), 32 / np.pi)


@settings(max_examples=200, deadline=None)
@given(
    longitude=st.floats(-np.pi, np.pi),
    latitude=st.floats(-np.pi / 2, np.pi / 2),
    scale=st.floats(1e-3, 1e3),
)
def test_lift_inverts_project_over_the_whole_sphere(longitude, latitude, scale):
    bearing = ray(longitude, latitude)
    uv, valid = CAMERA.project(scale * bearing[None])
    assert valid.all() and CAMERA.contains(uv).all()
    back, valid_back = CAMERA.lift(uv)
    assert valid_back.all()
    np.testing.assert_allclose(back[0], bearing, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(back, axis=1), 1.0, atol=1e-15)


@settings(max_examples=200, deadline=None)
@given(u=st.floats(-0.5, 63.5), v=st.floats(-0.5, 31.5))
def test_project_inverts_lift_on_the_sensor(u, v):
    bearings, valid = CAMERA.lift(np.array([[u, v]]))
    assert valid.all()
    uv, _ = CAMERA.project(bearings)
    if abs(abs(bearings[0, 1]) - 1.0) < 1e-12:  # a pole: every u is the same ray, projected at cx
        assert uv[0, 1] == pytest.approx(v, abs=1e-6)
        return
    if abs(u + 0.5) < 1e-9 or abs(u - 63.5) < 1e-9:  # the seam: both edges are longitude +-pi
        assert uv[0, 0] == pytest.approx(-0.5, abs=1e-6) or uv[0, 0] == pytest.approx(63.5, abs=1e-6)
        return
    np.testing.assert_allclose(uv[0], [u, v], atol=1e-9)


@settings(max_examples=100, deadline=None)
@given(u=st.floats(-1e3, 1e3), v=st.floats(-0.5, 31.5), turns=st.integers(-5, 5))
def test_lift_wraps_u_at_the_seam(u, v, turns):
    """u and u + k W are the same longitude: lift is periodic in u."""
    a, valid_a = CAMERA.lift(np.array([[u, v]]))
    b, valid_b = CAMERA.lift(np.array([[u + turns * 64, v]]))
    assert valid_a.all() and valid_b.all()
    np.testing.assert_allclose(a, b, atol=1e-9)


def test_the_seam_joins_the_image_edges():
    """Rays just either side of straight behind land at opposite edges, one pixel apart across the
    seam; straight behind (atan2(0, -1) = pi) is the right edge."""
    eps = 1e-9
    uv, valid = CAMERA.project(np.array([ray(np.pi - eps, 0.2), ray(-np.pi + eps, 0.2), ray(np.pi, 0.2)]))
    assert valid.all()
    assert uv[0, 0] == pytest.approx(63.5, abs=1e-6) and uv[1, 0] == pytest.approx(-0.5, abs=1e-6)
    assert uv[2, 0] == 63.5
    left, _ = CAMERA.lift(np.array([[-0.5, 10.0], [63.5, 10.0]]))
    np.testing.assert_allclose(left[0], left[1], atol=1e-15)  # both edges are the same ray
    centres, _ = CAMERA.lift(np.array([[0.0, 15.5], [63.0, 15.5]]))  # neighbours across the seam
    assert np.arccos(centres[0] @ centres[1]) == pytest.approx(2 * np.pi / 64, rel=1e-12)


@settings(max_examples=50, deadline=None)
@given(u=st.floats(-0.5, 63.5))
def test_the_poles_are_the_top_and_bottom_edges(u):
    bearings, valid = CAMERA.lift(np.array([[u, -0.5], [u, 31.5]]))
    assert valid.all()
    np.testing.assert_allclose(bearings, [[0, -1, 0], [0, 1, 0]], atol=1e-15)
    uv, valid = CAMERA.project(np.array([[0.0, -2.0, 0.0], [0.0, 3.0, 0.0], [1e-300, 1.0, 0.0]]))
    assert valid.all()
    np.testing.assert_allclose(uv, [[31.5, -0.5], [31.5, 31.5], [47.5, 31.5]], atol=1e-12)


def test_validity_the_origin_and_rows_beyond_the_poles():
    uv, valid = CAMERA.project(np.array([[0.0, 0.0, 0.0], [np.nan, 0.0, 1.0], [np.inf, 0.0, 1.0], [1.0, 2.0, -3.0]]))
    assert valid.tolist() == [False, False, False, True]
    assert np.isnan(uv[:3]).all() and np.isfinite(uv[3]).all()
    bearings, valid = CAMERA.lift(np.array([[10.0, -0.5 - 1e-9], [10.0, 31.5 + 1e-9], [np.nan, 3.0], [1e6, 3.0]]))
    assert valid.tolist() == [False, False, False, True]
    assert np.isnan(bearings[:3]).all()


def test_every_pixel_sees_the_world():
    mask = ODD.valid_mask()
    assert mask.shape == (23, 45) and mask.all()
    bearings, _ = ODD.lift(ODD.pixel_grid())
    # equal-angle columns and rows: the pixel centres' longitudes and latitudes are evenly spaced
    longitude = np.arctan2(bearings[:, 0], bearings[:, 2]).reshape(23, 45)
    np.testing.assert_allclose(np.diff(longitude, axis=1), 2 * np.pi / 45, atol=1e-12)
    latitude = np.arcsin(bearings[:, 1]).reshape(23, 45)
    np.testing.assert_allclose(np.diff(latitude, axis=0), np.pi / 23, atol=1e-12)


@pytest.mark.parametrize(
    "size, message",
    [
        ((0, 960), "resolution"),
        ((1920.5, 960), "resolution"),
        ((float("nan"), 960), "finite"),
        ((1920, -1), "resolution"),
    ],
)
def test_bad_resolutions_raise_camera_error(size, message):
    with pytest.raises(CameraError, match=message):
        EquirectangularCamera(*size)
