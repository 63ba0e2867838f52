"""Issue 14's speed figures against their targets: one line per figure, PASS or MISS from the
number as measured (not rounded), NOT RUN where the bench cannot measure it yet.

Every bench runs on one core: ``make bench`` sets ``OPENBLAS_NUM_THREADS=1`` and each bench
calls :func:`one_thread` for OpenCV.
"""

from __future__ import annotations

import cv2


def one_thread() -> None:
    """OpenCV on one thread, as the targets are stated."""
    cv2.setNumThreads(1)


def check(figure: str, value: float, unit: str, target: float, *, at_least: bool = False) -> bool:
    """Print ``figure``'s value against its target (at most, or ``at_least``); returns whether met."""
    met = value >= target if at_least else value <= target
    bound = ">=" if at_least else "<="
    print(f"  target | {figure}: {value:.4g} {unit} ({bound} {target:g} {unit}): {'PASS' if met else 'MISS'}")
    return met


def not_run(figure: str, why: str) -> None:
    """A target this bench does not measure yet, and why."""
    print(f"  target | {figure}: NOT RUN ({why})")
