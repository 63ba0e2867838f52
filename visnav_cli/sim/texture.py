"""Seeded procedural grayscale textures for the world's surfaces, packed in one atlas.

Every surface gets its own image, drawn from its own generator: walls in (arc length along
the polyline, height from the top), floor and ceiling in (X, Z). The patterns are
multi-scale rectangles, bricks, posters with lettering, tiles and panels in varied contrast:
rich in corners from a few centimetres up to a metre (what the cameras see from 1 to 10 m),
without large blank areas.

The atlas holds ``LEVELS`` pre-filtered levels (a mip pyramid by ``cv2.pyrDown``) of every
surface, so that the renderer samples distant surfaces from a coarser level instead of
aliasing them into noise. Long walls are cut into tiles of at most ``CHUNK_TEXELS``
columns, each with a margin so that bilinear sampling never reads a neighbour.

Coordinates: level-0 column ``j`` of a surface image is centred on ``s = (j - PAD + 0.5) /
texels_per_m``; ``cv2.pyrDown`` centres level-l texel ``j`` on level-0 coordinate ``2**l j``.
"""

from __future__ import annotations

import string
from dataclasses import dataclass

import cv2
import numpy as np

from visnav_cli.arrays import keep_last, read_only
from visnav_cli.errors import SimError
from visnav_cli.sim.world import WorldSpec

#: Texture resolution of every surface (texels per metre, level 0).
TEXELS_PER_M = 100.0
#: Mip levels (1, 1/2, ... 1/16 resolution).
LEVELS = 5
#: Level-0 margin around every surface image (texels, a multiple of 2**(LEVELS - 1)).
PAD = 32
#: Largest tile width (level-0 texels) and atlas width; cv2.remap needs sides < 32767.
CHUNK_TEXELS = 4096
ATLAS_WIDTH = 8192
_MAX_SIDE = 32000
#: Texels kept either side of a tile for bilinear sampling.
_MARGIN = 2
#: Pre-filter of level 0 against aliasing of the drawn edges (texels).
_BLUR_SIGMA = 0.7


