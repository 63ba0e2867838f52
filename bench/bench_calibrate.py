"""Calibration speed: the 15 real fisheye images, reading and detection included.

Runs :func:`visnav_cli.camera.calibrate.calibrate` on the 15 real fisheye photographs kept
outside the repository (:data:`IMAGES`; pattern 8x6, 117 mm squares) a few times and prints the median wall time, with the time of
reading + detection alone. Target (issue 6): at most 10 s.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # as the visnav entry point does

import time
from pathlib import Path

import cv2
import numpy as np
from targets import one_thread

from visnav_cli.camera.calibrate import Board, calibrate, detect_board

REPEATS = 5
IMAGES = Path(__file__).resolve().parents[1] / ".." / "shared" / "data" / "calibration" / "fisheye-748x480"
BOARD = Board(8, 6, 0.117)


def main() -> None:
    files = sorted(IMAGES.glob("*.jpg"))
    if not files:
        print(f"bench_calibrate: skipped, no images in {IMAGES.resolve()}")
        return
    total, detection = [], []
    for _ in range(REPEATS):
        start = time.perf_counter()
        for f in files:
            detect_board(cv2.imread(str(f), cv2.IMREAD_GRAYSCALE), BOARD)
        detection.append(time.perf_counter() - start)
        start = time.perf_counter()
        result = calibrate(((f.name, cv2.imread(str(f), cv2.IMREAD_GRAYSCALE)) for f in files), BOARD)
        total.append(time.perf_counter() - start)
    c = result.camera
    print(
        f"bench_calibrate {len(files)} real fisheye images: median {np.median(total):.2f} s "
        f"(reading + detection {np.median(detection):.2f} s) over {REPEATS} runs (target <= 10 s); "
        f"RMS {result.rms_px:.3f} px, xi {c.xi:.4f}, fx {c.fx:.2f}, {len(result.used)} views used"
    )


if __name__ == "__main__":
    one_thread()
    main()
