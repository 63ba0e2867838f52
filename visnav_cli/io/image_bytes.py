"""The size an image declares before it is decoded: raw ``width x height``, the PNG IHDR chunk,
the JPEG SOF segment, and the headers of the other files a folder of images may hold (TIFF's
first IFD, BMP, PGM / PPM). An image declaring more than :data:`MAX_IMAGE_PIXELS` (a decompression
bomb, or a damaged size field) is refused with one line before any decoder allocates for it."""

from __future__ import annotations

import struct

import cv2
import numpy as np

from visnav_cli.errors import McapError

#: Largest image accepted: 50 megapixels, sides up to 2**16 (cameras of robots are far smaller).
MAX_IMAGE_PIXELS = 50_000_000
MAX_IMAGE_SIDE = 1 << 16
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
#: JPEG start-of-frame markers (baseline, progressive, lossless, arithmetic): not DHT C4, JPG C8, DAC CC.
_JPEG_SOF = {0xC0, 0xC1, 0xC2, 0xC3, 0xC5, 0xC6, 0xC7, 0xC9, 0xCA, 0xCB, 0xCD, 0xCE, 0xCF}


def check_declared_size(width: int, height: int, what: str) -> None:
    """McapError unless ``width x height`` is a plausible image size."""
    if width > MAX_IMAGE_SIDE or height > MAX_IMAGE_SIDE or width * height > MAX_IMAGE_PIXELS:
        raise McapError(
            f"{what} declares a {width}x{height} image, larger than {MAX_IMAGE_PIXELS // 1_000_000} megapixels: "
            "refused before decoding (a decompression bomb or a damaged header)"
        )


def _tiff_size(data: bytes) -> tuple[int, int] | None:
    """ImageWidth (256) and ImageLength (257) of a TIFF's first IFD (SHORT or LONG values); None
    for a cut file."""
    if len(data) < 8:
        return None
    order = "<" if data[:4] == b"II*\x00" else ">"
    (ifd,) = struct.unpack(order + "I", data[4:8])
    if len(data) < ifd + 2:
        return None
    (n,) = struct.unpack(order + "H", data[ifd : ifd + 2])
    size: dict[int, int] = {}
    for at in range(ifd + 2, min(ifd + 2 + 12 * n, len(data) - 11), 12):
        tag, kind = struct.unpack(order + "HH", data[at : at + 4])
        if tag in (256, 257) and kind in (3, 4):
            size[tag] = struct.unpack(
                order + ("H" if kind == 3 else "I"), data[at + 8 : at + (10 if kind == 3 else 12)]
            )[0]
    return (size[256], size[257]) if len(size) == 2 else None


def _other_size(data: bytes) -> tuple[int, int] | None:
    """``(width, height)`` a BMP or PGM / PPM header declares; None for another or a cut header."""
    if data[:2] == b"BM" and len(data) >= 26:
        width, height = struct.unpack("<ii", data[18:26])
        return abs(width), abs(height)  # a negative height is a top-down BMP
    if data[:1] == b"P" and data[1:2] in b"123456":  # Netpbm: magic, width, height, '#' comments
        words = [w for line in data[2:].split(b"\n") for w in line.split(b"#")[0].split()]
        if len(words) >= 2 and words[0].isdigit() and words[1].isdigit():
            return int(words[0]), int(words[1])
    return None


def declared_size(data: bytes | np.ndarray) -> tuple[int, int] | None:
    """``(width, height)`` a PNG, JPEG, TIFF, BMP or PGM / PPM declares in its header; None for
    another or a cut header."""
    head = bytes(data[:8])
    if head[:4] in (b"II*\x00", b"MM\x00*"):
        return _tiff_size(bytes(data))  # its first IFD may follow the pixels
    if head[:2] != b"\xff\xd8" and head != PNG_SIGNATURE:
        return _other_size(bytes(data[:4096]))
    if head == PNG_SIGNATURE:
        ihdr = bytes(data[8:24])
        if len(ihdr) == 16 and ihdr[4:8] == b"IHDR":
            width, height = struct.unpack(">II", ihdr[8:16])
            return int(width), int(height)
        return None
    if head[:2] != b"\xff\xd8":
        return None
    pos, end = 2, len(data)
    while pos + 4 <= end:  # marker segments: FF xx, then a 2-byte length counting itself
        if data[pos] != 0xFF:
            return None
        marker = int(data[pos + 1])
        if marker == 0xFF:  # fill byte
            pos += 1
            continue
        if marker in (0xD8, 0x01) or 0xD0 <= marker <= 0xD7:  # no length
            pos += 2
            continue
        if marker in (0xD9, 0xDA):  # end of image, start of scan: no frame header before it
            return None
        length = int(data[pos + 2]) << 8 | int(data[pos + 3])
        if marker in _JPEG_SOF:
            if pos + 9 > end:
                return None
            height = int(data[pos + 5]) << 8 | int(data[pos + 6])
            width = int(data[pos + 7]) << 8 | int(data[pos + 8])
            return width, height
        if length < 2:
            return None
        pos += 2 + length
    return None


def decode_gray(data: bytes | np.ndarray, what: str) -> np.ndarray | None:
    """uint8 gray (H, W) of PNG or JPEG bytes (None when they cannot be decoded), the declared
    size checked first (McapError)."""
    buffer = np.frombuffer(data, np.uint8)
    if not buffer.size:
        return None
    size = declared_size(buffer)
    if size is not None:
        check_declared_size(*size, what)
    return cv2.imdecode(buffer, cv2.IMREAD_GRAYSCALE)
