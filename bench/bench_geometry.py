"""Speed and accuracy of the essential-matrix estimators on 400 matches (method.md section 3).

Each repeat draws a new pose (0.5-1.5 m behind the key image, lateral angle and heading up to
about 30 deg) and scene (points around the path seen by the paper camera, 0.5 px noise, 30%
outliers), then times one full estimate (100 hypotheses, refit, rotation, parallax) of each of
our estimators and of ``cv2.findEssentialMat`` (RANSAC, identity K) on the bearings with
positive z (z > 0.1, about 80% of them), pinhole-normalised. Prints medians of the time and of
the e_cx error against the closed form (4). Then the planar estimator where the parallax is
little above the noise: the consecutive keys of points memories of generated paths (paper-sim,
0.5 px, keys 1 m apart, 0.01-0.02 rad of parallax), the e_cx error against the closed form.
"""

from __future__ import annotations

import time

import cv2
import numpy as np
from targets import check, one_thread

from visnav_cli.io.camera_files import read_camera
from visnav_cli.sim.pathgen import random_path
from visnav_cli.sim.paths import build_path
from visnav_cli.sim.points import points_memory
from visnav_cli.sim.world import WorldSpec
from visnav_cli.sim.worldgen import with_landmarks_around_path
from visnav_cli.vision.epipolar import default_threshold, estimate_epipolar
from visnav_cli.vision.perception import true_epipoles

REPEATS = 200
MATCHES = 400
NOISE_PX = 0.5
OUTLIERS = 0.3
#: The generated paths (of the autonomy study's kind, 30 to 80 m) of the low-parallax figure.
LOW_PARALLAX_PATHS = range(0, 40, 3)


def matches(camera, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, float]:
    """Noisy matched bearings (xc, xt) with outliers, and the true e_cx."""
    d, psi, phi = rng.uniform(0.5, 1.5), rng.uniform(-0.5, 0.5), rng.uniform(-0.5, 0.5)
    x, z = d * np.sin(psi), -d * np.cos(psi)  # the key image ahead: (5) with signed d < 0
    cam2world = np.array([[np.cos(phi), 0.0, -np.sin(phi)], [0.0, 1.0, 0.0], [np.sin(phi), 0.0, np.cos(phi)]])
    p_target = rng.uniform(
        [-8.0, -1.5, -8.0], [8.0, 1.0, 8.0], (4 * MATCHES, 3)
    )  # Y down: -1 .. 1.5 m above the camera
    uv_t, ok_t = camera.project(p_target)
    uv_c, ok_c = camera.project((p_target - [x, 0.0, z]) @ cam2world)
    keep = np.flatnonzero(ok_t & ok_c & camera.contains(uv_t) & camera.contains(uv_c))[:MATCHES]
    xt, ok_t = camera.lift(uv_t[keep] + rng.normal(0, NOISE_PX, (len(keep), 2)))
    xc, ok_c = camera.lift(uv_c[keep] + rng.normal(0, NOISE_PX, (len(keep), 2)))
    xc, xt = xc[ok_c & ok_t], xt[ok_c & ok_t]
    moved = rng.choice(len(xt), int(OUTLIERS * len(xt)), replace=False)
    xt[moved] = xt[np.roll(moved, 1)]
    e_cx = (x * np.cos(phi) + z * np.sin(phi)) / (z * np.cos(phi) - x * np.sin(phi))
    return xc, xt, e_cx


def opencv_e_cx(xc: np.ndarray, xt: np.ndarray, threshold: float) -> float:
    """e_cx from cv2.findEssentialMat on the bearings in front (z > 0.1), NaN if it fails."""
    front = (xc[:, 2] > 0.1) & (xt[:, 2] > 0.1)
    E, _ = cv2.findEssentialMat(
        xt[front, :2] / xt[front, 2:], xc[front, :2] / xc[front, 2:], np.eye(3), cv2.RANSAC, 0.999, threshold
    )
    if E is None:
        return float("nan")
    e_c = np.linalg.svd(E[:3])[0][:, 2]  # points2^T E points1 = 0: the current epipole is U[:, 2]
    return e_c[0] / e_c[2]


