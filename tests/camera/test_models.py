"""The Kannala-Brandt, double sphere and extended unified models, and the pinhole's k3:
round trips up to the rim of each model's field of view, invalid regions, masks, and
agreement with OpenCV and with the models they contain."""

from __future__ import annotations

from dataclasses import replace

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from visnav_cli.camera.double_sphere import DoubleSphereCamera
from visnav_cli.camera.eucm import EucmCamera
from visnav_cli.camera.kannala_brandt import KannalaBrandtCamera
from visnav_cli.camera.model import CentralCamera, lifted_pixels
from visnav_cli.camera.unified import UnifiedCamera
from visnav_cli.errors import CameraError
from visnav_cli.vision.epipolar import default_threshold

pytestmark = pytest.mark.numeric  # the models' inverses and OpenCV's projections are compared

CAMERAS: dict[str, CentralCamera] = {
    "kb": KannalaBrandtCamera(320, 240, 80.0, 79.0, 160.5, 120.5, 0.02, -0.004, 0.001, -0.0001),
    "kb-folding": KannalaBrandtCamera(320, 240, 80.0, 80.0, 160.5, 120.5, -0.1),  # stops increasing at 105 deg
    "ds": DoubleSphereCamera(320, 240, 70.0, 69.0, 160.5, 120.5, -0.2, 0.6),
    "ds-narrow-alpha": DoubleSphereCamera(320, 240, 90.0, 90.0, 160.5, 120.5, 0.5, 0.3),
    "eucm": EucmCamera(320, 240, 60.0, 59.0, 160.5, 120.5, 0.62, 1.1),
    "eucm-low-alpha": EucmCamera(320, 240, 120.0, 120.0, 160.5, 120.5, 0.3, 0.9),
    "pinhole-k3": UnifiedCamera(320, 240, 0.0, 200.0, 198.0, 160.5, 120.5, 0.0, -0.1, 0.01, 0.001, -0.001, 0.002),
}


def max_angle(camera: CentralCamera) -> float:
    """The largest angle off the optical axis (rad) that ``camera`` projects, by bisection along +x."""
    low, high = 0.0, np.pi
    for _ in range(60):
        mid = 0.5 * (low + high)
        _, valid = camera.project(np.array([[np.sin(mid), 0.0, np.cos(mid)]]))
        low, high = (mid, high) if valid[0] else (low, mid)
    return low


def bearing(angle: float, azimuth: float) -> np.ndarray:
    return np.array([np.sin(angle) * np.cos(azimuth), np.sin(angle) * np.sin(azimuth), np.cos(angle)])


def test_fields_of_view():
    degrees = {name: np.degrees(max_angle(camera)) for name, camera in CAMERAS.items()}
    kb = CAMERAS["kb"]
    assert degrees["kb"] == pytest.approx(np.degrees(kb.theta_max), abs=1e-6)  # type: ignore[attr-defined]
    assert 160.0 < degrees["kb"] < 170.0 and kb._dtheta_d(np.array(kb.theta_max)) == pytest.approx(0.0, abs=1e-9)  # type: ignore[attr-defined]
    equidistant = KannalaBrandtCamera(320, 240, 80.0, 80.0, 160.5, 120.5)  # monotonic: all but the back pole
    assert np.degrees(max_angle(equidistant)) == pytest.approx(180.0, abs=1e-6)
    assert degrees["kb-folding"] == pytest.approx(np.degrees(np.sqrt(1 / 0.3)), abs=1e-6)
    ds = CAMERAS["ds"]
    assert degrees["ds"] == pytest.approx(np.degrees(np.arccos(ds.min_z)), abs=1e-6)  # type: ignore[attr-defined]
    assert 90.0 < degrees["ds"] < 180.0 and 90.0 < degrees["eucm"] < 180.0
    # EUCM below alpha = 0.5: z > -alpha / (1 - alpha) rho, rho = sqrt(beta sin^2 + cos^2)
    a, b = 0.3, 0.9
    t = np.radians(degrees["eucm-low-alpha"])
    assert np.cos(t) == pytest.approx(-a / (1 - a) * np.sqrt(b * np.sin(t) ** 2 + np.cos(t) ** 2), abs=1e-9)


