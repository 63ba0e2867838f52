"""Tests of the renderer's compiled loops (visnav_cli/sim/render_kernel.py): each against the numpy
or OpenCV operations it replaces, and the whole renderer against the numpy renderer's bytes.

The kernels' arithmetic is the project's own (numba contracts nothing, the fused multiply-adds are
LLVM's exact fma), so their bytes are compared exactly on any CPU; the tests of the kernels'
results are marked ``numeric`` (CI runs them once more under another OpenBLAS kernel and with
OPENCV_CPU_DISABLE=AVX2,FMA3)."""

from __future__ import annotations

import hashlib
import os
import subprocess
import sys

import cv2
import numba
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from visnav_cli.io.camera_files import read_camera
from visnav_cli.io.config import REPO_ROOT, load
from visnav_cli.sim import render_kernel
from visnav_cli.sim.paths import PathSpec, build_path
from visnav_cli.sim.render import Renderer
from visnav_cli.sim.world import WorldSpec

#: SHA-256 of the renders of :func:`test_the_renderer_gives_the_numpy_renderers_bytes`, made by
#: the renderer before its loops were compiled (numpy and OpenCV only, commit db4fbbb, where
#: OpenCV fused its multiply-adds). The kernels fuse them on every CPU, and the OpenCV calls left
#: (remap, convertScaleAbs) gave these bytes too with OPENCV_CPU_DISABLE=AVX2,FMA3 and with
#: AVX,AVX2,FMA3,AVX512F,AVX512-SKX,AVX512-CLX (SSE4.2 code only): no skip.
NUMPY_RENDERER_DIGEST = "88ec8de63cecbbe402071f7967ddf710ede0fdb71a35269a5224e1362815ef5a"


def _opencv_fuses() -> bool:
    """Whether OpenCV's float32 ``scaleAdd`` and ``addWeighted`` are both fused multiply-adds
    here: ``(1 + 2**-12)**2 - (1 + 2**-11)`` is 2**-24 fused and 0 with the product rounded first.
    Each has code of its own per CPU level: with OPENCV_CPU_DISABLE=AVX2,FMA3 on an AVX-512 CPU,
    scaleAdd still runs fused AVX-512 code while addWeighted falls back to SSE and rounds."""
    a = np.full(64, 1 + 2**-12, np.float32)
    b = np.full(64, -(1 + 2**-11), np.float32)
    scale_add = cv2.scaleAdd(a, float(a[0]), b)[0]
    add_weighted = cv2.addWeighted(a, float(a[0]), b, 1.0, 0.0)[0]
    return bool(scale_add != 0.0 and add_weighted != 0.0)


#: OpenCV's arithmetic that the kernels reproduce is that of a CPU where OpenCV fuses
#: multiply-adds; elsewhere OpenCV's own bytes differ (the kernels' do not).
needs_opencv_fma = pytest.mark.skipif(
    not _opencv_fuses(),
    reason="OpenCV's float32 scaleAdd or addWeighted does not fuse multiply-adds here (no AVX2/FMA3 code dispatched)",
)


@pytest.mark.numeric
def test_the_renderer_gives_the_numpy_renderers_bytes():
    # Two worlds (the room has lidded boxes), a narrow and a wide camera, poses on and off the
    # path; plain, with noise and gain, and with gain alone.
    digest = hashlib.sha256()
    for world_name, path_name in (("paper-loop", "paper-loop"), ("room", "room-loop")):
        world = load(WorldSpec, REPO_ROOT / "configs" / "worlds" / f"{world_name}.yaml")
        path = build_path(load(PathSpec, REPO_ROOT / "configs" / "paths" / f"{path_name}.yaml"))
        poses = path.poses_at(np.linspace(0.0, path.length_m, 4, endpoint=False))
        poses = np.concatenate([poses, poses + np.random.default_rng(5).normal(0.0, 0.4, poses.shape)])
        for camera_name in ("paper-sim", "fisheye-748x480"):
            renderer = Renderer(world, read_camera(camera_name))
            for pose in poses:
                digest.update(renderer.render(pose).tobytes())
                digest.update(renderer.render(pose, gain=0.8, noise_std=2.0, rng=np.random.default_rng(1)).tobytes())
                digest.update(renderer.render(pose, gain=1.3).tobytes())
    assert digest.hexdigest() == NUMPY_RENDERER_DIGEST


