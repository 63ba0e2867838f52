"""Grayscale images of a world from any robot pose through any central camera.

The camera rotates only about the vertical axis and every wall is vertical, so the scene
along one azimuth is a 1-D problem: a horizontal ray cast per azimuth bin gives the few
nearest wall hits (distance, wall, arc length), and a pixel of that azimuth with vertical
slope ``t = b_y / |b_xz|`` (its bearing ``b``; Y down) sees wall hit j when
``(h_cam - top_j) / r_j <= t <= h_cam / r_j``, the first such j along the ray, else the
floor (t > 0) or the ceiling. Closed walls lower than the ceiling are lidded boxes: the
lid replaces the far face. Per bin these intervals cut the t axis into runs; the pixels
are stored sorted by (bin, t) once, so each frame the runs become per-pixel texture
coordinates in one pass over the pixels, and one ``cv2.remap`` of the texture atlas
(:mod:`visnav_cli.sim.texture`) draws the image. The per-bin and per-pixel loops are
compiled with numba (:mod:`visnav_cli.sim.render_kernel`).

Poses are (x, z, phi) on the ground (method.md section 1); the camera sits
``camera_height_m`` above the floor with camera-to-world rotation
``R = [[cos phi, 0, -sin phi], [0, 1, 0], [sin phi, 0, cos phi]]``, so
``p_world = R p_cam + (x, -camera_height_m, z)``.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import cast

import cv2
import numpy as np

from visnav_cli.camera.model import CentralCamera, lifted_pixels
from visnav_cli.errors import SimError
from visnav_cli.sim.texture import LEVELS, TEXELS_PER_M, Atlas, build_atlas
from visnav_cli.sim.world import WorldSpec, wall_segments

#: Azimuth bins per camera pixel (at the median pixel size), when not given.
#: Height of the simulated robot's camera above the floor (m): the one default of every simulated view.
CAMERA_HEIGHT_M = 1.0

_BINS_PER_PIXEL = 3.0
#: Wall hits kept per azimuth bin (a ray passing over boxes may need several).
_DEFAULT_LAYERS = 4
#: Width of the remap maps; cv2.remap needs sides < 32767.
_MAP_WIDTH = 1024


def _slope_key(t: np.ndarray) -> np.ndarray:
    """Monotonic map of a vertical slope in [-inf, inf] into [0, 1]."""
    return cast(np.ndarray, 0.5 + np.arctan(t) / np.pi)


def _pixel_angle(camera: CentralCamera, bearings: np.ndarray) -> np.ndarray:
    """Angular size (rad) of each pixel: the larger angle to its right and lower neighbours,
    (H*W,), NaN outside the valid mask."""
    grid = bearings.reshape(camera.height, camera.width, 3)
    with np.errstate(invalid="ignore"):
        right = np.arccos(np.clip(np.sum(grid[:, 1:] * grid[:, :-1], axis=2), -1, 1))
        down = np.arccos(np.clip(np.sum(grid[1:] * grid[:-1], axis=2), -1, 1))
    right = np.concatenate([right, right[:, -1:]], axis=1)
    down = np.concatenate([down, down[-1:]], axis=0)
    return cast(np.ndarray, np.fmax(right, down).ravel())


class Renderer:
    """Renders ``world`` through ``camera`` mounted ``camera_height_m`` above the floor.

    Args:
        world: the world to draw (its atlas is built here, once).
        camera: the camera; per-pixel bearings are lifted once.
        camera_height_m: height of the optical centre above the floor, below the ceiling.
        azimuth_bins: azimuth bins per full turn for the ray cast (default: 3 per pixel).
        max_layers: wall hits kept per bin; a ray passing over more boxes than this sees
            the floor or ceiling behind them.

    Raises:
        SimError: the camera height is not between the floor and the ceiling, or the
            camera sees nothing, or the arguments are out of range.
    """

    def __init__(
        self,
        world: WorldSpec,
        camera: CentralCamera,
        camera_height_m: float = CAMERA_HEIGHT_M,
        azimuth_bins: int | None = None,
        max_layers: int = _DEFAULT_LAYERS,
    ) -> None:
        if not 0.0 < camera_height_m < world.ceiling_height_m:
            raise SimError(
                f"camera height {camera_height_m} m must be between the floor and the ceiling "
                f"({world.ceiling_height_m} m)"
            )
        if max_layers < 1 or (azimuth_bins is not None and azimuth_bins < 8):
            raise SimError(f"need max_layers >= 1 and azimuth_bins >= 8, got {max_layers}, {azimuth_bins}")
        self.world, self.camera, self.camera_height_m = world, camera, float(camera_height_m)
        self._layers = max_layers
        self._atlas: Atlas = build_atlas(world)
        atlas = self._atlas
        self._wall_uv0 = np.vstack([atlas.wall_uv0, np.zeros((LEVELS, 2))])
        seg = wall_segments(world)
        self._p1, self._edge = seg.p1, seg.p2 - seg.p1
        self._edge_len = np.linalg.norm(self._edge, axis=1)
        self._seg_wall, self._seg_s0 = seg.wall, seg.s0_m
        self._top = np.array([w.height_m for w in world.walls] + [0.0])  # index -1: no wall
        self._lidded = np.array(
            [w.closed and w.height_m < world.ceiling_height_m - 1e-9 for w in world.walls] + [False]
        )
        # Per wall, with a last row for index -1 (no wall hit): top, lidded, camera inside (set
        # per frame), first atlas tile, chunks.
        first_tile = np.append(atlas.wall_first_tile, len(atlas.wall_uv0))
        chunks = np.append(atlas.wall_chunks, 1)
        self._walls = np.column_stack([self._top, self._lidded, np.zeros(len(self._top)), first_tile, chunks])
        self._heights = np.array(
            [self.camera_height_m, world.ceiling_height_m, atlas.wall_chunk_m, TEXELS_PER_M, LEVELS]
        )
        self._setup_pixels(azimuth_bins)

    # --- per-camera tables ----------------------------------------------------------------
    def _setup_pixels(self, azimuth_bins: int | None) -> None:
        cam, h = self.camera, self.camera_height_m
        bearings, valid = lifted_pixels(cam)
        if not valid.any():
            raise SimError("the camera has no valid pixel")
        angle = _pixel_angle(cam, bearings)
        flat = np.flatnonzero(valid)
        b = bearings[flat]
        azimuth = np.arctan2(b[:, 0], b[:, 2])
        rho = np.hypot(b[:, 0], b[:, 2])
        slope = b[:, 1] / np.maximum(rho, 1e-12)
        angle = np.nan_to_num(angle[flat], nan=float(np.nanmedian(angle[flat])))
        n_full = int(azimuth_bins or np.ceil(2 * np.pi * _BINS_PER_PIXEL / np.median(angle)))
        width = 2 * np.pi / n_full
        a_min = float(azimuth.min())
        if azimuth.max() - a_min > 2 * np.pi - 2 * width:
            a_min = -np.pi
        n_bins = min(n_full, int((azimuth.max() - a_min) / width) + 1)
        k = np.clip(((azimuth - a_min) / width).astype(int), 0, n_bins - 1)
        order = np.lexsort((slope, k))
        self._n_full, self._n_bins, self._bin_width, self._a_min = n_full, n_bins, width, a_min
        centre = a_min + (np.arange(n_bins) + 0.5) * width
        self._bin_sin, self._bin_cos = np.sin(centre), np.cos(centre)
        # Mean angular pixel size per bin, for the walls' texture level.
        self._bin_angle = np.bincount(k, angle, n_bins) / np.maximum(np.bincount(k, minlength=n_bins), 1)
        k, slope, b, angle = k[order], slope[order], b[order], angle[order]
        self._pixels = flat[order]
        self._n_pixels = len(flat)
        self._key = k + _slope_key(slope)
        self._bin_start = np.searchsorted(k, np.arange(n_bins + 1))
        # Floor (t > 0) and ceiling pixels: the plane hit is p_cam = drop * b / b_y with
        # drop = h - plane height; texture level from the pixel's footprint there.
        ceiling = slope <= 0
        plane = ceiling.astype(int)
        by = np.where(ceiling, np.minimum(b[:, 1], -1e-9), np.maximum(b[:, 1], 1e-9))
        drop = np.where(ceiling, h - self.world.ceiling_height_m, h)
        footprint = angle * np.abs(drop / by) / np.sqrt(np.abs(by)) * TEXELS_PER_M
        level = np.clip(np.floor(np.log2(np.maximum(footprint, 1.0))), 0, LEVELS - 1).astype(int)
        scale = TEXELS_PER_M * 2.0**-level
        q = np.clip(b[:, [0, 2]] / by[:, None], -1e4, 1e4)
        self._pixel_terms = np.stack([q[:, 0] * scale, q[:, 1] * scale, slope], axis=1).astype(np.float32)
        # Per plane and level: scale, the atlas offsets cu, cv of the world origin, the box.
        atlas = self._atlas
        self._plane_table = (plane * LEVELS + level).astype(np.uint8)
        table_scale = np.tile(TEXELS_PER_M * 2.0 ** -np.arange(LEVELS), 2)
        uv0 = atlas.plane_uv0.reshape(-1, 2)
        self._plane_terms = np.column_stack(
            [table_scale, uv0 - atlas.plane_xz0 * table_scale[:, None], atlas.plane_uv_box.reshape(-1, 4)]
        ).astype(np.float32)
        rows = -(-self._n_pixels // _MAP_WIDTH)
        self._map_shape = (rows, _MAP_WIDTH)

    # --- ray cast -------------------------------------------------------------------------
    def _cast(self, x: float, z: float, phi: float) -> tuple[np.ndarray, ...]:
        """The ``max_layers`` nearest wall hits per azimuth bin: distance r (m), wall index
        (-1: none), arc length s (m) and |cos| of the incidence, each (n_bins, layers)."""
        from visnav_cli.sim import render_kernel  # numba: only where images are rendered

        n_bins, layers = self._n_bins, self._layers
        r_tab = np.full((n_bins, layers), np.inf)
        wall_tab = np.full((n_bins, layers), -1)
        s_tab = np.zeros((n_bins, layers))
        cos_tab = np.ones((n_bins, layers))
        if not len(self._p1):
            return r_tab, wall_tab, s_tab, cos_tab
        d1 = self._p1 - (x, z)
        d2 = d1 + self._edge
        beta1 = np.arctan2(d1[:, 0], d1[:, 1])
        span = np.angle(np.exp(1j * (np.arctan2(d2[:, 0], d2[:, 1]) - beta1)))
        start = beta1 + phi + np.minimum(span, 0.0)  # camera azimuth where the segment begins
        f0 = np.mod((start - self._a_min) / self._bin_width, self._n_full)
        first = np.ceil(f0 - 0.5).astype(int)
        count = np.maximum(np.floor(f0 + np.abs(span) / self._bin_width - 0.5).astype(int) - first + 1, 0)
        seg, k, r, u, den, key = render_kernel.ray_hits(
            first, count, self._n_full, self._bin_sin, self._bin_cos, np.cos(phi), np.sin(phi), d1, self._edge
        )
        render_kernel.nearest_hits(
            np.argsort(key),
            seg,
            k,
            r,
            u,
            den,
            self._seg_wall,
            self._seg_s0,
            self._edge_len,
            r_tab,
            wall_tab,
            s_tab,
            cos_tab,
        )
        return r_tab, wall_tab, s_tab, cos_tab

    def _inside(self, x: float, z: float) -> np.ndarray:
        """Whether (x, z) lies inside each closed wall (crossing number), (n_walls + 1,)."""
        p1, p2 = self._p1, self._p1 + self._edge
        with np.errstate(divide="ignore", invalid="ignore"):
            cross = ((p1[:, 1] > z) != (p2[:, 1] > z)) & (
                x < p1[:, 0] + (z - p1[:, 1]) * self._edge[:, 0] / self._edge[:, 1]
            )
        counts = np.bincount(self._seg_wall[cross], minlength=len(self._top))
        return cast(np.ndarray, counts % 2 == 1)

    # --- runs along each bin --------------------------------------------------------------
    def _runs(self, x: float, z: float, phi: float) -> tuple[np.ndarray, np.ndarray]:
        """Per-run texture coefficients (5, R) and run lengths (R,) over the sorted pixels.

        Per bin, the hits' slope intervals ``lo_j <= t <= hi_j`` cut the t axis into runs; a
        run shows the first hit whose interval holds it, else the floor or ceiling (see
        :func:`visnav_cli.sim.render_kernel.intervals`).
        """
        from visnav_cli.sim import render_kernel  # numba: only where images are rendered

        r, wall, s, cos_inc = self._cast(x, z, phi)
        walls = self._walls.copy()
        if self._lidded.any():
            walls[:, 2] = self._inside(x, z)
        n_bins, layers = r.shape
        breakpoints = np.empty((n_bins, 2 * layers + 1))
        runs = np.empty((5, n_bins * (2 * layers + 2)))
        render_kernel.intervals(
            r, wall, s, cos_inc, walls, self._wall_uv0, self._bin_angle, self._heights, breakpoints, runs
        )
        finite = np.isfinite(breakpoints)
        keys = np.nonzero(finite)[0] + _slope_key(breakpoints[finite])
        return runs, render_kernel.run_lengths(breakpoints, keys, self._key, self._bin_start)

    # --- images ---------------------------------------------------------------------------
    def render(
        self,
        pose_xzphi: Iterable[float],
        gain: float = 1.0,
        noise_std: float = 0.0,
        rng: np.random.Generator | None = None,
    ) -> np.ndarray:
        """The image seen from pose (x m, z m, phi rad), uint8 (H, W); 0 outside the mask.

        ``gain`` scales the intensities (exposure); ``noise_std`` > 0 adds Gaussian pixel
        noise of that standard deviation (grey levels) drawn from ``rng``. Values saturate.

        Raises:
            SimError: negative gain or noise, or noise without a generator.
        """
        from visnav_cli.sim import render_kernel

        if not (gain >= 0 and noise_std >= 0):
            raise SimError(f"gain and noise_std must be >= 0, got {gain}, {noise_std}")
        if noise_std > 0 and rng is None:
            raise SimError("pixel noise needs a seeded numpy Generator (rng)")
        x, z, phi = (float(v) for v in pose_xzphi)
        runs, lengths = self._runs(x, z, phi)
        c, s = np.cos(phi), np.sin(phi)
        # The map's tail past the pixels stays outside the atlas.
        map_u = np.full(self._map_shape, -10.0, np.float32)
        map_v = np.full(self._map_shape, -10.0, np.float32)
        pose_terms = np.array([x, z, c, s, -s], np.float32)
        render_kernel.texture_coordinates(
            lengths,
            runs,
            self._plane_table,
            self._plane_terms,
            self._pixel_terms,
            pose_terms,
            map_u.ravel(),
            map_v.ravel(),
        )
        values = cv2.remap(self._atlas.image, map_u, map_v, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT).ravel()
        noise = np.empty(0, np.float32)
        if noise_std > 0:  # one draw per valid pixel, in the renderer's pixel order
            assert rng is not None  # checked above
            noise = rng.standard_normal(self._n_pixels, dtype=np.float32)
        elif gain != 1.0:
            values = cv2.convertScaleAbs(values, alpha=gain).ravel()
        image = np.zeros(self.camera.height * self.camera.width, dtype=np.uint8)
        # numpy's precision for float32 grey levels times the gain plus noise times the std: float32
        # for Python numbers, float64 where either is a numpy float64 (or integer).
        gain_t, std_t = (np.result_type(np.float32, v).type(v) for v in (gain, noise_std))
        render_kernel.scatter(values[: self._n_pixels], noise, gain_t, std_t, self._pixels, image)
        return image.reshape(self.camera.height, self.camera.width)


def world_to_camera(
    points_world: np.ndarray, pose_xzphi: Iterable[float], camera_height_m: float = CAMERA_HEIGHT_M
) -> np.ndarray:
    """World points (N, 3) in the camera frame of pose (x, z, phi): ``R^T (p - c)``, (N, 3)."""
    x, z, phi = (float(v) for v in pose_xzphi)
    d = np.asarray(points_world, dtype=float).reshape(-1, 3) - (x, -camera_height_m, z)
    c, s = np.cos(phi), np.sin(phi)
    return np.stack([c * d[:, 0] + s * d[:, 2], d[:, 1], -s * d[:, 0] + c * d[:, 2]], axis=1)


def project_landmarks(
    world: WorldSpec,
    pose_xzphi: Iterable[float],
    camera: CentralCamera,
    camera_height_m: float = CAMERA_HEIGHT_M,
    occlusion: bool = False,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The world's landmarks seen from a pose, for points mode.

    Returns ``uv_px`` (N, 2) pixels (NaN where not visible), ``ids`` (N,) the landmark
    indices into ``world.landmarks``, and ``valid`` (N,): in front per the camera model
    and on the sensor, and with ``occlusion`` not hidden behind a wall (a wall segment
    crossing the sight line in plan view at a height it covers; lids need no test since a
    line entering a box through its lid leaves through a face).
    """
    points = world.landmarks_xyz()
    uv, valid = camera.project(world_to_camera(points, pose_xzphi, camera_height_m))
    valid &= camera.contains(uv)
    if occlusion and len(points) and world.walls:
        valid &= ~_occluded(world, points, pose_xzphi, camera_height_m)
    uv[~valid] = np.nan
    return uv, np.arange(len(points)), valid


