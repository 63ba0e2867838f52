"""Faults injected into the closed loop (issue 6): what goes wrong between teach and repeat.

A :class:`FaultConfig` (the ``faults`` section of a replay) says which faults act and how
strongly; a :class:`FaultInjector` applies them during :func:`visnav_cli.evaluation.replay.replay`, every
draw from the generator it is given. Each fault acts where it would on a robot:

- the camera: frames dropped (no image this control period, :meth:`FaultInjector.dropped`);
- the scene and the image (images mode, :meth:`FaultInjector.image`): an illumination change
  (global ``gain`` and ``gamma``, then a local bright patch, as sun through a window), a moving
  occluder (a textured vertical band, as a person walking across the view), motion blur along
  the image rows;
- the projected points (points mode, :meth:`FaultInjector.points`): the occluder hides the
  points behind it;
- the matching (:meth:`FaultInjector.view`): frames with almost no features (``starve_rate``
  of the frames keep ``starve_features``), and a fraction of features moved to random pixels:
  their matches become outliers.

Wheel slip is the robot's (:class:`~visnav_cli.sim.robot.RobotConfig` ``slip_*``), and the
start-up faults (off the path, part-way along it) are the replay's ``start_offset`` and
``start_at_m``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import cv2
import numpy as np

from visnav_cli.camera.model import CentralCamera
from visnav_cli.errors import ConfigError
from visnav_cli.vision.features import Features
from visnav_cli.vision.perception import View

#: The settings that only shape a fault, and that fault.
_SETTINGS_OF = {
    "starve_features": "starve_rate",
    "occluder_speed": "occluder_width",
    "patch_center": "patch_level",
    "patch_sigma": "patch_level",
}
#: Grey-level standard deviation and smoothing (px) of the occluder's texture.
_OCCLUDER_CONTRAST, _OCCLUDER_GRAIN_PX = 60.0, 2.0


@dataclass(frozen=True)
class FaultConfig:
    """The faults of a replay; the defaults are no fault.

    ``drop_rate``: probability that a control period gets no frame. ``starve_rate``:
    probability that a frame keeps only ``starve_features`` of its features (random ones).
    ``occluder_width``: width of the moving occluder as a fraction of the width of the field of
    view (the valid pixels' columns; 0: none); it sweeps across from left to right at
    ``occluder_speed`` field widths per second, again and again, from a random position. ``gain``, ``gamma``: the repeat's lighting against the
    teach's, grey = 255 (gain grey / 255) ** gamma. ``patch_level``: grey levels a bright
    Gaussian patch adds at its centre ``patch_center`` (fractions of width and height),
    standard deviation ``patch_sigma`` (fraction of the width). ``blur_px``: length of the
    motion blur along the rows (px; 0 or 1: none). ``outlier_fraction``: the share of a
    view's features moved to random valid pixels.
    """

    drop_rate: float = 0.0
    starve_rate: float = 0.0
    starve_features: int = 6
    occluder_width: float = 0.0
    occluder_speed: float = 0.1
    gain: float = 1.0
    gamma: float = 1.0
    patch_level: float = 0.0
    patch_center: tuple[float, float] = (0.3, 0.4)
    patch_sigma: float = 0.12
    blur_px: float = 0.0
    outlier_fraction: float = 0.0

    def __post_init__(self) -> None:
        for name in ("drop_rate", "starve_rate", "occluder_width", "outlier_fraction"):
            if not 0 <= getattr(self, name) <= 1:
                raise ConfigError(f"faults.{name} must be in [0, 1], got {getattr(self, name)}")
        for name in ("occluder_speed", "gain", "gamma", "patch_sigma"):
            if not 0 < getattr(self, name) < math.inf:
                raise ConfigError(f"faults.{name} must be > 0, got {getattr(self, name)}")
        for name in ("patch_level", "blur_px"):
            if not 0 <= getattr(self, name) < math.inf:
                raise ConfigError(f"faults.{name} must be >= 0, got {getattr(self, name)}")
        if self.starve_features < 0:
            raise ConfigError(f"faults.starve_features must be >= 0, got {self.starve_features}")
        if not all(0 <= c <= 1 for c in self.patch_center):
            raise ConfigError(f"faults.patch_center must be fractions in [0, 1], got {self.patch_center}")
        active = self.active
        for name, fault in _SETTINGS_OF.items():  # a setting of a fault that does not act is a mistake
            if name in active and fault not in active:
                raise ConfigError(f"faults.{name} has no effect without faults.{fault}")

    @property
    def active(self) -> tuple[str, ...]:
        """The names of the fields that differ from their defaults (the faults that act)."""
        return tuple(f.name for f in fields(self) if getattr(self, f.name) != f.default)

    @property
    def on_images(self) -> bool:
        """Whether a fault changes the rendered images (the image-only ones or the occluder)."""
        return bool(self.image_only) or self.occluder_width > 0

    @property
    def image_only(self) -> tuple[str, ...]:
        """The active faults that need rendered images (illumination, blur)."""
        return tuple(n for n in self.active if n in ("gain", "gamma", "patch_level", "blur_px"))


class FaultInjector:
    """The faults of ``config`` for one replay with ``camera``, drawing from ``rng``."""

    def __init__(self, config: FaultConfig, camera: CentralCamera, rng: np.random.Generator) -> None:
        self.config = config
        self.camera = camera
        self._rng = rng
        w, h = camera.width, camera.height
        valid = camera.valid_mask()
        self._valid_flat = np.flatnonzero(valid.ravel())
        columns = np.flatnonzero(valid.any(axis=0))
        self._field_px = (int(columns[0]), int(columns[-1]) + 1) if columns.size else (0, w)
        grey = np.arange(256, dtype=np.float64) / 255.0
        self._lut = np.clip(np.rint(255.0 * np.clip(config.gain * grey, 0.0, 1.0) ** config.gamma), 0, 255).astype(
            np.uint8
        )
        self._patch = None
        if config.patch_level > 0:
            u, v = np.meshgrid(np.arange(w) - config.patch_center[0] * w, np.arange(h) - config.patch_center[1] * h)
            self._patch = (
                config.patch_level * np.exp(-(u * u + v * v) / (2.0 * (config.patch_sigma * w) ** 2))
            ).astype(np.float32)
        self._band_px = round(config.occluder_width * (self._field_px[1] - self._field_px[0]))
        self._texture, self._phase_px = None, 0
        if self._band_px > 0:
            self._phase_px = int(rng.integers(self._field_px[1] - self._field_px[0] + self._band_px))
            grain = cv2.GaussianBlur(
                rng.standard_normal((h, self._band_px), dtype=np.float32), (0, 0), _OCCLUDER_GRAIN_PX
            )
            self._texture = np.clip(np.rint(128.0 + _OCCLUDER_CONTRAST * grain / grain.std()), 0, 255).astype(np.uint8)

    def dropped(self) -> bool:
        """Whether this control period's frame is lost (one draw per period)."""
        return self.config.drop_rate > 0 and bool(self._rng.random() < self.config.drop_rate)

    def _band(self, stamp_ns: int) -> tuple[int, int]:
        """The occluder's columns [u0, u1) at the stamp."""
        left, right = self._field_px
        travel = (self._phase_px + round(stamp_ns * 1e-9 * self.config.occluder_speed * (right - left))) % (
            right - left + self._band_px
        )
        return left + travel - self._band_px, left + travel

    def image(
        self, gray: np.ndarray, stamp_ns: int, noise_std: float = 0.0, noise_rng: np.random.Generator | None = None
    ) -> np.ndarray:
        """The noise-free rendered (H, W) uint8 image as the faulty repeat sees it: lighting,
        bright patch, occluder, blur, in that order (the scene, what stands in front of it, the
        camera's motion), then the camera's own Gaussian pixel noise of ``noise_std`` grey
        levels from ``noise_rng`` on the valid pixels."""
        c = self.config
        out = cv2.LUT(gray, self._lut) if (c.gain, c.gamma) != (1.0, 1.0) else gray.copy()
        if self._patch is not None:
            out = np.clip(np.rint(out + self._patch), 0, 255).astype(np.uint8)
        if self._texture is not None:
            u0, u1 = self._band(stamp_ns)
            lo, hi = max(u0, 0), min(u1, self.camera.width)
            out[:, lo:hi] = self._texture[:, lo - u0 : hi - u0]
        length = round(c.blur_px)
        if length > 1:
            out = cv2.blur(out, (length, 1))
        if noise_std > 0:
            assert noise_rng is not None  # the caller's generator (replay's)
            flat = out.ravel()  # a copy made above, or the LUT's output
            noisy = flat[self._valid_flat] + noise_rng.standard_normal(self._valid_flat.size) * noise_std
            flat[self._valid_flat] = np.clip(np.rint(noisy), 0, 255)
        return out

    def points(self, uv_px: np.ndarray, ids: np.ndarray, stamp_ns: int) -> tuple[np.ndarray, np.ndarray]:
        """Projected points (N, 2) px and ids (N,) without those the occluder hides."""
        if self._band_px == 0:
            return uv_px, ids
        u0, u1 = self._band(stamp_ns)
        seen = (uv_px[:, 0] < u0) | (uv_px[:, 0] >= u1)
        return uv_px[seen], ids[seen]

    def view(self, view: View) -> View:
        """The view after the matching faults: starved (a few random features kept), then a
        fraction of its features moved to random valid pixels (re-lifted)."""
        c = self.config
        uv_px, bearings, features, ids = view.uv_px, view.bearings, view.features, view.ids
        if c.starve_rate > 0 and self._rng.random() < c.starve_rate and len(view) > c.starve_features:
            keep = np.sort(self._rng.choice(len(view), c.starve_features, replace=False))
            uv_px, bearings = uv_px[keep], bearings[keep]
            ids = None if ids is None else ids[keep]
            features = (
                None
                if features is None
                else Features(features.kind, features.uv_px[keep], features.descriptors[keep], features.scores[keep])
            )
        if c.outlier_fraction > 0 and len(uv_px):
            moved = np.flatnonzero(self._rng.random(len(uv_px)) < c.outlier_fraction)
            flat = self._rng.choice(self._valid_flat, moved.size)
            uv_px, bearings = uv_px.copy(), bearings.copy()
            uv_px[moved] = np.stack([flat % self.camera.width, flat // self.camera.width], axis=1)
            bearings[moved] = self.camera.lift(uv_px[moved])[0]
        if uv_px is view.uv_px:
            return view
        for array in (uv_px, bearings, ids):
            if array is not None:
                array.flags.writeable = False
        return View(uv_px, bearings, features=features, ids=ids)
