"""The double sphere model (Usenko, Demmel and Cremers 2018; Kalibr's ``ds``), vectorised.

A point is projected onto a unit sphere, then onto a second unit sphere shifted by ``xi``
along the optical axis, then perspectively from a centre ``alpha / (1 - alpha)`` behind the
second sphere's centre onto the normalised plane:

    d1 = |p|,  d2 = sqrt(x^2 + y^2 + (xi d1 + z)^2),
    m = p_xy / (alpha d2 + (1 - alpha) (xi d1 + z)),  u = fx m_x + cx,  v = fy m_y + cy,

valid on the domain ``z > -w2 d1`` with ``w2 = (w1 + xi) / sqrt(2 w1 xi + xi^2 + 1)`` and
``w1 = alpha / (1 - alpha)`` (alpha <= 0.5) or ``(1 - alpha) / alpha`` (above). Its inverse
is closed form on ``r^2 = |m|^2 <= 1 / (2 alpha - 1)`` (any r for alpha <= 0.5):

    m_z = (1 - alpha^2 r^2) / (alpha sqrt(1 - (2 alpha - 1) r^2) + 1 - alpha),
    X = (m_z xi + sqrt(m_z^2 + (1 - xi^2) r^2)) / (m_z^2 + r^2) (m_x, m_y, m_z) - (0, 0, xi).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from visnav_cli.camera.model import SensorGrid, check_intrinsics, normalised, sphere_horizon, to_pixels, unit_rows
from visnav_cli.errors import CameraError


@dataclass(frozen=True)
class DoubleSphereCamera(SensorGrid):
    """Intrinsics of a double sphere camera: pixels, ``xi`` in [-1, 1], ``alpha`` in [0, 1]."""

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float
    xi: float
    alpha: float

    def __post_init__(self) -> None:
        check_intrinsics(self.width, self.height, self.fx, self.fy, (self.cx, self.cy, self.xi, self.alpha))
        # xi = -1 is degenerate: every ray through the centre meets the second sphere at its pole
        # (the pixel at the centre subtends no angle)
        if not (-1.0 < self.xi <= 1.0 and 0.0 <= self.alpha <= 1.0):
            raise CameraError(f"double sphere needs xi in (-1, 1] and alpha in [0, 1], got {self.xi}, {self.alpha}")

    @property
    def centre_pixel_rad(self) -> float:
        return (1.0 + self.xi) / self.fx  # on the axis the denominator is 1 + xi

    @property
    def min_z(self) -> float:
        """``-w2``: the smallest z of a unit ray in the model's domain (exclusive)."""
        w1 = sphere_horizon(self.alpha)
        return -(w1 + self.xi) / float(np.sqrt(2.0 * w1 * self.xi + self.xi**2 + 1.0))

    def project(self, p_cam: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Project camera-frame points (N, 3) to ``uv_px`` (N, 2), NaN where invalid, and
        ``valid`` (N,): False at the origin and outside the domain ``z > -w2 d1``."""
        p_cam = np.asarray(p_cam, dtype=float).reshape(-1, 3)
        x, y, z = p_cam.T
        d1 = np.linalg.norm(p_cam, axis=1)
        k = self.xi * d1 + z
        denominator = self.alpha * np.sqrt(x * x + y * y + k * k) + (1.0 - self.alpha) * k
        valid = (d1 > 0) & (z > self.min_z * d1) & (denominator > 0)
        with np.errstate(divide="ignore", invalid="ignore"):
            m = p_cam[:, :2] / denominator[:, None]
        uv = to_pixels(self.fx, self.fy, self.cx, self.cy, m, valid)
        return uv, valid

    def lift(self, uv_px: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Lift pixels (N, 2) to unit ``bearings`` (N, 3) in closed form, NaN where invalid, and
        ``valid`` (N,): False beyond ``r^2 = 1 / (2 alpha - 1)`` or where the ray leaves the domain."""
        m = normalised(self.fx, self.fy, self.cx, self.cy, uv_px)
        r2 = np.sum(m * m, axis=1)
        a, xi = self.alpha, self.xi
        inner = 1.0 - (2.0 * a - 1.0) * r2
        with np.errstate(invalid="ignore", divide="ignore"):
            mz = (1.0 - a * a * r2) / (a * np.sqrt(inner) + 1.0 - a)
            outer = mz * mz + (1.0 - xi * xi) * r2
            factor = (mz * xi + np.sqrt(outer)) / (mz * mz + r2)
            bearings = unit_rows(
                np.stack([factor * m[:, 0], factor * m[:, 1], factor * mz - xi], axis=1), np.isfinite(r2)
            )
            valid = (inner >= 0.0) & (outer >= 0.0) & (bearings[:, 2] > self.min_z)
        bearings[~valid] = np.nan
        return bearings, valid
