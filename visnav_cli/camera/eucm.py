"""The extended unified model (Khomutenko, Garcia and Martinet 2016; Kalibr's ``eucm``), vectorised.

The unified model with the sphere stretched into an ellipsoid of revolution (``beta``) and
the projection centre written as a weight ``alpha`` between the ellipsoid and the plane:

    rho = sqrt(beta (x^2 + y^2) + z^2),
    m = p_xy / (alpha rho + (1 - alpha) z),  u = fx m_x + cx,  v = fy m_y + cy,

valid on ``z > -w rho`` with ``w = alpha / (1 - alpha)`` (alpha <= 0.5) or ``(1 - alpha) /
alpha`` (above). With beta = 1 it is the unified model with ``xi = alpha / (1 - alpha)`` and
focal length ``fx (1 + xi)``. Its inverse is closed form on ``r^2 = |m|^2 <= 1 / (beta (2 alpha
- 1))`` (any r for alpha <= 0.5):

    m_z = (1 - beta alpha^2 r^2) / (alpha sqrt(1 - (2 alpha - 1) beta r^2) + 1 - alpha),
    X = (m_x, m_y, m_z) / sqrt(r^2 + m_z^2).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import cast

import numpy as np

from visnav_cli.camera.model import SensorGrid, check_intrinsics, normalised, sphere_horizon, to_pixels, unit_rows
from visnav_cli.errors import CameraError


@dataclass(frozen=True)
class EucmCamera(SensorGrid):
    """Intrinsics of an extended unified camera: pixels, ``alpha`` in [0, 1], ``beta`` > 0."""

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float
    alpha: float
    beta: float

    def __post_init__(self) -> None:
        check_intrinsics(self.width, self.height, self.fx, self.fy, (self.cx, self.cy, self.alpha, self.beta))
        if not (0.0 <= self.alpha <= 1.0 and self.beta > 0.0):
            raise CameraError(f"EUCM needs alpha in [0, 1] and beta > 0, got {self.alpha}, {self.beta}")

    @property
    def centre_pixel_rad(self) -> float:
        return 1.0 / self.fx  # on the axis rho = z: the denominator is 1

    def _rho(self, p: np.ndarray) -> np.ndarray:
        return cast(np.ndarray, np.sqrt(self.beta * (p[:, 0] ** 2 + p[:, 1] ** 2) + p[:, 2] ** 2))

    def project(self, p_cam: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Project camera-frame points (N, 3) to ``uv_px`` (N, 2), NaN where invalid, and
        ``valid`` (N,): False at the origin and outside ``z > -w rho``."""
        p_cam = np.asarray(p_cam, dtype=float).reshape(-1, 3)
        rho = self._rho(p_cam)
        denominator = self.alpha * rho + (1.0 - self.alpha) * p_cam[:, 2]
        valid = (rho > 0) & (p_cam[:, 2] > -sphere_horizon(self.alpha) * rho) & (denominator > 0)
        with np.errstate(divide="ignore", invalid="ignore"):
            m = p_cam[:, :2] / denominator[:, None]
        return to_pixels(self.fx, self.fy, self.cx, self.cy, m, valid), valid

    def lift(self, uv_px: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Lift pixels (N, 2) to unit ``bearings`` (N, 3) in closed form, NaN where invalid, and
        ``valid`` (N,): False beyond ``r^2 = 1 / (beta (2 alpha - 1))`` or outside the domain."""
        m = normalised(self.fx, self.fy, self.cx, self.cy, uv_px)
        r2 = np.sum(m * m, axis=1)
        a = self.alpha
        inner = 1.0 - (2.0 * a - 1.0) * self.beta * r2
        with np.errstate(invalid="ignore"):
            mz = (1.0 - self.beta * a * a * r2) / (a * np.sqrt(inner) + 1.0 - a)
            bearings = unit_rows(np.stack([m[:, 0], m[:, 1], mz], axis=1), np.isfinite(r2))
            valid = (inner >= 0.0) & (bearings[:, 2] > -sphere_horizon(a) * self._rho(bearings))
        bearings[~valid] = np.nan
        return bearings, valid
