"""The simulated 2.5-D indoor world: vertical walls on a floor plan, a floor, a ceiling and
optional 3-D landmark points, as loaded from ``configs/worlds/NAME.yaml``.

Frames are those of method.md section 1: world X, Z on the floor plan, Y vertical pointing
down, the floor at Y = 0 (a height h above the floor is Y = -h). A wall is a polyline of
(x, z) points extruded from the floor up to ``height_m``; a closed polyline lower than the
ceiling is a box (furniture) with a lid at its top. Every surface carries a seeded
procedural texture (see :mod:`visnav_cli.sim.texture`).

Load a world with ``visnav_cli.io.config.load(WorldSpec, path)``; this module does no I/O.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Literal

import numpy as np

from visnav_cli.errors import ConfigError

#: Texture styles of walls (see :mod:`visnav_cli.sim.texture`).
WallStyle = Literal["collage", "bricks", "posters"]


@dataclass(frozen=True)
class Wall:
    """A vertical wall: the polyline ``points`` (x m, z m) extruded from the floor to
    ``height_m``; ``closed`` joins the last point back to the first. Its texture is drawn in
    (arc length along the polyline, height) from ``texture_seed`` in the given ``style``."""

    points: tuple[tuple[float, float], ...]
    height_m: float
    texture_seed: int
    closed: bool = False
    style: WallStyle = "collage"

    def __post_init__(self) -> None:
        if len(self.points) < (3 if self.closed else 2):
            raise ConfigError(
                f"points: {'a closed' if self.closed else 'an open'} wall needs at least "
                f"{3 if self.closed else 2} points, got {len(self.points)}"
            )
        xz = np.asarray(self.points, dtype=float)
        if not np.all(np.isfinite(xz)):
            raise ConfigError("points: coordinates must be finite")
        if np.any(np.linalg.norm(np.diff(self.polyline(), axis=0), axis=1) < 1e-3):
            raise ConfigError("points: consecutive points must be at least 1 mm apart")
        if not (np.isfinite(self.height_m) and self.height_m > 0):
            raise ConfigError(f"height_m: must be > 0, got {self.height_m}")
        if self.texture_seed < 0:
            raise ConfigError(f"texture_seed: must be >= 0, got {self.texture_seed}")

    def polyline(self) -> np.ndarray:
        """The vertices in drawing order, closed ones repeating the first at the end, (K, 2)."""
        xz = np.asarray(self.points, dtype=float)
        return np.vstack([xz, xz[:1]]) if self.closed else xz

    @property
    def length_m(self) -> float:
        """Arc length of the polyline (m), the width of its texture."""
        return float(np.sum(np.linalg.norm(np.diff(self.polyline(), axis=0), axis=1)))


@dataclass(frozen=True)
class WorldSpec:
    """A world file: walls under a flat ceiling at ``ceiling_height_m``, textures seeded by
    ``seed`` and each wall's ``texture_seed`` (unique per wall: no two walls alike), and
    ``landmarks`` (X, Y, Z) in metres for points mode (Y down: from the floor, Y = 0, up)."""

    name: str
    seed: int
    ceiling_height_m: float
    walls: tuple[Wall, ...] = ()
    landmarks: tuple[tuple[float, float, float], ...] = ()

    def __post_init__(self) -> None:
        if self.seed < 0:
            raise ConfigError(f"seed: must be >= 0, got {self.seed}")
        if not (np.isfinite(self.ceiling_height_m) and self.ceiling_height_m > 0):
            raise ConfigError(f"ceiling_height_m: must be > 0, got {self.ceiling_height_m}")
        for i, wall in enumerate(self.walls):
            if wall.height_m > self.ceiling_height_m + 1e-9:
                raise ConfigError(
                    f"walls[{i}].height_m: {wall.height_m} is above the ceiling ({self.ceiling_height_m})"
                )
        seeds = [wall.texture_seed for wall in self.walls]
        if len(set(seeds)) != len(seeds):
            raise ConfigError("walls: texture_seed must differ between walls (no two walls alike)")
        if self.landmarks and not np.all(np.isfinite(self.landmarks)):
            raise ConfigError("landmarks: coordinates must be finite")

    def landmarks_xyz(self) -> np.ndarray:
        """Landmark points in the world frame, (N, 3), read-only (built once per world)."""
        return self._landmarks_xyz

    @functools.cached_property
    def _landmarks_xyz(self) -> np.ndarray:
        points = np.asarray(self.landmarks, dtype=float).reshape(-1, 3)
        points.flags.writeable = False
        return points


@dataclass(frozen=True)
class WallSegments:
    """All wall segments of a world as arrays: endpoints ``p1``, ``p2`` (S, 2) in (x, z),
    the index of their ``wall`` (S,) and the arc length ``s0_m`` (S,) of ``p1`` along it."""

    p1: np.ndarray
    p2: np.ndarray
    wall: np.ndarray
    s0_m: np.ndarray


def wall_segments(world: WorldSpec) -> WallSegments:
    """The straight pieces of every wall polyline, in wall order."""
    p1, p2, wall, s0 = [], [], [], []
    for i, w in enumerate(world.walls):
        line = w.polyline()
        lengths = np.linalg.norm(np.diff(line, axis=0), axis=1)
        p1.append(line[:-1])
        p2.append(line[1:])
        wall.append(np.full(len(lengths), i))
        s0.append(np.concatenate([[0.0], np.cumsum(lengths)[:-1]]))
    if not p1:
        return WallSegments(np.zeros((0, 2)), np.zeros((0, 2)), np.zeros(0, dtype=int), np.zeros(0))
    return WallSegments(np.vstack(p1), np.vstack(p2), np.concatenate(wall), np.concatenate(s0))
