"""The paper's frames and ROS REP-103 ``map``, vectorised (method.md section 1).

Paper world: X, Y, Z with Y vertical pointing down; the robot moves on the floor with
state (x, z, phi) and kinematics (1): xdot = -v sin(phi), zdot = v cos(phi), phidot = omega.
Heading phi = 0 faces +Z; phi grows turning left (towards -X).

ROS ``map`` (REP-103: x forward, y left, z up): x_ros = Z, y_ros = -X, z_ros = -Y, and the
yaw about z_ros (counter-clockwise seen from above) equals phi. The map is a proper rotation
of the paper's world, so the paper's start (5, -5, 0 deg) is (x_ros, y_ros, yaw) = (-5, -5, 0)
and a left turn (omega > 0) is a positive yaw rate in ROS too.

Quaternions are ``(..., 4)`` arrays in ROS order ``(x, y, z, w)``.
"""

from __future__ import annotations

import math
from typing import cast

import numpy as np
import numpy.typing as npt


def paper2ros_xy(x: npt.ArrayLike, z: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """Paper ground coordinates (x, z) in metres, any shape -> (x_ros, y_ros) = (z, -x)."""
    return np.asarray(z, dtype=float), -np.asarray(x, dtype=float)


def ros2paper_xy(x_ros: npt.ArrayLike, y_ros: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """Inverse of :func:`paper2ros_xy`: (x_ros, y_ros) -> (x, z) = (-y_ros, x_ros)."""
    return -np.asarray(y_ros, dtype=float), np.asarray(x_ros, dtype=float)


def paper2ros_points(p_world: npt.ArrayLike) -> np.ndarray:
    """Paper world points (X, Y, Z), shape (..., 3) -> ROS map points (Z, -X, -Y), (..., 3)."""
    p_world = np.asarray(p_world, dtype=float)
    return np.stack([p_world[..., 2], -p_world[..., 0], -p_world[..., 1]], axis=-1)


def yaw_to_quaternion(yaw: npt.ArrayLike) -> np.ndarray:
    """Rotation by ``yaw`` rad about z_ros, any shape (...) -> unit quaternion (..., 4) xyzw."""
    half = 0.5 * np.asarray(yaw, dtype=float)
    q = np.zeros(half.shape + (4,))  # (filled in place: a teach log makes 27k of them, one at a time)
    q[..., 2] = np.sin(half)
    q[..., 3] = np.cos(half)
    return q


def quaternion_to_yaw(q_xyzw: npt.ArrayLike) -> np.ndarray:
    """Yaw in (-pi, pi] of quaternions (..., 4) xyzw (any norm) -> (...)."""
    x, y, z, w = np.moveaxis(np.asarray(q_xyzw, dtype=float), -1, 0)
    return cast(np.ndarray, np.arctan2(2.0 * (w * z + x * y), w * w + x * x - y * y - z * z))


def cam2world_rotation(phi: npt.ArrayLike) -> np.ndarray:
    """Camera-to-world rotation for heading ``phi`` rad, any shape (...) -> (..., 3, 3).

    ``R = [[cos phi, 0, -sin phi], [0, 1, 0], [sin phi, 0, cos phi]]``: the optical axis
    (camera z) points along the motion of (1), (-sin phi, 0, cos phi); camera y stays the
    world's Y (down). ``p_world = R @ p_cam + camera_position``.
    """
    phi = np.asarray(phi, dtype=float)
    c, s = np.cos(phi), np.sin(phi)
    zeros, ones = np.zeros_like(phi), np.ones_like(phi)
    rows = [[c, zeros, -s], [zeros, ones, zeros], [s, zeros, c]]
    return np.stack([np.stack(row, axis=-1) for row in rows], axis=-2)


def world2key_pose(pose_world: npt.ArrayLike, key_pose_world: npt.ArrayLike) -> np.ndarray:
    """(..., 3) robot poses (x m, z m, phi rad) in the world frame -> the same poses in the frame
    of the key pose (..., 3) they are relative to: (x, z) rotated by -phi_key, phi - phi_key."""
    pose, key = np.asarray(pose_world, dtype=float), np.asarray(key_pose_world, dtype=float)
    dx, dz = pose[..., 0] - key[..., 0], pose[..., 1] - key[..., 1]
    c, s = np.cos(key[..., 2]), np.sin(key[..., 2])
    return np.stack([c * dx + s * dz, -s * dx + c * dz, pose[..., 2] - key[..., 2]], axis=-1)


def key2world_pose(pose_key: npt.ArrayLike, key_pose_world: npt.ArrayLike) -> np.ndarray:
    """The inverse of :func:`world2key_pose`: (..., 3) poses in the frame of the key pose
    (..., 3) -> the same poses in the world frame."""
    pose, key = np.asarray(pose_key, dtype=float), np.asarray(key_pose_world, dtype=float)
    c, s = np.cos(key[..., 2]), np.sin(key[..., 2])
    x, z = pose[..., 0], pose[..., 1]
    return np.stack([key[..., 0] + c * x - s * z, key[..., 1] + s * x + c * z, key[..., 2] + pose[..., 2]], axis=-1)


def offset_pose(
    pose: tuple[float, float, float] | np.ndarray, left_m: float, turn_deg: float
) -> tuple[float, float, float]:
    """A pose (x m, z m, phi rad) moved ``left_m`` metres to the left of its heading (along the
    heading turned +90 deg, (-cos phi, -sin phi)) and turned ``turn_deg`` degrees to the left."""
    x, z, phi = (float(v) for v in pose)
    return x - left_m * math.cos(phi), z - left_m * math.sin(phi), phi + math.radians(turn_deg)


def quaternion_to_matrix(q_xyzw: npt.ArrayLike) -> np.ndarray:
    """Rotation matrix (3, 3) of a quaternion (4,) xyzw (normalised first; any nonzero norm)."""
    x, y, z, w = np.asarray(q_xyzw, dtype=float) / np.linalg.norm(q_xyzw)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def rotation_angle_rad(rotation: npt.ArrayLike) -> float:
    """The angle (rad, in [0, pi]) a rotation matrix (3, 3) turns by: acos((trace - 1) / 2)."""
    return math.acos(max(-1.0, min(1.0, (float(np.trace(np.asarray(rotation, dtype=float))) - 1.0) / 2.0)))


def matrix_to_quaternion(rotation: npt.ArrayLike) -> np.ndarray:
    """Unit quaternion (4,) xyzw, w >= 0, of a rotation matrix (3, 3) (Shepperd's method: the
    largest of the four diagonal combinations first, for precision)."""
    r = np.asarray(rotation, dtype=float)
    trace = np.trace(r)
    k = int(np.argmax([trace, r[0, 0], r[1, 1], r[2, 2]]))
    if k == 0:
        s = 2.0 * math.sqrt(1.0 + trace)
        q = [(r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s, s / 4]
    else:
        i, j, m = [(0, 1, 2), (1, 2, 0), (2, 0, 1)][k - 1]
        s = 2.0 * math.sqrt(1.0 + r[i, i] - r[j, j] - r[m, m])
        q = [0.0, 0.0, 0.0, (r[m, j] - r[j, m]) / s]
        q[i], q[j], q[m] = s / 4, (r[j, i] + r[i, j]) / s, (r[m, i] + r[i, m]) / s
    out = np.array(q)
    return out if out[3] >= 0 else -out
