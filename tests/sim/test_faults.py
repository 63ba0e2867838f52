"""The faults of the repeat (issue 6): their settings, and what each one does to a frame, an
image, the projected points and a view, on real cameras and the real front end."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from visnav_cli.errors import ConfigError
from visnav_cli.io.camera_files import read_camera
from visnav_cli.sim.faults import FaultConfig, FaultInjector
from visnav_cli.vision.perception import Frontend

PAPER = read_camera("paper-sim")  # tiny valid disk: the occluder's field is a part of the width
PINHOLE = read_camera("pinhole-640x480")  # every pixel valid


def injector(camera=PINHOLE, seed: int = 0, **faults) -> FaultInjector:
    return FaultInjector(FaultConfig(**faults), camera, np.random.default_rng(seed))


def texture(camera, seed: int = 0) -> np.ndarray:
    """A smooth random grey image (H, W) uint8 with plenty of corners."""
    noise = cv2.GaussianBlur(np.random.default_rng(seed).standard_normal((camera.height, camera.width)), (0, 0), 1.5)
    return np.clip(128.0 + 50.0 * noise / noise.std(), 0, 255).astype(np.uint8)


def points_view(camera=PAPER, n: int = 200, seed: int = 0):
    """A points-mode view of n random valid pixels (off the integer grid) with shuffled ids."""
    rng = np.random.default_rng(seed)
    flat = rng.choice(np.flatnonzero(camera.valid_mask().ravel()), n, replace=False)
    uv_px = np.stack([flat % camera.width, flat // camera.width], axis=1) + rng.uniform(-0.3, 0.3, (n, 2))
    return Frontend(camera).view_from_points(uv_px, rng.permutation(n) + 100)


def field_columns(camera) -> tuple[int, int]:
    """[left, right) of the columns holding valid pixels."""
    columns = np.flatnonzero(camera.valid_mask().any(axis=0))
    return int(columns[0]), int(columns[-1]) + 1


def band_of(inj: FaultInjector, stamp_ns: int) -> tuple[int, int]:
    """The occluder's columns [u0, u1) read off a black image (its texture is never a black column)."""
    black = np.zeros((inj.camera.height, inj.camera.width), np.uint8)
    changed = np.flatnonzero(np.any(inj.image(black, stamp_ns) != 0, axis=0))
    assert changed.size and np.array_equal(changed, np.arange(changed[0], changed[-1] + 1))  # one band
    return int(changed[0]), int(changed[-1]) + 1


# ------------------------------------------------------------------------------ settings


@pytest.mark.parametrize(
    "name, value",
    [
        ("drop_rate", 1.5),
        ("starve_rate", -0.1),
        ("occluder_width", 2.0),
        ("gain", 0.0),
        ("gamma", -1.0),
        ("patch_level", -1.0),
        ("blur_px", -1.0),
        ("starve_features", -1),
        ("patch_center", (1.5, 0.0)),
        ("outlier_fraction", 1.1),
        ("occluder_speed", 0.0),
        ("patch_sigma", 0.0),
        ("drop_rate", float("nan")),
    ],
)
def test_out_of_range_fault_settings_raise(name, value):
    with pytest.raises(ConfigError, match=f"faults.{name}"):
        FaultConfig(**{name: value})


@pytest.mark.parametrize(
    "name, value, fault",
    [
        ("starve_features", 3, "starve_rate"),
        ("occluder_speed", 0.5, "occluder_width"),
        ("patch_center", (0.5, 0.5), "patch_level"),
        ("patch_sigma", 0.3, "patch_level"),
    ],
)
def test_a_setting_of_a_fault_that_does_not_act_raises(name, value, fault):
    with pytest.raises(ConfigError, match=f"faults.{name} has no effect without faults.{fault}"):
        FaultConfig(**{name: value})
    active = {"starve_rate": 0.2, "occluder_width": 0.3, "patch_level": 80.0}[fault]
    assert name in FaultConfig(**{name: value, fault: active}).active


