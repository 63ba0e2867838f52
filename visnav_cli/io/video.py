"""Video files (MP4, MKV, MOV, AVI, ...) read through OpenCV's FFmpeg backend, their frames
stamped with the container's own times.

A frame's stamp is its presentation time, ``CAP_PROP_POS_MSEC`` once it is decoded (the stream's
timestamp less its start time, so the first frame is at 0 as a player shows it), in int nanoseconds: never
index / frame rate, so a variable-frame-rate file keeps its own times. :func:`open_video` first
reads the file's packets without decoding them (OpenCV's raw mode, ``CAP_PROP_FORMAT`` -1: a few
milliseconds for thousands of frames) for the frame count and times, so that an undecodable or
empty file, a segment holding no frame and damaged timestamps fail before any work;
:func:`video_frames` then decodes, skipping (without converting) the frames before the segment and
stopping after it.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from visnav_cli.errors import ConfigError, McapError, OutputError
from visnav_cli.io.atomic import atomic_path
from visnav_cli.io.mcap_read import ImageFrame
from visnav_cli.io.mcap_records import NS_PER_S, ReadStats

#: Files read as videos (the containers of MP4, Matroska, QuickTime, AVI and their kin).
VIDEO_SUFFIXES = frozenset({".mp4", ".avi", ".mov", ".mkv", ".webm", ".m4v", ".mpg", ".mpeg", ".wmv"})
NS_PER_MS = 1_000_000
#: The codec :func:`write_video` writes in each container: FFV1 (lossless) in Matroska, Motion JPEG in
#: AVI, MPEG-4 part 2 in MP4 and QuickTime (the FFmpeg bundled with OpenCV writes no H.264).
WRITE_FOURCC = {".mkv": "FFV1", ".avi": "MJPG", ".mp4": "mp4v", ".mov": "mp4v"}


def is_video(path: Path) -> bool:
    """Whether ``path`` names a video by its extension (any case)."""
    return Path(path).suffix.lower() in VIDEO_SUFFIXES


@dataclass(frozen=True)
class Segment:
    """The part of a video to read: the frames stamped ``start_ns <= stamp < end_ns`` (no end: to
    the last frame), in the file's own time."""

    start_ns: int = 0
    end_ns: int | None = None

    def holds(self, stamps_ns: np.ndarray) -> np.ndarray:
        """Which of ``stamps_ns`` are in the segment."""
        inside = stamps_ns >= self.start_ns
        return inside if self.end_ns is None else inside & (stamps_ns < self.end_ns)

    def describe(self) -> str:
        start = f"--start {self.start_ns / NS_PER_S:g} s"
        return f"from {start} on" if self.end_ns is None else f"between {start} and --end {self.end_ns / NS_PER_S:g} s"


WHOLE = Segment()


def segment_from_seconds(start_s: float | None, end_s: float | None) -> Segment:
    """The segment ``--start`` / ``--end`` give (seconds in the file's time; None: its first or
    last frame); ConfigError unless 0 <= start < end, both finite."""
    if start_s is not None and not (math.isfinite(start_s) and start_s >= 0):
        raise ConfigError(f"--start must be a time in the video, seconds >= 0, got {start_s!r}")
    if end_s is not None and not (math.isfinite(end_s) and end_s > (start_s or 0.0)):
        rule = f"after --start {start_s:g}" if start_s else "> 0"
        raise ConfigError(f"--end must be a time in the video, seconds {rule}, got {end_s!r}")
    return Segment(round((start_s or 0.0) * NS_PER_S), None if end_s is None else round(end_s * NS_PER_S))


def open_capture(path: Path) -> cv2.VideoCapture:
    """The file opened by OpenCV's FFmpeg backend (never its image-sequence reader, which takes
    a ``%d`` in a name for a pattern); McapError when FFmpeg cannot open it."""
    capture = cv2.VideoCapture(str(path), cv2.CAP_FFMPEG)
    if not capture.isOpened():
        capture.release()
        raise McapError(f"OpenCV cannot decode {path}: not a video its FFmpeg reads (damaged, or an unknown codec)")
    return capture


def _stamp_ns(capture: cv2.VideoCapture) -> int:
    """The presentation time of the frame (or packet) just read, ms -> int ns."""
    return round(capture.get(cv2.CAP_PROP_POS_MSEC) * NS_PER_MS)


def _gray(image: np.ndarray) -> np.ndarray:
    return image if image.ndim == 2 else cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)


@dataclass(frozen=True)
class Video:
    """A video opened by :func:`open_video`: ``stamps_ns`` (N,) the times of its frames in the
    segment, in presentation order."""

    path: Path
    segment: Segment
    stamps_ns: np.ndarray

    @property
    def n_frames(self) -> int:
        return len(self.stamps_ns)


