"""Seeded generators of the bundled worlds (written to ``configs/worlds`` by
``tools/make_worlds.py``).

Walls around a path are the boundary of the region within a lateral distance D of the path,
where D is piecewise constant along the path on each side (steps make alcoves); the region
is rasterised on a fine grid with a distance transform, its contours simplified into
polylines and cut into pieces of different styles. Boxes (lidded furniture) are placed
between the path and the walls; landmarks for points mode are drawn around the path as in
the paper's simulation. Coordinates are rounded to millimetres.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any, cast

import cv2
import numpy as np

from visnav_cli.sim.paths import TaughtPath
from visnav_cli.sim.world import Wall, WallStyle, WorldSpec

_STYLES: tuple[WallStyle, ...] = ("collage", "bricks", "posters")
#: Grid cell of the distance transform (m).
_CELL_M = 0.04


def _mm(values: np.ndarray) -> tuple[tuple[Any, ...], ...]:
    """Nested tuples of floats rounded to millimetres (a tuple per row: 2 or 3 floats)."""
    return tuple(tuple(float(v) for v in row) for row in np.round(np.asarray(values, dtype=float), 3))


@dataclass(frozen=True)
class _Band:
    """The rasterised neighbourhood of a path: cell centres ``x0 + col * cell``, ``z0 + row
    * cell``; per cell the distance to the path (m), the arc length of the nearest path point
    and the side (+1 left, -1 right)."""

    x0: float
    z0: float
    dist_m: np.ndarray
    s_m: np.ndarray
    side: np.ndarray

    def lookup(self, xz: np.ndarray) -> tuple[int, ...]:
        """Grid (row, col) of points (N, 2), clipped to the grid."""
        col = np.clip(np.rint((xz[:, 0] - self.x0) / _CELL_M).astype(int), 0, self.dist_m.shape[1] - 1)
        row = np.clip(np.rint((xz[:, 1] - self.z0) / _CELL_M).astype(int), 0, self.dist_m.shape[0] - 1)
        return row, col


def _band(path: TaughtPath, margin_m: float) -> _Band:
    pts = np.stack([path.x_m, path.z_m], axis=1)[::10]  # every 1 cm
    s = path.s_m[::10]
    x0, z0 = pts.min(axis=0) - margin_m
    shape = tuple(np.ceil((pts.max(axis=0) + margin_m - (x0, z0)) / _CELL_M).astype(int)[::-1] + 1)
    src = np.full(shape, 255, dtype=np.uint8)
    col = np.rint((pts[:, 0] - x0) / _CELL_M).astype(int)
    row = np.rint((pts[:, 1] - z0) / _CELL_M).astype(int)
    src[row, col] = 0
    sample_at = np.full(shape, -1)
    sample_at[row, col] = np.arange(len(pts))  # one path sample per marked cell
    _, labels = cv2.distanceTransformWithLabels(src, cv2.DIST_L2, 5, labelType=cv2.DIST_LABEL_PIXEL)
    zero_rc = np.argwhere(src == 0)  # labels number the zero cells in raster order
    nearest = sample_at[zero_rc[labels - 1, 0], zero_rc[labels - 1, 1]]
    rr, cc = np.mgrid[0 : shape[0], 0 : shape[1]]
    delta = np.stack([x0 + cc * _CELL_M, z0 + rr * _CELL_M], axis=-1) - pts[nearest]
    phi = path.phi_rad[::10][nearest]
    left = -np.cos(phi) * delta[..., 0] - np.sin(phi) * delta[..., 1]  # normal (-cos, -sin)
    return _Band(float(x0), float(z0), np.linalg.norm(delta, axis=-1), s[nearest], np.where(left >= 0, 1, -1))


def _steps(
    rng: np.random.Generator, length_m: float, values_m: tuple[float, float], step_m: tuple[float, float]
) -> tuple[np.ndarray, np.ndarray]:
    """A piecewise-constant function of arc length: (breaks (K,), values (K,))."""
    breaks = [0.0]
    while breaks[-1] < length_m:
        breaks.append(breaks[-1] + rng.uniform(*step_m))
    return np.asarray(breaks[:-1]), rng.uniform(*values_m, size=len(breaks) - 1)


def _wall_offsets(
    band: _Band,
    rng: np.random.Generator,
    length_m: float,
    left_m: tuple[float, float],
    right_m: tuple[float, float],
    step_m: tuple[float, float],
) -> np.ndarray:
    """Per-cell wall distance D: piecewise constant along the path, per side."""
    offsets = np.zeros(band.dist_m.shape)
    for side, values in ((1, left_m), (-1, right_m)):
        breaks, d = _steps(rng, length_m, values, step_m)
        here = band.side == side
        offsets[here] = d[np.searchsorted(breaks, band.s_m[here], side="right") - 1]
    return offsets


def _contours(band: _Band, region: np.ndarray) -> list[np.ndarray]:
    """Closed boundary polylines (K, 2) in metres of a boolean region, simplified to ~1 cell."""
    found, _ = cv2.findContours(region.astype(np.uint8), cv2.RETR_CCOMP, cv2.CHAIN_APPROX_NONE)
    lines = []
    for c in found:
        if cv2.contourArea(c) * _CELL_M**2 < 0.5:
            continue
        simple = cv2.approxPolyDP(c, 1.5, True)[:, 0, :].astype(float)
        lines.append(np.stack([band.x0 + simple[:, 0] * _CELL_M, band.z0 + simple[:, 1] * _CELL_M], axis=1))
    return lines


def _split_closed(line: np.ndarray, rng: np.random.Generator, piece_m: tuple[float, float]) -> list[np.ndarray]:
    """Cut a closed polyline at vertices into open pieces of about ``piece_m`` metres, each
    sharing its end points with its neighbours (different walls, different textures)."""
    ring = np.vstack([line, line[:1]])
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(ring, axis=0), axis=1))])
    cuts = [0]
    while True:
        target = s[cuts[-1]] + rng.uniform(*piece_m)
        nxt = int(np.searchsorted(s, target))
        if nxt >= len(ring) - 1 or s[-1] - s[nxt] < piece_m[0] / 2:
            break
        cuts.append(max(nxt, cuts[-1] + 1))
    cuts.append(len(ring) - 1)
    return [ring[a : b + 1] for a, b in zip(cuts[:-1], cuts[1:])]


class _Walls:
    """Collects walls with unique texture seeds and rotating styles."""

    rng: np.random.Generator
    walls: list[Wall]

    def __init__(self, rng: np.random.Generator) -> None:
        self.rng, self.walls = rng, []

    def add(self, points: np.ndarray, height_m: float, closed: bool = False) -> None:
        style = _STYLES[int(self.rng.integers(len(_STYLES)))]
        self.walls.append(
            Wall(
                points=_mm(points),
                height_m=round(float(height_m), 3),
                texture_seed=len(self.walls) + 1,
                closed=closed,
                style=style,
            )
        )


def _box(centre: np.ndarray, heading: float, width_m: float, depth_m: float) -> np.ndarray:
    """Corners (4, 2) of a rectangle of ``width_m`` along the heading direction (-sin, cos)."""
    along = np.array([-np.sin(heading), np.cos(heading)]) * width_m / 2
    across = np.array([-np.cos(heading), -np.sin(heading)]) * depth_m / 2
    return cast(np.ndarray, centre + np.array([-along - across, along - across, along + across, -along + across]))


def _perimeter(corners: np.ndarray, step_m: float = 0.05) -> np.ndarray:
    ring = np.vstack([corners, corners[:1]])
    pieces = [
        a + np.linspace(0, 1, max(2, int(np.linalg.norm(b - a) / step_m)), endpoint=False)[:, None] * (b - a)
        for a, b in zip(ring[:-1], ring[1:])
    ]
    return np.vstack(pieces)


def _place_boxes(
    path: TaughtPath,
    band: _Band,
    offsets: np.ndarray,
    walls: _Walls,
    rng: np.random.Generator,
    near_m: float,
    clearance_m: float,
    height_m: tuple[float, float],
) -> None:
    """Boxes along both sides: their outline at least ``near_m`` from the path and
    ``clearance_m`` inside the walls, apart from each other."""
    taken: np.ndarray = np.zeros(band.dist_m.shape, dtype=np.uint8)
    for side in (1, -1):
        s = rng.uniform(0.5, 2.0)
        while s < path.length_m:
            width, depth = rng.uniform(0.5, 1.4), rng.uniform(0.35, 0.8)
            x, z, phi = path.poses_at(np.array([s]))[0]
            lateral = near_m + rng.uniform(0.0, 0.3) + depth / 2
            centre = np.array([x, z]) + side * lateral * np.array([-np.cos(phi), -np.sin(phi)])
            corners = _box(centre, phi + np.radians(rng.uniform(-10, 10)), width, depth)
            rc = band.lookup(_perimeter(corners))
            cells = np.round((corners - (band.x0, band.z0)) / _CELL_M).astype(np.int32)
            footprint = cv2.fillPoly(np.zeros_like(taken), [cells], 1)
            footprint = cv2.dilate(footprint, np.ones((9, 9), np.uint8))  # keep boxes 0.16 m apart
            if (
                band.dist_m[rc].min() >= near_m + _CELL_M
                and np.all(offsets[rc] - band.dist_m[rc] >= clearance_m)
                and not np.any(taken & footprint)
            ):
                walls.add(corners, rng.uniform(*height_m), closed=True)
                taken |= footprint
            s += width + rng.uniform(0.8, 3.0)


def landmarks_around_path(
    path: TaughtPath,
    rng: np.random.Generator,
    per_m_per_side: float = 15.0,
    lateral_m: tuple[float, float] = (1.5, 3.5),
    y_m: tuple[float, float] = (-3.0, 0.0),
) -> np.ndarray:
    """Points (N, 3) as in the paper's simulation: ``per_m_per_side`` per metre of path on each
    side, at a distance from the path within ``lateral_m`` and Y within ``y_m`` (rejection
    sampling against the whole path, so tight turns do not bring points closer)."""
    want = int(round(per_m_per_side * path.length_m))
    kept: dict[int, list[np.ndarray]] = {1: [], -1: []}  # rows (3,) per side
    while min(len(v) for v in kept.values()) < want:
        n = 4 * want
        s = rng.uniform(0.0, path.length_m, n)
        side = rng.choice([1, -1], n)
        lateral = rng.uniform(*lateral_m, n)
        y = rng.uniform(*y_m, n)
        x, z, phi = path.poses_at(s).T
        xz = np.stack([x - side * lateral * np.cos(phi), z - side * lateral * np.sin(phi)], axis=1)
        s_near, signed = path.project(xz)
        dist = np.linalg.norm(xz - path.poses_at(s_near)[:, :2], axis=1)
        ok = (dist >= lateral_m[0]) & (dist <= lateral_m[1])
        for sd in (1, -1):
            pick = ok & (np.sign(signed) == sd)
            kept[sd].extend(np.stack([xz[pick, 0], y[pick], xz[pick, 1]], axis=1))
    return np.vstack([kept[1][:want], kept[-1][:want]])


def with_landmarks_around_path(world: WorldSpec, path: TaughtPath) -> WorldSpec:
    """``world`` with its landmarks replaced by :func:`landmarks_around_path` of ``path``, drawn
    with the world's seed and rounded to the millimetre (as a world file would hold them)."""
    points = landmarks_around_path(path, np.random.default_rng(world.seed))
    return replace(world, landmarks=tuple(map(tuple, np.round(points, 3).tolist())))


