"""Memory building on the paper-loop teach log (fisheye-748x480, 4 fps; target >= 300 frames/s),
and the consecutive-key epipoles against the plain OpenCV way (at most 4 ms per pair; at least
6 times faster than OpenCV's, with at most a third of its error: issue 14).

1. Throughput of ``visnav build-memory`` without the final write: opening the log (topics,
   attachments, odometry and truth tables), decoding every JPEG frame, Harris + ZNCC
   features, matching and planar RANSAC against the current key (median of repeats). Wall
   time, with the frames read and JPEG-decoded on a second thread and their features made on a
   third, a few frames ahead (as the command does; OpenCV and OpenBLAS on one thread each); the
   process's CPU time is printed too.
2. For every pair of consecutive keys of that memory (key i-1 current, key i target), the
   epipole e_cx two ways, each timed end to end from the two gray images:
   - ours: ``Frontend.view_from_image`` of both (Harris + ZNCC, lifted) + ``relate`` (planar
     RANSAC, 100 hypotheses);
   - OpenCV: ``cv2.ORB_create(500)`` inside the valid mask, ``cv2.BFMatcher(NORM_HAMMING,
     crossCheck=True)``, the matches lifted to bearings, those with z > 0.1 in both views
     pinhole-normalised, ``cv2.findEssentialMat`` (RANSAC, p 0.999, the same threshold).
   The error is the angle between the estimated and the true epipole directions, the truth
   from /ground_truth/pose and the closed forms (4).

Uses ``datasets/paper-loop-teach.mcap`` when present (``make demo`` writes it), else
simulates it into a temporary folder first (about 40 s).
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np
from targets import check, one_thread

from visnav_cli.evaluation.pipeline import DEFAULT_MIN_SHARED
from visnav_cli.io.camera_files import read_camera
from visnav_cli.io.mcap_records import ReadStats
from visnav_cli.io.memory_file import open_teach_log, teach_frames
from visnav_cli.memory.build import build_memory
from visnav_cli.vision.perception import Frontend, FrontendConfig, true_epipoles

REPEATS = 3
PAIR_REPEATS = 5
DATASET = Path(__file__).resolve().parents[1] / "datasets" / "paper-loop-teach.mcap"
CAMERA = "fisheye-748x480"


def teach_log(folder: Path) -> Path:
    if DATASET.exists():
        return DATASET
    out = folder / "paper-loop-teach.mcap"
    subprocess.run(
        [
            sys.executable,
            "-m",
            "visnav_cli.cli.main",
            "simulate",
            "teach",
            "--world",
            "paper-loop",
            "--path",
            "paper-loop",
            "--camera",
            CAMERA,
            "-o",
            str(out),
        ],
        check=True,
        capture_output=True,
    )
    return out


def opencv_e_cx(gray_cur, gray_key, camera, mask, threshold) -> float:
    """e_cx of the current view from ORB + brute force + findEssentialMat; NaN when it fails."""
    orb = cv2.ORB_create(nfeatures=500)
    kp_c, des_c = orb.detectAndCompute(gray_cur, mask)
    kp_k, des_k = orb.detectAndCompute(gray_key, mask)
    if des_c is None or des_k is None:
        return float("nan")
    matches = cv2.BFMatcher(cv2.NORM_HAMMING, crossCheck=True).match(des_c, des_k)
    xc, ok_c = camera.lift(np.array([kp_c[m.queryIdx].pt for m in matches]).reshape(-1, 2))
    xt, ok_t = camera.lift(np.array([kp_k[m.trainIdx].pt for m in matches]).reshape(-1, 2))
    front = ok_c & ok_t & (xc[:, 2] > 0.1) & (xt[:, 2] > 0.1)
    if np.count_nonzero(front) < 5:
        return float("nan")
    E, _ = cv2.findEssentialMat(
        xt[front, :2] / xt[front, 2:], xc[front, :2] / xc[front, 2:], np.eye(3), cv2.RANSAC, 0.999, threshold
    )
    if E is None:
        return float("nan")
    e_c = np.linalg.svd(E[:3])[0][:, 2]  # points2^T E points1 = 0: the current epipole is U[:, 2]
    return e_c[0] / e_c[2]


def ours_e_cx(gray_cur, gray_key, frontend, rng) -> float:
    relation = frontend.relate(frontend.view_from_image(gray_cur), frontend.view_from_image(gray_key), rng)
    return float("nan") if relation.epipolar is None else relation.epipolar.e_cx


def direction_error_deg(estimate: float, truth: float) -> float:
    delta = np.arctan(estimate) - np.arctan(truth)  # the epipole's direction, mod pi
    return float(np.degrees(abs((delta + np.pi / 2) % np.pi - np.pi / 2)))


def main() -> None:
    camera = read_camera(CAMERA)
    with tempfile.TemporaryDirectory() as folder:
        log_path = teach_log(Path(folder))
        seconds, cpu_seconds = [], []
        for _ in range(REPEATS):
            start, cpu_start = time.perf_counter(), time.process_time()
            log = open_teach_log(log_path)
            memory = build_memory(
                teach_frames(log, ReadStats()),
                camera,
                FrontendConfig(),
                DEFAULT_MIN_SHARED,
                np.random.default_rng(0),
                odom=log.odom,
                truth=log.truth,
            )
            seconds.append(time.perf_counter() - start)
            cpu_seconds.append(time.process_time() - cpu_start)
    frames = log.n_images
    gaps = memory.spacing_m("odom")[1:]
    print(
        f"build-memory  paper-loop, {CAMERA}, {frames} frames, N_min {DEFAULT_MIN_SHARED}: "
        f"median {np.median(seconds):.1f} s wall, {frames / np.median(seconds):.0f} frames/s "
        f"(decoding and features on worker threads; CPU time of all threads {np.median(cpu_seconds):.1f} s)"
    )
    check("build-memory on the paper-loop teach log", frames / np.median(seconds), "frames/s", 300.0, at_least=True)
    print(
        f"  {len(memory)} keys, spacing (odometry) mean {gaps.mean():.2f} m, median {np.median(gaps):.2f} m, "
        f"min {gaps.min():.2f} m, max {gaps.max():.2f} m, p10-p90 {np.percentile(gaps, 10):.2f}-"
        f"{np.percentile(gaps, 90):.2f} m"
    )

    frontend = Frontend(camera)
    mask = camera.valid_mask().astype(np.uint8) * 255
    truth = memory.poses("true")
    e_true, _ = true_epipoles(truth[:-1], truth[1:])
    cv2.setRNGSeed(0)
    rng = np.random.default_rng(0)
    methods = {
        "ours (harris-zncc, planar)": lambda cur, key: ours_e_cx(cur, key, frontend, rng),
        "opencv (orb, bf, findEssentialMat)": lambda cur, key: opencv_e_cx(
            cur, key, camera, mask, frontend.threshold_rad
        ),
    }
    print(
        f"consecutive-key epipoles: {len(memory) - 1} pairs, times from the two images (median of "
        f"{PAIR_REPEATS} repeats per pair), error of the epipole direction against the closed forms (4)"
    )
    per_pair: dict[str, tuple[float, float]] = {}  # median ms, median error (deg)
    for name, method in methods.items():
        times, errors = [], []
        for i in range(1, len(memory)):
            cur, key = memory.keys[i - 1].gray, memory.keys[i].gray
            pair_times = []
            for _ in range(PAIR_REPEATS):
                start = time.perf_counter()
                estimate = method(cur, key)
                pair_times.append(time.perf_counter() - start)
            times.append(np.median(pair_times))
            errors.append(direction_error_deg(estimate, e_true[i - 1]))
        errors = np.array(errors)
        failed = int(np.count_nonzero(np.isnan(errors)))
        print(
            f"  {name:36s} {1e3 * np.median(times):6.2f} ms/pair   error median {np.nanmedian(errors):5.2f} deg, "
            f"p90 {np.nanpercentile(errors, 90):5.2f} deg, max {np.nanmax(errors):5.2f} deg"
            + (f", {failed} failed" if failed else "")
        )
        per_pair[name] = 1e3 * float(np.median(times)), float(np.nanmedian(errors))
    (ours_ms, ours_err), (cv_ms, cv_err) = per_pair.values()
    check("consecutive-key epipoles, ours", ours_ms, "ms/pair", 4.0)
    check(
        "against cv2.findEssentialMat (ORB + BFMatcher) per image pair: speed", cv_ms / ours_ms, "x", 6.0, at_least=True
    )
    check("against cv2.findEssentialMat per image pair: error ratio, ours / OpenCV's", ours_err / cv_err, "x", 1 / 3)


if __name__ == "__main__":
    one_thread()
    main()
