"""The renderer's per-frame loops compiled with numba (:class:`visnav_cli.sim.render.Renderer`).

:func:`ray_hits` crosses every wall segment with the azimuth bins it spans and
:func:`nearest_hits` keeps each bin's nearest crossings (the ray cast); per bin,
:func:`intervals` turns those hits into runs along the vertical slope t with their texture
coefficients, and :func:`run_lengths` finds where each run starts among the sorted pixels;
:func:`texture_coordinates` gives every pixel's atlas coordinates for ``cv2.remap``, and
:func:`scatter` adds the pixel noise and writes the image. They replace numpy code over
(bins, layers) arrays and per-pixel ``np.repeat``s and give its bytes: the same IEEE float64
and float32 operations in the same order (numba contracts nothing without ``fastmath``, and
``error_model="numpy"`` makes a division by zero give inf or nan, as in numpy, instead of
raising), with OpenCV's arithmetic where it was OpenCV's:

- ``cv2.scaleAdd(a, alpha, b)`` on float32 is ``fma(a, float32(alpha), b)``;
- ``cv2.addWeighted(a, alpha, b, beta, 0)`` on float32 is ``fma(a, alpha, b * beta)``;

with the fused multiply-add from LLVM's ``llvm.fma.f32``, exact with or without an FMA unit.
That is OpenCV's result where it dispatches to AVX2 and FMA3 (as on this project's machines);
elsewhere OpenCV rounds the product first, and these kernels still give the fused bytes, the
same on every machine. The transcendental functions (the segments' ``arctan2``, the slope
keys' ``arctan``) and the crossings' ``argsort`` stay in numpy.

Only the renderer imports this module, when it first renders; :func:`visnav_cli.compiled.compiled`
caches the machine code on disk (``bench/bench_render.py`` measures compiling and loading it).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, cast

import numpy as np
from llvmlite import ir
from numba import types
from numba.extending import intrinsic

from visnav_cli.compiled import compiled


@intrinsic
def _fma32_intrinsic(typingctx: Any, a: Any, b: Any, c: Any) -> Any:
    """``a * b + c`` in float32 with one rounding (LLVM's fma intrinsic)."""
    sig = types.float32(types.float32, types.float32, types.float32)

    def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
        f32 = ir.FloatType()
        fma = builder.module.declare_intrinsic("llvm.fma", [f32], ir.FunctionType(f32, [f32, f32, f32]))
        return builder.call(fma, args)

    return sig, codegen


#: ``fma(a, b, c)`` of three float32 values inside compiled code (numba passes typingctx itself).
_fma32 = cast(Callable[[Any, Any, Any], Any], _fma32_intrinsic)


@compiled
def texture_coordinates(
    lengths: np.ndarray,
    runs: np.ndarray,
    plane_table: np.ndarray,
    plane_terms: np.ndarray,
    pixel_terms: np.ndarray,
    pose_terms: np.ndarray,
    map_u: np.ndarray,
    map_v: np.ndarray,
) -> None:
    """Atlas coordinates (u, v) of every sorted pixel, written to ``map_u`` and ``map_v``.

    Args:
        lengths: (R,) int64 pixels in each run (:func:`run_lengths`).
        runs: (5, R) float64 run coefficients (:func:`intervals`): a wall run has
            ``u = wall_u``, ``v = wall_a + wall_b * t``; a plane run (weight 1) maps the pixel's
            floor or ceiling point at vertical drop ``drop`` below the camera into the atlas.
        plane_table: (N,) uint8 row of ``plane_terms`` of each pixel (its plane and level).
        plane_terms: (P, 7) float32: scale (texels/m), cu, cv, and the box u lo, u hi, v lo, v hi.
        pixel_terms: (N, 3) float32: the plane hit's qx, qz per metre of drop, and the slope t.
        pose_terms: (5,) float32: x, z, cos phi, sin phi, -sin phi.
        map_u, map_v: (>= N,) float32, written for the first N.
    """
    x, z, c, s, minus_s = pose_terms[0], pose_terms[1], pose_terms[2], pose_terms[3], pose_terms[4]
    i = 0
    for run in range(lengths.size):
        wall_u, wall_a, wall_b = np.float32(runs[0, run]), np.float32(runs[1, run]), np.float32(runs[2, run])
        weight, drop = np.float32(runs[3, run]), np.float32(runs[4, run])
        for _ in range(lengths[run]):
            plane = plane_terms[plane_table[i]]
            qx, qz = pixel_terms[i, 0], pixel_terms[i, 1]
            # u = scaleAdd(scale, x, cu) + addWeighted(qx, c, qz, -s, 0) * drop, clipped to the box
            u = _fma32(plane[0], x, plane[1]) + _fma32(qx, c, qz * minus_s) * drop
            map_u[i] = min(max(u, plane[3]), plane[4]) * weight + wall_u
            v = _fma32(plane[0], z, plane[2]) + _fma32(qx, s, qz * c) * drop
            map_v[i] = min(max(v, plane[5]), plane[6]) * weight + wall_a + wall_b * pixel_terms[i, 2]
            i += 1


@compiled
def scatter(
    values: np.ndarray, noise: np.ndarray, gain: float, std: float, pixels: np.ndarray, image: np.ndarray
) -> None:
    """``image[pixels] = values``, with pixel noise when ``noise`` is not empty: numpy's
    ``clip(rint(float32(values) * gain + noise * std), 0, 255)`` in the precision of ``gain``
    and ``std``.

    Args:
        values: (N,) uint8 sampled grey levels in sorted pixel order.
        noise: (N,) float32 standard normal draws, or (0,) for none.
        gain, std: the exposure gain and the noise's standard deviation (grey levels), each
            float32 or float64: the type numpy gives its product with float32.
        pixels: (N,) int64 flat image index of each sorted pixel.
        image: (H * W,) uint8, written at ``pixels``.
    """
    if noise.size == 0:
        for i in range(values.size):
            image[pixels[i]] = values[i]
        return
    for i in range(values.size):
        noisy = np.rint(np.float32(values[i]) * gain + noise[i] * std)
        image[pixels[i]] = np.uint8(min(max(noisy, np.float32(0.0)), np.float32(255.0)))


@compiled
def intervals(
    r: np.ndarray,
    wall: np.ndarray,
    s: np.ndarray,
    cos_inc: np.ndarray,
    walls: np.ndarray,
    wall_uv0: np.ndarray,
    bin_angle: np.ndarray,
    heights: np.ndarray,
    breakpoints: np.ndarray,
    runs: np.ndarray,
) -> None:
    """Per azimuth bin, the breakpoints of its runs along t and each run's coefficients.

    Hit j of a bin is seen at slopes ``(h - top_j) / r_j <= t <= h / r_j``, the nearest such
    hit first; these intervals' ends (and 0, between the ceiling and the floor) cut the t axis
    into runs, each of one surface.

    Args:
        r, wall, s, cos_inc: (B, L) the ray cast's hits (``Renderer._cast``).
        walls: (W + 1, 5) float64 per wall, the last row for "no wall": top (m), lidded,
            camera inside, first atlas tile, chunks.
        wall_uv0: (tiles + LEVELS, 2) atlas origin of every wall tile and level.
        bin_angle: (B,) mean angular pixel size of each bin (rad).
        heights: (5,) camera height, ceiling height, wall chunk (m), texels per metre, levels.
        breakpoints: (B, 2L + 1) float64, written: each bin's sorted breakpoints (inf: none).
        runs: (5, B * (2L + 2)) float64, written: wall u, wall a, wall b, plane weight, drop
            of the runs between -inf, the breakpoints and inf.
    """
    n_bins, layers = r.shape
    h, ceiling, chunk_m, texels = heights[0], heights[1], heights[2], heights[3]
    levels = int(heights[4])
    none = walls.shape[0] - 1
    lo = np.empty(layers)
    hi = np.empty(layers)
    top = np.empty(layers)
    lid = np.zeros(layers, dtype=np.bool_)
    hit = np.empty(layers, dtype=np.int64)
    n_runs = 2 * layers + 2
    for b in range(n_bins):
        needed = layers  # nothing behind a full-height wall is seen
        for j in range(layers):
            w = wall[b, j]
            if w >= 0 and walls[w, 0] >= ceiling - 1e-9:
                needed = j + 1
                break
        for j in range(layers):
            w = wall[b, j] if j < needed else -1
            hit[j] = w if w >= 0 else none
            top[j] = walls[hit[j], 0]
            lo[j] = (h - top[j]) / r[b, j] if w >= 0 else np.inf
            hi[j] = h / r[b, j] if w >= 0 else np.inf
        # Lids: a hit on a lidded box is an exit when an odd number of hits on the same box (plus
        # one if the camera is inside it) come before it; its face is hidden, and the lid is seen
        # between the exit's and the entry's "top" slopes.
        for j in range(layers):
            lid[j] = False
            if hit[j] == none or walls[hit[j], 1] == 0.0:
                continue
            before, entry_lo = 0, np.nan
            for i in range(j):
                if hit[i] == hit[j]:
                    before += 1
                    entry_lo = lo[i]
            if (before + int(walls[hit[j], 2])) % 2 == 1 and np.isfinite(entry_lo):
                lid[j] = True
                hi[j] = entry_lo
        for j in range(layers):  # an empty interval is no interval
            if not lo[j] <= hi[j]:
                lo[j] = hi[j] = np.inf
        row = breakpoints[b]
        row[:layers] = lo
        row[layers : 2 * layers] = hi
        row[2 * layers] = 0.0
        for k in range(1, 2 * layers + 1):  # insertion sort: a handful of values
            value, i = row[k], k
            while i > 0 and row[i - 1] > value:
                row[i] = row[i - 1]
                i -= 1
            row[i] = value
        for k in range(n_runs):  # run k, from breakpoint k - 1 to k: the first hit holding its midpoint
            a = row[k - 1] if k > 0 else -np.inf
            e = row[k] if k < n_runs - 1 else np.inf
            if np.isinf(a):
                mid = e - 1.0
            elif np.isinf(e):
                mid = a + 1.0
            else:
                mid = (a + e) / 2
            if not np.isfinite(mid):
                mid = 0.0
            j = -1
            for layer in range(layers):
                if lo[layer] <= mid <= hi[layer]:
                    j = layer
                    break
            out = b * n_runs + k
            if j >= 0 and not lid[j]:  # a wall: its level from the pixel footprint on it
                w = hit[j]
                footprint = bin_angle[b] * r[b, j] / max(cos_inc[b, j], 0.25) * texels
                level = min(max(int(np.floor(np.log2(max(footprint, 1.0)))), 0), levels - 1)
                chunk = min(max(int(s[b, j] / chunk_m), 0), int(walls[w, 4]) - 1)
                tile = int(walls[w, 3]) + chunk * levels + level
                scale = texels * 2.0**-level
                runs[0, out] = wall_uv0[tile, 0] + s[b, j] * scale
                runs[1, out] = wall_uv0[tile, 1] + (top[j] - h) * scale
                runs[2, out] = r[b, j] * scale
                runs[3, out] = 0.0
                runs[4, out] = 0.0
            else:  # the floor or ceiling, or a lid
                runs[0, out] = runs[1, out] = runs[2, out] = 0.0
                runs[3, out] = 1.0
                runs[4, out] = h - top[j] if j >= 0 else (h if mid > 0 else h - ceiling)


@compiled
def run_lengths(
    breakpoints: np.ndarray, finite_keys: np.ndarray, pixel_keys: np.ndarray, bin_start: np.ndarray
) -> np.ndarray:
    """(B * (2L + 2),) int64 pixels in each run of :func:`intervals`.

    A run ends at its bin's end, or at a finite breakpoint: the first sorted pixel whose key
    is at least the breakpoint's (``finite_keys``, the bin index plus the slope key, in
    breakpoint order), as ``np.searchsorted(pixel_keys, key)`` finds it; here by galloping
    forward from the previous breakpoint's pixel, since the keys come in order.
    """
    n_bins, width = breakpoints.shape
    n = pixel_keys.size
    lengths = np.empty(n_bins * (width + 1), dtype=np.int64)
    pos, q, last = 0, 0, -np.inf
    for b in range(n_bins):
        start = bin_start[b]
        for k in range(width):
            end = bin_start[b + 1]
            if np.isfinite(breakpoints[b, k]):
                key = finite_keys[q]
                q += 1
                if key < last:  # (not for sorted breakpoints; a search from the start keeps it exact)
                    pos = 0
                if pos < n and pixel_keys[pos] < key:  # pixel_keys[low] < key <= pixel_keys[high]
                    low, step = pos, 1
                    while low + step < n and pixel_keys[low + step] < key:
                        low += step
                        step *= 2
                    high = min(low + step, n)
                    while high - low > 1:
                        middle = (low + high) // 2
                        if pixel_keys[middle] < key:
                            low = middle
                        else:
                            high = middle
                    pos = high
                last, end = key, pos
            if end < start:  # (never for sorted keys; a negative run would overrun the pixels)
                raise ValueError("a run ends before it starts")
            lengths[b * (width + 1) + k] = end - start
            start = end
        lengths[b * (width + 1) + width] = bin_start[b + 1] - start
    return lengths


@compiled
def ray_hits(
    first: np.ndarray,
    count: np.ndarray,
    n_full: int,
    bin_sin: np.ndarray,
    bin_cos: np.ndarray,
    cos_phi: float,
    sin_phi: float,
    d1: np.ndarray,
    edge: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Every (segment, bin) crossing in front of the camera, for ``Renderer._cast``.

    Args:
        first, count: (S,) int64 the first bin (mod ``n_full``) and the number of bins each
            wall segment spans.
        n_full: bins per full turn; bins from ``len(bin_sin)`` on are outside the camera.
        bin_sin, bin_cos: (B,) sine and cosine of each bin's centre azimuth (camera frame).
        cos_phi, sin_phi: the robot's heading.
        d1: (S, 2) each segment's first end point from the camera, (x, z) m.
        edge: (S, 2) each segment's second end point minus its first.

    Returns ``(seg, k, r, u, den, key)``, one entry per crossing with ``r > 1e-6``, in
    segment and bin order: the segment, the bin, the distance r (m), the position u along
    the segment (0..1 inside it), the ray-segment determinant, and the sort key
    ``k * 1e5 + min(r, 9e4)``.
    """
    n_bins = bin_sin.size
    total = 0
    for i in range(count.size):
        total += count[i]
    seg = np.empty(total, dtype=np.int64)
    k_out = np.empty(total, dtype=np.int64)
    r_out, u_out, den_out, key = np.empty(total), np.empty(total), np.empty(total), np.empty(total)
    n = 0
    for i in range(count.size):
        e0, e1, a0, a1 = edge[i, 0], edge[i, 1], d1[i, 0], d1[i, 1]
        for offset in range(count[i]):
            k = (first[i] + offset) % n_full
            if k >= n_bins:
                continue
            # the ray of bin k in the world: azimuth a_k - phi, direction (sin, cos) in (x, z)
            dx = bin_sin[k] * cos_phi - bin_cos[k] * sin_phi
            dz = bin_cos[k] * cos_phi + bin_sin[k] * sin_phi
            den = dx * e1 - dz * e0
            if den == 0.0:  # (numpy's division gives inf or nan: no hit)
                continue
            r = (a0 * e1 - a1 * e0) / den
            if not (np.isfinite(r) and r > 1e-6):
                continue
            seg[n], k_out[n], r_out[n], den_out[n] = i, k, r, den
            u_out[n] = (a0 * dz - a1 * dx) / den
            key[n] = k * 1e5 + min(r, 9e4)
            n += 1
    return seg[:n], k_out[:n], r_out[:n], u_out[:n], den_out[:n], key[:n]


@compiled
def nearest_hits(
    order: np.ndarray,
    seg: np.ndarray,
    k: np.ndarray,
    r: np.ndarray,
    u: np.ndarray,
    den: np.ndarray,
    seg_wall: np.ndarray,
    seg_s0: np.ndarray,
    edge_len: np.ndarray,
    r_tab: np.ndarray,
    wall_tab: np.ndarray,
    s_tab: np.ndarray,
    cos_tab: np.ndarray,
) -> None:
    """The nearest ``L`` crossings of each bin into the (B, L) tables of ``Renderer._cast``.

    Args:
        order: (M,) the crossings of :func:`ray_hits` sorted by its key (bin, then distance).
        seg, k, r, u, den: (M,) :func:`ray_hits`'s crossings.
        seg_wall, seg_s0, edge_len: (S,) each segment's wall, arc length at its first end
            point and length (m).
        r_tab, wall_tab, s_tab, cos_tab: (B, L), written where a bin has a crossing: the
            distance, the wall, the arc length along the wall and |cos| of the incidence.
    """
    layers = r_tab.shape[1]
    rank, last = 0, -1
    for i in range(order.size):
        j = order[i]
        b = k[j]
        rank = rank + 1 if b == last else 0
        last = b
        if rank >= layers:
            continue
        g = seg[j]
        r_tab[b, rank] = r[j]
        wall_tab[b, rank] = seg_wall[g]
        s_tab[b, rank] = seg_s0[g] + min(max(u[j], 0.0), 1.0) * edge_len[g]
        cos_tab[b, rank] = abs(den[j]) / edge_len[g]
