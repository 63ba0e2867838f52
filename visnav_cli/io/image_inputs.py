"""Images to calibrate from: image files and globs, video files (every N-th frame) and the images
of a log in any layout :mod:`.image_logs` reads (MCAP, rosbag2, ROS 1 bag, EuRoC / TUM-VI folder),
as ``(name, gray uint8 image or None when unreadable)``."""

from __future__ import annotations

import glob
from collections.abc import Callable, Iterator
from contextlib import suppress
from pathlib import Path

import cv2
import numpy as np

from visnav_cli.errors import ConfigError, McapError
from visnav_cli.io.image_logs import is_plain_folder, iter_log_images
from visnav_cli.io.mcap_records import ReadStats
from visnav_cli.io.video import decoded_frames, is_video, open_capture

Frames = Iterator[tuple[str, np.ndarray | None]]


def expand_inputs(inputs: list[str]) -> list[Path]:
    """Files and globs (expanded here too, for quoted patterns) -> existing files, in order."""
    paths: list[Path] = []
    for text in inputs:
        if any(ch in text for ch in "*?["):
            matches = sorted(glob.glob(text))
            if not matches:
                raise ConfigError(f"no file matches {text!r}")
            paths += [Path(m) for m in matches if not Path(m).is_dir()]
        elif not Path(text).exists():
            raise ConfigError(f"no such image or video: {text}")
        elif Path(text).is_dir():
            raise ConfigError(f"{text} is a directory; give image files or a glob such as '{text}/*.png'")
        else:
            paths.append(Path(text))
    return paths


def _video_frames(path: Path, every: int) -> Frames:
    index = -1
    with suppress(McapError):  # OpenCV cannot open it: unreadable
        for index, (_, gray) in enumerate(decoded_frames(path)):
            if index % every == 0:
                yield f"{path}#{index}", gray
    if index < 0:
        yield str(path), None


def iter_frames(paths: list[Path], mcap: Path | None, topic: str | None, every: int, stats: ReadStats) -> Frames:
    """``(name, gray uint8 or None if unreadable)`` of every image file, every ``every``-th
    frame of each video and of the log's images (``mcap``: any layout but a plain folder)."""
    for path in paths:
        if is_video(path):
            yield from _video_frames(path, every)
        else:
            yield str(path), cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
    if mcap is not None:
        for index, frame in enumerate(iter_log_images(mcap, topic, stats)[1]):
            if index % every == 0:
                yield f"{mcap}#{index}", frame.gray


def count_frames(paths: list[Path], mcap: Path | None, topic: str | None, every: int) -> int:
    """How many frames :func:`iter_frames` yields (a video's count is its container's estimate)."""
    count = 0
    for path in paths:
        if is_video(path):
            capture = open_capture(path)
            count += max(1, -(-int(capture.get(cv2.CAP_PROP_FRAME_COUNT)) // every))
            capture.release()
        else:
            count += 1
    if mcap is not None:
        if is_plain_folder(mcap):
            raise ConfigError(f"{mcap} is a folder of images: give them as IMAGES, e.g. '{mcap}/*.png'")
        count += -(-iter_log_images(mcap, topic, ReadStats())[0] // every)
    return count


def counted(frames: Frames, advance: Callable[[int], None]) -> Frames:
    """``frames``, calling ``advance(1)`` after each."""
    for frame in frames:
        yield frame
        advance(1)
