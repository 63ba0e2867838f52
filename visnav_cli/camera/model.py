"""What the rest of visnav needs from a camera: the :class:`CentralCamera` protocol.

Every model here is central (all rays meet in one optical centre), so a pixel is a unit
bearing and back. The models: :class:`~visnav_cli.camera.unified.UnifiedCamera` (unified /
Mei with radtan; xi = 0 is a pinhole), :class:`~visnav_cli.camera.kannala_brandt.KannalaBrandtCamera`,
:class:`~visnav_cli.camera.double_sphere.DoubleSphereCamera` and
:class:`~visnav_cli.camera.eucm.EucmCamera`. :class:`SensorGrid` holds the pixel bookkeeping
they share.
"""

from __future__ import annotations

from typing import Protocol, cast

import numpy as np

from visnav_cli.arrays import keep_last, read_only
from visnav_cli.errors import CameraError


class CentralCamera(Protocol):
    """A central camera model on a ``width`` x ``height`` sensor (pixel centres at integers)."""

    @property
    def width(self) -> int: ...

    @property
    def height(self) -> int: ...

    @property
    def cx(self) -> float:
        """Principal point, u (px)."""
        ...

    @property
    def cy(self) -> float:
        """Principal point, v (px)."""
        ...

    @property
    def centre_pixel_rad(self) -> float:
        """Angle (rad) subtended by one pixel along u at the principal point."""
        ...

    def project(self, p_cam: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(N, 3) camera-frame points -> ``uv_px`` (N, 2), NaN where invalid, and ``valid`` (N,)."""
        ...

    def lift(self, uv_px: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(N, 2) pixels -> unit ``bearings`` (N, 3), NaN where invalid, and ``valid`` (N,)."""
        ...

    def contains(self, uv_px: np.ndarray) -> np.ndarray:
        """(N, 2) pixels -> (N,) bool, on the sensor."""
        ...

    def pixel_grid(self) -> np.ndarray:
        """(height * width, 2) pixel centres, row-major."""
        ...

    def valid_mask(self) -> np.ndarray:
        """(height, width) bool, read-only: the pixels that see the world."""
        ...


class SensorGrid:
    """The sensor's pixels, shared by the models (which define ``width``, ``height`` and ``lift``)."""

    width: int
    height: int

    def lift(self, uv_px: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        raise NotImplementedError

    def contains(self, uv_px: np.ndarray) -> np.ndarray:
        """Whether pixels lie on the sensor, (N, 2) -> (N,) bool (pixel centres at integers)."""
        uv_px = np.asarray(uv_px, dtype=float).reshape(-1, 2)
        with np.errstate(invalid="ignore"):
            return (
                (uv_px[:, 0] >= -0.5)
                & (uv_px[:, 0] <= self.width - 0.5)
                & (uv_px[:, 1] >= -0.5)
                & (uv_px[:, 1] <= self.height - 0.5)
            )

    def pixel_grid(self) -> np.ndarray:
        """Pixel centres of the whole sensor, shape (height * width, 2), row-major."""
        v, u = np.mgrid[0 : self.height, 0 : self.width].astype(float)
        return np.stack([u.ravel(), v.ravel()], axis=1)

    def valid_mask(self) -> np.ndarray:
        """(height, width) bool, read-only: the pixels that see the world (lift is valid)."""
        _, valid = lifted_pixels(cast(CentralCamera, self))
        return valid.reshape(self.height, self.width)


@keep_last
def lifted_pixels(camera: CentralCamera) -> tuple[np.ndarray, np.ndarray]:
    """``camera.lift(camera.pixel_grid())``, read-only: the bearings (height * width, 3) of every
    pixel and their validity. Kept for the last camera lifted (cameras are values), so that the
    renderer and the frontend of one run lift the sensor once."""
    bearings, valid = camera.lift(camera.pixel_grid())
    return read_only(bearings), read_only(valid)


def check_intrinsics(width: float, height: float, fx: float, fy: float, values: tuple[float, ...]) -> None:
    """The checks every model makes: finite parameters, a whole positive resolution, positive focal lengths.

    Raises:
        CameraError: one of them fails.
    """
    if not all(np.isfinite((fx, fy, *values))):
        raise CameraError("camera parameters must be finite numbers")
    if int(width) != width or int(height) != height or width <= 0 or height <= 0:
        raise CameraError(f"camera resolution must be positive integers, got {width}x{height}")
    if fx <= 0 or fy <= 0:
        raise CameraError(f"focal lengths must be positive, got fx={fx}, fy={fy}")


def normalised(fx: float, fy: float, cx: float, cy: float, uv_px: np.ndarray) -> np.ndarray:
    """Pixels to normalised image coordinates ``((u - cx) / fx, (v - cy) / fy)``, (N, 2) -> (N, 2)."""
    uv_px = np.asarray(uv_px, dtype=float).reshape(-1, 2)
    return np.stack([(uv_px[:, 0] - cx) / fx, (uv_px[:, 1] - cy) / fy], axis=1)


def to_pixels(fx: float, fy: float, cx: float, cy: float, m: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """Normalised coordinates (N, 2) to pixels (N, 2), NaN where not ``valid`` (N,)."""
    uv = np.stack([fx * m[:, 0] + cx, fy * m[:, 1] + cy], axis=1)
    uv[~valid] = np.nan
    return uv


def unit_rows(v: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """Rows of ``v`` (N, 3) scaled to unit length, NaN where not ``valid`` (N,)."""
    with np.errstate(invalid="ignore", divide="ignore"):
        out = v / np.linalg.norm(v, axis=1, keepdims=True)
    out[~valid] = np.nan
    return cast(np.ndarray, out)


def sphere_horizon(alpha: float) -> float:
    """``w1`` of the double sphere and EUCM domains: ``alpha / (1 - alpha)`` for alpha <= 0.5,
    ``(1 - alpha) / alpha`` above."""
    return alpha / (1.0 - alpha) if alpha <= 0.5 else (1.0 - alpha) / alpha