@pytest.mark.parametrize("name", CAMERAS)
@settings(max_examples=80, deadline=None)
@given(fraction=st.floats(0.0, 0.95), azimuth=st.floats(-np.pi, np.pi), scale=st.floats(0.1, 50.0))
def test_lift_inverts_project_up_to_the_rim(name, fraction, azimuth, scale):
    camera = CAMERAS[name]
    # the pinhole's distortion polynomial folds over at about 50 deg: test it where it is monotonic
    limit = np.radians(40.0) if name == "pinhole-k3" else max_angle(camera)
    ray = bearing(fraction * limit, azimuth)
    uv, valid = camera.project(ray[None] * scale)
    assert valid.all()
    back, valid_back = camera.lift(uv)
    assert valid_back.all()
    np.testing.assert_allclose(back[0], ray, atol=1e-8)
    np.testing.assert_allclose(np.linalg.norm(back, axis=1), 1.0, atol=1e-12)


@pytest.mark.parametrize("name", CAMERAS)
@settings(max_examples=80, deadline=None)
@given(u=st.floats(-200.0, 520.0), v=st.floats(-200.0, 440.0))
def test_project_inverts_lift_and_invalid_pixels_are_nan(name, u, v):
    camera = CAMERAS[name]
    bearings, valid = camera.lift(np.array([[u, v]]))
    if not valid[0]:
        assert np.isnan(bearings).all()
        return
    np.testing.assert_allclose(np.linalg.norm(bearings, axis=1), 1.0, atol=1e-12)
    uv, valid_uv = camera.project(bearings)
    assert valid_uv.all()
    np.testing.assert_allclose(uv[0], [u, v], atol=1e-6)


@pytest.mark.parametrize("name", [n for n in CAMERAS if n != "pinhole-k3"])
def test_rays_beyond_the_rim_and_at_the_origin_are_invalid_and_nan(name):
    camera = CAMERAS[name]
    limit = max_angle(camera)
    outside = [bearing(min(np.pi, limit + d), 0.3) for d in (1e-6, 0.05)] + [np.zeros(3), [0.0, 0.0, -1.0]]
    uv, valid = camera.project(np.array(outside))
    assert not valid.any() and np.isnan(uv).all()


def test_pixels_beyond_the_image_of_the_rim_do_not_lift():
    fold = CAMERAS["kb-folding"]
    radius = 80.0 * fold.theta_d(np.array(fold.theta_max))  # type: ignore[attr-defined]
    _, valid = fold.lift(np.array([[160.5 + 0.999 * radius, 120.5], [160.5 + 1.001 * radius, 120.5]]))
    assert valid.tolist() == [True, False]
    ds = CAMERAS["ds"]  # alpha > 0.5: the image is the disk r^2 <= 1 / (2 alpha - 1)
    radius = 70.0 / np.sqrt(2 * 0.6 - 1)
    bearings, valid = ds.lift(np.array([[160.5 + 0.99 * radius, 120.5], [160.5 + 1.01 * radius, 120.5]]))
    assert valid.tolist() == [True, False] and np.isnan(bearings[1]).all()


@pytest.mark.parametrize("name", CAMERAS)
def test_valid_mask_is_where_lift_is_valid_and_sees_within_the_fov(name):
    camera = CAMERAS[name]
    mask = camera.valid_mask()
    assert mask.shape == (camera.height, camera.width) and mask.any()
    bearings, valid = camera.lift(camera.pixel_grid())
    assert (mask.ravel() == valid).all()
    angles = np.arccos(np.clip(bearings[valid, 2], -1, 1))
    assert angles.max() < max_angle(camera) + 1e-9


