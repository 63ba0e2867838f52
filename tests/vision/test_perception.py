"""The perception front end: views of images and point sets, their relations, the closed forms (4)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from visnav_cli.camera.unified import UnifiedCamera
from visnav_cli.errors import CameraError, ConfigError, FeatureError
from visnav_cli.frames import cam2world_rotation
from visnav_cli.io.camera_files import read_camera
from visnav_cli.io.config import load, resolve_preset
from visnav_cli.sim.render import Renderer
from visnav_cli.sim.world import WorldSpec
from visnav_cli.vision.epipolar import derotated_error
from visnav_cli.vision.features import FeatureConfig
from visnav_cli.vision.measurement import centroid_error
from visnav_cli.vision.perception import Frontend, FrontendConfig, true_epipoles

pytestmark = pytest.mark.numeric  # views and relations go through OpenCV and LAPACK

PAPER = read_camera("paper-sim")
SMALL = UnifiedCamera(160, 120, 1.2, 90.0, 90.0, 79.5, 59.5)


def landmarks(rng: np.random.Generator, n: int = 400) -> np.ndarray:
    """Points (n, 3) around the origin, 1.5-6 m away, 0.1-2.5 m above the floor (Y down)."""
    r, a = rng.uniform(1.5, 6.0, n), rng.uniform(-np.pi, np.pi, n)
    return np.stack([r * np.sin(a), -rng.uniform(0.1, 2.5, n), r * np.cos(a)], axis=1)


def project(points: np.ndarray, pose, camera: UnifiedCamera = PAPER, height_m: float = 1.0):
    """Pixels (N, 2) and ids (N,) of the points visible from a robot pose (x, z, phi)."""
    p_cam = (points - [pose[0], -height_m, pose[1]]) @ cam2world_rotation(pose[2])
    uv, valid = camera.project(p_cam)
    valid &= camera.contains(uv)
    return uv[valid], np.flatnonzero(valid)


@pytest.fixture(scope="module")
def room_renderer():
    return Renderer(load(WorldSpec, resolve_preset("room", "worlds")), SMALL)


def render(renderer: Renderer, pose) -> np.ndarray:
    return renderer.render(pose, 1.0, 1.0, np.random.default_rng(0))


# --- the closed forms ------------------------------------------------------------------
def test_true_epipoles_are_the_closed_forms_in_the_target_frame():
    rng = np.random.default_rng(0)
    rel = np.stack([rng.uniform(-1, 1, 50), rng.uniform(-2, -0.5, 50), rng.uniform(-0.6, 0.6, 50)], axis=1)
    x, z, phi = rel.T
    e_cx, e_tx = true_epipoles(rel, np.zeros(3))  # target at the origin: (4) as printed
    np.testing.assert_allclose(e_cx, (x * np.cos(phi) + z * np.sin(phi)) / (z * np.cos(phi) - x * np.sin(phi)))
    np.testing.assert_allclose(e_tx, x / z)
    # moving both robots by one rigid motion of the floor changes nothing
    a, t = 0.7, np.array([3.0, -2.0])
    rotate = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])  # world x-z turned with heading +a
    cur = np.column_stack([rel[:, :2] @ rotate.T + t, phi + a])
    moved = true_epipoles(cur, np.array([t[0], t[1], a]))
    np.testing.assert_allclose(moved, (e_cx, e_tx), atol=1e-12)


# --- points mode ------------------------------------------------------------------------
def test_points_relation_matches_ids_and_recovers_the_closed_forms():
    rng = np.random.default_rng(1)
    points = landmarks(rng)
    frontend = Frontend(PAPER)
    for _ in range(20):
        target = rng.uniform([-0.5, -0.5, -0.5], [0.5, 0.5, 0.5])
        current = target + rng.uniform([-0.4, -1.5, -0.4], [0.4, -0.5, 0.4])
        key = frontend.view_from_points(*project(points, target))
        view = frontend.view_from_points(*project(points, current))
        relation = frontend.relate(view, key, rng)
        common = np.intersect1d(view.ids, key.ids)
        np.testing.assert_array_equal(view.ids[relation.pairs[:, 0]], common)
        np.testing.assert_array_equal(key.ids[relation.pairs[:, 1]], common)
        e_cx, _ = true_epipoles(current, target)
        assert relation.epipolar.e_cx == pytest.approx(e_cx, abs=1e-7)
        assert relation.n_shared == relation.n_inliers == len(common)
        shift = view.uv_px[relation.pairs[:, 0]] - key.uv_px[relation.pairs[:, 1]]
        assert relation.image_error_px == pytest.approx(np.mean(np.hypot(*shift.T)))  # (14)
        m = relation.to_measurement()
        assert m.valid and m.n_inliers == len(common) and m.e_c == relation.epipolar.e_cx and m.key_ahead
        assert m.parallax_rad == relation.parallax_rad > 0.0 and m.image_error == relation.image_error_px
        assert m.residual_rad == relation.epipolar.residual_rad < 1e-6  # noise-free: no bearing noise
        # the key's heading relative to the robot, positive to the left
        assert m.rel_yaw_rad == pytest.approx(target[2] - current[2], abs=1e-7)
        # the centroid baseline's feature over the inliers, left out for the controllers that do not read it
        inliers = relation.inlier_pairs
        both = view.bearings[inliers[:, 0]], key.bearings[inliers[:, 1]]
        assert m.centroid_error_rad == relation.centroid_error_rad == centroid_error(*both)
        assert m.derotated_error == derotated_error(*both, relation.epipolar.R_cur_from_target)
        without = relation.to_measurement(centroid=False)
        assert np.isnan(without.centroid_error_rad) and without == dataclasses.replace(m, centroid_error_rad=math.nan)


def test_a_key_behind_the_robot_has_the_same_epipole_ratio_but_is_not_ahead():
    """e_c = e_x / e_z is the same for a key ahead and the key mirrored behind: only the
    unit epipole's sign (cheirality) tells them apart, and the measurement carries it."""
    rng = np.random.default_rng(7)
    points = landmarks(rng)
    frontend = Frontend(PAPER)
    key = frontend.view_from_points(*project(points, (0.0, 0.0, 0.0)))
    for current in ((0.2, -0.8, 0.1), (-0.2, 0.8, 0.1)):  # before the key, then past it (mirrored)
        m = frontend.relate(frontend.view_from_points(*project(points, current)), key, rng).to_measurement()
        assert m.e_c == pytest.approx(true_epipoles(np.array(current), np.zeros(3))[0], abs=1e-7)
        assert m.key_ahead is (current[1] < 0)