def path_world(
    name: str,
    path: TaughtPath,
    seed: int,
    ceiling_height_m: float,
    left_m: tuple[float, float],
    right_m: tuple[float, float],
    boxes: bool,
    landmarks: bool,
) -> WorldSpec:
    """Walls at a piecewise-constant distance in ``left_m`` / ``right_m`` either side of the
    path (steps every 1.5 to 5 m make alcoves; around the ends of an open path they close
    it), full height; optional boxes 0.5 to 1.5 m high between path and walls, at least 1.5 m
    from the path; optional landmarks as in :func:`landmarks_around_path`."""
    rng = np.random.default_rng(seed)
    band = _band(path, max(left_m[1], right_m[1]) + 1.0)
    offsets = _wall_offsets(band, rng, path.length_m, left_m, right_m, (1.5, 5.0))
    walls = _Walls(rng)
    for line in _contours(band, band.dist_m <= offsets):
        for piece in _split_closed(line, rng, (6.0, 14.0)):
            walls.add(piece, ceiling_height_m)
    if boxes:
        _place_boxes(path, band, offsets, walls, rng, near_m=1.5, clearance_m=0.15, height_m=(0.5, 1.5))
    points = landmarks_around_path(path, rng) if landmarks else np.zeros((0, 3))
    return WorldSpec(
        name=name, seed=seed, ceiling_height_m=ceiling_height_m, walls=tuple(walls.walls), landmarks=_mm(points)
    )


