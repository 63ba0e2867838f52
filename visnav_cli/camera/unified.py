"""The unified (Mei) camera model, the paper's (2), vectorised over points.

A 3-D point ``p_cam`` in the camera frame (x right, y down, z forward) is projected onto
the unit sphere, then perspectively from a centre ``xi`` above the sphere's centre onto the
normalised plane, distorted by Mei's radial-tangential model and mapped to pixels:

    Xs = p / |p|,  m = Xs_xy / (Xs_z + xi),  m_d = distort(m),
    u = fx m_d,x + skew m_d,y + cx,  v = fy m_d,y + cy.

``xi = 0`` is a pinhole camera. The parameters and their conventions are those of
``cv2.omnidir``; see ``docs`` / method.md section 2.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from visnav_cli.arrays import row_norms
from visnav_cli.camera.model import CentralCamera, SensorGrid
from visnav_cli.errors import CameraError

#: Newton iterations of the undistortion; converges to machine precision well before this.
_UNDISTORT_ITERATIONS = 20
#: Largest residual |distort(m) - m_d| (normalised units) accepted as a converged inverse.
_UNDISTORT_TOLERANCE = 1e-10


@dataclass(frozen=True)
class UnifiedCamera(SensorGrid):
    """Intrinsics of a central camera under the unified model with radtan distortion.

    Attributes are in pixels except ``xi`` and the distortion coefficients (unitless). ``k3``
    (the r^6 term of OpenCV's and ROS ``plumb_bob``'s pinhole) is for the pinhole (xi = 0)
    only, and enters the equations only where it is nonzero.
    """

    width: int
    height: int
    xi: float
    fx: float
    fy: float
    cx: float
    cy: float
    skew: float = 0.0
    k1: float = 0.0
    k2: float = 0.0
    p1: float = 0.0
    p2: float = 0.0
    k3: float = 0.0

    def __post_init__(self) -> None:
        values = (self.xi, self.fx, self.fy, self.cx, self.cy, self.skew, self.k1, self.k2, self.p1, self.p2, self.k3)
        if not all(np.isfinite(values)):
            raise CameraError("camera parameters must be finite numbers")
        if int(self.width) != self.width or int(self.height) != self.height or self.width <= 0 or self.height <= 0:
            raise CameraError(f"camera resolution must be positive integers, got {self.width}x{self.height}")
        if self.fx <= 0 or self.fy <= 0:
            raise CameraError(f"focal lengths must be positive, got fx={self.fx}, fy={self.fy}")
        if self.xi < 0:
            raise CameraError(f"xi must be >= 0, got {self.xi}")
        if self.k3 != 0.0 and self.xi != 0.0:
            raise CameraError(f"k3 is for the pinhole (xi = 0) only, got k3={self.k3} with xi={self.xi}")

    # --- matrices in OpenCV's form -------------------------------------------------------
    @property
    def K(self) -> np.ndarray:
        """3x3 camera matrix (with skew), as ``cv2.omnidir`` takes it."""
        return np.array([[self.fx, self.skew, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    @property
    def D(self) -> np.ndarray:
        """Distortion coefficients ``(k1, k2, p1, p2)``, shape (4,), or ``(k1, k2, p1, p2, k3)``
        (5,) when k3 is nonzero (OpenCV's order)."""
        return np.array([self.k1, self.k2, self.p1, self.p2, *([self.k3] if self.k3 else [])])

    @property
    def has_distortion(self) -> bool:
        return any((self.k1, self.k2, self.p1, self.p2, self.k3))

    @property
    def centre_pixel_rad(self) -> float:
        """Angle of one pixel along u at the principal point, ``(1 + xi) / fx`` (rad)."""
        return (1.0 + self.xi) / self.fx

    @property
    def min_z(self) -> float:
        """Smallest sphere z-coordinate that still projects one to one: ``-min(xi, 1/xi)``."""
        if self.xi == 0.0:
            return 0.0
        return -min(self.xi, 1.0 / self.xi)

    # --- distortion ----------------------------------------------------------------------
    def distort(self, m: np.ndarray) -> np.ndarray:
        """Mei's radial-tangential distortion of normalised points, (N, 2) -> (N, 2); the identity
        (a copy) without coefficients."""
        if not self.has_distortion:
            return m.copy()
        x, y = m[:, 0], m[:, 1]
        r2 = x * x + y * y
        radial = 1.0 + self.k1 * r2 + self.k2 * r2 * r2
        if self.k3:
            radial = radial + self.k3 * r2 * r2 * r2
        xd = x * radial + 2.0 * self.p1 * x * y + self.p2 * (r2 + 2.0 * x * x)
        yd = y * radial + self.p1 * (r2 + 2.0 * y * y) + 2.0 * self.p2 * x * y
        return np.stack([xd, yd], axis=1)

    def undistort(self, m_d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Inverse of :meth:`distort` by Newton's method, (N, 2) -> ((N, 2), valid (N,)).

        ``valid`` is False where the iteration did not converge (outside the region where
        the distortion is invertible); those rows are NaN.
        """
        if not self.has_distortion:
            return m_d.copy(), np.isfinite(m_d).all(axis=1)
        k1, k2, p1, p2 = self.k1, self.k2, self.p1, self.p2
        m = m_d.copy()
        active = np.arange(len(m))  # points still moving; converged ones drop out
        for _ in range(_UNDISTORT_ITERATIONS):
            x, y = m[active, 0], m[active, 1]
            r2 = x * x + y * y
            radial = 1.0 + k1 * r2 + k2 * r2 * r2
            dradial = 2.0 * (k1 + 2.0 * k2 * r2)  # d radial / d x = dradial * x
            if self.k3:
                radial = radial + self.k3 * r2 * r2 * r2
                dradial = dradial + 6.0 * self.k3 * r2 * r2
            j11 = radial + dradial * x * x + 2.0 * p1 * y + 6.0 * p2 * x
            j12 = dradial * x * y + 2.0 * p1 * x + 2.0 * p2 * y
            j22 = radial + dradial * y * y + 6.0 * p1 * y + 2.0 * p2 * x
            f = self.distort(m[active]) - m_d[active]
            det = j11 * j22 - j12 * j12  # the Jacobian is symmetric
            with np.errstate(divide="ignore", invalid="ignore"):
                dx = (j22 * f[:, 0] - j12 * f[:, 1]) / det
                dy = (-j12 * f[:, 0] + j11 * f[:, 1]) / det
                m[active] -= np.stack([dx, dy], axis=1)
                active = active[~(np.abs(dx) + np.abs(dy) <= 1e-15)]
            if not active.size:
                break
        with np.errstate(invalid="ignore"):
            residual = np.linalg.norm(self.distort(m) - m_d, axis=1)
            valid = residual < _UNDISTORT_TOLERANCE * np.maximum(1.0, np.linalg.norm(m_d, axis=1))
        m[~valid] = np.nan
        return m, valid

    # --- projection and lifting ------------------------------------------------------------
    def project(self, p_cam: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Project camera-frame points to pixels.

        Args:
            p_cam: (N, 3) points in the camera frame (any scale; only the direction counts).

        Returns:
            ``uv_px`` (N, 2) pixel coordinates, NaN where not projectable, and ``valid`` (N,),
            False for points behind the model's horizon (``Xs_z <= -min(xi, 1/xi)``) or at the
            origin. Points may project outside the sensor: see :meth:`contains`.
        """
        p_cam = np.asarray(p_cam, dtype=float).reshape(-1, 3)
        norm = row_norms(p_cam)
        with np.errstate(divide="ignore", invalid="ignore"):
            xs = p_cam / norm[:, None]
            valid = (norm > 0) & (xs[:, 2] > self.min_z)
            m = xs[:, :2] / (xs[:, 2:3] + self.xi)
        m[~valid] = np.nan
        md = self.distort(m)
        uv = np.stack([self.fx * md[:, 0] + self.skew * md[:, 1] + self.cx, self.fy * md[:, 1] + self.cy], axis=1)
        valid &= np.isfinite(uv).all(axis=1)
        uv[~valid] = np.nan
        return uv, valid

    def lift(self, uv_px: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Lift pixels to unit bearings on the sphere, the paper's (2) in closed form.

        Args:
            uv_px: (N, 2) pixel coordinates.

        Returns:
            ``bearings`` (N, 3) unit vectors in the camera frame, NaN where invalid, and
            ``valid`` (N,): False outside the model's image disk (``1 + (1 - xi^2) r^2 < 0``)
            or where the distortion cannot be inverted.
        """
        uv_px = np.asarray(uv_px, dtype=float).reshape(-1, 2)
        yd = (uv_px[:, 1] - self.cy) / self.fy
        xd = (uv_px[:, 0] - self.cx - self.skew * yd) / self.fx
        m, valid = self.undistort(np.stack([xd, yd], axis=1))
        r2 = (m * m).sum(axis=1)
        arg = 1.0 + (1.0 - self.xi**2) * r2
        with np.errstate(invalid="ignore"):
            valid &= arg >= 0.0
            factor = (self.xi + np.sqrt(np.where(valid, arg, np.nan))) / (r2 + 1.0)
        bearings = np.stack([factor * m[:, 0], factor * m[:, 1], factor - self.xi], axis=1)
        bearings /= row_norms(bearings, keepdims=True)
        bearings[~valid] = np.nan
        return bearings, valid


def ray_disagreement_px(camera: CentralCamera, other: CentralCamera, step_px: int = 8) -> float:
    """How far apart two cameras put the same rays: the median, over the pixels ``camera`` sees
    (every ``step_px``-th), of the distance from each pixel to where ``other`` projects its ray
    (px; inf where ``other`` cannot project it). 0 for the same camera."""
    uv_px = camera.pixel_grid().reshape(camera.height, camera.width, 2)[::step_px, ::step_px].reshape(-1, 2)
    bearings, valid = camera.lift(uv_px)
    uv_other, projected = other.project(bearings[valid])
    distance = np.linalg.norm(uv_other - uv_px[valid], axis=1)
    return float(np.median(np.where(projected, distance, np.inf))) if len(distance) else float("inf")
