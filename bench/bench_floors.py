"""The least time a figure of issue 14 can take with every output byte-identical: the time of the
library calls whose bytes its outputs are made of, on their real inputs, against its target.

An images-mode step's image is ``cv2.remap`` of the texture atlas plus the pixel noise of
``rng.standard_normal``; its features come from ``cv2.cornerHarris``, their matches from the ZNCC
products of ``cv2.gemm``, and the RANSAC's estimate from numpy's LAPACK calls (QR, SVD, solve,
det; the BLAS products are not counted). Other code for any of them gives other bits, and every
result downstream changes, unless it copies their arithmetic bit for bit (the copies of
``cv2.remap`` and of the noise draw written so far were slower than the calls).
Each call is recorded while the real code runs (paper-loop world, fisheye 748x480, 30 poses
around the path, each related to a view 0.8 m ahead as to its next key), then timed alone
(median per frame). A floor beyond its target means the target cannot be met while these calls
make the outputs' bytes; one within it bounds nothing.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

import cv2
import numpy as np
from targets import one_thread

from visnav_cli.camera.model import lifted_pixels
from visnav_cli.io.camera_files import read_camera
from visnav_cli.io.config import REPO_ROOT, load
from visnav_cli.io.mcap_write import encode_gray
from visnav_cli.sim.paths import PathSpec, build_path
from visnav_cli.sim.render import Renderer
from visnav_cli.sim.world import WorldSpec
from visnav_cli.vision.perception import Frontend

FRAMES = 30
AHEAD_M = 0.8
REPEATS = 5
#: (module, function) pairs recorded, by the name the floors use.
CALLS = {
    "remap": (cv2, "remap"),
    "cornerHarris": (cv2, "cornerHarris"),
    "gemm": (cv2, "gemm"),
    **{f"linalg.{name}": (np.linalg, name) for name in ("qr", "svd", "solve", "det")},
}


@contextmanager
def recording(calls: dict[str, list[tuple[Any, ...]]]) -> Iterator[None]:
    """Wraps every function of :data:`CALLS`: each call appends (args, kwargs), copied."""
    originals = {name: getattr(module, attr) for name, (module, attr) in CALLS.items()}

    def wrap(name: str, function: Callable[..., Any]) -> Callable[..., Any]:
        def recorded(*args: Any, **kwargs: Any) -> Any:
            copies = tuple(a.copy() if isinstance(a, np.ndarray) else a for a in args)
            calls.setdefault(name, []).append((function, copies, kwargs))
            return function(*args, **kwargs)

        return recorded

    for name, (module, attr) in CALLS.items():
        setattr(module, attr, wrap(name, originals[name]))
    try:
        yield
    finally:
        for name, (module, attr) in CALLS.items():
            setattr(module, attr, originals[name])


def timed_ms(calls: list[tuple[Any, ...]]) -> float:
    """Milliseconds the recorded calls take together (median of repeats)."""
    times = []
    for _ in range(REPEATS):
        start = time.perf_counter()
        for function, args, kwargs in calls:
            function(*args, **kwargs)
        times.append(time.perf_counter() - start)
    return 1e3 * float(np.median(times))


def floor(figure: str, parts: dict[str, float], unit: str, target: float, *, at_least: bool = False) -> None:
    """Print the floor's parts and total against the target."""
    total = sum(parts.values())
    value = 1e3 / total if at_least else total  # a rate from the time per frame
    above = value < target if at_least else value > target
    verdict = "beyond the target: unreachable while these calls make the bytes" if above else "within it: no bound"
    terms = " + ".join(f"{name} {ms:.2f}" for name, ms in parts.items())
    bound = ">=" if at_least else "<="
    shown = f"{value:.0f} {unit} from {terms} = {total:.2f} ms" if at_least else f"{terms} = {total:.2f} ms"
    print(f"  floor | {figure}: {shown} ({bound} {target:g} {unit}): {verdict}")


def main() -> None:
    world = load(WorldSpec, REPO_ROOT / "configs" / "worlds" / "paper-loop.yaml")
    path = build_path(load(PathSpec, REPO_ROOT / "configs" / "paths" / "paper-loop.yaml"))
    camera = read_camera("fisheye-748x480")
    renderer, frontend = Renderer(world, camera), Frontend(camera)
    n_pixels = int(np.count_nonzero(lifted_pixels(camera)[1]))  # the renderer draws noise for these
    s = np.linspace(0.0, path.length_m - AHEAD_M, FRAMES, endpoint=False)
    rng = np.random.default_rng(0)
    frames = []  # per frame: {name: ms}
    for pose, ahead in zip(path.poses_at(s), path.poses_at(s + AHEAD_M)):
        key = frontend.view_from_image(renderer.render(ahead, 1.0, 1.0, rng))
        render_calls: dict[str, list[tuple[Any, ...]]] = {}
        with recording(render_calls):
            gray = renderer.render(pose, 1.0, 1.0, rng)  # the replay's gain and noise
        perception_calls: dict[str, list[tuple[Any, ...]]] = {}
        with recording(perception_calls):
            frontend.relate(frontend.view_from_image(gray), key, rng)
        jpeg = np.frombuffer(encode_gray(gray, "jpeg"), np.uint8)
        frames.append(
            {
                "remap": timed_ms(render_calls["remap"]),
                "noise": timed_ms([(rng.standard_normal, (n_pixels,), {"dtype": np.float32})]),
                "cornerHarris": timed_ms(perception_calls["cornerHarris"]),
                "gemm": timed_ms(perception_calls["gemm"]),
                "LAPACK": timed_ms([c for name, cs in perception_calls.items() if "linalg" in name for c in cs]),
                "decode": timed_ms([(cv2.imdecode, (jpeg, cv2.IMREAD_GRAYSCALE), {})]),
            }
        )
    ms = {name: float(np.median([f[name] for f in frames])) for name in frames[0]}
    print(
        f"floors: fisheye {camera.width}x{camera.height}, {FRAMES} poses of the paper-loop, each related to a view "
        f"{AHEAD_M} m ahead; per frame (median ms): " + ", ".join(f"{k} {v:.2f}" for k, v in ms.items())
    )
    render = {"cv2.remap": ms["remap"], "standard_normal": ms["noise"]}
    perception = {"cv2.cornerHarris": ms["cornerHarris"], "cv2.gemm": ms["gemm"], "LAPACK": ms["LAPACK"]}
    floor("images-mode render", render, "ms", 3.0)
    floor("images-mode control step", {**render, **perception}, "ms", 8.0)
    floor("images-mode perception", perception, "ms", 4.5)
    floor("planar RANSAC", {"LAPACK": ms["LAPACK"]}, "ms", 0.7)
    floor(
        "consecutive-key epipoles, per pair (two images' features)",
        {"2 cv2.cornerHarris": 2 * ms["cornerHarris"], "cv2.gemm": ms["gemm"], "LAPACK": ms["LAPACK"]},
        "ms",
        4.0,
    )
    per_core = {name: value / 2 for name, value in {"cv2.imdecode": ms["decode"], **perception}.items()}
    floor("build-memory, each frame's work spread over 2 cores", per_core, "frames/s", 300.0, at_least=True)


if __name__ == "__main__":
    one_thread()
    main()
