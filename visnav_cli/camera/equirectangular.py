"""The equirectangular (360 degree) camera: the longitude and latitude of the bearing as pixels.

What Insta360, Ricoh Theta and GoPro Max cameras write once their two fisheyes are stitched.
In the camera frame (x right, y down, z forward) a bearing ``b`` has

    longitude = atan2(b_x, b_z)  in (-pi, pi], 0 straight ahead, positive to the right,
    latitude  = asin(b_y)        in [-pi/2, pi/2], positive below the horizon,

and the pixel (pixel centres at integers, as every model here)

    u = (longitude + pi) W / (2 pi) - 1/2,   v = (latitude + pi/2) H / pi - 1/2.

So the pixel u = 0 is centred half a pixel east of longitude -pi (straight behind), the
principal point ``(cx, cy) = ((W - 1) / 2, (H - 1) / 2)`` looks straight ahead, the row v =
-1/2 is the zenith and v = H - 1/2 the nadir. The seam is the edge u = -1/2 = W - 1/2 behind
the camera: ``lift`` wraps u (any finite u is a longitude), ``project`` puts longitude pi on
u = W - 1/2. Every bearing is valid, the poles included (both map to their row's middle,
u = cx); every pixel of the sensor sees the world. There are no intrinsics beyond the
resolution: nothing to calibrate.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from visnav_cli.camera.model import SensorGrid, check_intrinsics


@dataclass(frozen=True)
class EquirectangularCamera(SensorGrid):
    """An equirectangular image of the whole sphere, ``width`` x ``height`` pixels (360 x 180 deg)."""

    width: int
    height: int

    def __post_init__(self) -> None:
        check_intrinsics(self.width, self.height, self.fx, self.fy, ())

    @property
    def fx(self) -> float:
        """Pixels per radian of longitude, ``W / (2 pi)``."""
        return self.width / (2.0 * np.pi)

    @property
    def fy(self) -> float:
        """Pixels per radian of latitude, ``H / pi``."""
        return self.height / np.pi

    @property
    def cx(self) -> float:
        return (self.width - 1) / 2.0

    @property
    def cy(self) -> float:
        return (self.height - 1) / 2.0

    @property
    def centre_pixel_rad(self) -> float:
        return 1.0 / self.fx  # on the equator one pixel along u is 2 pi / W

    def project(self, p_cam: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Project camera-frame points (N, 3) to ``uv_px`` (N, 2), NaN where invalid, and
        ``valid`` (N,): False only at the origin (and for non-finite points)."""
        p_cam = np.asarray(p_cam, dtype=float).reshape(-1, 3)
        norm = np.linalg.norm(p_cam, axis=1)
        valid = np.isfinite(norm) & (norm > 0)
        with np.errstate(invalid="ignore", divide="ignore"):
            longitude = np.arctan2(p_cam[:, 0], p_cam[:, 2])
            latitude = np.arcsin(np.clip(p_cam[:, 1] / norm, -1.0, 1.0))
        uv = np.stack(
            [(longitude / (2.0 * np.pi) + 0.5) * self.width - 0.5, (latitude / np.pi + 0.5) * self.height - 0.5], axis=1
        )
        uv[~valid] = np.nan
        return uv, valid

    def lift(self, uv_px: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Lift pixels (N, 2) to unit ``bearings`` (N, 3), NaN where invalid, and ``valid`` (N,):
        any finite u (it wraps at the seam) and v within the poles' rows, ``-1/2 <= v <= H - 1/2``."""
        uv_px = np.asarray(uv_px, dtype=float).reshape(-1, 2)
        # the same as (u - cx) / fx and (v - cy) / fy, exact at the seam and the poles
        longitude = ((uv_px[:, 0] + 0.5) / self.width - 0.5) * (2.0 * np.pi)
        latitude = ((uv_px[:, 1] + 0.5) / self.height - 0.5) * np.pi
        with np.errstate(invalid="ignore"):
            valid = np.isfinite(longitude) & (np.abs(latitude) <= np.pi / 2)
        cos_lat = np.cos(latitude)
        bearings = np.stack([cos_lat * np.sin(longitude), np.sin(latitude), cos_lat * np.cos(longitude)], axis=1)
        bearings[~valid] = np.nan
        return bearings, valid
