"""Epipolar geometry on the sphere: closed forms (4), noise, outliers, degeneracies, rotations."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from visnav_cli.errors import ConfigError, GeometryError
from visnav_cli.io.camera_files import read_camera
from visnav_cli.sim.pathgen import random_path
from visnav_cli.sim.paths import build_path
from visnav_cli.sim.points import points_memory
from visnav_cli.sim.world import WorldSpec
from visnav_cli.sim.worldgen import with_landmarks_around_path
from visnav_cli.vision.epipolar import (
    MIN_MATCHES,
    _median,
    default_threshold,
    derotated_error,
    derotated_parallax,
    estimate_epipolar,
    kabsch_rotation,
)
from visnav_cli.vision.perception import true_epipoles

pytestmark = pytest.mark.numeric  # the RANSAC, refit and Gauss-Newton solve through LAPACK

PAPER = read_camera("paper-sim")
THRESHOLD = default_threshold(PAPER)
ESTIMATORS = sorted(MIN_MATCHES)


def cam2world(phi: float) -> np.ndarray:
    """Camera-to-world rotation for heading phi (method.md section 1)."""
    c, s = np.cos(phi), np.sin(phi)
    return np.array([[c, 0.0, -s], [0.0, 1.0, 0.0], [s, 0.0, c]])


def closed_forms(x: float, z: float, phi: float) -> tuple[float, float]:
    """The paper's (4): (e_cx, e_tx) for the current pose (x, z, phi) in the target key frame."""
    return (x * np.cos(phi) + z * np.sin(phi)) / (z * np.cos(phi) - x * np.sin(phi)), x / z


def polar_pose(d: float, psi: float, phi: float) -> tuple[float, float, float]:
    """(x, z, phi) from the polar form (5) with signed d (negative: the key image is ahead)."""
    return -d * np.sin(psi), d * np.cos(psi), phi


def to_views(p_target: np.ndarray, pose: tuple[float, float, float]) -> tuple[np.ndarray, np.ndarray]:
    """Points in the target (key) camera frame -> the same points in the current camera frame."""
    x, z, phi = pose
    return (p_target - np.array([x, 0.0, z])) @ cam2world(phi), p_target


def scene(
    rng: np.random.Generator,
    pose: tuple[float, float, float],
    n: int = 300,
    noise_px: float = 0.0,
    outlier_fraction: float = 0.0,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Matched bearings (xc, xt) of random 3-D points seen by the paper camera from both poses.

    Points are projected to pixels, perturbed by Gaussian pixel noise and lifted back. A
    fraction of the target bearings is then shuffled among themselves (outliers).
    Returns xc, xt (M, 3) and the true inlier mask (M,), M <= n.
    """
    p_target = rng.uniform([-8.0, -1.5, -8.0], [8.0, 1.0, 8.0], (3 * n, 3))  # around both cameras
    p_current, _ = to_views(p_target, pose)
    keep = (np.linalg.norm(p_target, axis=1) > 1.0) & (np.linalg.norm(p_current, axis=1) > 1.0)
    pixels = []
    for p in (p_current, p_target):
        uv, valid = PAPER.project(p)
        keep &= valid & PAPER.contains(uv)
        pixels.append(uv)
    keep = np.flatnonzero(keep)[:n]
    (xc, valid_c), (xt, valid_t) = (PAPER.lift(uv[keep] + rng.normal(0.0, noise_px, (len(keep), 2))) for uv in pixels)
    xc, xt = xc[valid_c & valid_t], xt[valid_c & valid_t]  # noise pushes a few off the valid disk
    inlier = np.ones(len(xc), dtype=bool)
    moved = rng.choice(len(xt), int(outlier_fraction * len(xt)), replace=False)
    xt[moved] = xt[np.roll(moved, 1)]
    inlier[moved] = False
    return xc, xt, inlier


def epipole_error_rad(estimated: float, true: float) -> float:
    """Angle between the epipole directions arctan(e_x): what the controller feeds back."""
    delta = np.arctan(estimated) - np.arctan(true)
    return abs((delta + np.pi / 2) % np.pi - np.pi / 2)


def skew(v: np.ndarray) -> np.ndarray:
    """[v]x, the cross-product matrix."""
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rodrigues' formula."""
    k = skew(unit(axis))
    return np.eye(3) + np.sin(angle) * k + (1.0 - np.cos(angle)) * k @ k


def unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def estimate(xc, xt, estimator="planar", rng=0, threshold_rad=THRESHOLD, **options):
    """estimate_epipolar with the paper camera's default threshold; ``rng`` a generator or a seed."""
    rng = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)
    return estimate_epipolar(xc, xt, rng, threshold_rad=threshold_rad, estimator=estimator, **options)