def test_the_sensor_is_lifted_once_per_camera_value_read_only():
    camera = CAMERAS["kb"]
    bearings, valid = lifted_pixels(camera)
    expected = camera.lift(camera.pixel_grid())
    np.testing.assert_array_equal(bearings, expected[0])
    np.testing.assert_array_equal(valid, expected[1])
    assert not bearings.flags.writeable and not valid.flags.writeable and not camera.valid_mask().flags.writeable
    again = lifted_pixels(replace(camera))  # an equal camera, another object: the same arrays
    assert again[0] is bearings and again[1] is valid
    other = lifted_pixels(CAMERAS["ds"])
    assert other[0] is not bearings and lifted_pixels(camera)[0] is not bearings  # the last camera only


def test_valid_mask_is_the_image_disk_of_the_fov():
    small = KannalaBrandtCamera(160, 160, 20.0, 20.0, 79.5, 79.5, -0.1)  # the disk fits on the sensor
    radius = 20.0 * small.theta_d(np.array(small.theta_max))
    assert small.valid_mask().sum() == pytest.approx(np.pi * radius**2, rel=0.02)
    ds = DoubleSphereCamera(160, 160, 30.0, 30.0, 79.5, 79.5, -0.2, 0.6)
    # the lifted disk r^2 <= 1/(2 alpha - 1) reaches beyond the domain: the mask is the smaller of the two
    rim = np.arccos(ds.min_z)
    uv, _ = ds.project(np.array([[np.sin(rim - 1e-9), 0.0, np.cos(rim - 1e-9)]]))
    radius = min(uv[0, 0] - 79.5, 30.0 / np.sqrt(0.2))
    assert ds.valid_mask().sum() == pytest.approx(np.pi * radius**2, rel=0.02)


def test_kannala_brandt_matches_cv2_fisheye():
    camera = CAMERAS["kb"]
    rng = np.random.default_rng(3)
    p_cam = rng.normal(size=(500, 3))
    p_cam[:, 2] = np.abs(p_cam[:, 2]) + 0.05
    uv, valid = camera.project(p_cam)
    expected, _ = cv2.fisheye.projectPoints(p_cam.reshape(1, -1, 3), np.zeros(3), np.zeros(3), camera.K, camera.D)  # type: ignore[attr-defined]
    assert valid.all()
    np.testing.assert_allclose(uv, expected.reshape(-1, 2), atol=1e-6)
    undistorted = cv2.fisheye.undistortPoints(uv.reshape(1, -1, 2), camera.K, camera.D)  # type: ignore[attr-defined]
    bearings, _ = camera.lift(uv)
    near = bearings[:, 2] > 0.5  # within 60 deg: cv2's fixed 10 iterations fall short further out
    assert near.sum() > 200
    np.testing.assert_allclose(
        (bearings[:, :2] / bearings[:, 2:])[near], undistorted.reshape(-1, 2)[near], rtol=1e-6, atol=1e-6
    )


def test_models_that_contain_others_agree_with_them():
    rng = np.random.default_rng(4)
    p_cam = rng.normal(size=(300, 3))
    p_cam[:, 2] = np.abs(p_cam[:, 2])
    xi, f = 0.8, 150.0
    unified = UnifiedCamera(320, 240, xi, f, f, 160.5, 120.5)
    eucm = EucmCamera(320, 240, f / (1 + xi), f / (1 + xi), 160.5, 120.5, xi / (1 + xi), 1.0)
    ds_alpha0 = DoubleSphereCamera(320, 240, f, f, 160.5, 120.5, xi, 0.0)  # alpha = 0: the unified model
    ds_xi0 = DoubleSphereCamera(320, 240, f, f, 160.5, 120.5, 0.0, 0.6)  # xi = 0: EUCM with beta = 1
    eucm_b1 = EucmCamera(320, 240, f, f, 160.5, 120.5, 0.6, 1.0)
    for a, b in ((unified, eucm), (unified, ds_alpha0), (ds_xi0, eucm_b1)):
        np.testing.assert_allclose(a.project(p_cam)[0], b.project(p_cam)[0], atol=1e-9)
    for camera in (unified, eucm, ds_alpha0):  # the same pixel angle on the axis
        assert camera.centre_pixel_rad == pytest.approx((1 + xi) / f, rel=1e-12)