def test_active_and_image_only_name_the_faults_that_act():
    assert FaultConfig().active == () and FaultConfig().image_only == ()
    assert FaultConfig(drop_rate=0.0, gain=1.0).active == ()  # set to the defaults: no fault
    c = FaultConfig(blur_px=3.0, drop_rate=0.3, gain=1.2, occluder_width=0.2, outlier_fraction=0.1)
    assert c.active == ("drop_rate", "occluder_width", "gain", "blur_px", "outlier_fraction")  # field order
    assert c.image_only == ("gain", "blur_px")  # the occluder also hides points: not image-only
    assert FaultConfig(gamma=0.7, patch_level=40.0, starve_rate=0.2).image_only == ("gamma", "patch_level")
    assert FaultConfig(starve_rate=0.2, starve_features=3).image_only == ()


# ------------------------------------------------------------------------------ no fault


def test_no_fault_leaves_frames_images_points_and_views_untouched():
    inj = injector(PAPER)
    gray = texture(PAPER)
    out = inj.image(gray, 123_000_000)
    assert out.dtype == np.uint8 and out.tobytes() == gray.tobytes()
    view = points_view()
    assert inj.view(view) is view
    uv_px, ids = view.uv_px.copy(), view.ids.copy()
    kept_uv, kept_ids = inj.points(uv_px, ids, 5_000_000_000)
    assert np.array_equal(kept_uv, uv_px) and np.array_equal(kept_ids, ids)
    assert not any(inj.dropped() for _ in range(200))


# ------------------------------------------------------------------------------ images


@pytest.mark.parametrize("gain, gamma", [(1.6, 0.7), (0.5, 1.5), (1.0, 2.0), (1.3, 1.0)])
def test_gain_and_gamma_map_grey_levels(gain, gamma):
    levels = np.arange(256, dtype=np.uint8)
    ramp = np.resize(levels, (PINHOLE.height, PINHOLE.width)).astype(np.uint8)  # every level, every row
    out = injector(gain=gain, gamma=gamma).image(ramp, 0)
    expected = 255.0 * np.minimum(gain * ramp / 255.0, 1.0) ** gamma  # grey = 255 (gain grey / 255) ** gamma
    assert np.all(np.abs(out - expected) <= 0.5 + 1e-9)
    saturated = ramp >= 255.0 / gain
    assert np.all(out[saturated] == 255) and np.all(out[ramp == 0] == 0)


def test_a_few_grey_levels_by_hand():
    row = np.array([[0, 64, 100, 128, 200, 255]], np.uint8).repeat(PINHOLE.height, 0)
    row = np.pad(row, ((0, 0), (0, PINHOLE.width - row.shape[1])))
    assert injector(gamma=2.0).image(row, 0)[0, :6].tolist() == [0, 16, 39, 64, 157, 255]  # 255 (x/255)^2
    assert injector(gain=2.0).image(row, 0)[0, :6].tolist() == [0, 128, 200, 255, 255, 255]  # 2x, saturated
    assert injector(gain=0.5, gamma=1.5).image(row, 0)[0, 5] == 90  # 255 0.5^1.5 = 90.2


def test_the_bright_patch_raises_the_centre_and_not_a_far_corner():
    w, h = PINHOLE.width, PINHOLE.height
    centre = round(0.4 * h), round(0.3 * w)  # (v, u) of patch_center (0.3, 0.4)
    out = injector(patch_level=80.0, patch_center=(0.3, 0.4)).image(np.full((h, w), 100, np.uint8), 0)
    assert abs(int(out[centre]) - 180) <= 1
    assert out[h - 1, w - 1] == 100 and out[0, w - 1] == 100
    along = out[centre[0], centre[1] :].astype(int)  # falls off away from the centre
    assert np.all(np.diff(along) <= 0) and along[0] > along[100] > along[-1]
    bright = injector(patch_level=80.0, patch_center=(0.3, 0.4)).image(np.full((h, w), 220, np.uint8), 0)
    assert bright[centre] == 255  # saturates, never wraps around