def main() -> None:
    camera = read_camera("paper-sim")
    threshold = default_threshold(camera)
    rng, ransac = np.random.default_rng(0), np.random.default_rng(1)
    cv2.setRNGSeed(0)
    methods = {
        "planar": lambda xc, xt: estimate_epipolar(xc, xt, ransac, threshold_rad=threshold).e_cx,
        "eight-point": lambda xc, xt: (
            estimate_epipolar(xc, xt, ransac, threshold_rad=threshold, estimator="eight-point").e_cx
        ),
        "cv2.findEssentialMat": lambda xc, xt: opencv_e_cx(xc, xt, threshold),
    }
    seconds = {name: [] for name in methods}
    errors = {name: [] for name in methods}
    sizes = []
    for _ in range(REPEATS):
        xc, xt, e_cx = matches(camera, rng)
        sizes.append(len(xc))
        for name, method in methods.items():
            start = time.perf_counter()
            estimate = method(xc, xt)
            seconds[name].append(time.perf_counter() - start)
            delta = np.arctan(estimate) - np.arctan(e_cx)  # the epipole's direction, mod pi
            errors[name].append(abs((delta + np.pi / 2) % np.pi - np.pi / 2))
    print(
        f"geometry: {REPEATS} repeats, {int(np.median(sizes))} matches (median), {NOISE_PX} px noise, "
        f"{OUTLIERS:.0%} outliers, paper camera, threshold {threshold:.4f} rad"
    )
    for name in methods:
        err = np.degrees(errors[name])
        failed = np.count_nonzero(np.isnan(err))
        print(
            f"  {name:22s} median {1e3 * np.median(seconds[name]):6.3f} ms   e_cx error median "
            f"{np.nanmedian(err):5.2f} deg, p90 {np.nanpercentile(err, 90):5.2f} deg"
            + (f", {failed} failed" if failed else "")
        )
    check("planar RANSAC, 400 matches, 30 % outliers (median)", 1e3 * float(np.median(seconds["planar"])), "ms", 0.7)
    low_parallax(camera)


def low_parallax(camera) -> None:
    """The e_cx error of the planar estimator between consecutive keys of points memories of
    generated paths (the autonomy study's generated paths, their landmarks drawn around them)."""
    errors = []
    for index in LOW_PARALLAX_PATHS:
        path = build_path(random_path(np.random.default_rng([index, 2]), (30.0, 80.0), name=f"generated-{index}"))
        world = with_landmarks_around_path(WorldSpec("corridor", 0, 2.7), path)
        memory = points_memory(world, path, camera, 1.0, NOISE_PX, np.random.default_rng(0))
        frontend, poses = memory.make_frontend(), memory.poses("true")
        for i in range(1, len(memory)):
            relation = frontend.relate(memory.keys[i - 1].view, memory.keys[i].view, np.random.default_rng(i))
            e_cx = relation.epipolar.e_cx if relation.epipolar is not None else np.nan
            errors.append(abs(np.arctan(e_cx) - np.arctan(true_epipoles(poses[i - 1], poses[i])[0])))
    err = np.degrees(errors)
    print(
        f"low parallax: {len(err)} consecutive key pairs of {len(LOW_PARALLAX_PATHS)} generated paths' points memories "
        f"(paper-sim, {NOISE_PX} px, keys 1 m apart): planar e_cx error median {np.nanmedian(err):.2f} deg, "
        f"p99 {np.nanpercentile(err, 99):.2f} deg, max {np.nanmax(err):.1f} deg, {np.count_nonzero(err > 10)} beyond 10 deg"
        + (f", {np.count_nonzero(np.isnan(err))} failed" if np.isnan(err).any() else "")
    )


if __name__ == "__main__":
    one_thread()
    main()
