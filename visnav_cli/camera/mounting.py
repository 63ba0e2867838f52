"""How a camera sits on the robot: the rigid transform ``cam2base`` (method.md section 1).

The camera's optical frame is x right, y down, z forward (as ROS optical frames); the robot's
base frame is REP-103's (x forward, y left, z up). ``R_base_cam`` maps optical-frame vectors to
base-frame ones; ``t_base_cam`` (m) is the optical centre in the base frame. The level camera
looking along the robot's heading is :data:`R_LEVEL`; ``ROLL,PITCH,YAW`` degrees about the base
axes (positive pitch looks down, positive yaw looks left) mean
``R_base_cam = Rz(yaw) Ry(pitch) Rx(roll) R_LEVEL``.

Perception works in the *virtual level camera*: a :class:`MountedCamera` lifts a pixel to the
bearing ``b_level = R_LEVEL^T R_base_cam b_cam`` and projects a level-frame point through the
real lens, so the planar estimator (3), the epipoles (4) and the control law (5) and every
stage after them run unchanged in the robot's frame, while feature detection stays on the raw
image. :func:`mount` returns a level camera as it is, so a level mounting changes no number.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import cast

import numpy as np

from visnav_cli.camera.model import CentralCamera
from visnav_cli.errors import CameraError

#: Optical frame (x right, y down, z forward) -> base frame (x forward, y left, z up), level.
R_LEVEL = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])
R_LEVEL.flags.writeable = False
#: Largest |R^T R - I| entry (and |det R - 1|) accepted as a rotation (files hold ~9 digits).
ROTATION_TOLERANCE = 1e-6


def _axis_rotation(axis: int, angle_rad: float) -> np.ndarray:
    """Right-handed rotation by ``angle_rad`` about base axis 0 (x), 1 (y) or 2 (z), 3x3."""
    c, s = math.cos(angle_rad), math.sin(angle_rad)
    i, j = [(1, 2), (2, 0), (0, 1)][axis]
    r = np.eye(3)
    r[i, i], r[i, j], r[j, i], r[j, j] = c, -s, s, c
    return r


@dataclass(frozen=True)
class Mounting:
    """``cam2base``: ``R_base_cam`` (row-major 9 floats) and ``t_base_cam`` (m, base frame).

    Raises:
        CameraError: ``R_base_cam`` is not a rotation (orthonormal, determinant +1, within
            :data:`ROTATION_TOLERANCE`) or a value is not finite.
    """

    R_base_cam: tuple[float, ...]
    t_base_cam: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        r = np.asarray(self.R_base_cam, dtype=float)
        t = np.asarray(self.t_base_cam, dtype=float)
        if r.shape != (9,) or t.shape != (3,) or not (np.isfinite(r).all() and np.isfinite(t).all()):
            raise CameraError("a mounting needs a 3x3 rotation and a 3-vector translation of finite numbers")
        r = r.reshape(3, 3)
        off = max(float(np.abs(r.T @ r - np.eye(3)).max()), abs(float(np.linalg.det(r)) - 1.0))
        if off > ROTATION_TOLERANCE:
            raise CameraError(
                f"the camera mounting's rotation is not a rotation matrix (R^T R or det R off by {off:.2g})"
            )

    @classmethod
    def from_matrix(
        cls, R_base_cam: np.ndarray, t_base_cam: np.ndarray | tuple[float, ...] = (0.0, 0.0, 0.0)
    ) -> Mounting:
        r = np.asarray(R_base_cam, dtype=float)
        if r.shape != (3, 3):
            raise CameraError(f"a mounting's rotation must be 3x3, got shape {r.shape}")
        t = tuple(float(v) for v in np.asarray(t_base_cam, dtype=float).ravel())
        return cls(tuple(float(v) for v in r.ravel()), t)  # type: ignore[arg-type]  # (3 checked in post_init)

    @classmethod
    def from_rpy_deg(cls, roll_deg: float, pitch_deg: float, yaw_deg: float) -> Mounting:
        """``Rz(yaw) Ry(pitch) Rx(roll) R_LEVEL`` (degrees about the base axes), no translation."""
        r = _axis_rotation(2, math.radians(yaw_deg)) @ _axis_rotation(1, math.radians(pitch_deg))
        return cls.from_matrix(r @ _axis_rotation(0, math.radians(roll_deg)) @ R_LEVEL)

    @property
    def rotation(self) -> np.ndarray:
        """``R_base_cam`` as a 3x3 array."""
        return np.asarray(self.R_base_cam, dtype=float).reshape(3, 3)

    @property
    def R_level_cam(self) -> np.ndarray:
        """Optical frame -> virtual level camera frame: ``R_LEVEL^T R_base_cam``, 3x3."""
        return cast(np.ndarray, R_LEVEL.T @ self.rotation)

    @property
    def is_level(self) -> bool:
        """Whether the rotation is :data:`R_LEVEL` (to 1e-12)."""
        return bool(np.allclose(self.rotation, R_LEVEL, rtol=0.0, atol=1e-12))

    def rpy_deg(self) -> tuple[float, float, float]:
        """(roll, pitch, yaw) degrees of :meth:`from_rpy_deg` that give this rotation."""
        r = self.rotation @ R_LEVEL.T  # Rz(yaw) Ry(pitch) Rx(roll)
        pitch = math.asin(max(-1.0, min(1.0, -float(r[2, 0]))))
        return (
            math.degrees(math.atan2(float(r[2, 1]), float(r[2, 2]))),
            math.degrees(pitch),
            math.degrees(math.atan2(float(r[1, 0]), float(r[0, 0]))),
        )

    def matrix4(self) -> np.ndarray:
        """``T_base_cam``, 4x4 homogeneous (the camera files' key)."""
        out = np.eye(4)
        out[:3, :3], out[:3, 3] = self.rotation, self.t_base_cam
        return out

    def describe(self) -> str:
        """``--mount ROLL,PITCH,YAW`` text of the rotation (to 0.01 deg)."""
        return ",".join(f"{round(v, 2) + 0.0:g}" for v in self.rpy_deg())  # (+ 0.0: no "-0")


LEVEL = Mounting.from_matrix(R_LEVEL)


@dataclass(frozen=True)
class MountedCamera:
    """A central camera as its virtual level camera sees: bearings and points in the frame
    ``R_LEVEL^T R_base_cam`` of the optical frame (x right, y down, z along the heading).
    The pixels, the sensor and the valid mask are the lens's own."""

    lens: CentralCamera
    mounting: Mounting

    @property
    def width(self) -> int:
        return self.lens.width

    @property
    def height(self) -> int:
        return self.lens.height

    @property
    def cx(self) -> float:
        return self.lens.cx

    @property
    def cy(self) -> float:
        return self.lens.cy

    @property
    def centre_pixel_rad(self) -> float:
        return self.lens.centre_pixel_rad

    def project(self, p_cam: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(N, 3) level-frame points -> the lens's ``uv_px`` (N, 2) and ``valid`` (N,)."""
        p_level = np.asarray(p_cam, dtype=float).reshape(-1, 3)
        return self.lens.project(p_level @ self.mounting.R_level_cam)  # rows: R_level_cam^T p

    def lift(self, uv_px: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(N, 2) pixels -> unit level-frame bearings (N, 3), NaN where invalid, and ``valid``."""
        bearings, valid = self.lens.lift(uv_px)
        return bearings @ self.mounting.R_level_cam.T, valid

    def contains(self, uv_px: np.ndarray) -> np.ndarray:
        return self.lens.contains(uv_px)

    def pixel_grid(self) -> np.ndarray:
        return self.lens.pixel_grid()

    def valid_mask(self) -> np.ndarray:
        return self.lens.valid_mask()


#: An optical axis within this angle of the vertical (up or down) "looks vertically".
VERTICAL_AXIS_RAD = math.radians(30.0)


def looks_vertically(camera: CentralCamera) -> bool:
    """Whether a mounted camera's optical axis is within :data:`VERTICAL_AXIS_RAD` of the
    vertical: its image turns about the principal point as the robot turns (features use
    radial patches, :mod:`visnav_cli.vision.features`)."""
    mounting = unmounted(camera)[1]
    return mounting is not None and abs(float(mounting.rotation[2, 2])) >= math.cos(VERTICAL_AXIS_RAD)


def mount(camera: CentralCamera, mounting: Mounting | None) -> CentralCamera:
    """``camera``'s lens under ``mounting``: a :class:`MountedCamera`, or the lens itself when
    the mounting is None or level (the level camera, whatever its translation, changes nothing:
    the simulator puts the optical centre on the robot's axis and perception uses rotations only)."""
    lens = unmounted(camera)[0]
    if mounting is None or mounting.is_level:
        return lens
    return MountedCamera(lens, mounting)


def unmounted(camera: CentralCamera) -> tuple[CentralCamera, Mounting | None]:
    """The lens of a camera and its mounting (None for a camera that is not mounted)."""
    if isinstance(camera, MountedCamera):
        return camera.lens, camera.mounting
    return camera, None


def mounting_of(camera: CentralCamera) -> Mounting:
    """The camera's mounting, :data:`LEVEL` when it has none."""
    return unmounted(camera)[1] or LEVEL