def test_views_without_baseline_share_everything_but_have_no_epipole():
    rng = np.random.default_rng(2)
    points = landmarks(rng)
    frontend = Frontend(PAPER)
    key = frontend.view_from_points(*project(points, (0.0, 0.0, 0.0)))
    turned = frontend.view_from_points(*project(points, (0.0, 0.0, 0.3)))  # turning on the spot
    relation = frontend.relate(turned, key, rng)
    assert relation.epipolar is None and "degenerate" in relation.reason
    assert relation.n_shared == relation.n_matches == len(np.intersect1d(turned.ids, key.ids)) > 50
    assert np.isnan(relation.image_error_px) and relation.inlier_pairs.shape == (0, 2)
    m = relation.to_measurement()
    assert not m.valid and m.n_inliers == 0 and np.isnan(m.e_c)


@pytest.mark.parametrize(
    ("current_ids", "key_ids"), [([], [3, 5]), ([3, 5], []), ([1, 2], [7, 9]), ([0, 4, 8, 9], [4, 9, 12])]
)
def test_points_pairs_are_the_common_ids_in_order(current_ids, key_ids):
    frontend = Frontend(PAPER)

    def view(ids):
        uv_px = np.tile([PAPER.cx, PAPER.cy], (len(ids), 1)) + np.arange(len(ids))[:, None]
        return frontend.view_from_points(uv_px, np.array(ids, dtype=np.int64))

    current, key = view(current_ids), view(key_ids)
    pairs = frontend.relate(current, key, np.random.default_rng(0)).pairs
    _, in_current, in_key = np.intersect1d(current.ids, key.ids, assume_unique=True, return_indices=True)
    assert pairs.dtype == np.int64 and pairs.shape == (len(in_current), 2)
    np.testing.assert_array_equal(pairs, np.stack([in_current, in_key], axis=1))