def paper_loop_world(path: TaughtPath, seed: int = 1) -> WorldSpec:
    """The paper-loop world: walls 2.4-3.4 m outside and 2.2-2.9 m inside the loop, boxes
    1.5 m or more from the path, about 15 landmarks per metre per side."""
    return path_world("paper-loop", path, seed, 3.0, left_m=(2.2, 2.9), right_m=(2.4, 3.4), boxes=True, landmarks=True)


def corridor_world(path: TaughtPath, seed: int = 3) -> WorldSpec:
    """A corridor 1.5-2 m either side of the path, closed around its ends."""
    return path_world("corridor", path, seed, 2.7, left_m=(1.5, 2.0), right_m=(1.5, 2.0), boxes=False, landmarks=False)


def room_world(seed: int = 2) -> WorldSpec:
    """A 6 x 5 m living room (x -3..3, z -2.5..2.5), 2.6 m high, with a door recess and
    furniture kept away from the room-loop path."""
    rng = np.random.default_rng(seed)
    walls = _Walls(rng)
    h = 2.6
    walls.add(np.array([[-3.0, -2.5], [3.0, -2.5]]), h)
    walls.add(np.array([[3.0, -2.5], [3.0, -0.9], [3.35, -0.9], [3.35, 0.1], [3.0, 0.1], [3.0, 2.5]]), h)  # door
    walls.add(np.array([[3.0, 2.5], [-3.0, 2.5]]), h)
    walls.add(np.array([[-3.0, 2.5], [-3.0, -2.5]]), h)
    furniture = [  # (x_min, z_min, x_max, z_max, height)
        (-2.9, -1.0, -2.1, 1.0, 0.85),  # sofa
        (-0.5, 0.0, 0.5, 0.6, 0.45),  # coffee table
        (-1.2, 2.1, 0.8, 2.45, 1.9),  # bookshelf
        (2.3, 1.7, 2.9, 2.4, 1.1),  # cabinet
        (2.55, -2.4, 2.9, -1.3, 0.6),  # TV stand
        (-2.9, -2.4, -2.0, -1.8, 0.75),  # desk
    ]
    for x0, z0, x1, z1, height in furniture:
        walls.add(np.array([[x0, z0], [x1, z0], [x1, z1], [x0, z1]]), height, closed=True)
    return WorldSpec(name="room", seed=seed, ceiling_height_m=h, walls=tuple(walls.walls))


