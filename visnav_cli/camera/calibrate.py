"""Intrinsic calibration from chessboard images: the unified model (2), a pinhole or a fisheye.

Detection: ``cv2.findChessboardCorners`` (adaptive threshold, normalised image) refined by
``cv2.cornerSubPix``, falling back to ``cv2.findChessboardCornersSB``. Fit: Mei's unified
model with ``cv2.omnidir.calibrate`` (xi, fx, fy, cx, cy, skew, k1, k2, p1, p2) or a pinhole
with ``cv2.calibrateCamera`` (k3 fixed at 0, so the result is a :class:`UnifiedCamera` with
xi = 0 and the same radial-tangential distortion), or Kannala-Brandt with ``cv2.fisheye.calibrate``
(a :class:`KannalaBrandtCamera`, skew fixed at 0). Robust passes then drop the worst view
while its reprojection error is far above the median, fitting again each time (one at a
time: a bad view inflates its neighbours' errors in the fit it spoils).

Skew: Kalibr's camchain has no skew, so callers writing Kalibr files fix it at 0
(``fix_skew=True``); it is estimated only on request (the CLI does so for ``--format opencv``).
"""

from __future__ import annotations

import dataclasses
import re
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any, Literal, cast, get_args

import cv2
import numpy as np

from visnav_cli.camera.kannala_brandt import KannalaBrandtCamera
from visnav_cli.camera.model import CentralCamera
from visnav_cli.camera.unified import UnifiedCamera
from visnav_cli.errors import CalibrationError, ConfigError

Model = Literal["omni", "pinhole", "fisheye"]
MODELS: tuple[str, ...] = get_args(Model)

#: Fewest views that constrain the intrinsics (and that cv2.omnidir accepts).
MIN_VIEWS = 3
#: The worst view is an outlier when its RMS error exceeds this many times the median ...
OUTLIER_FACTOR = 3.0
#: ... and this many pixels (so that uniformly excellent views are never dropped).
OUTLIER_FLOOR_PX = 0.1
#: Below this grey-level range (max - min) an image is reported as blank.
BLANK_RANGE = 16

_CLASSIC_FLAGS = cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_NORMALIZE_IMAGE
_SUBPIX_CRITERIA = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_COUNT, 40, 0.001)
#: cornerSubPix half window: half the shortest corner spacing, clipped to this range (px).
_SUBPIX_HALF_WINDOW = (2, 5)
_OMNI_NO_DISTORTION = (
    cv2.omnidir.CALIB_FIX_K1 | cv2.omnidir.CALIB_FIX_K2 | cv2.omnidir.CALIB_FIX_P1 | cv2.omnidir.CALIB_FIX_P2
)
_PINHOLE_NO_DISTORTION = cv2.CALIB_FIX_K1 | cv2.CALIB_FIX_K2 | cv2.CALIB_ZERO_TANGENT_DIST
_FISHEYE_FLAGS = cv2.fisheye.CALIB_RECOMPUTE_EXTRINSIC | cv2.fisheye.CALIB_FIX_SKEW
_FISHEYE_NO_DISTORTION = (
    cv2.fisheye.CALIB_FIX_K1 | cv2.fisheye.CALIB_FIX_K2 | cv2.fisheye.CALIB_FIX_K3 | cv2.fisheye.CALIB_FIX_K4
)
_FIT_CRITERIA = (cv2.TERM_CRITERIA_COUNT + cv2.TERM_CRITERIA_EPS, 1000, 1e-12)

#: Why a solver left a view out, by model; and the solver's name.
_REJECTED = {
    "omni": "rejected by the initialisation of cv2.omnidir.calibrate",
    "fisheye": "corners beyond 88 deg off the axis at a first fit (cv2.fisheye.calibrate cannot go past 90), "
    "or degenerate for its initialisation",
}
_SOLVER = {"omni": "cv2.omnidir.calibrate", "fisheye": "cv2.fisheye.calibrate"}
#: cv2.fisheye.calibrate undistorts to the plane: it fails on any view with a corner at 90 deg
#: or more off the axis. A first fit on the views within this angle (deg) at its own starting
#: guess (equidistant, f = max(width, height) / pi) tells which views are within FISHEYE_MAX_DEG.
FISHEYE_START_DEG, FISHEYE_MAX_DEG = 60.0, 88.0

