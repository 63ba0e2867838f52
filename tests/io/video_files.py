"""Videos for the tests, written for real: constant-rate files through cv2.VideoWriter (visnav's own
writer), and
variable-rate Matroska files (which no writer of the environment makes: OpenCV's writes a constant
rate, and there is no ffmpeg) through :func:`write_mkv`, a small muxer of JPEG or PNG frames at
the times given, decoded by OpenCV's FFmpeg as any other Matroska file."""

from __future__ import annotations

import struct
from collections.abc import Iterable, Sequence
from pathlib import Path

import cv2
import numpy as np

from visnav_cli.io.video import write_video as visnav_write_video

#: Matroska codec of a frame format (the frames are cv2.imencode's bytes)
_MKV_CODECS = {".jpg": "V_MJPEG", ".png": "V_MS/VFW/FOURCC"}


def write_video(path: Path, images: Iterable[np.ndarray], fps: float) -> Path:
    """Gray ``images`` as a constant-rate video through visnav's writer (``simulate teach -o``'s:
    FFV1 in Matroska, MJPG in AVI, MPEG-4 in MP4 and QuickTime); returns ``path``."""
    visnav_write_video(path, images, fps)
    return path


def write_empty_video(path: Path) -> Path:
    """A video of no frame: the header cv2.VideoWriter writes for a 160x120 MJPG AVI."""
    cv2.VideoWriter(str(path), cv2.CAP_FFMPEG, cv2.VideoWriter.fourcc(*"MJPG"), 5.0, (160, 120), False).release()
    return path


def _vint(n: int) -> bytes:
    """An EBML variable-size integer (a size), in the fewest bytes."""
    for length in range(1, 9):
        if n < (1 << (7 * length)) - 1:
            return (n | (1 << (7 * length))).to_bytes(length, "big")
    raise ValueError(n)


def _element(element_id: int, payload: bytes | int | str) -> bytes:
    if isinstance(payload, int):
        payload = payload.to_bytes(max(1, (payload.bit_length() + 7) // 8), "big")
    elif isinstance(payload, str):
        payload = payload.encode("ascii")
    return element_id.to_bytes((element_id.bit_length() + 7) // 8, "big") + _vint(len(payload)) + payload


def write_mkv(
    path: Path,
    stamps_us: Sequence[int],
    images: Sequence[np.ndarray],
    frame_format: str = ".jpg",
    codec_id: str | None = None,
) -> Path:
    """A Matroska file of one video track: each gray image encoded as ``frame_format`` (JPEG, or
    PNG behind a VFW header) in a cluster of its own at its time ``stamps_us`` (microseconds: the
    timestamp scale is 1 us), so any spacing of the times, variable rate included. ``codec_id``
    overrides the track's codec (an unknown one makes a file no decoder reads)."""
    height, width = images[0].shape
    video = _element(0xE0, _element(0xB0, width) + _element(0xBA, height))
    private = b""
    if frame_format == ".png":  # BITMAPINFOHEADER of the MPNG fourcc: FFmpeg's PNG decoder
        private = _element(0x63A2, struct.pack("<IiiHH4sIiiII", 40, width, height, 1, 24, b"MPNG", 0, 0, 0, 0, 0))
    track = _element(0xD7, 1) + _element(0x73C5, 1) + _element(0x83, 1)
    track += _element(0x86, codec_id or _MKV_CODECS[frame_format]) + private + video
    info = _element(0x2AD7B1, 1000) + _element(0x4D80, "visnav tests") + _element(0x5741, "visnav tests")
    body = _element(0x1549A966, info) + _element(0x1654AE6B, _element(0xAE, track))
    for stamp_us, image in zip(stamps_us, images, strict=True):
        ok, data = cv2.imencode(frame_format, image)
        assert ok
        block = _vint(1) + struct.pack(">hB", 0, 0x80) + data.tobytes()  # track 1, at the cluster's time, a key frame
        body += _element(0x1F43B675, _element(0xE7, int(stamp_us)) + _element(0xA3, block))
    header = _element(0x4286, 1) + _element(0x42F7, 1) + _element(0x42F2, 4) + _element(0x42F3, 8)
    header += _element(0x4282, "matroska") + _element(0x4287, 4) + _element(0x4285, 2)
    path.write_bytes(_element(0x1A45DFA3, header) + _element(0x18538067, body))
    return path