def test_blur_smooths_along_the_rows_and_keeps_the_mean():
    gray = texture(PINHOLE)
    out = injector(blur_px=9.0).image(gray, 0)

    def row_energy(img):
        return float(np.mean(np.diff(img.astype(float), axis=1) ** 2))

    assert row_energy(out) < 0.3 * row_energy(gray)
    assert abs(float(out.mean()) - float(gray.mean())) < 1.0
    rows = np.repeat(gray[:, :1], PINHOLE.width, axis=1)  # constant along every row: nothing to blur
    assert np.array_equal(injector(blur_px=9.0).image(rows, 0), rows)
    assert np.array_equal(injector(blur_px=1.0).image(gray, 0), gray)  # 1 px: no blur


def test_the_occluder_is_a_band_in_the_field_that_moves_with_the_stamp_and_wraps():
    left, right = field_columns(PAPER)
    width = round(0.2 * (right - left))
    inj = injector(PAPER, seed=3, occluder_width=0.2, occluder_speed=1.0)  # one field width per second
    period = right - left + width  # columns travelled before the band comes round again
    bands = [band_of(inj, k * 100_000_000) for k in range(30)]
    u0 = np.array([b[0] for b in bands])
    assert all(u1 - b0 == width for b0, u1 in bands)
    assert np.all(u0 < right) and np.all(u0 + width > left)  # always over the field of view
    shift = np.array([round(k * 0.1 * (right - left)) for k in range(30)])
    assert np.array_equal((u0 - u0[0]) % period, shift % period)
    assert np.any(np.diff(u0) < 0) and np.all(np.diff(u0)[np.diff(u0) > 0] == np.diff(shift)[np.diff(u0) > 0])
    black = np.zeros((PAPER.height, PAPER.width), np.uint8)
    first = inj.image(black, 0)[:, u0[0] : u0[0] + width]
    assert first.std() > 20  # a textured band ...
    assert np.array_equal(inj.image(black, 700_000_000)[:, u0[7] : u0[7] + width], first)  # ... that moves as one
    gray = texture(PAPER)
    out = inj.image(gray, 0)
    outside = np.ones(PAPER.width, bool)
    outside[bands[0][0] : bands[0][1]] = False
    assert np.array_equal(out[:, outside], gray[:, outside])  # the rest of the image is untouched


def test_the_occluder_hides_exactly_the_points_behind_it():
    inj = injector(PAPER, seed=1, occluder_width=0.3, occluder_speed=0.5)
    u = np.arange(0.0, PAPER.width, 0.5)
    uv_px = np.stack([u, np.full_like(u, 240.0)], axis=1)
    ids = np.arange(len(u)) + 7
    for stamp_ns in (0, 700_000_000, 2_300_000_000):
        u0, u1 = band_of(inj, stamp_ns)
        kept_uv, kept_ids = inj.points(uv_px, ids, stamp_ns)
        seen = (u < u0) | (u >= u1)
        assert np.array_equal(kept_uv, uv_px[seen]) and np.array_equal(kept_ids, ids[seen])
        assert np.count_nonzero(~seen) == 2 * (u1 - u0)


# ------------------------------------------------------------------------------ views


def test_starving_keeps_exactly_starve_features_rows_of_a_points_view():
    view = points_view()
    starved = injector(PAPER, starve_rate=1.0, starve_features=6).view(view)
    assert len(starved) == 6 and starved.bearings.shape == (6, 3) and starved.ids.shape == (6,)
    rows = np.searchsorted(view.ids, starved.ids)  # the kept rows of the original view
    assert np.array_equal(view.ids[rows], starved.ids) and np.all(np.diff(starved.ids) > 0)
    assert np.array_equal(starved.uv_px, view.uv_px[rows]) and np.array_equal(starved.bearings, view.bearings[rows])
    few = points_view(n=5)
    assert injector(PAPER, starve_rate=1.0, starve_features=6).view(few) is few  # already starved
    assert len(injector(PAPER, starve_rate=1.0, starve_features=0).view(view)) == 0


