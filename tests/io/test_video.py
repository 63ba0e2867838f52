"""Video files read as image logs: stamps from the container's times (a variable-rate Matroska file
keeps its own), a segment cut with --start / --end, and one-line errors for what OpenCV cannot read."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from tests.io.mcap_logs import textured
from tests.io.video_files import write_empty_video, write_mkv, write_video
from visnav_cli.errors import ConfigError, McapError, OutputError
from visnav_cli.io.image_logs import iter_log_images, open_image_source
from visnav_cli.io.mcap_records import ReadStats
from visnav_cli.io.video import decoded_frames, open_video, segment_from_seconds
from visnav_cli.io.video import write_video as visnav_write_video

MS = 1_000_000
GRAYS = [textured(seed, (60, 80)) for seed in range(6)]
#: a variable rate: 10, 20, 4 and 30 Hz gaps, and a time to the microsecond
VFR_US = [0, 100_000, 150_000, 400_000, 433_333, 1_000_001]


def _read(path: Path, start_s: float | None = None, end_s: float | None = None) -> tuple[list, ReadStats, int]:
    source = open_image_source(path, start_s=start_s, end_s=end_s)
    assert source is not None and source.layout == "video" and source.topic == path.name
    stats = ReadStats()
    frames = list(source.frames(stats))
    return frames, stats, source.n_images


@pytest.mark.parametrize("suffix", [".mkv", ".avi", ".mp4", ".mov"])
def test_a_constant_rate_video_gives_its_frames_at_its_times(tmp_path, suffix):
    frames, stats, count = _read(write_video(tmp_path / f"v{suffix}", GRAYS, fps=4.0))
    assert [f.stamp_ns for f in frames] == [k * 250 * MS for k in range(6)]
    assert count == stats.decoded == 6 and not stats.problems()
    worst = max(int(np.abs(f.gray.astype(int) - g).max()) for f, g in zip(frames, GRAYS))
    assert worst == 0 if suffix == ".mkv" else worst < 80  # FFV1 is lossless; MJPG and MPEG-4 are not


@pytest.mark.parametrize("frame_format", [".png", ".jpg"])
def test_a_variable_rate_video_keeps_its_own_times(tmp_path, frame_format):
    """Not index / frame rate: each frame at the time its block carries, to the microsecond."""
    frames, stats, count = _read(write_mkv(tmp_path / "vfr.mkv", VFR_US, GRAYS, frame_format))
    assert [f.stamp_ns for f in frames] == [t * 1000 for t in VFR_US]
    assert count == stats.decoded == 6
    if frame_format == ".png":
        for frame, gray in zip(frames, GRAYS):
            np.testing.assert_array_equal(frame.gray, gray)


def test_start_and_end_cut_a_segment_of_the_files_time(tmp_path):
    """[start, end): 0.15 s is in, 0.4333 s is out; the count is the segment's."""
    path = write_mkv(tmp_path / "vfr.mkv", VFR_US, GRAYS, ".png")
    frames, stats, count = _read(path, 0.15, 0.433333)
    assert [f.stamp_ns for f in frames] == [150 * MS, 400 * MS]
    assert count == stats.decoded == 2 and not stats.problems()
    frames, _, count = _read(path, start_s=0.401)
    assert [f.stamp_ns for f in frames] == [433_333_000, 1_000_001_000] and count == 2
    frames, _, _ = _read(path, end_s=0.1)
    assert [f.stamp_ns for f in frames] == [0]


def test_times_count_from_the_streams_start(tmp_path):
    """A stream whose first block is 2.5 s in starts at 0, as a player shows it."""
    frames, _, _ = _read(write_mkv(tmp_path / "late.mkv", [2_500_000, 2_600_000], GRAYS[:2], ".png"))
    assert [f.stamp_ns for f in frames] == [0, 100 * MS]


@pytest.mark.parametrize(
    ("start_s", "end_s", "message"),
    [
        (-1.0, None, "--start must be a time in the video, seconds >= 0, got -1.0"),
        (float("nan"), None, "--start must be a time in the video, seconds >= 0, got nan"),
        (None, 0.0, "--end must be a time in the video, seconds > 0, got 0.0"),
        (2.0, 1.5, "--end must be a time in the video, seconds after --start 2, got 1.5"),
        (2.0, 2.0, "--end must be a time in the video, seconds after --start 2, got 2.0"),
        (None, float("inf"), "--end must be a time in the video, seconds > 0, got inf"),
    ],
)
def test_a_bad_range_is_refused(start_s, end_s, message):
    with pytest.raises(ConfigError, match=f"^{message.replace('+', '[+]')}$"):
        segment_from_seconds(start_s, end_s)


