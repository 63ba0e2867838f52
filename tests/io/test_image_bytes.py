"""The declared size of PNG and JPEG images, read from their headers, and the refusal of
decompression bombs before decoding."""

from __future__ import annotations

import struct
import zlib

import cv2
import numpy as np
import pytest

from tests.io.mcap_logs import encode, textured
from visnav_cli.errors import McapError
from visnav_cli.io.image_bytes import MAX_IMAGE_PIXELS, check_declared_size, declared_size, decode_gray


def _png_declaring(width: int, height: int) -> bytes:
    """A PNG whose IHDR declares ``width x height`` (valid CRC) and holds one row of zeros."""
    ihdr = struct.pack(">II5B", width, height, 8, 0, 0, 0, 0)
    chunk = b"IHDR" + ihdr
    idat = zlib.compress(b"\x00" * (width + 1))
    return (
        b"\x89PNG\r\n\x1a\n"
        + struct.pack(">I", 13)
        + chunk
        + struct.pack(">I", zlib.crc32(chunk))
        + struct.pack(">I", len(idat))
        + b"IDAT"
        + idat
        + struct.pack(">I", zlib.crc32(b"IDAT" + idat))
    )


def _jpeg_declaring(jpeg: bytes, width: int, height: int) -> bytes:
    """``jpeg`` with its SOF segment's height and width replaced."""
    for marker in (b"\xff\xc0", b"\xff\xc2"):
        at = jpeg.find(marker)
        if at > 0:
            return jpeg[: at + 5] + struct.pack(">HH", height, width) + jpeg[at + 9 :]
    raise AssertionError("no SOF segment")


@pytest.mark.parametrize("shape", [(48, 64), (1, 1), (120, 160), (480, 748)])
def test_the_declared_size_of_png_and_jpeg(shape):
    gray = textured(1, shape)
    assert declared_size(encode(gray, ".png")) == (shape[1], shape[0])
    assert declared_size(encode(gray, ".jpg")) == (shape[1], shape[0])
    progressive = cv2.imencode(".jpg", gray, [cv2.IMWRITE_JPEG_PROGRESSIVE, 1])[1].tobytes()
    assert declared_size(progressive) == (shape[1], shape[0])


def test_a_jpeg_with_an_exif_segment_before_its_frame():
    jpeg = encode(textured(2), ".jpg")
    app1 = b"\xff\xe1" + struct.pack(">H", 2 + 300) + b"Exif\x00\x00" + bytes(294)
    assert declared_size(jpeg[:2] + app1 + jpeg[2:]) == (64, 48)


@pytest.mark.parametrize(
    "data", [b"", b"\x89PNG", b"\x89PNG\r\n\x1a\n\x00\x00", b"\xff\xd8\xff", b"\xff\xd8\xff\xda\x00\x02", b"GIF89a"]
)
def test_no_size_from_other_or_cut_headers(data):
    assert declared_size(data) is None


def test_decode_gray_is_cv2_imdecode():
    gray = textured(3)
    for ext in (".png", ".jpg"):
        data = encode(gray, ext)
        np.testing.assert_array_equal(
            decode_gray(data, "x"), cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_GRAYSCALE)
        )
    assert decode_gray(b"", "x") is None
    assert decode_gray(b"not an image", "x") is None


def test_a_valid_png_of_70000_by_1_is_refused():
    data = encode(np.zeros((1, 70_000), np.uint8), ".png")
    assert cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_GRAYSCALE).shape == (1, 70_000)  # OpenCV would
    with pytest.raises(McapError, match=r"frame\.png declares a 70000x1 image.*refused before decoding"):
        decode_gray(data, "frame.png")


@pytest.mark.parametrize(
    "data",
    [_png_declaring(60_000, 60_000), _jpeg_declaring(encode(textured(4), ".jpg"), 65_535, 65_535)],
    ids=["png", "jpeg"],
)
def test_decompression_bombs_are_refused(data):
    with pytest.raises(McapError, match="refused before decoding"):
        decode_gray(data, "bomb")


def _tiff_declaring(width: int, height: int, order: str = "<") -> bytes:
    """A TIFF header whose first IFD declares ``width x height`` (ImageWidth LONG, ImageLength SHORT)."""
    magic = b"II*\x00" if order == "<" else b"MM\x00*"
    entries = struct.pack(order + "HHII", 256, 4, 1, width) + struct.pack(order + "HHIHH", 257, 3, 1, height, 0)
    return magic + struct.pack(order + "I", 8) + struct.pack(order + "H", 2) + entries + struct.pack(order + "I", 0)


@pytest.mark.parametrize("ext", [".tif", ".bmp", ".pgm", ".ppm"])
def test_the_declared_size_of_the_other_folder_formats(ext):
    gray = textured(5, (48, 64))
    data = cv2.imencode(ext, cv2.cvtColor(gray, cv2.COLOR_GRAY2BGR) if ext == ".ppm" else gray)[1].tobytes()
    assert declared_size(data) == (64, 48)
    np.testing.assert_array_equal(decode_gray(data, "x"), cv2.imdecode(np.frombuffer(data, np.uint8), 0))
    assert declared_size(b"P5\n# a comment\n640 # and another\n480\n255\n") == (640, 480)


@pytest.mark.parametrize(
    "data",
    [
        _tiff_declaring(20_000, 20_000),
        _tiff_declaring(20_000, 20_000, ">"),
        b"BM" + bytes(16) + struct.pack("<ii", 20_000, -20_000) + bytes(28),
        b"P5\n20000 20000\n255\n",
    ],
    ids=["tiff", "tiff-big-endian", "bmp", "pgm"],
)
def test_bombs_in_the_other_folder_formats_are_refused(data):
    """A folder of images may hold TIFF (deflate: a small file can declare gigapixels), BMP, PGM / PPM."""
    with pytest.raises(McapError, match="declares a 20000x20000 image.*refused before decoding"):
        decode_gray(data, "bomb")


def test_the_limit():
    check_declared_size(MAX_IMAGE_PIXELS // 5000, 5000, "x")
    with pytest.raises(McapError, match="larger than 50 megapixels"):
        check_declared_size(MAX_IMAGE_PIXELS // 5000 + 1, 5000, "x")