CLASSIC = "findChessboardCorners"
SECTOR_BASED = "findChessboardCornersSB"


@dataclass(frozen=True)
class Board:
    """A planar chessboard: ``columns`` x ``rows`` inner corners, squares ``square_m`` wide."""

    columns: int
    rows: int
    square_m: float

    def __post_init__(self) -> None:
        if self.columns < 2 or self.rows < 2:
            raise ConfigError(f"a chessboard needs at least 2x2 inner corners, got {self.columns}x{self.rows}")
        if not np.isfinite(self.square_m) or self.square_m <= 0:
            raise ConfigError(f"the square size must be a positive number of metres, got {self.square_m}")

    @property
    def size(self) -> str:
        return f"{self.columns}x{self.rows}"

    def spacing_px(self, corners_uv_px: np.ndarray) -> float:
        """Shortest distance between neighbouring corners of a (columns * rows, 2) grid."""
        grid = corners_uv_px.reshape(self.rows, self.columns, 2)
        return float(min(np.linalg.norm(np.diff(grid, axis=axis), axis=2).min() for axis in (0, 1)))

    def object_points(self) -> np.ndarray:
        """Inner corners in the board frame (z = 0), in OpenCV's order, shape (columns * rows, 3)."""
        j, i = np.divmod(np.arange(self.columns * self.rows), self.columns)
        return np.stack([i, j, np.zeros_like(i)], axis=1) * self.square_m


@dataclass(frozen=True, eq=False)
class Detection:
    """The board search in one input frame.

    ``corners_uv_px`` is (columns * rows, 2) in OpenCV's order, or None when no board was
    found; ``note`` names the detector that found it, or says why none did.
    """

    name: str
    corners_uv_px: np.ndarray | None
    note: str

    @property
    def found(self) -> bool:
        return self.corners_uv_px is not None


@dataclass(frozen=True, eq=False)
class CalibrationResult:
    """A calibration and how it was reached.

    ``detections`` covers every input frame in order; ``used`` indexes the views of the final
    fit, ``view_errors_px`` is their RMS reprojection error (same order); ``dropped`` lists
    ``(index, reason)`` for views with a board that were left out.
    """

    camera: CentralCamera
    model: str
    board: Board
    rms_px: float
    detections: tuple[Detection, ...]
    used: tuple[int, ...]
    view_errors_px: tuple[float, ...]
    dropped: tuple[tuple[int, str], ...]


