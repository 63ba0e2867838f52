"""Calibration from chessboards: the real fisheye images, synthetic renders through known
cameras, the robust pass, and every way the input can be unusable."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import cv2
import numpy as np
import pytest

from visnav_cli.camera.calibrate import Board, calibrate, coverage_figure, coverage_image, detect_board
from visnav_cli.camera.kannala_brandt import KannalaBrandtCamera
from visnav_cli.camera.unified import UnifiedCamera, ray_disagreement_px
from visnav_cli.errors import CalibrationError, ConfigError
from visnav_cli.io.camera_files import read_camera
from visnav_cli.sim.chessboard import board_poses, render_views

pytestmark = pytest.mark.numeric  # OpenCV's calibrations are optimisers

REAL = Path(__file__).resolve().parents[2] / ".." / "shared" / "data" / "calibration" / "fisheye-748x480"
BOARD = Board(8, 6, 0.117)


@pytest.fixture(scope="module")
def real():
    """The 15 real fisheye images (pattern 8x6, 117 mm squares) calibrated once."""
    files = sorted(REAL.glob("*.jpg"))
    if not files:
        pytest.skip(f"the real calibration images are not available ({REAL.resolve()} is missing or empty)")
    return calibrate(((f.name, cv2.imread(str(f), cv2.IMREAD_GRAYSCALE)) for f in files), BOARD)


def test_real_fisheye_images_calibrate_below_a_third_of_a_pixel(real):
    assert len(real.detections) == 15 and len(real.used) == 15 and real.dropped == ()
    assert real.rms_px < 0.3
    assert max(real.view_errors_px) < 0.3
    assert real.camera.skew == 0.0  # Kalibr output: skew fixed
    # The converged least-squares fit gives xi ~ 1.52 (fx ~ 525); PROVENANCE.md's 1.34 (fx 487)
    # is where cv2.omnidir stops after 200 iterations. xi trades off against k1, k2 along a
    # valley: both cameras reproject these corners equally well (next test), so the range is
    # wide and the geometry is what is checked.
    assert 1.2 < real.camera.xi < 1.6
    assert real.camera.cx == pytest.approx(374, abs=20) and real.camera.cy == pytest.approx(240, abs=20)


def test_real_calibration_is_the_preset_and_sees_the_rays_of_the_200_iteration_fit(real):
    # configs/cameras/fisheye-748x480.yaml is this calibration's output.
    preset = read_camera("fisheye-748x480")
    for name in ("xi", "fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2"):
        assert getattr(real.camera, name) == pytest.approx(getattr(preset, name), rel=1e-6, abs=1e-9), name
    # PROVENANCE.md's parameters (xi 1.34, fx 487) lift the corners to the same rays.
    corners_uv_px = np.concatenate([d.corners_uv_px for d in real.detections])
    ours, valid_ours = real.camera.lift(corners_uv_px)
    theirs, valid_theirs = FISHEYE_LIKE.lift(corners_uv_px)
    assert valid_ours.all() and valid_theirs.all()
    angle_deg = np.degrees(np.arccos(np.clip(np.sum(ours * theirs, axis=1), -1.0, 1.0)))
    assert angle_deg.max() < 0.05  # about 0.2 px


def test_coverage_map_marks_every_used_corner_and_blacks_out_the_invalid_rim(real):
    image = coverage_image(real)
    assert image.shape == (480, 748, 3) and image.dtype == np.uint8
    for view in real.used:
        u, v = np.round(real.detections[view].corners_uv_px).astype(int).T
        assert np.all(image[v, u].max(axis=1) > 64)  # coloured, not the grey background
    outside = ~real.camera.valid_mask()
    assert outside.any() and np.mean(np.all(image[outside] == 0, axis=1)) > 0.99  # bar dots at the rim


def test_coverage_figure_has_a_title_and_legend_above_the_map(real):
    figure = coverage_figure(real)
    band = figure.shape[0] - 480
    assert figure.shape[1:] == (748, 3) and band > 40
    np.testing.assert_array_equal(figure[band:], coverage_image(real))
    text = figure[:band] < 128  # dark text on white, on every line of the band
    assert text.any() and all(text[18 * i + 4 : 18 * i + 20].any() for i in range(3))


#: A fisheye like the real one (its 200-iteration fit), pinned so that these scenarios do not
#: follow the preset: through the converged preset, seed 3 also puts a tiny board on the rim
#: whose SB detection is 5.6 px off at one corner (rightly dropped, but not the point here).
FISHEYE_LIKE = UnifiedCamera(748, 480, 1.335, 487.09, 486.77, 384.66, 238.90, 0.0, -0.4256, 0.0972, 0.00198, 5.6e-05)


def _views(camera: UnifiedCamera, n_views: int, seed: int) -> list[tuple[str, np.ndarray]]:
    images = render_views(camera, BOARD, board_poses(camera, BOARD, n_views, np.random.default_rng(seed)))
    return [(f"view_{i:02d}", image) for i, image in enumerate(images)]


def _assert_recovered(found: UnifiedCamera, truth: UnifiedCamera) -> None:
    for name in ("fx", "fy", "cx", "cy"):
        assert getattr(found, name) == pytest.approx(getattr(truth, name), rel=0.01), name
    assert found.xi == pytest.approx(truth.xi, abs=0.05)


def test_synthetic_fisheye_views_recover_the_true_camera():
    truth = read_camera("fisheye-748x480")
    result = calibrate(_views(truth, 20, seed=0), BOARD)
    assert len(result.used) >= 10 and result.rms_px < 0.1
    _assert_recovered(result.camera, truth)
    assert result.camera.k1 == pytest.approx(truth.k1, abs=0.02)


def test_synthetic_paper_sim_like_views_recover_the_true_camera():
    # The paper's camera (xi 2.875, fx 222.9) sees through a disk of only fx / sqrt(xi^2 - 1)
    # = 83 px: too small for a chessboard. Same xi and principal point, 2.5 x the focal
    # lengths: a 207 px disk, up to 110 deg off axis, as for a catadioptric camera.
    paper = read_camera("paper-sim")
    truth = dataclasses.replace(paper, fx=2.5 * paper.fx, fy=2.5 * paper.fy)
    # Without distortion in the fit: with it, xi = 1.4 and k1 = -0.44 reproject the same
    # corners to 0.05 px (the model's xi / distortion ambiguity), so xi is not identifiable.
    result = calibrate(_views(truth, 20, seed=0), BOARD, distortion=False)
    assert len(result.used) >= 8 and result.rms_px < 0.1
    _assert_recovered(result.camera, truth)
    assert not result.camera.has_distortion


def test_pinhole_model_recovers_a_pinhole_camera():
    truth = read_camera("pinhole-640x480")
    result = calibrate(_views(truth, 10, seed=1), BOARD, model="pinhole", distortion=False)
    assert result.model == "pinhole" and result.camera.xi == 0.0
    for name in ("fx", "fy", "cx", "cy"):
        assert getattr(result.camera, name) == pytest.approx(getattr(truth, name), rel=0.01), name


def test_a_stretched_view_is_left_out_by_the_robust_pass_and_only_it():
    truth = FISHEYE_LIKE
    views = _views(truth, 11, seed=3)
    name, image = views[-1]
    stretch = np.float32([[1.04, 0.0, -0.04 * truth.cx], [0.0, 1.0, 0.0]])  # 4 % wider: not this lens
    views[-1] = ("stretched", cv2.warpAffine(image, stretch, (truth.width, truth.height)))
    result = calibrate(views, BOARD)
    assert result.detections[-1].found
    assert len(result.dropped) == 1
    index, reason = result.dropped[0]
    assert result.detections[index].name == "stretched" and reason.startswith("reprojection error")
    assert result.rms_px < 0.1 and max(result.view_errors_px) < 0.1


def test_images_without_a_board_or_of_another_size_are_reported_and_skipped():
    truth = read_camera("pinhole-640x480")
    views = _views(truth, 4, seed=2)
    blank = np.full((480, 640), 128, np.uint8)
    noise = np.random.default_rng(0).integers(0, 256, (480, 640), dtype=np.uint8)
    small = np.zeros((240, 320), np.uint8)
    frames = [*views, ("blank", blank), ("noise", noise), ("small", small), ("broken", None)]
    result = calibrate(frames, BOARD, model="pinhole", distortion=False)
    notes = {d.name: d.note for d in result.detections}
    assert "blank" in notes["blank"]
    assert "no 8x6 board found" in notes["noise"]
    assert "320x240" in notes["small"] and "640x480" in notes["small"]
    assert "cannot read" in notes["broken"]
    assert sorted(result.detections[i].name for i in result.used) == [name for name, _ in views]


def test_detected_corners_are_in_opencv_order_matching_object_points():
    camera = read_camera("pinhole-640x480")
    pose = board_poses(camera, BOARD, 1, np.random.default_rng(5))[0]
    found = detect_board(render_views(camera, BOARD, (pose,))[0], BOARD)
    true_uv_px, _ = camera.project(pose.to_cam(BOARD.object_points()))
    # A 9 x 7 board looks the same turned by 180 deg: either order is a valid detection.
    error_px = min(np.abs(found.corners_uv_px - true_uv_px).max(), np.abs(found.corners_uv_px[::-1] - true_uv_px).max())
    assert error_px < 0.2


def test_unusable_input_raises_one_line_errors():
    with pytest.raises(CalibrationError, match="no readable image among the 2 inputs"):
        calibrate([("a", None), ("b", None)], BOARD)
    blank = np.full((100, 120), 200, np.uint8)
    with pytest.raises(CalibrationError, match=r"any of the 2 images read; check --pattern"):
        calibrate([("a", blank), ("b", blank), ("c", None)], BOARD)
    views = _views(read_camera("pinhole-640x480"), 2, seed=0)
    with pytest.raises(CalibrationError, match="only 2 of 2 images show the 8x6 board; need at least 3"):
        calibrate(views, BOARD)
    with pytest.raises(ConfigError, match="unknown camera model 'kannala'"):
        calibrate(views, BOARD, model="kannala")
    with pytest.raises(ConfigError, match="at least 2x2"):
        Board(1, 6, 0.1)
    with pytest.raises(ConfigError, match="positive"):
        Board(8, 6, 0.0)


def test_object_points_are_row_major_with_columns_along_x():
    points = Board(3, 2, 0.5).object_points()
    assert points.tolist() == [[0, 0, 0], [0.5, 0, 0], [1.0, 0, 0], [0, 0.5, 0], [0.5, 0.5, 0], [1.0, 0.5, 0]]


def test_omni_fit_of_a_narrow_angle_lens_fails_with_a_hint():
    views = _views(read_camera("pinhole-640x480"), 4, seed=0)
    with pytest.raises(CalibrationError, match="omni fit of 4 views failed .*try --model pinhole"):
        calibrate(views, BOARD)


def test_too_few_views_left_after_the_omni_initialisation_is_an_error():
    # A fisheye view among pinhole views of the same size: cv2.omnidir drops some at its start.
    pinhole = UnifiedCamera(748, 480, 0.0, 400.0, 400.0, 373.5, 239.5)
    views = _views(FISHEYE_LIKE, 1, seed=0) + _views(pinhole, 2, seed=0)
    with pytest.raises(CalibrationError, match=r"kept only [12] of 3 views after its initialisation"):
        calibrate(views, BOARD)


def test_fisheye_model_recovers_a_kannala_brandt_camera_and_leaves_out_views_past_90_deg():
    truth = read_camera("kannala-brandt-748x480")
    result = calibrate(_views(truth, 12, seed=0), BOARD, model="fisheye")
    assert result.model == "fisheye" and isinstance(result.camera, KannalaBrandtCamera)
    assert len(result.used) >= 6 and result.rms_px < 0.05
    for name in ("fx", "fy", "cx", "cy"):
        assert getattr(result.camera, name) == pytest.approx(getattr(truth, name), rel=0.002), name
    # k1..k4 trade off against each other; the rays are what is identified: within 0.05 px
    assert ray_disagreement_px(truth, result.camera) < 0.05
    assert result.dropped and all(reason.startswith("corners beyond 88 deg") for _, reason in result.dropped)
    for view, _ in result.dropped:  # each dropped view has a corner past 88 deg through the true camera
        bearings, _ = truth.lift(result.detections[view].corners_uv_px)
        assert bearings[:, 2].min() < np.cos(np.radians(88.0))


def test_real_fisheye_images_calibrate_as_kannala_brandt_and_see_the_omni_rays(real):
    files = sorted(REAL.glob("*.jpg"))
    result = calibrate(((f.name, cv2.imread(str(f), cv2.IMREAD_GRAYSCALE)) for f in files), BOARD, model="fisheye")
    assert len(result.used) == 15 and result.dropped == () and result.rms_px < 0.15  # 0.103 px measured
    # the two models' frames may differ by a small rotation (their principal points differ by
    # 0.9 px): compare what does not depend on it, the angle each board's diagonals subtend
    for d in result.detections:
        ours, _ = result.camera.lift(d.corners_uv_px)
        omni, _ = real.camera.lift(d.corners_uv_px)
        for i, j in ((0, -1), (7, 40)):
            angles = [np.degrees(np.arccos(np.clip(b[i] @ b[j], -1.0, 1.0))) for b in (ours, omni)]
            # 0.25 deg at most measured (1 px at the centre is 0.27 deg): the models part at the rim
            assert angles[0] == pytest.approx(angles[1], abs=0.3), d.name


def test_fisheye_with_too_few_views_near_enough_the_axis_is_a_calibration_error():
    truth = read_camera("kannala-brandt-748x480")
    views = _views(truth, 12, seed=0)
    with pytest.raises(CalibrationError, match="the fisheye fit of 3 views failed .*within 90 deg of the axis"):
        calibrate([views[0], views[9], views[2]], BOARD, model="fisheye")
