"""A plain per-pixel ray cast of a world, the reference ``bench_render`` measures the renderer
against (issue 14: at least 20 times faster).

Every valid pixel's ray, in the world, is intersected in numpy with every wall segment (a
vertical rectangle from the floor to the wall's top), every lid (the top of a closed box lower
than the ceiling: a polygon, hit where the ray's point at that height is inside it, by the
crossing number) and the floor and ceiling; the nearest hit's atlas coordinates follow the
atlas's conventions (:class:`visnav_cli.sim.texture.Atlas`) and one ``cv2.remap`` samples them,
as the renderer does. What the renderer saves is the cast: one 2-D cast per azimuth bin and
runs of pixels sorted by slope, where this casts every pixel against every surface.

The texture level of a wall hit is chosen from the pixel's own angular size (the renderer's from
its azimuth bin's mean), so the two images differ slightly where a level changes.
"""

from __future__ import annotations

from collections.abc import Iterable

import cv2
import numpy as np

from visnav_cli.camera.model import CentralCamera
from visnav_cli.sim.render import CAMERA_HEIGHT_M, _pixel_angle
from visnav_cli.sim.texture import LEVELS, TEXELS_PER_M, build_atlas
from visnav_cli.sim.world import WorldSpec, wall_segments

#: Pixels cast at once (memory: chunk x surfaces floats per array).
CHUNK = 8192
#: Width of the remap maps.
MAP_WIDTH = 1024