floats = st.floats(-1e3, 1e3, width=32)


@pytest.mark.numeric
@needs_opencv_fma
@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), x=floats, z=floats, phi=st.floats(-7.0, 7.0))
def test_texture_coordinates_are_opencvs_arithmetic(seed, x, z, phi):
    # The numpy and OpenCV float32 sequence the kernel replaces, on random tables.
    rng = np.random.default_rng(seed)
    n, n_runs, n_planes = 300, 7, 10
    lengths = rng.multinomial(n, np.ones(n_runs) / n_runs).astype(np.int64)
    runs = rng.normal(0.0, 300.0, (5, n_runs))
    runs[3] = rng.integers(0, 2, n_runs)
    plane_table = rng.integers(0, n_planes, n).astype(np.uint8)
    plane_terms = rng.normal(0.0, 500.0, (n_planes, 7)).astype(np.float32)
    plane_terms[:, 4] = plane_terms[:, 3] + np.abs(plane_terms[:, 4])  # lo <= hi
    plane_terms[:, 6] = plane_terms[:, 5] + np.abs(plane_terms[:, 6])
    pixel_terms = rng.normal(0.0, 50.0, (n, 3)).astype(np.float32)
    c, s = np.cos(phi), np.sin(phi)
    map_u, map_v = np.empty(n + 5, np.float32), np.empty(n + 5, np.float32)
    pose_terms = np.array([x, z, c, s, -s], np.float32)
    render_kernel.texture_coordinates(lengths, runs, plane_table, plane_terms, pixel_terms, pose_terms, map_u, map_v)

    wall_u, wall_a, wall_b, weight, drop = (np.repeat(v.astype(np.float32), lengths) for v in runs)
    scale, cu, cv, u_lo, u_hi, v_lo, v_hi = (np.ascontiguousarray(t) for t in plane_terms[plane_table].T)
    qx, qz, slope = (np.ascontiguousarray(t) for t in pixel_terms.T)
    u = cv2.scaleAdd(scale, x, cu) + cv2.addWeighted(qx, c, qz, -s, 0.0) * drop
    u = np.minimum(np.maximum(u, u_lo), u_hi) * weight + wall_u
    v = cv2.scaleAdd(scale, z, cv) + cv2.addWeighted(qx, s, qz, c, 0.0) * drop
    v = np.minimum(np.maximum(v, v_lo), v_hi) * weight + wall_a + wall_b * slope
    np.testing.assert_array_equal(map_u[:n].view(np.int32), u.ravel().view(np.int32))
    np.testing.assert_array_equal(map_v[:n].view(np.int32), v.ravel().view(np.int32))


@pytest.mark.numeric
@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), gain=st.floats(0.0, 3.0), std=st.floats(0.0, 40.0))
def test_scatter_adds_numpys_noise(seed, gain, std):
    rng = np.random.default_rng(seed)
    values = rng.integers(0, 256, 500).astype(np.uint8)
    pixels = rng.permutation(800)[:500].astype(np.int64)
    noise = rng.standard_normal(500, dtype=np.float32)
    expected = np.zeros(800, np.uint8)
    for kind in (np.float32, np.float64):  # the scalars' type sets the precision, as in numpy
        noisy = np.zeros(800, np.uint8)
        render_kernel.scatter(values, noise, kind(gain), kind(std), pixels, noisy)
        expected[pixels] = np.clip(np.rint(values.astype(np.float32) * kind(gain) + noise * kind(std)), 0, 255).astype(
            np.uint8
        )
        np.testing.assert_array_equal(noisy, expected)
    plain = np.zeros(800, np.uint8)
    render_kernel.scatter(values, np.empty(0, np.float32), np.float32(gain), np.float32(std), pixels, plain)
    expected[pixels] = values
    np.testing.assert_array_equal(plain, expected)