def living_room_world(seed: int = 4) -> WorldSpec:
    """A 6 x 8 m living room (x -3..3, z -4..4), 2.5 m high, with a door recess and furniture 1 m
    or more from the living-room path: our stand-in for the living room of the paper's real
    experiment (section IV-B), which gives no dimensions (the size was chosen to hold the path of
    its Fig. 8)."""
    rng = np.random.default_rng(seed)
    walls = _Walls(rng)
    h = 2.5
    walls.add(np.array([[-3.0, -4.0], [3.0, -4.0]]), h)
    walls.add(np.array([[3.0, -4.0], [3.0, 4.0]]), h)
    walls.add(np.array([[3.0, 4.0], [-3.0, 4.0]]), h)
    walls.add(np.array([[-3.0, 4.0], [-3.0, 0.9], [-3.35, 0.9], [-3.35, -0.1], [-3.0, -0.1], [-3.0, -4.0]]), h)  # door
    furniture = [  # (x_min, z_min, x_max, z_max, height)
        (2.1, -1.5, 2.9, 1.0, 0.85),  # sofa
        (1.3, 1.3, 2.0, 2.0, 0.45),  # coffee table
        (-2.95, -3.2, -2.6, -1.2, 1.9),  # bookshelf
        (-2.95, 0.2, -2.5, 1.2, 0.6),  # TV stand
        (-1.9, -2.0, -1.1, -1.2, 0.9),  # armchair
        (1.4, 2.9, 2.4, 3.6, 1.1),  # cabinet
        (-2.9, 2.4, -2.3, 3.6, 0.75),  # desk
    ]
    for x0, z0, x1, z1, height in furniture:
        walls.add(np.array([[x0, z0], [x1, z0], [x1, z1], [x0, z1]]), height, closed=True)
    return WorldSpec(name="living-room", seed=seed, ceiling_height_m=h, walls=tuple(walls.walls))
