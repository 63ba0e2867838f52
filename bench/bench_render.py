"""Rendering speed: median milliseconds per frame along the paper-loop path.

For each camera preset, a :class:`~visnav_cli.sim.render.Renderer` of the paper-loop world
(built once, not timed) renders 50 poses 1.08 m apart around the loop; prints the median
and 90th percentile per frame without and with pixel noise (sigma 2, gain 0.9), and the
set-up time (the world's atlas is drawn for the first camera and kept for the others), and
again for a second renderer in the process (the camera's lifted pixels kept too). Targets: at
most 20 ms median at 640x480 (issue 4), 3 ms at the fisheye's 748x480 (issue 14). For the fisheye, the plain per-pixel numpy ray cast of :mod:`raycast` renders every
10th of the poses: its median time against ours in the same run (at least 20 times, issue 14)
and how far its images are from ours. Last, the first render of a fresh process (numba's
import and its compiled loops), with an empty numba cache and again from the disk cache.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time

import numpy as np
from raycast import PlainRayCast
from targets import check, one_thread

from visnav_cli.io.camera_files import read_camera
from visnav_cli.io.config import REPO_ROOT, load
from visnav_cli.sim.paths import PathSpec, build_path
from visnav_cli.sim.render import Renderer
from visnav_cli.sim.world import WorldSpec

FRAMES = 50
CAMERAS = ("pinhole-640x480", "paper-sim", "fisheye-748x480")


def timed(render, poses) -> np.ndarray:
    """Milliseconds per call of ``render(pose)``, after one warm-up call."""
    render(poses[0])
    times = []
    for pose in poses:
        start = time.perf_counter()
        render(pose)
        times.append(time.perf_counter() - start)
    return np.array(times) * 1e3


def main() -> None:
    world = load(WorldSpec, REPO_ROOT / "configs" / "worlds" / "paper-loop.yaml")
    path = build_path(load(PathSpec, REPO_ROOT / "configs" / "paths" / "paper-loop.yaml"))
    poses = path.poses_at(np.linspace(0.0, path.length_m, FRAMES, endpoint=False))
    rng = np.random.default_rng(0)
    for name in CAMERAS:
        camera = read_camera(name)
        start = time.perf_counter()
        renderer = Renderer(world, camera)
        setup_s = time.perf_counter() - start
        start = time.perf_counter()
        Renderer(world, camera)  # a second run of the process: the lifted pixels and the atlas are kept
        again_s = time.perf_counter() - start
        plain = timed(renderer.render, poses)
        noisy = timed(lambda p: renderer.render(p, gain=0.9, noise_std=2.0, rng=rng), poses)
        print(
            f"bench_render {name} {camera.width}x{camera.height}: median {np.median(plain):.1f} ms/frame "
            f"(p90 {np.percentile(plain, 90):.1f}), with noise {np.median(noisy):.1f} ms; "
            f"set-up {setup_s:.2f} s (again in this process {again_s:.2f} s); {FRAMES} frames of paper-loop "
            "(target <= 20 ms at 640x480)"
        )
        if name == "fisheye-748x480":
            check("render, fisheye 748x480 (median)", float(np.median(plain)), "ms", 3.0)
            compare_plain(world, camera, renderer, poses[::10], float(np.median(plain)))


def compare_plain(world: WorldSpec, camera, renderer: Renderer, poses: np.ndarray, ours_ms: float) -> None:
    """The plain per-pixel ray cast on ``poses``: its median time against ``ours_ms``, and the
    share of valid pixels within 10 grey levels of our image."""
    reference = PlainRayCast(world, camera)
    plain = timed(reference.render, poses)
    mask = camera.valid_mask()
    close = [
        float(np.mean(np.abs(renderer.render(p).astype(int) - reference.render(p).astype(int))[mask] <= 10))
        for p in poses
    ]
    print(
        f"bench_render plain per-pixel numpy ray cast, fisheye-748x480: median {np.median(plain):.0f} ms/frame over "
        f"{len(poses)} poses; its images within 10 grey levels of ours on {100 * min(close):.1f} % of the pixels "
        "or more"
    )
    check(
        "our render against a plain per-pixel numpy ray cast of the same world",
        float(np.median(plain)) / ours_ms,
        "x",
        20.0,
        at_least=True,
    )


#: A fresh process's first fisheye render, timed from just before it (numba is imported there).
_FIRST_RENDER = """
import time
import numpy as np
from visnav_cli.io.camera_files import read_camera
from visnav_cli.io.config import REPO_ROOT, load
from visnav_cli.sim.render import Renderer
from visnav_cli.sim.world import WorldSpec
renderer = Renderer(load(WorldSpec, REPO_ROOT / "configs" / "worlds" / "paper-loop.yaml"), read_camera("fisheye-748x480"))
start = time.perf_counter()
renderer.render((0.0, 0.0, 0.0))
print(time.perf_counter() - start)
"""


def first_render() -> None:
    """The first render of a process: numba compiles the renderer's loops into an empty cache,
    then loads them from it."""
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache}
        seconds = [
            float(
                subprocess.run(
                    [sys.executable, "-c", _FIRST_RENDER], env=env, capture_output=True, text=True, check=True
                ).stdout
            )
            for _ in range(2)
        ]
    print(
        f"bench_render first render of a process, fisheye-748x480: {seconds[0]:.2f} s compiling the renderer's loops "
        f"(an empty numba cache), {seconds[1]:.2f} s loading them from the disk cache (each with numba's import)"
    )


if __name__ == "__main__":
    one_thread()
    main()
    first_render()