@pytest.mark.numeric
def test_noise_keeps_numpys_precision_for_numpy_scalars():
    # numpy computes the noisy image in float64 when the gain or the noise std is a numpy float64
    # (float32 for Python numbers); a gain just above 1.5 puts odd grey levels' products on either
    # side of a half in float32 and float64.
    world = load(WorldSpec, REPO_ROOT / "configs" / "worlds" / "room.yaml")
    renderer = Renderer(world, read_camera("paper-sim"))
    pose = (0.5, -1.0, 0.3)
    pixels = renderer._pixels
    values = renderer.render(pose).ravel()[pixels].astype(np.float32)
    noise = np.random.default_rng(1).standard_normal(len(pixels), dtype=np.float32)
    for gain, std in ((1.5 + 2**-30, 1e-30), (np.float64(1.5 + 2**-30), 1e-30), (0.8, np.float64(2.0 + 2**-40))):
        expected = np.zeros(renderer.camera.height * renderer.camera.width, np.uint8)
        expected[pixels] = np.clip(np.rint(values * gain + noise * std), 0, 255).astype(np.uint8)
        image = renderer.render(pose, gain, std, np.random.default_rng(1))
        np.testing.assert_array_equal(image.ravel(), expected)


@pytest.mark.numeric
@settings(max_examples=50, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n_bins=st.integers(1, 12), width=st.integers(1, 9))
def test_run_lengths_are_searchsorted_differences(seed, n_bins, width):
    # Pixels sorted by bin and slope key; per bin sorted breakpoints, some infinite; ties included.
    rng = np.random.default_rng(seed)
    bins = np.sort(rng.integers(0, n_bins, 60))
    pixel_keys = bins + np.round(rng.uniform(0.0, 1.0, 60), 1)
    order = np.lexsort((pixel_keys, bins))
    pixel_keys, bins = pixel_keys[order], bins[order]
    bin_start = np.searchsorted(bins, np.arange(n_bins + 1))
    t = np.round(rng.normal(0.0, 2.0, (n_bins, width)), 1)
    t[rng.uniform(size=t.shape) < 0.3] = np.inf
    breakpoints = np.sort(t, axis=1)
    finite = np.isfinite(breakpoints)
    slope_key = 0.5 + np.arctan(breakpoints) / np.pi
    keys = (np.arange(n_bins)[:, None] + slope_key)[finite]
    lengths = render_kernel.run_lengths(breakpoints, keys, pixel_keys, bin_start)
    pos = np.broadcast_to(bin_start[1:, None], breakpoints.shape).copy()
    pos[finite] = np.searchsorted(pixel_keys, keys)
    bounds = np.concatenate([bin_start[:-1, None], pos, bin_start[1:, None]], axis=1)
    np.testing.assert_array_equal(lengths, np.diff(bounds, axis=1).ravel())


