"""Synthetic chessboard views: where the boards go, how exactly they are drawn."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from visnav_cli.camera.calibrate import Board, detect_board
from visnav_cli.camera.unified import UnifiedCamera
from visnav_cli.errors import SimError
from visnav_cli.io.camera_files import read_camera
from visnav_cli.sim import chessboard
from visnav_cli.sim.chessboard import BoardPose, board_poses, calibration_views, render_views

BOARD = Board(8, 6, 0.117)
PINHOLE = UnifiedCamera(640, 480, 0.0, 400.0, 400.0, 319.5, 239.5)


def test_views_are_deterministic_for_a_seed_and_differ_between_seeds():
    camera = read_camera("pinhole-640x480")
    a = calibration_views(camera, BOARD, 2, np.random.default_rng(7))
    b = calibration_views(camera, BOARD, 2, np.random.default_rng(7))
    c = calibration_views(camera, BOARD, 2, np.random.default_rng(8))
    assert all(x.tobytes() == y.tobytes() for x, y in zip(a, b))
    assert a[0].tobytes() != c[0].tobytes()
    assert a[0].shape == (480, 640) and a[0].dtype == np.uint8


def test_boards_lie_wholly_on_the_sensor_and_spread_over_the_field_of_view():
    camera = read_camera("fisheye-748x480")
    poses = board_poses(camera, BOARD, 12, np.random.default_rng(0))
    valid = camera.valid_mask()
    centres = []
    for pose in poses:
        uv_px, ok = camera.project(pose.to_cam(BOARD.object_points()))
        assert ok.all() and camera.contains(uv_px).all()
        u, v = np.round(uv_px).astype(int).T
        assert valid[v, u].all()
        centres.append(uv_px.mean(axis=0))
    offsets = np.array(centres) - [camera.cx, camera.cy]
    quadrants = {(bool(x > 0), bool(y > 0)) for x, y in offsets}
    assert len(quadrants) == 4
    assert np.linalg.norm(offsets, axis=1).max() > 150  # reaches well into the periphery


def test_edges_are_drawn_at_their_sub_pixel_position():
    # Fronto-parallel board: square side 400 * 0.117 / 2 = 23.4 px, first inner corner at
    # (237.5 + 0.37, 181.5); the edge below it is vertical at u = 237.87 between a black
    # square (left, above the corner row) and a white one.
    pose = BoardPose(np.eye(3), np.array([-0.41 + 0.37 * 2.0 / 400.0, -0.29, 2.0]))
    image = render_views(PINHOLE, BOARD, (pose,))[0].astype(float)
    edge_u = PINHOLE.project(pose.to_cam(BOARD.object_points()[:1]))[0][0, 0]
    row = image[int(181.5 - 11), 226:250]  # 11 px above the corner row, 24 px across the edge
    white = (row - chessboard.BLACK) / (chessboard.WHITE - chessboard.BLACK)
    # Blur keeps the sum: the white part of the row is 249.5 - edge_u pixels long.
    assert np.sum(white) == pytest.approx(249.5 - edge_u, abs=0.05)


def test_detected_corners_match_the_true_projection_to_hundredths_of_a_pixel():
    camera = read_camera("fisheye-748x480")
    poses = board_poses(camera, BOARD, 6, np.random.default_rng(1))
    errors_px = []
    for pose, image in zip(poses, render_views(camera, BOARD, poses)):
        found = detect_board(image, BOARD)
        if found.found:
            true_uv_px, _ = camera.project(pose.to_cam(BOARD.object_points()))
            # A 9 x 7 board looks the same turned by 180 deg: either corner order is right.
            orders = (found.corners_uv_px, found.corners_uv_px[::-1])
            errors_px.append(min((np.linalg.norm(c - true_uv_px, axis=1) for c in orders), key=np.max))
    errors_px = np.concatenate(errors_px)
    assert errors_px.size >= 3 * BOARD.columns * BOARD.rows
    assert np.median(errors_px) < 0.04 and np.percentile(errors_px, 95) < 0.1


def test_outside_the_valid_disk_is_black_and_the_scene_is_grey():
    full = read_camera("fisheye-748x480")
    camera = dataclasses.replace(
        full, width=374, height=240, fx=full.fx / 2, fy=full.fy / 2, cx=full.cx / 2, cy=full.cy / 2
    )
    image = calibration_views(camera, BOARD, 1, np.random.default_rng(2))[0]
    valid = camera.valid_mask()
    assert image[0, 0] == chessboard.OUTSIDE and not valid[0, 0]
    assert np.argmax(np.bincount(image[valid])) == chessboard.BACKGROUND


def test_impossible_requests_raise_sim_errors():
    with pytest.raises(SimError, match="at least 1"):
        board_poses(PINHOLE, BOARD, 0, np.random.default_rng(0))
    tiny = UnifiedCamera(40, 30, 0.0, 30.0, 30.0, 19.5, 14.5)
    with pytest.raises(SimError, match="cannot place a 8x6 board"):
        board_poses(tiny, BOARD, 1, np.random.default_rng(0))
    blind = UnifiedCamera(40, 30, 3.0, 10.0, 10.0, 500.0, 500.0)  # valid disk off the sensor
    with pytest.raises(SimError, match="no valid pixels"):
        board_poses(blind, BOARD, 1, np.random.default_rng(0))