def _packet_stamps_ns(path: Path) -> np.ndarray:
    """The presentation times of every packet of the file's video stream (raw mode: nothing is
    decoded), sorted (packets come in decoding order)."""
    capture = open_capture(path)
    try:
        capture.set(cv2.CAP_PROP_FORMAT, -1)  # raw packets (were raw mode missing, grab would decode)
        stamps = []
        while capture.grab():
            stamps.append(_stamp_ns(capture))
    finally:
        capture.release()
    return np.sort(np.array(stamps, dtype=np.int64))


def open_video(path: Path, segment: Segment = WHOLE) -> Video:
    """Check the video at ``path`` and time its frames in ``segment``: McapError when OpenCV
    cannot open it, it has no frame, two frames share a time (damaged timestamps), or no frame
    is in the segment."""
    path = Path(path)
    stamps_ns = _packet_stamps_ns(path)
    if len(stamps_ns) == 0:
        raise McapError(f"{path} is an empty video: it has no frames")
    repeated = np.flatnonzero(np.diff(stamps_ns) == 0)
    if len(repeated):
        raise McapError(
            f"{path} has {len(repeated)} frame(s) stamped at the time of another (first at "
            f"{stamps_ns[repeated[0]] / NS_PER_S:.6f} s): its timestamps are damaged"
        )
    inside = stamps_ns[segment.holds(stamps_ns)]
    if len(inside) == 0:
        raise McapError(
            f"{path} has no frame {segment.describe()}: its {len(stamps_ns)} frames run from "
            f"{stamps_ns[0] / NS_PER_S:.3f} s to {stamps_ns[-1] / NS_PER_S:.3f} s"
        )
    return Video(path, segment, inside)


def decoded_frames(path: Path) -> Iterator[tuple[int, np.ndarray]]:
    """``(stamp_ns, gray uint8)`` of every frame of the video, in order; McapError when OpenCV
    cannot open it."""
    capture = open_capture(path)
    try:
        while True:
            ok, image = capture.read()
            if not ok:
                return
            yield _stamp_ns(capture), _gray(image)
    finally:
        capture.release()


def video_frames(video: Video, topic: str, stats: ReadStats) -> Iterator[ImageFrame]:
    """The frames of ``video``'s segment, decoded, as images of ``topic`` (stamp and log time the
    frame's time). A frame that decodes to nothing is counted as skipped in ``stats``; OpenCV stops
    reading a file at a frame it cannot decode, noted as the damage in ``stats``."""
    capture = open_capture(video.path)
    first_ns, last_ns = int(video.stamps_ns[0]), int(video.stamps_ns[-1])
    stamp_ns = -1
    try:
        while capture.grab():
            stamp_ns = _stamp_ns(capture)
            if stamp_ns < first_ns:  # before the segment: not converted
                continue
            if stamp_ns > last_ns:
                return
            ok, image = capture.retrieve()
            if not ok:
                stats.skipped += 1
                continue
            stats.decoded += 1
            yield ImageFrame(stamp_ns, stamp_ns, topic, _gray(image))
    finally:
        capture.release()
    if stamp_ns < last_ns:
        after = "" if stamp_ns < first_ns else f" after the frame at {stamp_ns / NS_PER_S:.3f} s"
        stats.damage = f"{video.path} cannot be decoded further{after}"


def write_video(path: Path, images: Iterable[np.ndarray], fps: float) -> int:
    """Gray ``images`` (uint8 (H, W), one size) as a constant-rate video at ``fps``, atomically, in
    the codec :data:`WRITE_FOURCC` gives its extension; returns the frame count. OutputError when
    OpenCV cannot write it or there is no image."""
    fourcc = WRITE_FOURCC.get(Path(path).suffix.lower())
    if fourcc is None:
        raise OutputError(f"visnav writes videos as {', '.join(WRITE_FOURCC)}, not {Path(path).name}")
    count = 0
    with atomic_path(path) as tmp:
        writer: cv2.VideoWriter | None = None
        try:
            for image in images:
                if writer is None:
                    size = (image.shape[1], image.shape[0])
                    writer = cv2.VideoWriter(
                        str(tmp), cv2.CAP_FFMPEG, cv2.VideoWriter.fourcc(*fourcc), fps, size, False
                    )
                    if not writer.isOpened():
                        raise OutputError(f"OpenCV cannot write {path} ({fourcc} at {fps:g} fps)")
                writer.write(image)
                count += 1
        finally:
            if writer is not None:
                writer.release()
        if count == 0:
            raise OutputError(f"no image to write into {path}")
    return count
