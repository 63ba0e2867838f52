"""Feature detection and matching on a 640x480 fisheye frame pair (method.md section 4).

The frames look into a textured box room (half-size 3 m, seeded procedural texture on the
six walls) through a unified camera (xi 1.3) whose valid disk leaves the sensor's corners
black; the second frame is 0.25 m further forward, 0.05 m to the right, turned 3 deg, with
a different exposure and sensor noise. Ground truth: each feature of the key frame is
lifted, intersected with the room and projected into the current frame.

Timed (median over repeats, key features precomputed once, as for a key image):
``detect(current frame) + match(key, current)``, and each part alone, for harris-zncc and
for orb; beside them cv2.BFMatcher(NORM_HAMMING, crossCheck=True) on the same ORB
descriptors. A match is correct when it lies within 2 px of the ground truth.
"""

from __future__ import annotations

import time

import cv2
import numpy as np
from targets import one_thread

from visnav_cli.camera.unified import UnifiedCamera
from visnav_cli.vision.features import FeatureConfig, detect, match

REPEATS = 50
ROOM_HALF_M = 3.0
TEXELS = 1024  # per wall side
CORRECT_PX = 2.0
CAMERA = UnifiedCamera(640, 480, xi=1.3, fx=300.0, fy=300.0, cx=319.5, cy=239.5)


def yaw(phi_rad: float) -> np.ndarray:
    """Camera-to-world rotation for heading phi (method.md section 1)."""
    c, s = np.cos(phi_rad), np.sin(phi_rad)
    return np.array([[c, 0.0, -s], [0.0, 1.0, 0.0], [s, 0.0, c]])


def wall_atlas(rng: np.random.Generator) -> np.ndarray:
    """(TEXELS, 6 TEXELS) uint8: multi-scale blobs plus random rectangles, one wall per block."""
    shape = (TEXELS, 6 * TEXELS)
    atlas = np.zeros(shape, np.float32)
    for sigma in (2.0, 4.0, 8.0, 16.0):
        atlas += sigma * cv2.GaussianBlur(rng.standard_normal(shape).astype(np.float32), (0, 0), sigma)
    atlas = cv2.normalize(atlas, None, 40, 200, cv2.NORM_MINMAX)
    for (u0, v0), (w, h), grey in zip(
        rng.integers(0, shape[::-1], (1800, 2)), rng.integers(8, 80, (1800, 2)), rng.uniform(10, 245, 1800)
    ):
        cv2.rectangle(atlas, (int(u0), int(v0)), (int(u0 + w), int(v0 + h)), float(grey), -1)
    return atlas


def hit_room(origin_m: np.ndarray, dirs_world: np.ndarray) -> np.ndarray:
    """(3,), (N, 3) -> (N, 3) first intersection of rays from inside with the box walls."""
    with np.errstate(divide="ignore", invalid="ignore"):  # zero components; NaN rays stay NaN
        t = (np.sign(dirs_world) * ROOM_HALF_M - origin_m) / dirs_world
        t = np.where(np.isfinite(t) & (t > 0), t, np.inf).min(axis=1)
        return origin_m + t[:, None] * dirs_world


def render(atlas, cam2world, origin_m, gain, offset, rng) -> np.ndarray:
    """(480, 640) uint8 view from ``origin_m`` with heading rotation ``cam2world``."""
    bearings, valid = CAMERA.lift(CAMERA.pixel_grid())
    p_world = hit_room(origin_m, bearings @ cam2world.T)
    axis = np.abs(p_world / ROOM_HALF_M).argmax(axis=1)
    wall = 2 * axis + (p_world[np.arange(len(axis)), axis] > 0)
    # the two coordinates along the wall, scaled to texels
    other = np.array([[1, 2], [0, 2], [0, 1]])[axis]
    along = np.take_along_axis(p_world, other, axis=1)
    texel = (along / ROOM_HALF_M + 1.0) * 0.5 * (TEXELS - 1)
    map_u = (wall * TEXELS + texel[:, 0]).astype(np.float32).reshape(CAMERA.height, CAMERA.width)
    map_v = texel[:, 1].astype(np.float32).reshape(CAMERA.height, CAMERA.width)
    image = cv2.remap(atlas, map_u, map_v, cv2.INTER_LINEAR)
    image = gain * image + offset + rng.normal(0.0, 2.0, image.shape)
    image[~valid.reshape(image.shape)] = 0.0
    return np.clip(np.rint(image), 0, 255).astype(np.uint8)


def ground_truth(uv_key_px, key_origin, cur_origin, cur_cam2world) -> np.ndarray:
    """(N, 2) key-frame pixels -> (N, 2) where the same wall point appears in the current frame."""
    bearings, _ = CAMERA.lift(uv_key_px)
    p_world = hit_room(key_origin, bearings)
    uv_px, _ = CAMERA.project((p_world - cur_origin) @ cur_cam2world)
    return uv_px


def median_ms(run) -> float:
    run()
    times = []
    for _ in range(REPEATS):
        start = time.perf_counter()
        run()
        times.append(time.perf_counter() - start)
    return 1e3 * float(np.median(times))


def main() -> None:
    rng = np.random.default_rng(7)
    atlas = wall_atlas(rng)
    key_origin, cur_origin = np.zeros(3), np.array([0.05, 0.0, 0.25])
    cur_cam2world = yaw(np.deg2rad(3.0))
    key_frame = render(atlas, np.eye(3), key_origin, 1.0, 0.0, rng)
    cur_frame = render(atlas, cur_cam2world, cur_origin, 1.1, -8.0, rng)
    mask = CAMERA.valid_mask()
    print(f"bench_features: 640x480 fisheye frame pair, {REPEATS} repeats, cv2 threads {cv2.getNumThreads()}")
    for kind in ("harris-zncc", "orb"):
        config = FeatureConfig(kind=kind, max_features=500)
        key = detect(key_frame, mask, config)
        current = detect(cur_frame, mask, config)
        matches = match(key, current, config)
        truth_px = ground_truth(key.uv_px[matches.pairs[:, 0]], key_origin, cur_origin, cur_cam2world)
        error_px = np.linalg.norm(truth_px - current.uv_px[matches.pairs[:, 1]], axis=1)
        total = median_ms(lambda: match(key, detect(cur_frame, mask, config), config))
        detect_ms = median_ms(lambda: detect(cur_frame, mask, config))
        match_ms = median_ms(lambda: match(key, current, config))
        print(
            f"  {kind:12s} features {len(key)}/{len(current)}  matches {len(matches)}  "
            f"correct (<= {CORRECT_PX:g} px) {np.mean(error_px <= CORRECT_PX):.1%}  "
            f"detect+match {total:.2f} ms (detect {detect_ms:.2f}, match {match_ms:.2f})"
        )
    matcher = cv2.BFMatcher(cv2.NORM_HAMMING, crossCheck=True)
    bf_ms = median_ms(lambda: matcher.match(key.descriptors, current.descriptors))
    print(f"  {'orb':12s} cv2.BFMatcher(NORM_HAMMING, crossCheck=True) match alone {bf_ms:.2f} ms")


if __name__ == "__main__":
    one_thread()
    main()