def test_starving_keeps_exactly_starve_features_rows_of_an_images_view():
    view = Frontend(PINHOLE).view_from_image(texture(PINHOLE))
    assert len(view) > 100
    starved = injector(starve_rate=1.0, starve_features=9).view(view)
    f, original = starved.features, view.features
    assert len(starved) == len(f) == 9 and starved.ids is None
    rows = [int(np.flatnonzero(np.all(view.uv_px == uv, axis=1))[0]) for uv in starved.uv_px]
    assert len(set(rows)) == 9 and rows == sorted(rows)
    assert np.array_equal(f.uv_px, starved.uv_px) and np.array_equal(starved.bearings, view.bearings[rows])
    assert np.array_equal(f.descriptors, original.descriptors[rows]) and np.array_equal(f.scores, original.scores[rows])
    assert f.kind == original.kind


def test_starving_acts_on_about_starve_rate_of_the_frames():
    view = points_view()
    inj = injector(PAPER, starve_rate=0.25, starve_features=6)
    starved = sum(len(inj.view(view)) == 6 for _ in range(1000))
    assert 200 <= starved <= 300  # binomial sd 14


def test_outliers_move_every_feature_or_none():
    view = points_view()
    moved = injector(PAPER, outlier_fraction=1.0).view(view)
    assert len(moved) == len(view) and np.array_equal(moved.ids, view.ids)
    assert np.all(np.any(moved.uv_px != view.uv_px, axis=1))  # every row moved
    assert np.array_equal(moved.uv_px, np.round(moved.uv_px))  # to pixels ...
    u, v = moved.uv_px.astype(int).T
    assert np.all(PAPER.valid_mask()[v, u])  # ... that see the world
    assert np.allclose(moved.bearings, PAPER.lift(moved.uv_px)[0])  # re-lifted
    assert np.allclose(np.linalg.norm(moved.bearings, axis=1), 1.0)
    assert injector(PAPER, outlier_fraction=0.0).view(view) is view
    half = injector(PAPER, outlier_fraction=0.5).view(view)
    changed = np.any(half.uv_px != view.uv_px, axis=1)
    assert 0.35 < changed.mean() < 0.65
    assert np.array_equal(half.bearings[~changed], view.bearings[~changed])


def test_outliers_in_an_images_view_keep_the_descriptors():
    view = Frontend(PINHOLE).view_from_image(texture(PINHOLE))
    moved = injector(outlier_fraction=1.0).view(view)
    assert np.all(np.any(moved.uv_px != view.uv_px, axis=1))
    assert np.allclose(moved.bearings, PINHOLE.lift(moved.uv_px)[0])
    assert np.array_equal(moved.features.descriptors, view.features.descriptors)  # the match is kept, misplaced


# ------------------------------------------------------------------------------ frames, determinism


@pytest.mark.parametrize("rate, low, high", [(0.0, 0, 0), (1.0, 2000, 2000), (0.3, 520, 680)])  # sd 20 at 0.3
def test_drop_rate_drops_that_share_of_the_frames(rate, low, high):
    inj = injector(drop_rate=rate)
    assert low <= sum(inj.dropped() for _ in range(2000)) <= high


def every_fault(seed: int) -> tuple:
    inj = injector(
        PAPER,
        seed=seed,
        drop_rate=0.3,
        starve_rate=0.3,
        starve_features=5,
        occluder_width=0.3,
        gain=1.2,
        gamma=0.8,
        patch_level=30.0,
        blur_px=3.0,
        outlier_fraction=0.2,
    )
    gray, view = texture(PAPER), points_view()
    uv_px = np.stack([np.arange(640.0), np.full(640, 200.0)], axis=1)
    stamps_ns = [k * 100_000_000 for k in range(20)]
    return tuple(
        (
            inj.dropped(),
            inj.image(gray, t).tobytes(),
            inj.points(uv_px, np.arange(640), t)[1].tobytes(),
            inj.view(view).uv_px.tobytes(),
        )
        for t in stamps_ns
    )


def test_the_same_seed_gives_the_same_faults():
    assert every_fault(5) == every_fault(5)
    assert every_fault(5) != every_fault(6)
