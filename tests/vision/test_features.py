"""Harris + ZNCC and ORB features on small synthetic textures with known motion."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from visnav_cli.camera.unified import UnifiedCamera
from visnav_cli.errors import ConfigError, FeatureError
from visnav_cli.io.config import build
from visnav_cli.vision.features import FeatureConfig, Features, detect, match, normalise_patches, radial_patches

pytestmark = pytest.mark.numeric  # Harris, ZNCC and ORB run OpenCV's SIMD code

KINDS = ("harris-zncc", "orb")
#: Position error tolerated per front end: Harris corners sit on pixels; ORB's coarse
#: pyramid levels quantise keypoints to 1.2**7 ~ 3.6 px.
TOLERANCE_PX = {"harris-zncc": 1.0, "orb": 3.0}
SHIFT_PX = np.array([7.0, -4.0])


def texture(seed: int, shape=(240, 320), low=30, high=200) -> np.ndarray:
    """(H, W) uint8 seeded multi-scale blob texture with intensities in [low, high]."""
    rng = np.random.default_rng(seed)
    image = np.zeros(shape, np.float32)
    for sigma in (1.0, 2.0, 4.0):
        image += sigma * cv2.GaussianBlur(rng.standard_normal(shape).astype(np.float32), (0, 0), sigma)
    return cv2.normalize(image, None, low, high, cv2.NORM_MINMAX).astype(np.uint8)


def shifted_pair(seed: int, shape=(240, 320)) -> tuple[np.ndarray, np.ndarray]:
    """Two crops of one texture; a scene point at uv in the first is at uv + SHIFT_PX in the second."""
    du, dv = SHIFT_PX.astype(int)
    margin = 16
    big = texture(seed, (shape[0] + 2 * margin, shape[1] + 2 * margin))
    crop = lambda u0, v0: big[v0 : v0 + shape[0], u0 : u0 + shape[1]]  # noqa: E731
    return crop(margin, margin), crop(margin - du, margin - dv)


def matched_uv(a: Features, b: Features, config: FeatureConfig):
    matches = match(a, b, config)
    return a.uv_px[matches.pairs[:, 0]], b.uv_px[matches.pairs[:, 1]], matches


def raw_patches(image: np.ndarray, uv_px: np.ndarray, size: int) -> np.ndarray:
    h = size // 2
    return np.array([image[v - h : v + h + 1, u - h : u + h + 1] for u, v in uv_px.astype(int)], float)


@pytest.mark.parametrize("kind", KINDS)
def test_matches_recover_a_known_shift(kind):
    config = FeatureConfig(kind=kind, max_features=300)
    image_a, image_b = shifted_pair(1)
    uv_a, uv_b, _ = matched_uv(detect(image_a, None, config), detect(image_b, None, config), config)
    error_px = np.linalg.norm(uv_a + SHIFT_PX - uv_b, axis=1)
    assert len(error_px) >= 150
    assert np.mean(error_px <= TOLERANCE_PX[kind]) > 0.9


def test_harris_zncc_recovers_a_known_homography():
    config = FeatureConfig(max_features=300)
    image = texture(2)
    homography = np.array([[1.02, 0.03, 3.0], [-0.02, 0.99, 2.0], [1e-5, 2e-5, 1.0]])
    warped = cv2.warpPerspective(image, homography, image.shape[::-1], borderMode=cv2.BORDER_REFLECT)
    uv_a, uv_b, _ = matched_uv(detect(image, None, config), detect(warped, None, config), config)
    true_b = cv2.perspectiveTransform(uv_a[None], homography)[0]
    assert len(uv_a) >= 150
    assert np.mean(np.linalg.norm(true_b - uv_b, axis=1) <= 1.0) > 0.9


@pytest.mark.parametrize("kind, patch_px", [("harris-zncc", 11), ("harris-zncc", 21), ("orb", 31)])
def test_every_patch_lies_inside_the_camera_valid_mask(kind, patch_px):
    camera = UnifiedCamera(320, 240, xi=1.4, fx=100.0, fy=100.0, cx=160.0, cy=120.0)
    mask = camera.valid_mask()
    assert 0.2 < mask.mean() < 0.9  # a disk inside the sensor: the mask matters
    image = texture(3)
    config = FeatureConfig(kind=kind, patch_size=patch_px if kind == "harris-zncc" else 11)
    uv_px = np.rint(detect(image, mask, config).uv_px).astype(int)
    h = patch_px // 2
    assert len(uv_px) >= 50
    assert all(mask[v - h : v + h + 1, u - h : u + h + 1].all() for u, v in uv_px)
    assert all(u - h >= 0 and v - h >= 0 for u, v in uv_px)
    unmasked = np.rint(detect(image, None, config).uv_px).astype(int)
    assert not mask[unmasked[:, 1], unmasked[:, 0]].all()


@pytest.mark.parametrize("radius_px", [2, 8])
def test_corners_keep_the_minimum_spacing(radius_px):
    config = FeatureConfig(min_spacing_px=radius_px, max_features=2000)
    uv_px = detect(texture(4), None, config).uv_px
    apart_px = np.abs(uv_px[:, None] - uv_px[None]).max(axis=2) + np.diag(np.full(len(uv_px), np.inf))
    assert len(uv_px) >= 100
    assert apart_px.min() > radius_px
    dense = detect(texture(4), None, FeatureConfig(min_spacing_px=1, max_features=2000)).uv_px
    assert (np.abs(dense[:, None] - dense[None]).max(axis=2) + np.diag(np.full(len(dense), np.inf))).min() <= 2


def test_tied_maxima_of_symmetric_blobs_give_one_corner_each():
    image = np.full((100, 100), 50, np.uint8)
    for v0 in range(20, 100, 20):
        for u0 in range(20, 100, 20):
            image[v0 : v0 + 2, u0 : u0 + 2] = 200  # 2x2 dots: four equal Harris maxima each
    uv_px = detect(image, None, FeatureConfig(min_spacing_px=5)).uv_px
    assert len(uv_px) == 16
    assert np.all(np.abs(uv_px - (np.rint((uv_px - 20) / 20) * 20 + 20.5)) <= 1.5)


def test_max_features_keeps_the_strongest():
    image = texture(5)
    many = detect(image, None, FeatureConfig(max_features=400))
    few = detect(image, None, FeatureConfig(max_features=50))
    assert len(many) == 400 and len(few) == 50
    assert np.all(np.diff(many.scores) <= 0)
    np.testing.assert_array_equal(few.uv_px, many.uv_px[:50])


@pytest.mark.parametrize("gain, offset", [(1.25, 20.0), (0.6, 5.0)])
def test_zncc_is_invariant_to_gain_and_offset(gain, offset):
    config = FeatureConfig(max_features=300)
    image = texture(6, low=30, high=170)
    relit = np.clip(np.rint(gain * image.astype(float) + offset), 0, 255).astype(np.uint8)
    a, b = detect(image, None, config), detect(relit, None, config)
    uv_a, uv_b, matches = matched_uv(a, b, config)
    same_place = np.all(uv_a == uv_b, axis=1)
    assert len(uv_a) > 0.9 * len(a) and same_place.mean() > 0.95
    assert np.all(matches.scores[same_place] > 0.99)


def test_match_scores_are_the_zncc_of_the_image_patches():
    config = FeatureConfig(max_features=200)
    image_a, image_b = shifted_pair(7)
    image_b = image_b // 2 + 40
    uv_a, uv_b, matches = matched_uv(detect(image_a, None, config), detect(image_b, None, config), config)
    patches_a, patches_b = raw_patches(image_a, uv_a, 11), raw_patches(image_b, uv_b, 11)
    expected = [np.corrcoef(p.ravel(), q.ravel())[0, 1] for p, q in zip(patches_a, patches_b)]
    assert len(expected) >= 100
    np.testing.assert_allclose(matches.scores, expected, atol=1e-5)


def test_matches_are_exactly_the_mutual_best_pairs_above_threshold():
    config = FeatureConfig(max_features=80, zncc_min=0.5)
    image_a, image_b = shifted_pair(8)
    image_b = np.clip(image_b + np.random.default_rng(0).normal(0, 12, image_b.shape), 0, 255).astype(np.uint8)
    a, b = detect(image_a, None, config), detect(image_b, None, config)
    patches = np.concatenate([raw_patches(image_a, a.uv_px, 11), raw_patches(image_b, b.uv_px, 11)])
    zncc = np.corrcoef(patches.reshape(len(patches), -1))[: len(a), len(a) :]
    expected = {
        (i, j)
        for i in range(len(a))
        for j in range(len(b))
        if zncc[i, j] >= 0.5 and zncc[i, j] == zncc[i].max() and zncc[i, j] == zncc[:, j].max()
    }
    found = set(map(tuple, match(a, b, config).pairs.tolist()))
    assert len(expected) >= 20
    assert found == expected


def test_orb_matches_equal_opencv_brute_force_with_cross_check():
    config = FeatureConfig(kind="orb", max_features=300, orb_max_hamming=256)
    image_a, image_b = shifted_pair(9)
    a, b = detect(image_a, None, config), detect(image_b, None, config)
    opencv = cv2.BFMatcher(cv2.NORM_HAMMING, crossCheck=True).match(a.descriptors, b.descriptors)
    expected = {(m.queryIdx, m.trainIdx) for m in opencv}
    assert len(expected) >= 100
    assert set(map(tuple, match(a, b, config).pairs.tolist())) == expected


@pytest.mark.parametrize("kind", KINDS)
def test_search_window_bounds_the_displacement(kind):
    image_a, image_b = shifted_pair(10)
    counts = {}
    for window_px in (12.0, 5.0):  # the true shift is about 8.1 px
        config = FeatureConfig(kind=kind, max_features=300, max_shift_px=window_px)
        uv_a, uv_b, _ = matched_uv(detect(image_a, None, config), detect(image_b, None, config), config)
        assert np.all(np.linalg.norm(uv_b - uv_a, axis=1) <= window_px)
        counts[window_px] = len(uv_a)
        if window_px == 12.0:
            correct = np.linalg.norm(uv_a + SHIFT_PX - uv_b, axis=1) <= TOLERANCE_PX[kind]
            assert len(correct) >= 150 and correct.mean() > 0.9
    assert counts[5.0] < 0.2 * counts[12.0]


@pytest.mark.parametrize("kind", KINDS)
def test_images_without_features_give_empty_results(kind):
    config = FeatureConfig(kind=kind)
    full = detect(texture(11), None, config)
    descriptor_width = full.descriptors.shape[1]
    for gray, mask in (
        (np.zeros((240, 320), np.uint8), None),
        (texture(11), np.zeros((240, 320), bool)),
        (texture(11)[:5, :5], None),
        (np.zeros((0, 0), np.uint8), None),
    ):
        empty = detect(gray, mask, config)
        assert len(empty) == 0
        assert empty.uv_px.shape == (0, 2) and empty.scores.shape == (0,)
        assert empty.descriptors.shape == (0, descriptor_width)
        for a, b in ((empty, full), (full, empty), (empty, empty)):
            matches = match(a, b, config)
            assert matches.pairs.shape == (0, 2) and matches.scores.shape == (0,)


@pytest.mark.parametrize("kind", KINDS)
def test_detect_and_match_are_deterministic_and_read_only(kind):
    config = FeatureConfig(kind=kind)
    image_a, image_b = shifted_pair(12)
    runs = [(detect(image_a, None, config), detect(image_b, None, config)) for _ in range(2)]
    (a1, b1), (a2, b2) = runs
    for x, y in ((a1, a2), (b1, b2)):
        np.testing.assert_array_equal(x.uv_px, y.uv_px)
        np.testing.assert_array_equal(x.descriptors, y.descriptors)
    np.testing.assert_array_equal(match(a1, b1, config).pairs, match(a2, b2, config).pairs)
    with pytest.raises(ValueError):
        a1.uv_px[0, 0] = 1.0


@pytest.mark.parametrize(
    "gray, mask, message",
    [
        (np.zeros((10, 10), np.float32), None, "2-D uint8"),
        (np.zeros((10, 10, 3), np.uint8), None, "2-D uint8"),
        ([[0, 1], [2, 3]], None, "2-D uint8"),
        (np.zeros((10, 10), np.uint8), np.ones((10, 11), bool), "mask shape"),
    ],
)
def test_detect_rejects_bad_input(gray, mask, message):
    with pytest.raises(FeatureError, match=message):
        detect(gray, mask, FeatureConfig())


def test_match_rejects_features_of_another_front_end_or_patch_size():
    image = texture(13)
    harris, orb = FeatureConfig(), FeatureConfig(kind="orb")
    with pytest.raises(FeatureError, match="cannot match"):
        match(detect(image, None, harris), detect(image, None, orb), harris)
    with pytest.raises(FeatureError, match="cannot match"):
        match(detect(image, None, harris), detect(image, None, harris), orb)
    large = FeatureConfig(patch_size=15)
    with pytest.raises(FeatureError, match="descriptor sizes differ"):
        match(detect(image, None, harris), detect(image, None, large), harris)


@pytest.mark.parametrize(
    "field, value",
    [
        ("kind", "sift"),
        ("patch_size", 10),
        ("patch_size", 1),
        ("zncc_min", 0.0),
        ("zncc_min", 1.5),
        ("max_features", 0),
        ("min_spacing_px", 0),
        ("harris_quality", 1.0),
        ("harris_k", 0.3),
        ("harris_block_size", 1),
        ("orb_max_hamming", 257),
        ("max_shift_px", 0.0),
    ],
)
def test_config_rejects_out_of_range_values(field, value):
    with pytest.raises(ConfigError, match=field):
        FeatureConfig(**{field: value})


def test_config_builds_from_a_yaml_mapping():
    config = build(FeatureConfig, {"kind": "orb", "max_shift_px": 20, "patch_size": 9}, "features")
    assert config == FeatureConfig(kind="orb", max_shift_px=20.0, patch_size=9)
    with pytest.raises(ConfigError, match="features.kind"):
        build(FeatureConfig, {"kind": "sift"}, "features")


patch_batches = st.integers(1, 6).flatmap(lambda n: arrays(np.uint8, (n, 7, 7), elements=st.integers(0, 255)))


@settings(max_examples=60, deadline=None)
@given(patches=patch_batches, gain=st.floats(0.05, 20.0), offset=st.floats(-100.0, 100.0))
def test_zncc_of_normalised_patches(patches, gain, offset):
    vectors = normalise_patches(patches)
    zncc = vectors @ vectors.T
    assert vectors.shape == (len(patches), 49)
    assert np.all(np.abs(zncc) <= 1.0 + 1e-5)
    varying = patches.reshape(len(patches), -1).std(axis=1) > 0
    np.testing.assert_allclose(np.diag(zncc)[varying], 1.0, atol=1e-5)
    np.testing.assert_array_equal(vectors[~varying], 0.0)
    relit = normalise_patches(gain * patches.astype(np.float64) + offset)
    np.testing.assert_allclose(relit, vectors, atol=1e-4)
    if varying.all() and len(patches) > 1:
        expected = np.corrcoef(patches.reshape(len(patches), -1).astype(float))
        np.testing.assert_allclose(zncc, expected, atol=1e-5)


@pytest.mark.parametrize("spacing", [1, 3, 5])
def test_equal_maxima_in_one_square_keep_the_first_as_the_dilation_does(monkeypatch, spacing):
    # small bright squares: their corners tie exactly (symmetry), a few px apart, some in one square
    rng = np.random.default_rng(spacing)
    image = np.full((120, 160), 40, np.uint8)
    for u, v, side in zip(rng.integers(8, 150, 60), rng.integers(8, 110, 60), rng.integers(2, 5, 60)):
        image[v : v + side, u : u + side] = 200
    image[60:, 80:] = texture(5, (60, 80))
    mask = np.ones(image.shape, bool)
    mask[:, :12] = False
    config = FeatureConfig(min_spacing_px=spacing, max_features=2000)
    compared = detect(image, mask, config)
    scores = compared.scores
    assert np.count_nonzero(scores[1:] == scores[:-1]) > 0  # ties survive only apart from each other
    monkeypatch.setattr("visnav_cli.vision.features._MAX_TIED", -1)  # every frame by dilation
    dilated = detect(image, mask, config)
    np.testing.assert_array_equal(compared.uv_px, dilated.uv_px)
    np.testing.assert_array_equal(compared.scores, dilated.scores)
    np.testing.assert_array_equal(compared.descriptors, dilated.descriptors)


# --- radial patches (a camera looking vertically: its image turns with the robot) -------------


def test_radial_patches_turn_with_the_image():
    # a textured image turned 40 deg about a centre: the radial patch of a corner is the patch of
    # the same corner turned; the square patch is not
    rng = np.random.default_rng(4)
    base = cv2.GaussianBlur((rng.random((201, 201)) * 255).astype(np.uint8), (0, 0), 1.5)
    centre = (100.0, 100.0)
    turn = cv2.getRotationMatrix2D(centre, 40.0, 1.0)
    turned = cv2.warpAffine(base, turn, (201, 201), flags=cv2.INTER_LINEAR)
    uv = np.array([[150.0, 100.0], [100.0, 40.0], [60.0, 130.0]])
    uv_turned = np.column_stack([uv, np.ones(3)]) @ turn.T
    a = normalise_patches(radial_patches(base, uv, 11, centre))
    b = normalise_patches(radial_patches(turned, uv_turned, 11, centre))
    zncc = np.sum(a * b, axis=1)
    assert (zncc > 0.9).all(), zncc  # bilinear resampling twice: not exactly 1

    def square(image: np.ndarray, at: np.ndarray) -> np.ndarray:  # the image's own axes: a centre far above
        return normalise_patches(radial_patches(image, at, 11, (float(at[:, 0].mean()), -1e9)))

    assert (np.sum(square(base, uv) * square(turned, uv_turned), axis=1) < 0.8).all()


def test_detect_with_a_radial_centre_keeps_the_corners():
    rng = np.random.default_rng(5)
    gray = cv2.GaussianBlur((rng.random((120, 160)) * 255).astype(np.uint8), (0, 0), 1.2)
    config = FeatureConfig()
    plain = detect(gray, None, config)
    radial = detect(gray, None, config, radial_centre=(79.5, 59.5))
    # the corners whose patch, turned any way (a 17 px square), lies in the image
    u, v = radial.uv_px.T
    assert len(radial) > 0.7 * len(plain)
    assert (u >= 8).all() and (u <= 151).all() and (v >= 8).all() and (v <= 111).all()
    assert ((plain.uv_px < 8) | (plain.uv_px > [151, 111])).any()  # which the square patches' did not need
    assert radial.descriptors.shape == plain.descriptors[: len(radial)].shape