# --- drawing ------------------------------------------------------------------------------
def _block_noise(rng: np.random.Generator, shape: tuple[int, int], cell_px: float, lo: int, hi: int) -> np.ndarray:
    """Piecewise-constant random grey levels on a grid of ``cell_px`` cells, randomly offset."""
    h, w = shape
    cell = max(int(round(cell_px)), 1)
    grid = rng.integers(lo, hi, size=(h // cell + 2, w // cell + 2)).astype(np.uint8)
    big = cv2.resize(grid, (grid.shape[1] * cell, grid.shape[0] * cell), interpolation=cv2.INTER_NEAREST)
    dy, dx = rng.integers(0, cell, size=2)
    return big[dy : dy + h, dx : dx + w]


def _rectangles(
    img: np.ndarray, rng: np.random.Generator, size_px: tuple[float, float], cover: float, outline: float = 0.0
) -> None:
    """Random axis-aligned rectangles of log-uniform sides in ``size_px`` until they cover about
    ``cover`` times the image area; a fraction ``outline`` are drawn as outlines."""
    h, w = img.shape
    mean_area = np.prod(size_px)
    n = int(cover * h * w / mean_area) + 1
    sides = np.exp(rng.uniform(np.log(size_px[0]), np.log(size_px[1]), size=(n, 2)))
    x0 = rng.uniform(-sides[:, 0], w, size=n)
    y0 = rng.uniform(-sides[:, 1], h, size=n)
    grey = rng.integers(0, 256, size=n)
    thickness = np.where(rng.random(n) < outline, np.maximum(1, (sides.min(axis=1) / 8).astype(int)), -1)
    for x, y, (sw, sh), g, t in zip(x0.astype(int), y0.astype(int), sides.astype(int), grey, thickness):
        cv2.rectangle(img, (int(x), int(y)), (int(x + sw), int(y + sh)), int(g), int(t))


def _text(img: np.ndarray, rng: np.random.Generator, x: int, y: int, w: int, h: int, tpm: float) -> None:
    """Lines of random capitals and digits filling the box (x, y, w, h): a poster's text."""
    letters = np.array(list(string.ascii_uppercase + string.digits))
    height_px = rng.uniform(0.05, 0.12) * tpm
    scale = height_px / 22.0  # FONT_HERSHEY_SIMPLEX capitals are about 22 px high at scale 1
    grey = int(rng.choice([rng.integers(0, 70), rng.integers(185, 256)]))
    thickness = max(1, int(round(height_px / 8)))
    line_y = y + height_px * 1.3
    while line_y < y + h:
        n = max(1, int(w / (height_px * 0.9)))
        text = "".join(rng.choice(letters, size=n))
        cv2.putText(img, text, (x, int(line_y)), cv2.FONT_HERSHEY_SIMPLEX, scale, grey, thickness, cv2.LINE_8)
        line_y += height_px * rng.uniform(1.4, 2.2)


def _collage(img: np.ndarray, rng: np.random.Generator, tpm: float) -> None:
    img[:] = _block_noise(rng, img.shape, rng.uniform(0.3, 0.6) * tpm, 70, 200)
    _rectangles(img, rng, (0.25 * tpm, 0.9 * tpm), 0.5, outline=0.3)
    _rectangles(img, rng, (0.06 * tpm, 0.25 * tpm), 0.35, outline=0.2)
    _rectangles(img, rng, (0.02 * tpm, 0.06 * tpm), 0.05)


def _bricks(img: np.ndarray, rng: np.random.Generator, tpm: float) -> None:
    h, w = img.shape
    brick_h = rng.uniform(0.15, 0.25) * tpm  # concrete blocks
    brick_w = rng.uniform(1.8, 2.6) * brick_h
    mortar = max(1, int(round(0.02 * tpm)))
    img[:] = int(rng.integers(20, 60)) if rng.random() < 0.5 else int(rng.integers(190, 240))
    for row, y in enumerate(np.arange(0.0, h, brick_h)):
        offset = (row % 2) * brick_w / 2 + rng.uniform(-0.1, 0.1) * brick_w
        xs = np.arange(-offset, w, brick_w)
        greys = rng.integers(60, 200, size=len(xs))
        for x, g in zip(xs, greys):
            cv2.rectangle(img, (int(x), int(y)), (int(x + brick_w) - mortar, int(y + brick_h) - mortar), int(g), -1)
    _rectangles(img, rng, (0.02 * tpm, 0.08 * tpm), 0.1)  # chips and stains
    _rectangles(img, rng, (0.3 * tpm, 0.8 * tpm), 0.15, outline=0.5)  # signs and frames


def _posters(img: np.ndarray, rng: np.random.Generator, tpm: float) -> None:
    h, w = img.shape
    img[:] = _block_noise(rng, img.shape, rng.uniform(0.08, 0.2) * tpm, 70, 190)
    _rectangles(img, rng, (0.03 * tpm, 0.1 * tpm), 0.3)
    n = int(w * h / (0.7 * tpm) ** 2) + 1
    for _ in range(n):
        pw, ph = (rng.uniform(0.3, 1.0, size=2) * tpm).astype(int)
        x, y = int(rng.uniform(-pw / 2, w)), int(rng.uniform(-ph / 2, h))
        cv2.rectangle(img, (x, y), (x + pw, y + ph), int(rng.integers(0, 256)), -1)
        border = max(1, int(0.015 * tpm))
        cv2.rectangle(img, (x, y), (x + pw, y + ph), int(rng.integers(0, 256)), border)
        sub = img[max(y, 0) : max(y + ph, 0), max(x, 0) : max(x + pw, 0)]
        if sub.size:
            _rectangles(sub, rng, (0.04 * tpm, 0.2 * tpm), 0.4, outline=0.3)
        _text(img, rng, x + 2 * border, y + 2 * border, pw - 4 * border, ph // 2, tpm)


def _tiles(img: np.ndarray, rng: np.random.Generator, tpm: float) -> None:
    h, w = img.shape
    tile = rng.uniform(0.3, 0.5) * tpm
    grout = max(1, int(round(0.015 * tpm)))
    img[:] = np.minimum(int(rng.integers(30, 80)), _block_noise(rng, img.shape, 0.03 * tpm, 20, 110))  # grout
    for y in np.arange(0.0, h, tile):
        for x in np.arange(0.0, w, tile):
            cv2.rectangle(
                img, (int(x) + grout, int(y) + grout), (int(x + tile), int(y + tile)), int(rng.integers(90, 235)), -1
            )
    _rectangles(img, rng, (0.04 * tpm, 0.18 * tpm), 0.15, outline=0.25)
    _rectangles(img, rng, (0.4 * tpm, 1.5 * tpm), 0.08, outline=1.0)  # rugs' edges


def _panels(img: np.ndarray, rng: np.random.Generator, tpm: float) -> None:
    h, w = img.shape
    panel = rng.uniform(0.5, 0.7) * tpm
    frame = max(1, int(round(0.025 * tpm)))
    img[:] = int(rng.integers(40, 90))
    for y in np.arange(0.0, h, 2 * panel):
        for x in np.arange(0.0, w, panel):
            cv2.rectangle(
                img,
                (int(x) + frame, int(y) + frame),
                (int(x + panel), int(y + 2 * panel)),
                int(rng.integers(120, 220)),
                -1,
            )
    fissures = _block_noise(rng, img.shape, 0.04 * tpm, 0, 50).astype(np.int16) - 25  # acoustic tiles
    img[:] = np.clip(img + fissures, 0, 255)
    _rectangles(img, rng, (0.03 * tpm, 0.12 * tpm), 0.12)  # vents, sprinklers, stains
    _rectangles(img, rng, (0.2 * tpm, 0.6 * tpm), 0.15, outline=0.4)  # lights


_STYLES = {"collage": _collage, "bricks": _bricks, "posters": _posters, "tiles": _tiles, "panels": _panels}


def surface_texture(rng: np.random.Generator, style: str, shape: tuple[int, int], texels_per_m: float) -> np.ndarray:
    """A (rows, cols) uint8 texture in ``style`` drawn from ``rng``, pre-blurred at 0.7 texel."""
    img = np.zeros(shape, dtype=np.uint8)
    _STYLES[style](img, rng, texels_per_m)
    return cv2.GaussianBlur(img, (0, 0), _BLUR_SIGMA)


def _rng(world_seed: int, kind: int, index: int) -> np.random.Generator:
    """The generator of one surface: kind 0 walls (index = texture_seed), 1 floor, 2 ceiling."""
    return np.random.default_rng([world_seed, kind, index])


# --- the atlas ----------------------------------------------------------------------------
@dataclass(frozen=True)
class Atlas:
    """All surface textures of a world, at every level, in one uint8 ``image`` (every array read-only).

    Wall ``w``, chunk ``c``, level ``l`` is tile ``wall_first_tile[w] + c * LEVELS + l``;
    its atlas coordinates are ``u = wall_uv0[tile, 0] + s_m * texels_per_m / 2**l`` and
    ``v = wall_uv0[tile, 1] + (height_m - h_m) * texels_per_m / 2**l`` (remap convention:
    integer coordinates are texel centres). ``wall_chunk_m`` is the length of a chunk.
    The floor (index 0) and ceiling (1) at level l map (X, Z) to
    ``u = plane_uv0[p, l, 0] + (X - plane_xz0[0]) * TEXELS_PER_M / 2**l`` (v from Z);
    ``plane_uv_box[p, l]`` = (u_min, u_max, v_min, v_max) is the region safe to sample.
    """

    image: np.ndarray
    wall_first_tile: np.ndarray
    wall_chunks: np.ndarray
    wall_uv0: np.ndarray
    wall_chunk_m: float
    plane_xz0: np.ndarray
    plane_uv0: np.ndarray
    plane_uv_box: np.ndarray


def _level_shapes(shape: tuple[int, int]) -> list[tuple[int, int]]:
    """(rows, cols) of every level of a surface image, as ``cv2.pyrDown`` halves them."""
    shapes = [shape]
    for _ in range(LEVELS - 1):
        shapes.append(((shapes[-1][0] + 1) // 2, (shapes[-1][1] + 1) // 2))
    return shapes


def _shelf_pack(sizes: list[tuple[int, int]]) -> tuple[np.ndarray, int]:
    """Top-left corners (K, 2) as (x, y) of rectangles (w, h) packed in shelves of
    ``ATLAS_WIDTH``, tallest first; returns the corners and the atlas height."""
    order = sorted(range(len(sizes)), key=lambda i: (-sizes[i][1], i))
    corners = np.zeros((len(sizes), 2), dtype=int)
    x = y = shelf_h = 0
    for i in order:
        w, h = sizes[i]
        if x + w > ATLAS_WIDTH:
            x, y, shelf_h = 0, y + shelf_h, 0
        corners[i] = (x, y)
        x += w
        shelf_h = max(shelf_h, h)
    return corners, y + shelf_h


def plane_extent(world: WorldSpec, margin_m: float = 2.0) -> tuple[float, float, float, float]:
    """(x_min, z_min, x_max, z_max) of the floor and ceiling textures: the walls' and the
    landmarks' extent (or the origin) plus ``margin_m``."""
    points = [w.polyline() for w in world.walls] + [world.landmarks_xyz()[:, [0, 2]], np.zeros((1, 2))]
    xz = np.vstack(points)
    lo, hi = xz.min(axis=0) - margin_m, xz.max(axis=0) + margin_m
    return float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1])


@keep_last
def build_atlas(world: WorldSpec) -> Atlas:
    """Draw every surface of ``world`` and pack all its levels into one atlas (read-only; the
    last world's is kept, so that the runs of one process on one world draw it once).

    The layout is planned before anything is drawn: tiles are (surface, level, columns
    a..b of that level's image).

    Raises:
        SimError: the floor plan or the total wall area is too large for one atlas.
    """
    x0, z0, x1, z1 = plane_extent(world)
    plane_shape = (int(np.ceil((z1 - z0) * TEXELS_PER_M)) + 2 * PAD, int(np.ceil((x1 - x0) * TEXELS_PER_M)) + 2 * PAD)
    if max(plane_shape) > ATLAS_WIDTH:
        raise SimError(
            f"world {world.name!r} is too large to texture: its floor plan spans "
            f"{x1 - x0:.0f} x {z1 - z0:.0f} m (at most {ATLAS_WIDTH / TEXELS_PER_M:.0f} m a side)"
        )
    surfaces: list[tuple[np.random.Generator, str, tuple[int, int]]] = [  # (rng, style, shape)
        (
            _rng(world.seed, 0, w.texture_seed),
            w.style,
            (int(np.ceil(w.height_m * TEXELS_PER_M)) + 2 * PAD, int(np.ceil(w.length_m * TEXELS_PER_M)) + 2 * PAD),
        )
        for w in world.walls
    ]
    surfaces += [(_rng(world.seed, 1, 0), "tiles", plane_shape), (_rng(world.seed, 2, 0), "panels", plane_shape)]
    n_walls = len(world.walls)
    chunk_m = CHUNK_TEXELS / TEXELS_PER_M
    wall_chunks = [max(1, int(np.ceil(w.length_m / chunk_m))) for w in world.walls]
    tiles: list[tuple[int, int, int, int]] = []  # (surface, level, first column, end column)
    for i, (_, _, shape) in enumerate(surfaces):
        for c in range(wall_chunks[i] if i < n_walls else 1):
            for lvl, (_, cols) in enumerate(_level_shapes(shape)):
                if i >= n_walls:
                    tiles.append((i, lvl, 0, cols))
                    continue
                # Level-l column of arc length s: (s * tpm + PAD - 0.5) * 2**-l.
                a = int(np.floor((c * CHUNK_TEXELS + PAD - 0.5) * 2.0**-lvl)) - _MARGIN
                b = int(np.ceil(((c + 1) * CHUNK_TEXELS + PAD - 0.5) * 2.0**-lvl)) + _MARGIN + 1
                tiles.append((i, lvl, max(a, 0), min(b, cols)))
    sizes = [(b - a, _level_shapes(surfaces[i][2])[lvl][0]) for i, lvl, a, b in tiles]
    corners, height = _shelf_pack(sizes)
    if height > _MAX_SIDE:
        raise SimError(f"world {world.name!r} has too much wall to texture ({height} atlas rows, at most {_MAX_SIDE})")
    image = np.zeros((height, ATLAS_WIDTH), dtype=np.uint8)
    levels: list[np.ndarray] = []
    drawn = -1
    for (i, lvl, a, b), (x, y), (w, h) in zip(tiles, corners, sizes):
        if i != drawn:  # first tile of a surface: draw it and its levels
            drawn = i
            rng, style, shape = surfaces[i]
            levels = [surface_texture(rng, style, shape, TEXELS_PER_M)]
            while len(levels) < LEVELS:
                levels.append(cv2.pyrDown(levels[-1]))
        image[y : y + h, x : x + w] = levels[lvl][:, a:b]
    image.flags.writeable = False
    # Atlas coordinates of s = 0 (walls) or X = x0, Z = z0 (planes) in each tile.
    info = np.array([(lvl, a) for _, lvl, a, _ in tiles], dtype=float)
    uv0 = corners + (PAD - 0.5) * 2.0 ** -info[:, :1] - np.stack([info[:, 1], np.zeros(len(tiles))], axis=1)
    first = np.concatenate([[0], np.cumsum(np.array(wall_chunks, dtype=int) * LEVELS)])
    plane = slice(first[-1], None)
    box = np.column_stack(
        [
            corners[plane, 0],
            corners[plane, 0] + np.array(sizes)[plane, 0] - 1,
            corners[plane, 1],
            corners[plane, 1] + np.array(sizes)[plane, 1] - 1,
        ]
    )
    return Atlas(
        image=image,
        wall_first_tile=read_only(first[:-1]),
        wall_chunks=read_only(np.array(wall_chunks, dtype=int)),
        wall_uv0=read_only(uv0[: first[-1]]),
        wall_chunk_m=chunk_m,
        plane_xz0=read_only(np.array([x0, z0])),
        plane_uv0=read_only(uv0[plane].reshape(2, LEVELS, 2)),
        plane_uv_box=read_only(box.reshape(2, LEVELS, 4).astype(float)),
    )
