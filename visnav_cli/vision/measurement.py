"""What one control period measured against its target key, for the controller: the
record :class:`Measurement` and the measurement functions of the baselines (the centroid
error, the pose angles)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


def centroid_error(bearings_cur: np.ndarray, bearings_key: np.ndarray) -> float:
    """Centroid feature of the baseline [9]: mean over matches of az_cur - az_key (rad).

    bearings_cur, bearings_key: (N, 3) matched unit bearings (camera frame x right, z forward).
    az = atan2(x, z) is the azimuth (positive to the right, like the image abscissa); on the
    sphere it replaces the abscissa x/z of the normalised plane, which is undefined for wide
    fields of view. Differences are wrapped to (-pi, pi].
    """
    az_cur = np.arctan2(bearings_cur[:, 0], bearings_cur[:, 2])
    az_key = np.arctan2(bearings_key[:, 0], bearings_key[:, 2])
    return float(np.mean(np.angle(np.exp(1j * (az_cur - az_key)))))


def pose_angles(rotation_key2cur: np.ndarray, key_in_cur: np.ndarray) -> tuple[float, float]:
    """Inputs of the pose baseline from the decomposition of E (Xc = R Xt + t).

    rotation_key2cur: R (3, 3); key_in_cur: t (3,), the key's centre in the current camera
    frame up to a positive scale (sign fixed by cheirality). Returns
    (rel_yaw_rad, key_azimuth_rad), both positive to the LEFT (the sense of positive omega):
    rel_yaw = phi_key - phi_current (R = R_cur^T R_key is method.md's heading rotation of angle
    rel_yaw, so rel_yaw = atan2(-R[0, 2], R[0, 0])) and the azimuth atan2(-t_x, t_z) of the
    key's centre; for a key ahead, tan(-key_azimuth) = e_c.
    """
    r, t = np.asarray(rotation_key2cur, dtype=float), np.asarray(key_in_cur, dtype=float)
    return math.atan2(-r[0, 2], r[0, 0]), math.atan2(-t[0], t[2])


@dataclass(frozen=True)
class Measurement:
    """What the front end measured in one control period against the current target key.

    Fields a kind does not use may stay NaN: rt/rt+ need e_c and parallax_rad, centroid needs
    centroid_error_rad, pose needs rel_yaw_rad, key_azimuth_rad and parallax_rad; every kind
    needs the switching signal (image_error or derotated_error). ``valid`` is False when the
    geometry failed.
    """

    n_inliers: int
    valid: bool
    n_matches: int = 0  # the matches RANSAC chose the inliers from (0: unknown)
    e_c: float = math.nan  # current epipole x, normalised (alpha_x = 1)
    key_ahead: bool = True  # the key's centre is in front of the camera (the unit epipole's z > 0)
    parallax_rad: float = math.nan  # mean de-rotated angle between matched bearings
    residual_rad: float = math.nan  # mean epipolar residual of the inliers: the bearing noise
    image_error: float = math.nan  # (14), mean distance between matched points (px)
    derotated_error: float = math.nan  # (14) after removing the estimated rotation
    centroid_error_rad: float = math.nan  # see centroid_error()
    rel_yaw_rad: float = math.nan  # see pose_angles()
    key_azimuth_rad: float = math.nan  # see pose_angles()
    heading_error_rad: float = math.nan  # phi_key - phi, from the views' best-fit rotation (no baseline needed)