# --- noise-free: the closed forms (4) --------------------------------------------------------
signed_distance = st.one_of(st.floats(-2.0, -0.1), st.floats(0.1, 2.0))
angle = st.floats(-0.6, 0.6)


@pytest.mark.parametrize("estimator", ESTIMATORS)
@settings(max_examples=25, deadline=None)
@given(d=signed_distance, psi=angle, phi=angle, seed=st.integers(0, 2**32 - 1))
def test_epipoles_match_closed_forms_noise_free(estimator, d, psi, phi, seed):
    pose = polar_pose(d, psi, phi)
    xc, xt, _ = scene(np.random.default_rng(seed), pose, n=200)
    result = estimate(xc, xt, estimator, seed)
    e_cx, e_tx = closed_forms(*pose)
    assert result.e_cx == pytest.approx(e_cx, abs=1e-9)
    assert result.e_tx == pytest.approx(e_tx, abs=1e-9)
    assert result.inliers.all() and result.n_inliers == len(xc) and result.residual_rad < 1e-12
    # Xc = R Xt + t with R = cam2world(phi)^T, t = -R (x, 0, z): e_c is t's direction, e_t the
    # current centre seen from the target camera.
    centre = np.array([pose[0], 0.0, pose[1]])
    R = cam2world(phi).T
    np.testing.assert_allclose(result.R_cur_from_target, R, atol=1e-9)
    np.testing.assert_allclose(result.e_c, unit(-R @ centre), atol=1e-9)
    np.testing.assert_allclose(result.t_dir_cur, result.e_c)
    np.testing.assert_allclose(result.e_t, unit(centre), atol=1e-9)
    E_true = skew(-R @ centre) @ R
    np.testing.assert_allclose(result.E, E_true / np.linalg.norm(E_true), atol=1e-9)
    if estimator == "planar":  # E = [[0, a, 0], [b, 0, c], [0, d, 0]]: e_cx = -d / a, e_tx = -c / b
        E = result.E
        assert result.e_cx == pytest.approx(-E[2, 1] / E[0, 1], rel=1e-12)
        assert result.e_tx == pytest.approx(-E[1, 2] / E[1, 0], rel=1e-12)


# --- general motion: properties on the whole sphere -------------------------------------------
vector = st.tuples(*[st.floats(-1.0, 1.0)] * 3).map(np.array)


@settings(max_examples=40, deadline=None)
@given(axis=vector, turn=st.floats(-np.pi, np.pi), t=vector, seed=st.integers(0, 2**32 - 1))
def test_eight_point_recovers_general_motion(axis, turn, t, seed):
    assume(np.linalg.norm(axis) > 0.1 and np.hypot(t[0], t[2]) > 0.1)
    R = rotation(axis, turn)
    rng = np.random.default_rng(seed)
    p_target = unit(rng.normal(size=(100, 3))) * rng.uniform(2.0, 10.0, (100, 1))
    p_current = p_target @ R.T + t  # Xc = R Xt + t
    xc, xt = unit(p_current), unit(p_target)
    E_true = skew(t) @ R
    assert np.abs(np.einsum("ni,ij,nj->n", xc, E_true, xt)).max() < 1e-12  # the constraint (3)
    result = estimate(xc, xt, "eight-point", rng)
    np.testing.assert_allclose(result.E, E_true / np.linalg.norm(E_true), atol=1e-8)
    np.testing.assert_allclose(result.E.T @ result.e_c, 0.0, atol=1e-12)  # left null vector
    np.testing.assert_allclose(result.E @ result.e_t, 0.0, atol=1e-12)  # right null vector
    np.testing.assert_allclose(result.R_cur_from_target, R, atol=1e-8)
    np.testing.assert_allclose(result.e_c, unit(t), atol=1e-8)
    np.testing.assert_allclose(result.e_t, unit(-R.T @ t), atol=1e-8)
    assert result.parallax_rad > 0.0