def detect_board(gray: np.ndarray, board: Board) -> Detection:
    """Find the board's inner corners in a uint8 (H, W) image; ``name`` is left empty."""
    pattern = (board.columns, board.rows)
    detector = CLASSIC
    found, corners = cv2.findChessboardCorners(gray, pattern, flags=_CLASSIC_FLAGS)
    if not found:
        detector = SECTOR_BASED
        found, corners = cv2.findChessboardCornersSB(gray, pattern)
    if found:  # both refined: on wide-angle images the SB corners alone are ~3x less accurate
        half = int(np.clip(board.spacing_px(corners) // 2, *_SUBPIX_HALF_WINDOW))
        corners = cv2.cornerSubPix(gray, corners, (half, half), (-1, -1), _SUBPIX_CRITERIA)
        return Detection("", corners.reshape(-1, 2).astype(float), detector)
    if int(gray.max()) - int(gray.min()) < BLANK_RANGE:
        return Detection("", None, "image is blank (almost no contrast)")
    return Detection(
        "", None, f"no {board.size} board found by {CLASSIC} or {SECTOR_BASED} (board cut off, too small or blurred?)"
    )


def detect_all(
    frames: Iterable[tuple[str, np.ndarray | None]], board: Board
) -> tuple[tuple[Detection, ...], tuple[int, int]]:
    """Detect the board in every frame ``(name, gray uint8 (H, W) or None if unreadable)``.

    Returns the detections and the image size ``(width, height)`` (of the first readable
    frame; frames of another size are reported, not used).

    Raises:
        CalibrationError: no frame was readable, or no frame shows the board.
    """
    detections: list[Detection] = []
    size: tuple[int, int] | None = None
    for name, gray in frames:
        if gray is None:
            detections.append(Detection(name, None, "cannot read the image"))
            continue
        height, width = gray.shape
        size = size or (width, height)
        if (width, height) != size:
            detections.append(Detection(name, None, f"image is {width}x{height}, the first one {size[0]}x{size[1]}"))
            continue
        detections.append(dataclasses.replace(detect_board(gray, board), name=name))
    if size is None:
        raise CalibrationError(f"no readable image among the {len(detections)} inputs")
    if not any(d.found for d in detections):
        n_read = sum(d.note != "cannot read the image" for d in detections)
        raise CalibrationError(
            f"no {board.size} chessboard found in any of the {n_read} images read; "
            "check --pattern (inner corners, columns x rows)"
        )
    return tuple(detections), size


def _short(error: cv2.error) -> str:
    return str(getattr(error, "err", "") or error).strip().splitlines()[-1]


def _fisheye_calibrate(
    corners: list[np.ndarray],
    obj: np.ndarray,
    size: tuple[int, int],
    flags: int,
    guess: tuple[np.ndarray, np.ndarray] | None = None,
) -> tuple[np.ndarray, np.ndarray, Any, Any, np.ndarray]:
    """``cv2.fisheye.calibrate`` from its own start or from ``guess`` (K, D): K, D, rvecs, tvecs
    and the positions (into ``corners``) of the views it used. A view it names as degenerate
    (its initial pose cannot be computed) is left out and the fit run again, as cv2.omnidir
    does itself."""
    kept = np.arange(len(corners))
    K0, D0 = guess if guess is not None else (np.eye(3), np.zeros(4))
    flags |= cv2.fisheye.CALIB_USE_INTRINSIC_GUESS if guess is not None else 0
    while True:
        try:
            _, K, D, rvecs, tvecs = cv2.fisheye.calibrate(
                [obj.reshape(-1, 1, 3)] * kept.size, [corners[k].reshape(-1, 1, 2) for k in kept],
                size, K0.copy(), D0.copy(), flags=flags, criteria=_FIT_CRITERIA,
            )  # fmt: skip
            return np.asarray(K), np.asarray(D), rvecs, tvecs, kept
        except cv2.error as e:
            bad = re.search(r"for input array (\d+)", str(e))
            if bad is None or kept.size <= MIN_VIEWS:
                raise
            kept = np.delete(kept, int(bad[1]))


def _within(camera: CentralCamera, corners_uv_px: np.ndarray, max_deg: float) -> bool:
    """Whether every corner lifts to a ray within ``max_deg`` of the optical axis."""
    bearings, valid = camera.lift(corners_uv_px)
    return bool(valid.all() and (bearings[:, 2] > np.cos(np.radians(max_deg))).all())


def _fit(
    corners: list[np.ndarray], board: Board, size: tuple[int, int], model: str, fix_skew: bool, distortion: bool
) -> tuple[CentralCamera, np.ndarray, np.ndarray]:
    """One fit. Returns the camera, the positions (into ``corners``) of the views the solver
    kept, and their RMS reprojection errors in px."""
    obj = board.object_points()
    try:
        if model == "omni":
            flags = (cv2.omnidir.CALIB_FIX_SKEW if fix_skew else 0) | (0 if distortion else _OMNI_NO_DISTORTION)
            # the cv2 stubs want arrays for K, xi and D; None (no initial guess) is what omnidir takes
            _, K, xi, D, rvecs, tvecs, idx = cv2.omnidir.calibrate(  # type: ignore[call-overload]
                [obj.reshape(1, -1, 3)] * len(corners),
                [c.reshape(1, -1, 2) for c in corners],
                size, None, None, None, flags, _FIT_CRITERIA,
            )  # fmt: skip
            kept = np.ravel(idx).astype(int) if idx is not None else np.arange(0)
            xi = float(np.ravel(xi)[0])
        elif model == "fisheye":
            # cv2.fisheye diverges from its own start when it fits k3, k4 or views far off the
            # axis: fit k1, k2 on the views near the axis first, then everything from there
            flags = _FISHEYE_FLAGS | (0 if distortion else _FISHEYE_NO_DISTORTION)
            f0, c0 = max(size) / np.pi, (np.array(size) - 1.0) / 2.0
            near = [c for c in corners if np.linalg.norm(c - c0, axis=1).max() < np.radians(FISHEYE_START_DEG) * f0]
            K, D, *_ = _fisheye_calibrate(
                near if len(near) >= MIN_VIEWS else corners, obj, size,
                flags | cv2.fisheye.CALIB_FIX_K3 | cv2.fisheye.CALIB_FIX_K4,
            )  # fmt: skip
            first = KannalaBrandtCamera(size[0], size[1], K[0, 0], K[1, 1], K[0, 2], K[1, 2], *np.ravel(D))
            kept = np.array([k for k, c in enumerate(corners) if _within(first, c, FISHEYE_MAX_DEG)], dtype=int)
            if kept.size >= MIN_VIEWS:
                K, D, rvecs, tvecs, used = _fisheye_calibrate([corners[k] for k in kept], obj, size, flags, (K, D))
                kept = kept[used]
            xi = 0.0
        else:
            _, K, D, rvecs, tvecs = cv2.calibrateCamera(
                [obj.astype(np.float32)] * len(corners),
                [c.reshape(-1, 1, 2).astype(np.float32) for c in corners],
                size, None, None, flags=cv2.CALIB_FIX_K3 | (0 if distortion else _PINHOLE_NO_DISTORTION),
                criteria=_FIT_CRITERIA,
            )  # fmt: skip
            kept, xi = np.arange(len(corners)), 0.0
    except cv2.error as e:
        hint = {
            "omni": "; for a narrow-angle lens try --model pinhole",
            "fisheye": "; cv2.fisheye needs views with every corner well within 90 deg of the axis",
        }.get(model, "")
        raise CalibrationError(f"the {model} fit of {len(corners)} views failed ({_short(e)}){hint}") from None
    if kept.size < MIN_VIEWS:
        raise CalibrationError(
            f"{_SOLVER[model]} kept only {kept.size} of {len(corners)} views after its initialisation "
            f"(need at least {MIN_VIEWS})"
        )
    camera: CentralCamera
    if model == "fisheye":
        camera = KannalaBrandtCamera(size[0], size[1], *map(float, (K[0, 0], K[1, 1], K[0, 2], K[1, 2], *np.ravel(D))))
    else:
        intrinsics = (K[0, 0], K[1, 1], K[0, 2], K[1, 2], K[0, 1], *np.ravel(D)[:4])
        camera = UnifiedCamera(size[0], size[1], xi, *map(float, intrinsics))
    errors = np.empty(kept.size)
    for n, (view, rvec, tvec) in enumerate(zip(kept, rvecs, tvecs)):
        p_cam = obj @ cv2.Rodrigues(np.ravel(rvec))[0].T + np.ravel(tvec)
        uv_px, valid = camera.project(p_cam)
        residual = np.where(valid[:, None], uv_px - corners[view], np.inf)
        errors[n] = np.sqrt(np.mean(np.sum(residual**2, axis=1)))
    return camera, kept, errors


def calibrate(
    frames: Iterable[tuple[str, np.ndarray | None]],
    board: Board,
    model: str = "omni",
    fix_skew: bool = True,
    distortion: bool = True,
) -> CalibrationResult:
    """Detect the board in every frame, fit ``model``; while the worst view is far above the
    median (OUTLIER_FACTOR, OUTLIER_FLOOR_PX), drop it and fit again.

    Args:
        frames: ``(name, gray)`` pairs, ``gray`` uint8 (H, W) or None for an unreadable input.
        board: the chessboard.
        model: ``"omni"`` (unified model, cv2.omnidir), ``"pinhole"`` (cv2.calibrateCamera) or
            ``"fisheye"`` (Kannala-Brandt, cv2.fisheye.calibrate).
        fix_skew: keep the skew at 0 (required to write a Kalibr file); omni only.
        distortion: fit k1, k2, p1, p2 (fisheye: k1..k4); when False they stay 0. With a large xi (a
            catadioptric camera) the distortion trades off against xi: xi = 2.9 without
            distortion and xi = 1.4 with k1 = -0.44 reproject the same corners to 0.05 px.

    Raises:
        ConfigError: unknown model.
        CalibrationError: nothing readable, no board anywhere, fewer than MIN_VIEWS usable
            views, or the solver failed.
    """
    if model not in MODELS:
        raise ConfigError(f"unknown camera model {model!r} (supported: {', '.join(MODELS)})")
    detections, size = detect_all(frames, board)
    views = [i for i, d in enumerate(detections) if d.found]
    if len(views) < MIN_VIEWS:
        raise CalibrationError(
            f"only {len(views)} of {len(detections)} images show the {board.size} board; "
            f"need at least {MIN_VIEWS} views"
        )
    corners = cast(list[np.ndarray], [detections[i].corners_uv_px for i in views])  # found: not None
    candidates = np.arange(len(views))  # positions in ``views`` of the next fit's views
    dropped: list[tuple[int, str]] = []
    while True:  # fit; drop the worst view if it is far above the median; fit again
        camera, kept, errors = _fit([corners[k] for k in candidates], board, size, model, fix_skew, distortion)
        dropped += [(views[k], _REJECTED.get(model, "")) for k in np.delete(candidates, kept)]
        kept = candidates[kept]
        limit = max(OUTLIER_FACTOR * float(np.median(errors)), OUTLIER_FLOOR_PX)
        worst = int(np.argmax(errors))
        if errors[worst] <= limit or kept.size <= MIN_VIEWS:
            break
        reason = f"reprojection error {errors[worst]:.2f} px > {limit:.2f} px ({OUTLIER_FACTOR:g}x the median view)"
        dropped.append((views[kept[worst]], reason))
        candidates = np.delete(kept, worst)
    return CalibrationResult(
        camera=camera,
        model=model,
        board=board,
        rms_px=float(np.sqrt(np.mean(errors**2))),
        detections=detections,
        used=tuple(views[k] for k in kept),
        view_errors_px=tuple(float(e) for e in errors),
        dropped=tuple(sorted(dropped)),
    )


def coverage_image(result: CalibrationResult) -> np.ndarray:
    """A BGR uint8 (H, W, 3) map of every detected corner over the image frame.

    Each used view is drawn as its corners and the outline of its corner grid, in one hue
    per view; dropped views as red crosses; pixels outside the camera's valid disk are black.
    """
    image = np.where(result.camera.valid_mask()[:, :, None], np.uint8(64), np.uint8(0)).repeat(3, axis=2)
    rows, columns = result.board.rows, result.board.columns
    for n, view in enumerate(result.used):
        corners_uv_px = cast(np.ndarray, result.detections[view].corners_uv_px)  # a used view's: found
        grid = np.round(corners_uv_px).astype(np.int32).reshape(rows, columns, 2)
        outline = np.concatenate([grid[0, :], grid[1:, -1], grid[-1, -2::-1], grid[-2:0:-1, 0]])
        hue = 180 * n // len(result.used)
        # numpy's stubs take np.uint8 of a nested list for a scalar; it is a (1, 1, 3) array
        colour = cv2.cvtColor(np.uint8([[[hue, 200, 255]]]), cv2.COLOR_HSV2BGR)[0, 0].tolist()  # type: ignore[arg-type, call-overload]
        cv2.polylines(image, [outline.reshape(-1, 1, 2)], True, colour, 1, cv2.LINE_AA)
        for u, v in grid.reshape(-1, 2):
            cv2.circle(image, (int(u), int(v)), 2, colour, -1, cv2.LINE_AA)
    for view, _ in result.dropped:
        for u, v in np.round(cast(np.ndarray, result.detections[view].corners_uv_px)).astype(int):  # found
            cv2.drawMarker(image, (int(u), int(v)), (0, 0, 255), cv2.MARKER_TILTED_CROSS, 6, 1)
    return image


def coverage_figure(result: CalibrationResult) -> np.ndarray:
    """:func:`coverage_image` under a caption band: its title and legend, (H + band, W, 3) uint8."""
    lines = [
        f"calibration coverage: {len(result.used)} views used, RMS {result.rms_px:.3f} px",
        "dots and outline: the corners of one used view (one colour per view)",
        f"red crosses: the corners of the {len(result.dropped)} dropped view(s); black: outside the lens' image",
    ]
    scale = max(0.3, min(0.45, 0.45 * result.camera.width / 720))  # fits 720 px; readable below
    band = np.full((18 * len(lines) + 8, result.camera.width, 3), 255, np.uint8)
    for i, line in enumerate(lines):
        cv2.putText(band, line, (6, 18 * i + 18), cv2.FONT_HERSHEY_SIMPLEX, scale, (0, 0, 0), 1, cv2.LINE_AA)
    return np.vstack([band, coverage_image(result)])