@pytest.mark.parametrize("name", CAMERAS)
def test_centre_pixel_rad_is_the_angle_of_one_pixel_at_the_principal_point(name):
    camera = CAMERAS[name]
    bearings, _ = camera.lift(np.array([[camera.cx, camera.cy], [camera.cx + 0.001, camera.cy]]))
    angle = np.arccos(np.clip(bearings[0] @ bearings[1], -1, 1)) / 0.001
    assert camera.centre_pixel_rad == pytest.approx(angle, rel=1e-3)


def test_unified_default_threshold_is_the_same_float_as_before():
    for xi, fx in ((0.0, 400.0), (1.517861120472313, 525.2722242807359), (2.875, 222.9)):
        camera = UnifiedCamera(640, 480, xi, fx, fx, 320.0, 240.0)
        assert default_threshold(camera) == 2.0 * (1.0 + xi) / fx


def test_pinhole_k3_matches_cv2_project_points_and_zero_k3_changes_nothing():
    camera = CAMERAS["pinhole-k3"]
    assert isinstance(camera, UnifiedCamera) and camera.D.tolist() == [-0.1, 0.01, 0.001, -0.001, 0.002]
    rng = np.random.default_rng(5)
    p_cam = rng.normal(size=(300, 3))
    p_cam[:, 2] = np.abs(p_cam[:, 2]) + 1.5
    expected, _ = cv2.projectPoints(p_cam, np.zeros(3), np.zeros(3), camera.K, camera.D)
    np.testing.assert_allclose(camera.project(p_cam)[0], expected.reshape(-1, 2), atol=1e-6)
    without = replace(camera, k3=0.0)
    assert without.D.shape == (4,) and not replace(without, k1=0, k2=0, p1=0, p2=0).has_distortion


@pytest.mark.parametrize(
    "make, message",
    [
        (lambda: KannalaBrandtCamera(320, 240, 0.0, 80.0, 160.0, 120.0), "focal lengths must be positive"),
        (lambda: KannalaBrandtCamera(320, 240, 80.0, 80.0, 160.0, 120.0, -30.0), "stops increasing"),
        (lambda: KannalaBrandtCamera(320, 240, 80.0, 80.0, 160.0, 120.0, float("nan")), "finite"),
        (lambda: KannalaBrandtCamera(0, 240, 80.0, 80.0, 160.0, 120.0), "resolution"),
        (lambda: DoubleSphereCamera(320, 240, 80.0, 80.0, 160.0, 120.0, 1.5, 0.5), "xi in \\(-1, 1\\]"),
        (lambda: DoubleSphereCamera(320, 240, 80.0, 80.0, 160.0, 120.0, -1.0, 0.5), "xi in \\(-1, 1\\]"),
        (lambda: DoubleSphereCamera(320, 240, 80.0, 80.0, 160.0, 120.0, 0.0, 1.2), "alpha in \\[0, 1\\]"),
        (lambda: EucmCamera(320, 240, 80.0, 80.0, 160.0, 120.0, 0.5, 0.0), "beta > 0"),
        (lambda: EucmCamera(320, 240, 80.0, -1.0, 160.0, 120.0, 0.5, 1.0), "focal lengths"),
        (lambda: UnifiedCamera(320, 240, 1.0, 80.0, 80.0, 160.0, 120.0, k3=0.1), "k3 is for the pinhole"),
    ],
)
def test_bad_parameters_raise_camera_error(make, message):
    with pytest.raises(CameraError, match=message):
        make()