def _occluded(world: WorldSpec, points: np.ndarray, pose_xzphi: Iterable[float], camera_height_m: float) -> np.ndarray:
    """Whether a wall hides each point (N, 3) from the camera at the pose, (N,)."""
    seg = wall_segments(world)
    top = np.array([w.height_m for w in world.walls])[seg.wall]
    x, z, _ = (float(v) for v in pose_xzphi)
    edge = seg.p2 - seg.p1
    hidden = np.zeros(len(points), dtype=bool)
    for start in range(0, len(points), 256):
        p = points[start : start + 256]
        sight = p[:, [0, 2]] - (x, z)  # (M, 2)
        d = seg.p1[None] - (x, z)  # (1, S, 2)
        den = sight[:, None, 0] * edge[None, :, 1] - sight[:, None, 1] * edge[None, :, 0]
        with np.errstate(divide="ignore", invalid="ignore"):
            lam = (d[..., 0] * edge[None, :, 1] - d[..., 1] * edge[None, :, 0]) / den  # along the sight line
            mu = (d[..., 0] * sight[:, None, 1] - d[..., 1] * sight[:, None, 0]) / den  # along the wall
        height = camera_height_m - lam * (p[:, None, 1] + camera_height_m)  # -Y along the line
        hidden[start : start + 256] = np.any(
            (lam > 1e-9) & (lam < 1 - 1e-9) & (mu >= 0) & (mu <= 1) & (height >= 0) & (height <= top[None]), axis=1
        )
    return hidden