@pytest.mark.numeric
@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), phi=st.floats(-7.0, 7.0), layers=st.integers(1, 4))
def test_ray_hits_and_nearest_hits_are_the_numpy_cast(seed, phi, layers):
    # Random segments around the camera, some through it (den = 0 or r <= 0), bins past the view.
    rng = np.random.default_rng(seed)
    n_seg, n_full, n_bins = 12, 64, 50
    d1 = np.round(rng.normal(0.0, 3.0, (n_seg, 2)), 1)
    edge = np.round(rng.normal(0.0, 3.0, (n_seg, 2)), 1)
    first = rng.integers(0, n_full, n_seg)
    count = rng.integers(0, 40, n_seg)
    centre = (np.arange(n_bins) + 0.5) * 2 * np.pi / n_full
    bin_sin, bin_cos = np.sin(centre), np.cos(centre)
    seg_wall, seg_s0, edge_len = rng.integers(0, 4, n_seg), rng.uniform(0, 9, n_seg), np.linalg.norm(edge, axis=1) + 0.1
    c, s = np.cos(phi), np.sin(phi)
    tables = (
        np.full((n_bins, layers), np.inf),
        np.full((n_bins, layers), -1),
        np.zeros((n_bins, layers)),
        np.ones((n_bins, layers)),
    )
    seg, k, r, u, den, key = render_kernel.ray_hits(first, count, n_full, bin_sin, bin_cos, c, s, d1, edge)
    render_kernel.nearest_hits(np.argsort(key), seg, k, r, u, den, seg_wall, seg_s0, edge_len, *tables)

    seg = np.repeat(np.arange(n_seg), count)
    offset = np.arange(len(seg)) - np.repeat(np.cumsum(count) - count, count)
    k = np.mod(first[seg] + offset, n_full)
    keep = k < n_bins
    seg, k = seg[keep], k[keep]
    dx = bin_sin[k] * c - bin_cos[k] * s
    dz = bin_cos[k] * c + bin_sin[k] * s
    e, d = edge[seg], d1[seg]
    den = dx * e[:, 1] - dz * e[:, 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        r = (d[:, 0] * e[:, 1] - d[:, 1] * e[:, 0]) / den
        u = (d[:, 0] * dz - d[:, 1] * dx) / den
    hit = np.isfinite(r) & (r > 1e-6)
    seg, k, r, u, den = seg[hit], k[hit], r[hit], u[hit], den[hit]
    order = np.argsort(k * 1e5 + np.minimum(r, 9e4))
    seg, k, r, u, den = seg[order], k[order], r[order], u[order], den[order]
    rank = np.arange(len(k)) - np.searchsorted(k, k)
    near = rank < layers
    seg, k, r, u, den, rank = seg[near], k[near], r[near], u[near], den[near], rank[near]
    expected = (
        np.full((n_bins, layers), np.inf),
        np.full((n_bins, layers), -1),
        np.zeros((n_bins, layers)),
        np.ones((n_bins, layers)),
    )
    expected[0][k, rank] = r
    expected[1][k, rank] = seg_wall[seg]
    expected[2][k, rank] = seg_s0[seg] + np.clip(u, 0.0, 1.0) * edge_len[seg]
    expected[3][k, rank] = np.abs(den) / edge_len[seg]
    for got, want in zip(tables, expected):
        np.testing.assert_array_equal(got, want)


def test_run_lengths_refuses_a_run_that_ends_before_it_starts():
    # A breakpoint key below its bin's pixels (impossible for the renderer's keys) would give a
    # negative length, and the coordinates kernel would run past the pixels: it raises instead.
    pixel_keys = np.array([0.1, 0.5, 1.1, 1.5])
    breakpoints = np.array([[0.3], [0.3]])
    with pytest.raises(ValueError, match="ends before it starts"):
        render_kernel.run_lengths(breakpoints, np.array([0.6, 0.2]), pixel_keys, np.array([0, 2, 4]))


def test_only_rendering_imports_numba():
    # The commands that draw no image (points-mode replays, memories from logs, calibration)
    # never pay numba's import.
    code = (
        "import sys, visnav_cli.cli.main, visnav_cli.sim.render, visnav_cli.evaluation.replay; "
        "print('numba' in sys.modules)"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=120)
    assert done.stdout.strip() == "False"


@pytest.mark.skipif(
    not hasattr(numba.config, "CACHE_LOCATOR_CLASSES"), reason="this numba cannot be told to find no cache folder"
)
def test_without_a_writable_cache_folder_the_kernels_compile_in_the_process(tmp_path):
    # A read-only install and home leave numba no folder for its disk cache; NUMBA_CACHE_LOCATOR_CLASSES
    # with only the IPython locator (which finds none outside IPython) is that case, even for root.
    code = (
        "import numpy as np; from visnav_cli.io.camera_files import read_camera; "
        "from visnav_cli.io.config import load, resolve_preset; from visnav_cli.sim.world import WorldSpec; "
        "from visnav_cli.sim.render import Renderer; "
        "r = Renderer(load(WorldSpec, resolve_preset('room', 'worlds')), read_camera('paper-sim')); "
        f"np.save({str(tmp_path / 'image.npy')!r}, r.render((0.5, 0.0, 0.3)))"
    )
    env = {**os.environ, "NUMBA_CACHE_LOCATOR_CLASSES": "IPythonCacheLocator"}
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=300)
    assert done.returncode == 0, done.stderr
    assert done.stderr.count("numba has no writable folder to cache visnav's compiled code") == 1
    renderer = Renderer(load(WorldSpec, REPO_ROOT / "configs" / "worlds" / "room.yaml"), read_camera("paper-sim"))
    np.testing.assert_array_equal(np.load(tmp_path / "image.npy"), renderer.render((0.5, 0.0, 0.3)))