# --- noise and outliers ----------------------------------------------------------------------
def median_errors(trials: int, distance: tuple[float, float], outliers: float, seed: int) -> dict[str, np.ndarray]:
    """Per estimator, on the same random poses and scenes (0.5 px noise): the median epipole errors
    (rad) of e_cx and e_tx, and the median inlier recall and precision."""
    scenes, ransac = np.random.default_rng(seed), np.random.default_rng(seed + 1)
    rows = {estimator: [] for estimator in ESTIMATORS}
    for _ in range(trials):
        pose = polar_pose(-scenes.uniform(*distance), scenes.uniform(-0.6, 0.6), scenes.uniform(-0.5, 0.5))
        xc, xt, inlier = scene(scenes, pose, noise_px=0.5, outlier_fraction=outliers)
        e_cx, e_tx = closed_forms(*pose)
        for estimator, row in rows.items():
            result = estimate(xc, xt, estimator, ransac)
            row.append(
                [
                    epipole_error_rad(result.e_cx, e_cx),
                    epipole_error_rad(result.e_tx, e_tx),
                    np.mean(result.inliers[inlier]),
                    np.mean(inlier[result.inliers]),
                ]
            )
    return {estimator: np.median(row, axis=0) for estimator, row in rows.items()}


def test_noise_and_outliers():
    # Baselines 0.5-1.5 m, 0.5 px noise, 30% outliers. Measured median errors (e_cx, e_tx):
    # planar 0.80, 1.07 deg; eight-point 2.1, 2.6 deg. Inlier recall 0.99, precision 0.95.
    errors = median_errors(60, (0.5, 1.5), 0.3, seed=7)
    for estimator, bound_deg in [("planar", 1.5), ("eight-point", 6.0)]:
        e_c, e_t, recall, precision = errors[estimator]
        assert np.degrees(e_c) < bound_deg and np.degrees(e_t) < bound_deg
        assert recall > 0.95 and precision > 0.9


def test_planar_beats_eight_point_near_the_key_image():
    # Baselines 0.1-0.3 m, 0.5 px noise: measured medians (e_cx, e_tx) 2.7, 2.9 deg (planar) vs
    # 3.6, 4.0 deg (eight-point); the ratio is 0.6-0.8 over other seeds.
    errors = median_errors(200, (0.1, 0.3), 0.0, seed=12)
    np.testing.assert_array_less(errors["planar"][:2], 0.85 * errors["eight-point"][:2])
    # With 30% outliers the gap widens (measured 7.9 vs 22 deg).
    errors = median_errors(40, (0.1, 0.3), 0.3, seed=12)
    np.testing.assert_array_less(errors["planar"][:2], 0.5 * errors["eight-point"][:2])


def test_the_planar_estimator_holds_where_the_parallax_is_little_above_the_noise():
    """paper-sim's points memory of a generated 80 m path: keys 1 m apart at 0.01-0.02 rad of
    parallax, the threshold 0.035 rad. Every minimal sample's E is poor there, and a refit of the
    winner's inliers can leave its basin: before the azimuth scan and the local optimisation's
    rules, 8 of the 83 consecutive key pairs gave epipoles 10 to 87 deg off the truth's. Since, over
    14 such paths (744 pairs, bench/bench_geometry.py): at most 3.8 deg, p99 2.5 deg."""
    path = build_path(random_path(np.random.default_rng([6, 2]), (30.0, 80.0), name="generated-6"))
    world = with_landmarks_around_path(WorldSpec("corridor", 0, 2.7), path)
    memory = points_memory(world, path, PAPER, 1.0, 0.5, np.random.default_rng(0))
    frontend, poses = memory.make_frontend(), memory.poses("true")
    error_deg = [
        np.degrees(
            np.arctan(frontend.relate(a.view, b.view, np.random.default_rng(i)).epipolar.e_cx)
            - np.arctan(true_epipoles(poses[i - 1], poses[i])[0])
        )
        for i, (a, b) in enumerate(zip(memory.keys, memory.keys[1:]), start=1)
    ]
    assert len(error_deg) == 83 and np.max(np.abs(error_deg)) < 6.0