class PlainRayCast:
    """Renders ``world`` through ``camera`` by casting every pixel against every surface."""

    def __init__(self, world: WorldSpec, camera: CentralCamera, camera_height_m: float = CAMERA_HEIGHT_M) -> None:
        self.camera, self.h, self.ceiling = camera, float(camera_height_m), float(world.ceiling_height_m)
        self.atlas = build_atlas(world)
        bearings, valid = camera.lift(camera.pixel_grid())
        angle = _pixel_angle(camera, bearings)
        self.pixels = np.flatnonzero(valid)
        self.b = bearings[self.pixels]
        self.angle = np.nan_to_num(angle[self.pixels], nan=float(np.nanmedian(angle[self.pixels])))
        seg = wall_segments(world)
        self.p1, self.edge, self.seg_wall, self.seg_s0 = seg.p1, seg.p2 - seg.p1, seg.wall, seg.s0_m
        self.edge_len = np.linalg.norm(self.edge, axis=1)
        self.top = np.array([w.height_m for w in world.walls])
        self.lids = [
            (i, w.polyline(), w.height_m)
            for i, w in enumerate(world.walls)
            if w.closed and w.height_m < world.ceiling_height_m - 1e-9
        ]
        # Floor (b_y > 0) and ceiling pixels: their plane's texture level, as the renderer picks it.
        by = self.b[:, 1]
        self.plane = (by <= 0).astype(int)
        by_safe = np.where(by <= 0, np.minimum(by, -1e-9), np.maximum(by, 1e-9))
        drop = np.where(by <= 0, self.h - self.ceiling, self.h)
        footprint = self.angle * np.abs(drop / by_safe) / np.sqrt(np.abs(by_safe)) * TEXELS_PER_M
        self.plane_level = np.clip(np.floor(np.log2(np.maximum(footprint, 1.0))), 0, LEVELS - 1).astype(int)

    def _walls(self, x: float, z: float, d: np.ndarray) -> tuple[np.ndarray, ...]:
        """Nearest wall face per ray (M, 3): distance t (inf: none), segment, arc u along it."""
        den = d[:, None, 0] * self.edge[None, :, 1] - d[:, None, 2] * self.edge[None, :, 0]
        d1 = self.p1 - (x, z)
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (d1[None, :, 0] * self.edge[None, :, 1] - d1[None, :, 1] * self.edge[None, :, 0]) / den
            u = (d1[None, :, 0] * d[:, None, 2] - d1[None, :, 1] * d[:, None, 0]) / den
        height = self.h - t * d[:, None, 1]
        hit = (t > 1e-9) & (u >= 0) & (u <= 1) & (height >= 0) & (height <= self.top[self.seg_wall][None])
        t = np.where(hit, t, np.inf)
        j = np.argmin(t, axis=1)
        rows = np.arange(len(d))
        return t[rows, j], j, u[rows, j]

    def _lids(self, x: float, z: float, d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Nearest lid per ray: distance t (inf: none) and the lid's height (m)."""
        best_t, best_top = np.full(len(d), np.inf), np.zeros(len(d))
        for _, polygon, top in self.lids:
            with np.errstate(divide="ignore", invalid="ignore"):
                t = (self.h - top) / d[:, 1]
            px, pz = x + t * d[:, 0], z + t * d[:, 2]
            a, b = polygon[:-1], polygon[1:]
            with np.errstate(divide="ignore", invalid="ignore"):
                cross = ((a[None, :, 1] > pz[:, None]) != (b[None, :, 1] > pz[:, None])) & (
                    px[:, None]
                    < a[None, :, 0] + (pz[:, None] - a[None, :, 1]) * (b - a)[None, :, 0] / (b - a)[None, :, 1]
                )
            inside = cross.sum(axis=1) % 2 == 1
            closer = inside & (t > 1e-9) & (t < best_t)
            best_t, best_top = np.where(closer, t, best_t), np.where(closer, top, best_top)
        return best_t, best_top

    def _coordinates(self, x: float, z: float, phi: float, rows: slice) -> tuple[np.ndarray, np.ndarray]:
        b = self.b[rows]
        c, s = np.cos(phi), np.sin(phi)
        d = np.stack([c * b[:, 0] - s * b[:, 2], b[:, 1], s * b[:, 0] + c * b[:, 2]], axis=1)
        t_wall, j, u_seg = self._walls(x, z, d)
        t_lid, lid_top = self._lids(x, z, d)
        with np.errstate(divide="ignore", invalid="ignore"):
            t_plane = np.where(d[:, 1] > 0, self.h / d[:, 1], (self.h - self.ceiling) / d[:, 1])
        t_plane = np.where(t_plane > 0, t_plane, np.inf)
        atlas = self.atlas
        # planes (floor, ceiling, lids): the pixel's plane and level
        level, plane = self.plane_level[rows], self.plane[rows]
        scale = TEXELS_PER_M * 2.0**-level
        t_flat = np.minimum(t_plane, t_lid)
        hx, hz = x + t_flat * d[:, 0], z + t_flat * d[:, 2]
        uv0, box = atlas.plane_uv0[plane, level], atlas.plane_uv_box[plane, level]
        u = np.clip(uv0[:, 0] + (np.nan_to_num(hx) - atlas.plane_xz0[0]) * scale, box[:, 0], box[:, 1])
        v = np.clip(uv0[:, 1] + (np.nan_to_num(hz) - atlas.plane_xz0[1]) * scale, box[:, 2], box[:, 3])
        # walls, where a face is the nearest hit
        wall = t_wall < t_flat
        seg = j[wall]
        w = self.seg_wall[seg]
        rho = np.hypot(d[wall, 0], d[wall, 2])
        r_plan = t_wall[wall] * rho
        cos_inc = np.abs(d[wall, 0] * self.edge[seg, 1] - d[wall, 2] * self.edge[seg, 0]) / (rho * self.edge_len[seg])
        footprint = self.angle[rows][wall] * r_plan / np.maximum(cos_inc, 0.25) * TEXELS_PER_M
        wall_level = np.clip(np.floor(np.log2(np.maximum(footprint, 1.0))), 0, LEVELS - 1).astype(int)
        arc = self.seg_s0[seg] + u_seg[wall] * self.edge_len[seg]
        chunk = np.clip((arc / atlas.wall_chunk_m).astype(int), 0, atlas.wall_chunks[w] - 1)
        tile = atlas.wall_first_tile[w] + chunk * LEVELS + wall_level
        wall_scale = TEXELS_PER_M * 2.0**-wall_level
        height = self.h - t_wall[wall] * d[wall, 1]
        u[wall] = atlas.wall_uv0[tile, 0] + arc * wall_scale
        v[wall] = atlas.wall_uv0[tile, 1] + (self.top[w] - height) * wall_scale
        return u, v

    def render(self, pose_xzphi: Iterable[float]) -> np.ndarray:
        """The image seen from pose (x m, z m, phi rad), uint8 (H, W); 0 outside the mask."""
        x, z, phi = (float(v) for v in pose_xzphi)
        n = len(self.pixels)
        u, v = np.empty(n, np.float32), np.empty(n, np.float32)
        for start in range(0, n, CHUNK):
            rows = slice(start, min(start + CHUNK, n))
            u[rows], v[rows] = self._coordinates(x, z, phi, rows)
        rows_, pad = -(-n // MAP_WIDTH), -n % MAP_WIDTH  # cv2.remap wants sides < 32767
        map_u = np.concatenate([u, np.full(pad, -10.0, np.float32)]).reshape(rows_, MAP_WIDTH)
        map_v = np.concatenate([v, np.full(pad, -10.0, np.float32)]).reshape(rows_, MAP_WIDTH)
        values = cv2.remap(self.atlas.image, map_u, map_v, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT)
        image = np.zeros(self.camera.height * self.camera.width, dtype=np.uint8)
        image[self.pixels] = values.ravel()[:n]
        return image.reshape(self.camera.height, self.camera.width)
