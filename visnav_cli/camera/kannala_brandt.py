"""The Kannala-Brandt model (Kannala and Brandt 2006), as OpenCV's ``cv2.fisheye`` and
Kalibr's ``pinhole`` + ``equidistant`` use it, vectorised over points.

The image radius is a polynomial in the angle ``theta`` between the ray and the optical axis
(the paper's (6), with its first coefficient fixed at 1 and four more terms):

    theta = atan2(|p_xy|, p_z),
    theta_d = theta (1 + k1 theta^2 + k2 theta^4 + k3 theta^6 + k4 theta^8),
    m = theta_d p_xy / |p_xy|,  u = fx m_x + cx,  v = fy m_y + cy.

It sees beyond 90 degrees: ``theta`` runs up to :attr:`KannalaBrandtCamera.theta_max`, where
``theta_d`` stops increasing (or pi). Lifting inverts the polynomial by Newton's method.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import cast

import numpy as np

from visnav_cli.camera.model import SensorGrid, check_intrinsics, normalised, to_pixels
from visnav_cli.errors import CameraError

#: Newton iterations on theta; converges to machine precision well before this.
_NEWTON_ITERATIONS = 30
#: Largest residual |theta_d(theta) - r_d| (normalised units) accepted as a converged inverse.
_NEWTON_TOLERANCE = 1e-10


@dataclass(frozen=True)
class KannalaBrandtCamera(SensorGrid):
    """Intrinsics of a Kannala-Brandt (equidistant fisheye) camera; pixels except k1..k4 (unitless)."""

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float
    k1: float = 0.0
    k2: float = 0.0
    k3: float = 0.0
    k4: float = 0.0

    def __post_init__(self) -> None:
        check_intrinsics(self.width, self.height, self.fx, self.fy, (self.cx, self.cy, *self.D))
        if self.theta_max < np.radians(10.0):
            raise CameraError(
                f"the Kannala-Brandt polynomial stops increasing at {np.degrees(self.theta_max):.1f} deg "
                "(k1..k4 out of range)"
            )

    @property
    def K(self) -> np.ndarray:
        """3x3 camera matrix, as ``cv2.fisheye`` takes it."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    @property
    def D(self) -> np.ndarray:
        """Distortion coefficients ``(k1, k2, k3, k4)``, shape (4,)."""
        return np.array([self.k1, self.k2, self.k3, self.k4])

    @property
    def centre_pixel_rad(self) -> float:
        return 1.0 / self.fx  # d theta_d / d theta = 1 at theta = 0

    @property
    def theta_max(self) -> float:
        """Largest ray angle (rad) of the model: the first zero of d theta_d / d theta, or pi."""
        # d theta_d / d theta = 1 + 3 k1 t + 5 k2 t^2 + 7 k3 t^3 + 9 k4 t^4 with t = theta^2
        roots = np.roots([9.0 * self.k4, 7.0 * self.k3, 5.0 * self.k2, 3.0 * self.k1, 1.0])
        real = roots.real[(np.abs(roots.imag) <= 1e-12 * np.abs(roots)) & (roots.real > 0.0)]
        return float(min(np.pi, np.sqrt(real.min()))) if real.size else float(np.pi)

    def theta_d(self, theta: np.ndarray) -> np.ndarray:
        """The distorted angle of (6): ``theta (1 + k1 theta^2 + ... + k4 theta^8)``, elementwise."""
        t = theta * theta
        return cast(np.ndarray, theta * (1.0 + t * (self.k1 + t * (self.k2 + t * (self.k3 + t * self.k4)))))

    def _dtheta_d(self, theta: np.ndarray) -> np.ndarray:
        t = theta * theta
        return cast(
            np.ndarray, 1.0 + t * (3.0 * self.k1 + t * (5.0 * self.k2 + t * (7.0 * self.k3 + t * 9.0 * self.k4)))
        )

    def project(self, p_cam: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Project camera-frame points to pixels.

        Args:
            p_cam: (N, 3) points in the camera frame (only the direction counts).

        Returns:
            ``uv_px`` (N, 2), NaN where not projectable, and ``valid`` (N,): False at the
            origin and for rays at ``theta >= theta_max``. Points may project off the sensor.
        """
        p_cam = np.asarray(p_cam, dtype=float).reshape(-1, 3)
        r_xy = np.hypot(p_cam[:, 0], p_cam[:, 1])
        theta = np.arctan2(r_xy, p_cam[:, 2])
        valid = (r_xy > 0) | (p_cam[:, 2] > 0)
        valid &= theta < self.theta_max
        with np.errstate(divide="ignore", invalid="ignore"):
            scale = np.where(r_xy > 0, self.theta_d(theta) / r_xy, 0.0)
        uv = to_pixels(self.fx, self.fy, self.cx, self.cy, p_cam[:, :2] * scale[:, None], valid)
        valid &= np.all(np.isfinite(uv), axis=1)
        uv[~valid] = np.nan
        return uv, valid

    def lift(self, uv_px: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Lift pixels to unit bearings, inverting (6) for theta by Newton's method.

        Args:
            uv_px: (N, 2) pixel coordinates.

        Returns:
            ``bearings`` (N, 3), NaN where invalid, and ``valid`` (N,): False beyond the image
            of ``theta_max`` (``r_d >= theta_d(theta_max)``) or where Newton did not converge.
        """
        m = normalised(self.fx, self.fy, self.cx, self.cy, uv_px)
        r_d = np.hypot(m[:, 0], m[:, 1])
        theta_max = self.theta_max
        with np.errstate(invalid="ignore"):
            valid = r_d < self.theta_d(np.array(theta_max))
        theta = np.where(valid, np.minimum(r_d, theta_max), np.nan)
        for _ in range(_NEWTON_ITERATIONS):
            with np.errstate(invalid="ignore"):
                theta = np.clip(theta - (self.theta_d(theta) - r_d) / self._dtheta_d(theta), 0.0, theta_max)
        with np.errstate(invalid="ignore"):
            valid &= np.abs(self.theta_d(theta) - r_d) < _NEWTON_TOLERANCE * np.maximum(1.0, r_d)
            valid &= theta < theta_max
            scale = np.where(r_d > 0, np.sin(theta) / r_d, 0.0)  # m = 0 there: the optical axis
        bearings = np.stack([m[:, 0] * scale, m[:, 1] * scale, np.cos(theta)], axis=1)
        bearings /= np.linalg.norm(bearings, axis=1, keepdims=True)
        bearings[~valid] = np.nan
        return bearings, valid