@pytest.mark.parametrize("estimator", ESTIMATORS)
def test_same_seed_same_result(estimator):
    xc, xt, _ = scene(np.random.default_rng(3), polar_pose(-1.0, 0.2, 0.1), noise_px=0.5, outlier_fraction=0.3)
    runs = [estimate(xc, xt, estimator, rng=5) for _ in range(2)]
    assert runs[0].E.tobytes() == runs[1].E.tobytes()
    assert runs[0].inliers.tobytes() == runs[1].inliers.tobytes()
    assert runs[0].parallax_rad == runs[1].parallax_rad
    with pytest.raises(ValueError):  # results are frozen, arrays included
        runs[0].E[0, 0] = 1.0


def test_noisy_pure_rotation_is_flagged_by_the_parallax():
    """Without baseline the noise decides the epipole: no error, but a parallax far below the guard."""
    rng = np.random.default_rng(4)
    xc, xt, _ = scene(rng, (0.0, 0.0, 0.3), noise_px=0.5)
    for estimator in ESTIMATORS:
        result = estimate(xc, xt, estimator, rng)
        assert np.isfinite([result.e_cx, result.e_tx]).all()
        assert result.parallax_rad < 0.02  # the controller's guard is 0.05 rad
    xc, xt, _ = scene(rng, polar_pose(-1.0, 0.1, 0.3), noise_px=0.5)
    assert estimate(xc, xt, rng=rng).parallax_rad > 0.05


# --- degenerate input ------------------------------------------------------------------------
def exact_views(p_target: np.ndarray, pose=(0.3, -1.0, 0.2)) -> tuple[np.ndarray, np.ndarray]:
    p_current, _ = to_views(p_target, pose)
    return unit(p_current), unit(p_target)


_r = np.random.default_rng(0)
_u, _v, _w = _r.uniform(-5, 5, 60), _r.uniform(-1.5, 1.0, 60), _r.uniform(2, 8, 60)
DEGENERATE = {
    "pure rotation": exact_views(np.column_stack([_u, _v, _w]), (0.0, 0.0, 0.3)),
    "points at camera height": exact_views(np.column_stack([_u, 0 * _v, _w])),
    "points on one line": exact_views(np.column_stack([1 + _u, 0.5 - 0.3 * _u, 4 + 2 * _u])),
    "points on one wall": exact_views(np.column_stack([_u, _v, 5.0 + 0.5 * _u])),
}


@pytest.mark.parametrize("estimator", ESTIMATORS)
@pytest.mark.parametrize("case", sorted(DEGENERATE))
def test_degenerate_configurations_raise(estimator, case):
    xc, xt = DEGENERATE[case]
    with pytest.raises(GeometryError, match="degenerate matches"):
        estimate(xc, xt, estimator)


def test_any_plane_is_degenerate_for_the_eight_point_only():
    xc, xt = exact_views(np.column_stack([_u, np.full(60, 1.0), _w]))  # the floor
    with pytest.raises(GeometryError, match="degenerate matches"):
        estimate(xc, xt, "eight-point")
    result = estimate(xc, xt, "planar")
    assert result.e_cx == pytest.approx(closed_forms(0.3, -1.0, 0.2)[0], abs=1e-9)


@pytest.mark.parametrize("estimator", ESTIMATORS)
def test_too_few_matches_raise(estimator):
    xc, xt, _ = scene(np.random.default_rng(1), polar_pose(-1.0, 0.0, 0.0))
    m = MIN_MATCHES[estimator]
    estimate(xc[:m], xt[:m], estimator)
    with pytest.raises(GeometryError, match=f"needs at least {m} matches, got {m - 1}"):
        estimate(xc[: m - 1], xt[: m - 1], estimator)


def test_vertical_motion_has_no_epipole_abscissa():
    p_target = unit(np.random.default_rng(3).normal(size=(50, 3))) * 5.0
    xc, xt = unit(p_target - [0.0, 1.0, 0.0]), unit(p_target)  # the camera moved straight up
    with pytest.raises(GeometryError, match="epipole is vertical"):
        estimate(xc, xt, "eight-point")


def test_inconsistent_matches_raise():
    rng = np.random.default_rng(2)
    xc, xt = unit(rng.normal(size=(8, 3))), unit(rng.normal(size=(8, 3)))
    # 8 random pairs: the exact 8-point fit loses them once projected to rank 2.
    with pytest.raises(GeometryError, match="agree on an essential matrix"):
        estimate(xc, xt, "eight-point", rng, threshold_rad=1e-6)