def test_a_segment_without_frames_says_where_the_frames_are(tmp_path):
    path = write_mkv(tmp_path / "vfr.mkv", VFR_US, GRAYS, ".png")
    with pytest.raises(
        McapError, match=r"has no frame from --start 5 s on: its 6 frames run from 0\.000 s to 1\.000 s$"
    ):
        open_image_source(path, start_s=5.0)
    with pytest.raises(McapError, match=r"no frame between --start 0\.2 s and --end 0\.3 s"):
        open_image_source(path, start_s=0.2, end_s=0.3)


def test_what_opencv_cannot_decode(tmp_path):
    junk = tmp_path / "junk.mp4"
    junk.write_bytes(b"\x00not a video" * 50)
    with pytest.raises(McapError, match=r"^OpenCV cannot decode .*junk\.mp4: not a video its FFmpeg reads"):
        open_image_source(junk)
    unknown = write_mkv(tmp_path / "codec.mkv", VFR_US, GRAYS, ".jpg", codec_id="V_NO_SUCH_CODEC")
    with pytest.raises(McapError, match=r"^OpenCV cannot decode .*codec\.mkv"):
        open_image_source(unknown)


def test_an_empty_video(tmp_path):
    path = write_empty_video(tmp_path / "empty.avi")
    assert path.stat().st_size > 0  # a header and no frame
    with pytest.raises(McapError, match=r"empty\.avi is an empty video: it has no frames$"):
        open_image_source(path)


def test_repeated_times_are_damaged_timestamps(tmp_path):
    path = write_mkv(tmp_path / "twice.mkv", [0, 100_000, 100_000, 200_000], GRAYS[:4], ".png")
    with pytest.raises(McapError, match=r"has 1 frame\(s\) stamped at the time of another \(first at 0\.100000 s\)"):
        open_video(path)


def test_reading_stops_at_a_frame_that_does_not_decode(tmp_path):
    """OpenCV stops at a broken frame: the frames before it are read, the rest is the damage noted."""
    path = write_mkv(tmp_path / "vfr.mkv", VFR_US, GRAYS, ".png")
    data = bytearray(path.read_bytes())
    third = [i for i in range(len(data)) if data[i : i + 4] == b"\x89PNG"][2]
    data[third + 16 : third + 200] = bytes(184)  # the PNG's size and first pixels zeroed
    path.write_bytes(bytes(data))
    frames, stats, _ = _read(path)
    assert [f.stamp_ns for f in frames] == [0, 100 * MS]
    assert stats.damage == f"{path} cannot be decoded further after the frame at 0.100 s"


def test_options_that_do_not_fit_a_video(tmp_path):
    path = write_video(tmp_path / "v.mkv", GRAYS, fps=4.0)
    with pytest.raises(ConfigError, match="is a video: it has no topics to choose from"):
        open_image_source(path, topic="/camera/image")
    with pytest.raises(ConfigError, match="--fps is for a plain folder of images; .* has its own stamps"):
        open_image_source(path, fps=4.0)
    folder = tmp_path / "images"
    folder.mkdir()
    cv2.imwrite(str(folder / "a.png"), GRAYS[0])
    with pytest.raises(ConfigError, match=r"--start and --end cut a video; .*images is not one \(\.avi, "):
        open_image_source(folder, fps=4.0, start_s=1.0)


def test_an_unknown_extension_names_what_a_log_may_be(tmp_path):
    path = tmp_path / "teach.flv"
    path.write_bytes(b"FLV\x01" + bytes(100))
    with pytest.raises(McapError, match=r"teach\.flv has an unknown extension \(\.flv\): give an MCAP log .*a video"):
        open_image_source(path)
    assert open_image_source(tmp_path / "missing.flv") is None  # missing: the MCAP reading says so


def test_an_upper_case_extension_and_the_log_reader(tmp_path):
    path = write_video(tmp_path / "V.MKV", GRAYS, fps=5.0)
    count, frames = iter_log_images(path, None, ReadStats())
    assert count == 6 and [f.stamp_ns for f in frames] == [k * 200 * MS for k in range(6)]


def test_decoded_frames_reads_every_frame_in_order(tmp_path):
    path = write_mkv(tmp_path / "vfr.mkv", VFR_US, GRAYS, ".png")
    got = list(decoded_frames(path))
    assert [t for t, _ in got] == [t * 1000 for t in VFR_US]
    np.testing.assert_array_equal(got[-1][1], GRAYS[-1])


def test_the_writer_refuses_what_it_cannot_write(tmp_path):
    with pytest.raises(OutputError, match=r"^visnav writes videos as \.mkv, \.avi, \.mp4, \.mov, not v\.webm$"):
        visnav_write_video(tmp_path / "v.webm", GRAYS, 4.0)
    with pytest.raises(OutputError, match=r"^no image to write into .*v\.mkv$"):
        visnav_write_video(tmp_path / "v.mkv", [], 4.0)
    with pytest.raises(OutputError, match=r"^OpenCV cannot write .*v\.mkv \(FFV1 at 0 fps\)$"):
        visnav_write_video(tmp_path / "v.mkv", GRAYS, 0.0)
    assert list(tmp_path.iterdir()) == []  # nothing left behind
