"""The unified camera model: round trips, unit bearings, agreement with OpenCV."""

from __future__ import annotations

from dataclasses import replace

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from visnav_cli.camera.unified import UnifiedCamera, ray_disagreement_px
from visnav_cli.errors import CameraError

pytestmark = pytest.mark.numeric  # compared with OpenCV's omnidir projection

XIS = [0.0, 1.0, 1.34, 2.875]
DISTORTIONS = [(0.0, 0.0, 0.0, 0.0), (-0.3, 0.08, 0.001, -0.002)]


def make_camera(xi: float, distortion: tuple[float, float, float, float], skew: float = 0.0) -> UnifiedCamera:
    f = 300.0 * (1.0 + xi)  # keeps the field of view on the sensor comparable across xi
    return UnifiedCamera(640, 480, xi, f, 0.99 * f, 320.5, 240.5, skew, *distortion)


def bearing_strategy(max_angle_deg: float):
    """Unit vectors within ``max_angle_deg`` of the optical axis."""
    return st.tuples(st.floats(0.0, np.radians(max_angle_deg)), st.floats(-np.pi, np.pi)).map(
        lambda a: np.array([np.sin(a[0]) * np.cos(a[1]), np.sin(a[0]) * np.sin(a[1]), np.cos(a[0])])
    )


@pytest.mark.parametrize("distortion", DISTORTIONS)
@pytest.mark.parametrize("xi", XIS)
@settings(max_examples=60, deadline=None)
@given(data=st.data())
def test_lift_inverts_project(xi, distortion, data):
    camera = make_camera(xi, distortion)
    # Stay where the distortion polynomial is monotonic: 40 deg for the pinhole, wider beyond.
    max_angle = 40.0 if xi == 0 else 70.0
    bearing = data.draw(bearing_strategy(max_angle))
    scale = data.draw(st.floats(0.1, 50.0))
    uv, valid = camera.project(bearing[None] * scale)
    assert valid.all()
    back, valid_back = camera.lift(uv)
    assert valid_back.all()
    np.testing.assert_allclose(back[0], bearing, atol=1e-9)
    np.testing.assert_allclose(np.linalg.norm(back, axis=1), 1.0, atol=1e-12)


@pytest.mark.parametrize("distortion", DISTORTIONS)
@pytest.mark.parametrize("xi", XIS)
@settings(max_examples=60, deadline=None)
@given(u=st.floats(0.0, 639.0), v=st.floats(0.0, 479.0))
def test_project_inverts_lift(xi, distortion, u, v):
    camera = make_camera(xi, distortion)
    bearings, valid = camera.lift(np.array([[u, v]]))
    if not valid[0]:
        assert np.isnan(bearings).all()
        return
    np.testing.assert_allclose(np.linalg.norm(bearings, axis=1), 1.0, atol=1e-12)
    uv, valid_uv = camera.project(bearings)
    assert valid_uv.all()
    np.testing.assert_allclose(uv[0], [u, v], atol=1e-6)


@pytest.mark.parametrize("xi", XIS)
def test_matches_cv2_omnidir_project_points(xi):
    rng = np.random.default_rng(1)
    for _ in range(5):
        distortion = tuple(rng.uniform([-0.4, -0.05, -0.005, -0.005], [0.1, 0.1, 0.005, 0.005]))
        camera = UnifiedCamera(
            640, 480, xi, *rng.uniform([150, 150, 280, 200], [500, 500, 360, 280]), rng.uniform(-1, 1), *distortion
        )
        p_cam = rng.normal(size=(500, 3))
        p_cam[:, 2] = np.abs(p_cam[:, 2]) + 0.5  # in front, where every model images the point
        uv, valid = camera.project(p_cam)
        expected, _ = cv2.omnidir.projectPoints(
            p_cam.reshape(1, -1, 3), np.zeros(3), np.zeros(3), camera.K, camera.xi, camera.D
        )
        assert valid.all()
        np.testing.assert_allclose(uv, expected.reshape(-1, 2), atol=1e-6)


def test_xi_zero_matches_cv2_project_points():
    rng = np.random.default_rng(2)
    camera = UnifiedCamera(640, 480, 0.0, 410.0, 405.0, 318.0, 242.0, 0.0, -0.2, 0.05, 0.001, -0.002)
    p_cam = rng.normal(size=(500, 3))
    p_cam[:, 2] = np.abs(p_cam[:, 2]) + 1.0
    uv, valid = camera.project(p_cam)
    expected, _ = cv2.projectPoints(p_cam, np.zeros(3), np.zeros(3), camera.K, camera.D)
    assert valid.all()
    np.testing.assert_allclose(uv, expected.reshape(-1, 2), atol=1e-6)


def test_points_behind_the_horizon_are_nan_and_masked():
    pinhole = make_camera(0.0, DISTORTIONS[0])
    uv, valid = pinhole.project(np.array([[0.0, 0.0, -1.0], [1.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.1, 0.0, 1.0]]))
    assert valid.tolist() == [False, False, False, True]
    assert np.isnan(uv[:3]).all() and np.isfinite(uv[3]).all()
    paper = UnifiedCamera(640, 480, 2.875, 222.9, 222.1, 305.1, 266.9)
    # xi > 1: visible up to Xs_z = -1/xi (about 110 deg off axis), not beyond.
    angles = np.radians([105.0, 115.0])
    uv, valid = paper.project(np.stack([np.sin(angles), 0 * angles, np.cos(angles)], axis=1))
    assert valid.tolist() == [True, False]


def test_paper_camera_valid_disk_radius():
    paper = UnifiedCamera(640, 480, 2.875, 222.9, 222.1, 305.1, 266.9)
    radius = 222.9 / np.sqrt(2.875**2 - 1)  # method.md: about 83 px
    uv = np.array([[305.1 + 0.98 * radius, 266.9], [305.1 + 1.02 * radius, 266.9]])
    _, valid = paper.lift(uv)
    assert valid.tolist() == [True, False]
    assert paper.valid_mask().sum() == pytest.approx(np.pi * radius**2 * 222.1 / 222.9, rel=0.01)


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"fx": 0.0}, "focal lengths must be positive"),
        ({"xi": -0.1}, "xi must be >= 0"),
        ({"width": 0}, "resolution"),
        ({"cx": float("nan")}, "finite"),
    ],
)
def test_bad_parameters_raise_camera_error(kwargs, message):
    params = {"width": 640, "height": 480, "xi": 1.0, "fx": 300.0, "fy": 300.0, "cx": 320.0, "cy": 240.0} | kwargs
    with pytest.raises(CameraError, match=message):
        UnifiedCamera(**params)


def test_ray_disagreement_is_zero_for_the_same_camera_and_grows_with_the_focal_length():
    camera = UnifiedCamera(160, 120, 1.2, 90.0, 90.0, 79.5, 59.5)
    assert ray_disagreement_px(camera, camera) == pytest.approx(0.0, abs=1e-6)
    near, far = (ray_disagreement_px(camera, replace(camera, fx=90.0 * s, fy=90.0 * s)) for s in (1.01, 1.3))
    assert 0.05 < near < far and far > 10.0
    assert ray_disagreement_px(camera, replace(camera, xi=0.0, fx=20.0, fy=20.0)) > 3.0