@pytest.mark.parametrize(
    "xc, xt, message",
    [
        (np.ones((10, 3)), np.ones((9, 3)), "two \\(N, 3\\) arrays"),
        (np.ones((10, 2)), np.ones((10, 2)), "two \\(N, 3\\) arrays"),
        (np.full((10, 3), np.nan), np.ones((10, 3)), "finite"),
    ],
)
def test_malformed_bearings_raise(xc, xt, message):
    with pytest.raises(GeometryError, match=message):
        estimate(xc, xt)
    with pytest.raises(GeometryError, match=message):
        derotated_error(xc, xt, np.eye(3))


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"estimator": "five-point"}, "unknown essential-matrix estimator"),
        ({"threshold_rad": 0.0}, "threshold must be positive"),
        ({"n_hypotheses": 0}, "hypothesis count"),
    ],
)
def test_bad_options_raise_config_error(kwargs, message):
    xc, xt, _ = scene(np.random.default_rng(1), polar_pose(-1.0, 0.0, 0.0), n=20)
    with pytest.raises(ConfigError, match=message):
        estimate(xc, xt, **kwargs)


def test_default_threshold_is_two_pixels_at_the_centre():
    # method.md: 2 (1 + xi) / fx, about 0.03 rad for the paper camera; 1 px at the centre is the
    # angle between the lifts of neighbouring pixels.
    centre = np.array([[PAPER.cx, PAPER.cy], [PAPER.cx + 2.0, PAPER.cy]])
    bearings, _ = PAPER.lift(centre)
    assert pytest.approx(np.arccos(bearings[0] @ bearings[1]), rel=1e-3) == THRESHOLD
    assert 0.03 < THRESHOLD < 0.04


# --- rotations and parallax ------------------------------------------------------------------
@settings(max_examples=40, deadline=None)
@given(axis=vector, turn=st.floats(-np.pi, np.pi), seed=st.integers(0, 2**32 - 1))
def test_kabsch_recovers_a_pure_rotation(axis, turn, seed):
    assume(np.linalg.norm(axis) > 0.1)
    R = rotation(axis, turn)
    xt = unit(np.random.default_rng(seed).normal(size=(20, 3)))
    xc = xt @ R.T
    np.testing.assert_allclose(kabsch_rotation(xc, xt), R, atol=1e-9)
    assert derotated_parallax(xc, xt) < 1e-7
    raw = np.median(np.arccos(np.clip(np.sum(xc * xt, axis=1), -1.0, 1.0)))
    assert derotated_error(xc, xt, np.eye(3)) == pytest.approx(raw, abs=1e-7)


def test_derotated_error_removes_the_rotation_not_the_translation():
    rng = np.random.default_rng(6)
    pose = polar_pose(-1.0, 0.2, 0.4)
    xc, xt, _ = scene(rng, pose)
    result = estimate(xc, xt, rng=rng)
    raw = derotated_error(xc, xt, np.eye(3))
    derotated = derotated_error(xc, xt, result.R_cur_from_target)
    assert derotated < 0.5 * raw  # the 0.4 rad turn dominates the raw image error
    assert derotated > 0.05  # the 1 m baseline's parallax stays
    assert result.parallax_rad == pytest.approx(derotated, rel=0.1)  # Kabsch or E: the same rotation


def test_kabsch_needs_two_non_parallel_bearings():
    with pytest.raises(GeometryError, match="at least 2 matches"):
        kabsch_rotation(np.array([[0.0, 0.0, 1.0]]), np.array([[0.0, 0.0, 1.0]]))
    with pytest.raises(GeometryError, match="parallel"):
        kabsch_rotation(np.tile([0.0, 0.0, 1.0], (5, 1)), np.tile([0.0, 1.0, 0.0], (5, 1)))
    with pytest.raises(GeometryError, match="at least 1 match"):
        derotated_error(np.empty((0, 3)), np.empty((0, 3)), np.eye(3))


@settings(max_examples=40, deadline=None)
@given(st.integers(1, 400), st.integers(0, 2**32 - 1), st.booleans())
def test_median_is_numpys_bit_for_bit(n, seed, with_nan):
    values = np.random.default_rng(seed).normal(size=n)
    if with_nan:
        values[n // 3] = np.nan
    expected = float(np.median(values))
    got = _median(values.copy())
    assert got == expected or (np.isnan(got) and np.isnan(expected))