def test_view_from_points_drops_invisible_points_and_sorts_ids():
    frontend = Frontend(PAPER)
    uv = np.array([[305.0, 266.0], [np.nan, np.nan], [0.0, 0.0], [320.0, 250.0]])  # (0, 0) is outside the disk
    view = frontend.view_from_points(uv, np.array([9, 4, 5, 2]))
    np.testing.assert_array_equal(view.ids, [2, 9])
    np.testing.assert_array_equal(view.uv_px, uv[[3, 0]])
    np.testing.assert_allclose(np.linalg.norm(view.bearings, axis=1), 1.0)
    assert view.mode == "points" and len(view) == 2 and not view.uv_px.flags.writeable


@pytest.mark.parametrize(
    "uv, ids, message",
    [
        (np.full((3, 2), 300.0), np.array([1, 2, 2]), "unique"),
        (np.zeros((3, 2)), np.array([1, 2]), r"uv_px \(N, 2\)"),
        (np.zeros((2, 3)), np.array([1, 2]), r"uv_px \(N, 2\)"),
        (np.zeros((2, 2)), np.array([0.5, 1.5]), "integers"),
    ],
)
def test_bad_points_raise(uv, ids, message):
    with pytest.raises(FeatureError, match=message):
        Frontend(PAPER).view_from_points(uv, ids)


# --- images mode ------------------------------------------------------------------------
def test_image_views_lift_their_features(room_renderer):
    frontend = Frontend(SMALL)
    view = frontend.view_from_image(render(room_renderer, (1.5, -1.6, 0.0)))
    assert view.mode == "images" and len(view) == len(view.features) > 50
    bearings, valid = SMALL.lift(view.uv_px)
    assert valid.all()
    np.testing.assert_array_equal(view.bearings, bearings)  # the lookup table is the lift itself
    orb = Frontend(SMALL, FrontendConfig(features=FeatureConfig(kind="orb")))
    orb_view = orb.view_from_image(render(room_renderer, (1.5, -1.6, 0.0)))
    np.testing.assert_allclose(orb_view.bearings, SMALL.lift(orb_view.uv_px)[0])  # sub-pixel: lifted


def test_image_relation_recovers_the_epipole(room_renderer):
    frontend = Frontend(SMALL)
    for target, current in (((1.5, 0.0, 0.0), (1.4, -0.3, 0.1)), ((0.0, -1.0, 0.0), (0.2, -1.4, -0.2))):
        key = frontend.view_from_image(render(room_renderer, target))
        view = frontend.view_from_image(render(room_renderer, current))
        relation = frontend.relate(view, key, np.random.default_rng(0))
        e_cx, _ = true_epipoles(np.array(current), np.array(target))
        assert relation.n_inliers >= 20
        assert abs(np.arctan(relation.epipolar.e_cx) - np.arctan(e_cx)) < np.radians(1.0)
    same = frontend.relate(key, key, np.random.default_rng(0))  # a robot standing at the key
    assert same.epipolar is None and same.n_shared == same.n_matches == len(key)


def test_wrong_image_size_and_mixed_modes_raise(room_renderer):
    frontend = Frontend(SMALL)
    with pytest.raises(CameraError, match="the images are 80x60 but the camera is 160x120"):
        frontend.view_from_image(np.zeros((60, 80), np.uint8))
    image = frontend.view_from_image(render(room_renderer, (1.5, -1.6, 0.0)))
    points = frontend.view_from_points(np.array([[80.0, 60.0]]), np.array([0]))
    with pytest.raises(FeatureError, match="cannot relate a view of points with a view of images"):
        frontend.relate(points, image, np.random.default_rng(0))


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"estimator": "five-point"}, "estimator must be one of"),
        ({"n_hypotheses": 0}, "n_hypotheses must be >= 1"),
        ({"threshold_rad": 0.0}, "threshold_rad must be > 0"),
    ],
)
def test_bad_frontend_config(kwargs, message):
    with pytest.raises(ConfigError, match=message):
        FrontendConfig(**kwargs)
