"""io/mcap_records.py: the record-level pass over damaged logs: corrupt frames skipped and
counted, a truncated file or a damaged chunk read up to the damage, a file that is no MCAP refused."""

from __future__ import annotations

import numpy as np
import pytest

from tests.io.mcap_logs import (
    NS,
    cdr_payloads,
    encode,
    images,
    raw_image,
    textured,
    write_images,
    write_long_log,
    write_plain,
)
from visnav_cli.errors import McapError
from visnav_cli.io.mcap_read import iter_images
from visnav_cli.io.mcap_summary import list_image_topics, read_attachments, read_metadata, summarize
from visnav_cli.io.mcap_write import Ros2McapWriter, compressed_image, mono8_image
from visnav_cli.io.ros_msgs import COMPRESSED_IMAGE, IMAGE, msgdef


def test_corrupt_frames_in_the_middle_are_skipped_and_counted(tmp_path):
    grays = [textured(i) for i in range(6)]
    frames_in = [(COMPRESSED_IMAGE, compressed_image(i + 1, encode(g, ".png"), "png")) for i, g in enumerate(grays)]
    frames_in[2] = (COMPRESSED_IMAGE, compressed_image(3, b"\x89PNG garbage", "png"))
    frames_in[3] = (COMPRESSED_IMAGE, compressed_image(4, b"", "png"))
    frames_in[4] = (IMAGE, raw_image(5, grays[4], "mono8"))  # on another topic below
    path = tmp_path / "corrupt.mcap"
    with Ros2McapWriter(path) as out:
        for i, (msgtype, msg) in enumerate(frames_in):
            out.write("/other" if msgtype == IMAGE else "/cam", msgtype, msg, (i + 1) * NS)
    frames, stats = images(path, "/cam")
    assert [f.stamp_ns for f in frames] == [1, 2, 6]
    np.testing.assert_array_equal(frames[2].gray, grays[5])
    assert (stats.decoded, stats.skipped) == (3, 2)
    assert stats.warnings() == ["skipped 2 undecodable message(s), used 3"]


def test_corrupt_cdr_and_short_raw_frames_are_skipped(tmp_path):
    good = [mono8_image(i + 1, textured(i, (8, 10))) for i in range(3)]
    short = mono8_image(9, textured(9, (8, 10))) | {"height": 50}  # data shorter than step * height
    payloads = cdr_payloads(tmp_path, IMAGE, [good[0], short, good[1], good[2]])
    payloads[2] = payloads[2][:20]  # truncated CDR
    path = write_plain(
        tmp_path / "cdr.mcap", "/cam", (IMAGE, "ros2msg", msgdef(IMAGE).encode()), "cdr", payloads, "ros2"
    )
    frames, stats = images(path)
    assert [f.stamp_ns for f in frames] == [1, 3]
    assert (stats.decoded, stats.skipped) == (2, 2)


def test_only_corrupt_frames_is_an_error(tmp_path):
    path = write_images(tmp_path / "bad.mcap", "/cam", [(COMPRESSED_IMAGE, compressed_image(1, b"nope", "jpeg"))] * 2)
    with pytest.raises(McapError, match=r"no readable image on /cam .*\(2 undecodable message\(s\)\)"):
        images(path)


def test_truncated_file_gives_what_precedes_the_cut(tmp_path):
    full = tmp_path / "full.mcap"
    grays = write_long_log(full)
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(full.read_bytes()[: int(0.6 * full.stat().st_size)])
    assert list_image_topics(cut) == {"/cam": IMAGE}  # no summary section: found by a linear pass
    frames, stats = images(cut)
    assert 0 < len(frames) < len(grays)
    assert [f.stamp_ns for f in frames] == [i * NS for i in range(len(frames))]
    for frame, gray in zip(frames, grays):
        np.testing.assert_array_equal(frame.gray, gray)
    assert stats.damage is not None and "truncated or damaged" in stats.damage and "\n" not in stats.damage
    assert stats.warnings() == [f"{stats.damage}; using what precedes it"] and stats.problems() == [stats.damage]

    summary = summarize(cut)
    assert summary.damage is not None
    counts = {t.topic: t.count for t in summary.topics}
    assert counts["/cam"] == len(frames) and 0 < counts["/odom"] <= len(frames) + 1
    assert summary.metadata == {"run": {"seed": "0"}} and summary.attachments == ()


def test_damaged_chunk_stops_reading_there(tmp_path):
    full = tmp_path / "full.mcap"
    grays = write_long_log(full)
    data = bytearray(full.read_bytes())
    data[len(data) // 2] ^= 0xFF  # inside the second chunk: its CRC no longer matches
    damaged = tmp_path / "damaged.mcap"
    damaged.write_bytes(bytes(data))
    frames, stats = images(damaged)
    assert 0 < len(frames) < len(grays) and stats.damage is not None
    np.testing.assert_array_equal(frames[-1].gray, grays[len(frames) - 1])


@pytest.mark.parametrize(
    ("content", "message"),
    [
        (None, "no such file"),
        ("directory", "is a directory"),
        (b"", "is empty"),
        (b"hello\n", "is not an MCAP file"),
        (b"\x89MCAP0\r\n\x01\xff", "not a readable MCAP file"),
    ],
)
def test_not_an_mcap(tmp_path, content, message):
    path = tmp_path / "log.mcap"
    if content == "directory":
        path.mkdir()
    elif content is not None:
        path.write_bytes(content)
    for read in (iter_images, list_image_topics, summarize, read_attachments, read_metadata):
        with pytest.raises(McapError, match=message) as error:
            read(path)
        assert "\n" not in str(error.value)
