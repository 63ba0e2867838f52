"""Synthetic chessboard views through a known camera, for checking the calibration.

Every pixel is lifted to a bearing with the camera's ``lift`` (for the unified model the
inverse of (2)), the ray is intersected with the board plane and the checker pattern is sampled there. A pixel
whose four corners fall in the same square (or all in the margin, or all off the board) is
uniform; every other pixel is the mean of SAMPLES sub-pixel rays on a Fibonacci lattice
(unlike a square grid, it resolves an edge of any orientation to 1/SAMPLES px), so edges
are anti-aliased and sub-pixel corner positions are accurate.

The board is ``columns + 1`` x ``rows + 1`` squares (``Board`` counts inner corners) inside
a white margin one square wide; the inner corner ``k`` (OpenCV order) sits at
``Board.object_points()[k]`` in the board frame (x along the columns, y along the rows,
z = 0).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import cast

import cv2
import numpy as np

from visnav_cli.camera.calibrate import Board
from visnav_cli.camera.model import CentralCamera
from visnav_cli.errors import SimError

BLACK, WHITE, BACKGROUND, OUTSIDE = 20.0, 235.0, 128.0, 0.0
#: Gaussian blur of the optics (px). Without it corners are too sharp for cv2.cornerSubPix,
#: which then locks onto pixel boundaries by up to 0.07 px (0.03 px with this blur).
BLUR_SIGMA_PX = 1.0
#: Width of the white margin around the squares, in squares.
MARGIN_SQUARES = 1.0
#: Sub-pixel rays for pixels that straddle an edge: a Fibonacci lattice of SAMPLES points,
#: point k at ((k + 1/2) / SAMPLES, ((k * LATTICE_STEP) mod SAMPLES + 1/2) / SAMPLES).
SAMPLES, LATTICE_STEP = 89, 55
#: Largest angle the board's diagonal subtends at the camera: drawn uniformly in this range
#: (deg); nearer poses are tried first, down to the smallest angle.
BOARD_ANGLE_DEG, MIN_BOARD_ANGLE_DEG = (80.0, 140.0), 30.0
#: Largest tilt of the board's normal away from the viewing ray (deg).
MAX_TILT_DEG = 50.0
#: Smallest distance (px) of the board from the sensor's edge or the valid disk's rim, and
#: between neighbouring corners.
BORDER_PX, MIN_SPACING_PX = 10.0, 10.0
#: Samples per side of the board outline that bounds the traced box.
OUTLINE_SAMPLES = 64
#: Random target pixels drawn per view; the one farthest from earlier targets is used.
CANDIDATES = 16
#: Poses tried per view before giving up; after each failure the target moves this factor
#: closer to the principal point (a narrow field of view has no room for a board near its edge).
MAX_TRIES, PULL = 200, 0.97

# Labels of what a ray hits (squares are numbered 0, 1, ...).
_MARGIN, _OFF_BOARD, _INVALID = -1, -2, -3


@dataclass(frozen=True, eq=False)
class BoardPose:
    """Board-to-camera transform: ``p_cam = board2cam_R @ p_board + board2cam_t_m``."""

    board2cam_R: np.ndarray
    board2cam_t_m: np.ndarray

    def to_cam(self, p_board: np.ndarray) -> np.ndarray:
        """(N, 3) board-frame points -> (N, 3) camera-frame points."""
        return cast(np.ndarray, p_board @ self.board2cam_R.T + self.board2cam_t_m)


def _outline(board: Board, per_side: int = 16) -> np.ndarray:
    """Points along the outer edge of the margin, board frame, shape (4 * per_side, 3)."""
    pad = (1.0 + MARGIN_SQUARES) * board.square_m
    x0, x1 = -pad, (board.columns - 1) * board.square_m + pad
    y0, y1 = -pad, (board.rows - 1) * board.square_m + pad
    s = np.linspace(0.0, 1.0, per_side, endpoint=False)
    xs = np.concatenate([x0 + s * (x1 - x0), np.full_like(s, x1), x1 - s * (x1 - x0), np.full_like(s, x0)])
    ys = np.concatenate([np.full_like(s, y0), y0 + s * (y1 - y0), np.full_like(s, y1), y1 - s * (y1 - y0)])
    return np.stack([xs, ys, np.zeros_like(xs)], axis=1)


def _fits(camera: CentralCamera, board: Board, pose: BoardPose, allowed: np.ndarray) -> bool:
    """Whether the whole board (with margin) lies on ``allowed`` (H, W) pixels and its
    corners are resolvable."""
    uv_px, valid = camera.project(pose.to_cam(np.concatenate([_outline(board), board.object_points()])))
    if not np.all(valid & camera.contains(uv_px)):
        return False
    u, v = np.clip(np.round(uv_px).astype(int), 0, [camera.width - 1, camera.height - 1]).T
    if not np.all(allowed[v, u]):
        return False
    return board.spacing_px(uv_px[-board.columns * board.rows :]) >= MIN_SPACING_PX


def _random_poses(board: Board, direction: np.ndarray, rng: np.random.Generator) -> list[BoardPose]:
    """A board centred on the unit ``direction`` (camera frame), facing the camera, turned
    in its plane and tilted at random; from near to far: the diagonal subtends angles from
    a random one in BOARD_ANGLE_DEG down to MIN_BOARD_ANGLE_DEG."""
    e1 = np.cross(direction, [0.0, 1.0, 0.0] if abs(direction[1]) < 0.9 else [1.0, 0.0, 0.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(direction, e1)
    spin, tilt_azimuth = rng.uniform(0.0, 2.0 * np.pi, 2)
    x_axis = np.cos(spin) * e1 + np.sin(spin) * e2
    facing = np.stack([x_axis, np.cross(direction, x_axis), direction], axis=1)  # columns: board axes
    tilt_axis = np.cos(tilt_azimuth) * e1 + np.sin(tilt_azimuth) * e2
    tilt, _ = cv2.Rodrigues(tilt_axis * np.deg2rad(rng.uniform(0.0, MAX_TILT_DEG)))
    board2cam_R = tilt @ facing
    pad = (1.0 + MARGIN_SQUARES) * board.square_m
    diagonal = np.hypot((board.columns - 1) * board.square_m + 2 * pad, (board.rows - 1) * board.square_m + 2 * pad)
    centre_board = np.array([(board.columns - 1) / 2, (board.rows - 1) / 2, 0.0]) * board.square_m
    angles = np.geomspace(rng.uniform(*BOARD_ANGLE_DEG), MIN_BOARD_ANGLE_DEG, 8)
    distances = 0.5 * diagonal / np.tan(0.5 * np.deg2rad(angles))
    return [BoardPose(board2cam_R, d * direction - board2cam_R @ centre_board) for d in distances]


def board_poses(camera: CentralCamera, board: Board, n_views: int, rng: np.random.Generator) -> tuple[BoardPose, ...]:
    """``n_views`` board poses whose images spread over the camera's field of view.

    Each view aims at the one of CANDIDATES random valid pixels farthest from the earlier
    views' targets (best-candidate sampling), draws spin and tilt, and takes the nearest of
    a few distances at which the whole board lands on the sensor; after a failure it tries
    again with a target pulled towards the principal point.

    Raises:
        SimError: ``n_views`` < 1, or the board cannot be placed in this camera's image.
    """
    if n_views < 1:
        raise SimError(f"the number of views must be at least 1, got {n_views}")
    # Pixels at least BORDER_PX from the sensor's edge and from the rim of the valid disk.
    border = int(np.ceil(BORDER_PX))
    padded = np.pad(camera.valid_mask(), border).astype(np.uint8)
    eroded = cv2.erode(padded, np.ones((2 * border + 1, 2 * border + 1), np.uint8))
    allowed = eroded[border:-border, border:-border] > 0
    pixels = np.argwhere(allowed)[:, ::-1].astype(float)
    if pixels.size == 0:
        raise SimError("the camera has no valid pixels to place a board in")
    targets: list[np.ndarray] = []
    poses: list[BoardPose] = []
    centre = np.array([camera.cx, camera.cy])
    for _ in range(n_views):
        for attempt in range(MAX_TRIES):
            candidates = pixels[rng.integers(0, len(pixels), CANDIDATES)]
            if targets:
                gaps = np.linalg.norm(candidates[:, None] - np.array(targets)[None], axis=2).min(axis=1)
                candidates = candidates[[np.argmax(gaps)]]
            target = centre + PULL**attempt * (candidates[0] - centre)  # failures pull it inwards
            direction = camera.lift(target[None])[0][0]
            pose = next((p for p in _random_poses(board, direction, rng) if _fits(camera, board, p, allowed)), None)
            if pose is not None:
                targets.append(target)
                poses.append(pose)
                break
        else:
            raise SimError(
                f"cannot place a {board.size} board wholly inside the image of this camera "
                f"after {MAX_TRIES} tries (view {len(poses) + 1})"
            )
    return tuple(poses)


def _shade(bearings: np.ndarray, valid: np.ndarray, board: Board, pose: BoardPose) -> tuple[np.ndarray, np.ndarray]:
    """Intensity and label (square number, _MARGIN, _OFF_BOARD or _INVALID) of what each
    ray hits, (N, 3) bearings -> ((N,), (N,)) floats."""
    R, t = pose.board2cam_R, pose.board2cam_t_m
    normal = R[:, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        depth = (normal @ t) / (bearings @ normal)  # the ray p = depth * b meets the plane z_board = 0
        hit = valid & (depth > 0)
        # Board coordinates in squares, shifted: the squares cover [0, columns + 1) x [0, rows + 1).
        q = (depth[:, None] * (bearings @ R[:, :2]) - t @ R[:, :2]) / board.square_m + 1.0
    qx, qy = q[:, 0], q[:, 1]
    cx, cy = np.floor(qx), np.floor(qy)
    with np.errstate(invalid="ignore"):
        in_squares = hit & (cx >= 0) & (cx <= board.columns) & (cy >= 0) & (cy <= board.rows)
        m = MARGIN_SQUARES
        in_board = hit & (qx >= -m) & (qx < board.columns + 1 + m) & (qy >= -m) & (qy < board.rows + 1 + m)
    black = in_squares & ((cx + cy) % 2 == 0)
    value = np.where(in_board, np.where(black, BLACK, WHITE), np.where(valid, BACKGROUND, OUTSIDE))
    label = np.where(
        in_squares, cx + cy * (board.columns + 1), np.where(in_board, _MARGIN, np.where(valid, _OFF_BOARD, _INVALID))
    )
    return value, label


def render_views(camera: CentralCamera, board: Board, poses: tuple[BoardPose, ...]) -> tuple[np.ndarray, ...]:
    """Render the board at each pose: uint8 (height, width) grey images.

    Pixels outside the camera's valid disk are black (OUTSIDE), the scene behind the board
    is uniform grey (BACKGROUND); the image is blurred by BLUR_SIGMA_PX. Only the box around
    the board's projected outline is traced. Sub-pixel rays are interpolated bilinearly
    between the exactly lifted rays of the pixel's corners (the lift is smooth at pixel
    scale: the error is far below 0.001 px); a pixel with a corner outside the valid disk
    is OUTSIDE.
    """
    height, width = camera.height, camera.width
    # Pixel corners at half-integers: (height + 1) x (width + 1) rays, lifted once.
    v, u = np.mgrid[0 : height + 1, 0 : width + 1] - 0.5
    corner_bearings, corner_valid = camera.lift(np.stack([u.ravel(), v.ravel()], axis=1))
    corner_bearings = corner_bearings.astype(np.float32)  # ample for sub-pixel positions, twice as fast
    grid_bearings = corner_bearings.reshape(height + 1, width + 1, 3)
    grid_valid = corner_valid.reshape(height + 1, width + 1)
    seen = grid_valid[:-1, :-1] & grid_valid[:-1, 1:] & grid_valid[1:, :-1] & grid_valid[1:, 1:]
    empty = np.where(seen, BACKGROUND, OUTSIDE)
    k = np.arange(SAMPLES)
    wu = ((k + 0.5) / SAMPLES).reshape(1, -1, 1).astype(np.float32)
    wv = ((k * LATTICE_STEP % SAMPLES + 0.5) / SAMPLES).reshape(1, -1, 1).astype(np.float32)
    images = []
    for pose in poses:
        outline_px, outline_valid = camera.project(pose.to_cam(_outline(board, OUTLINE_SAMPLES)))
        r0, c0, r1, c1 = 0, 0, height, width
        if np.all(outline_valid):
            (c0, r0), (c1, r1) = np.floor(outline_px.min(axis=0)) - 2, np.ceil(outline_px.max(axis=0)) + 3
            r0, c0, r1, c1 = int(max(r0, 0)), int(max(c0, 0)), int(min(r1, height)), int(min(c1, width))
        image = empty.copy()
        if r1 > r0 and c1 > c0:
            window = (slice(r0, r1 + 1), slice(c0, c1 + 1))  # the pixel corners of rows r0:r1, cols c0:c1
            value, label = _shade(grid_bearings[window].reshape(-1, 3), grid_valid[window].ravel(), board, pose)
            value, label = (a.reshape(r1 - r0 + 1, c1 - c0 + 1) for a in (value, label))
            corners = np.stack([label[:-1, :-1], label[:-1, 1:], label[1:, :-1], label[1:, 1:]])
            # A uniform pixel has the value of its corners; the others are supersampled.
            image[r0:r1, c0:c1] = value[:-1, :-1]
            rows, cols = np.nonzero(~np.all(corners == corners[0], axis=0))
            rows, cols = rows + r0, cols + c0
            top = (1 - wu) * grid_bearings[rows, cols][:, None] + wu * grid_bearings[rows, cols + 1][:, None]
            bottom = (1 - wu) * grid_bearings[rows + 1, cols][:, None] + wu * grid_bearings[rows + 1, cols + 1][:, None]
            sub_bearings = ((1 - wv) * top + wv * bottom).reshape(-1, 3)
            sub_value, _ = _shade(sub_bearings, np.all(np.isfinite(sub_bearings), axis=1), board, pose)
            image[rows, cols] = sub_value.reshape(rows.size, -1).mean(axis=1)
        images.append(np.round(cv2.GaussianBlur(image, (0, 0), BLUR_SIGMA_PX)).astype(np.uint8))
    return tuple(images)


def calibration_views(
    camera: CentralCamera, board: Board, n_views: int, rng: np.random.Generator
) -> tuple[np.ndarray, ...]:
    """``n_views`` rendered views of the board spread over the field of view (see
    :func:`board_poses` and :func:`render_views`)."""
    return render_views(camera, board, board_poses(camera, board, n_views, rng))
