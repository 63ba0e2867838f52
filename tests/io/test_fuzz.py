"""Fuzzing the readers: bit flips, truncations and random bytes of real files.

The MCAP reader (:mod:`visnav_cli.io.mcap_read`), the readers of the other layouts
(:mod:`visnav_cli.io.image_logs`: ROS 1 and rosbag2 bags, their metadata.yaml, EuRoC data.csv
files, PNG and JPEG images of the folder layouts), the memory reader
(:func:`~visnav_cli.io.memory_file.read_memory`) and the configuration loaders
(:func:`~visnav_cli.io.config.load` for worlds and paths,
:func:`~visnav_cli.io.camera_files.read_camera`) must, for any input, either give a result
or raise the project's own :class:`~visnav_cli.errors.VisnavError` (which the CLI prints as
one line): never another exception. Hypothesis turns any other exception into a failure.

Seeds are small real files made in a temporary folder: a teach log from ``visnav simulate
teach`` (zstd chunks with CRCs), the same log re-muxed without chunks (so that damage reaches
the message decoders instead of stopping at a chunk's CRC), a Foxglove JSON log, points and
images memories (chunked and re-muxed), and world, path and camera files.

The examples are derandomized (the same every run); ``VISNAV_FUZZ_EXAMPLES=5000`` runs that
many random examples per test instead, for a longer hunt.
"""

from __future__ import annotations

import base64
import json
import os
import shutil
import struct
from collections.abc import Callable
from pathlib import Path

import cv2
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from mcap.reader import SeekingReader
from mcap.records import Attachment, Channel, Header, Message, Metadata, Schema
from mcap.stream_reader import StreamReader
from mcap.writer import Writer as McapWriter
from typer.testing import CliRunner

from tests.io.bag_logs import teach_messages, write_bag, write_euroc, write_folder
from visnav_cli.camera.unified import UnifiedCamera
from visnav_cli.cli.main import app
from visnav_cli.errors import MemoryBuildError, VisnavError
from visnav_cli.io.camera_files import read_camera, write_camera
from visnav_cli.io.config import REPO_ROOT, load
from visnav_cli.io.mcap_read import iter_images, iter_messages
from visnav_cli.io.mcap_records import MAGIC, ReadStats
from visnav_cli.io.mcap_summary import read_attachments, read_metadata, summarize
from visnav_cli.io.mcap_write import Ros2McapWriter, mono8_image
from visnav_cli.io.memory_file import KEY_FEATURES, open_teach_log, read_memory, teach_frames
from visnav_cli.io.ros_msgs import IMAGE, msgdef
from visnav_cli.sim.paths import PathSpec
from visnav_cli.sim.world import WorldSpec

_LONG_HUNT = int(os.environ.get("VISNAV_FUZZ_EXAMPLES", "0"))
FUZZ = settings(
    max_examples=_LONG_HUNT or 60,
    deadline=None,
    derandomize=not _LONG_HUNT,
    database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
NS = 1_000_000_000


# --- seeds ---------------------------------------------------------------------------------
def _visnav(*args: object) -> None:
    result = CliRunner().invoke(app, [str(a) for a in args])
    assert result.exit_code == 0, result.output


def _remux_unchunked(source: Path, target: Path, schemas_data: dict[str, bytes] | None = None) -> Path:
    """The records of ``source`` rewritten without chunks (no CRC guards the messages), with
    the definitions of the schemas named in ``schemas_data`` replaced."""
    with open(source, "rb") as src, open(target, "wb") as dst:
        writer = McapWriter(dst, use_chunking=False)
        schemas: dict[int, int] = {0: 0}
        channels: dict[int, int] = {}
        for record in StreamReader(src).records:
            if isinstance(record, Header):
                writer.start(record.profile, record.library)
            elif isinstance(record, Schema):
                data = (schemas_data or {}).get(record.name, record.data)
                schemas[record.id] = writer.register_schema(record.name, record.encoding, data)
            elif isinstance(record, Channel):
                channels[record.id] = writer.register_channel(
                    record.topic, record.message_encoding, schemas[record.schema_id], record.metadata
                )
            elif isinstance(record, Message):
                writer.add_message(
                    channels[record.channel_id], record.log_time, record.data, record.publish_time, record.sequence
                )
            elif isinstance(record, Attachment):
                writer.add_attachment(record.log_time, record.create_time, record.name, record.media_type, record.data)
            elif isinstance(record, Metadata):
                writer.add_metadata(record.name, record.metadata)
        writer.finish()
    return target


def _foxglove_log(target: Path, teach: Path) -> Path:
    """Three frames of ``teach`` as foxglove.CompressedImage in JSON, unchunked."""
    with open(target, "wb") as stream:
        writer = McapWriter(stream, use_chunking=False)
        writer.start(profile="", library="fuzz")
        schema = writer.register_schema("foxglove.CompressedImage", "jsonschema", b'{"type": "object"}')
        channel = writer.register_channel("/fox/image", "json", schema)
        for _, frame in zip(range(3), iter_images(teach)):
            sec, nsec = divmod(frame.stamp_ns, NS)
            png = cv2.imencode(".png", frame.gray[::4, ::4])[1].tobytes()
            payload = {
                "timestamp": {"sec": sec, "nsec": nsec},
                "frame_id": "cam",
                "format": "png",
                "data": base64.b64encode(png).decode(),
            }
            writer.add_message(channel, frame.stamp_ns, json.dumps(payload).encode(), frame.stamp_ns)
        writer.finish()
    return target


def _raw_log(target: Path, teach: Path) -> Path:
    """Three quarter-size frames of ``teach`` as mono8 sensor_msgs/msg/Image."""
    with Ros2McapWriter(target) as out:
        for _, frame in zip(range(3), iter_images(teach)):
            out.write(
                "/camera/image_raw", IMAGE, mono8_image(frame.stamp_ns, frame.gray[::4, ::4].copy()), frame.stamp_ns
            )
    return target


@pytest.fixture(scope="module")
def seeds(tmp_path_factory) -> dict[str, bytes]:
    root = tmp_path_factory.mktemp("seeds")
    camera = root / "camera.yaml"
    write_camera(UnifiedCamera(160, 120, 1.2, 90.0, 90.0, 79.5, 59.5), camera)
    write_camera(UnifiedCamera(160, 120, 1.2, 90.0, 91.0, 79.5, 59.5, 0.5, -0.1, 0.01), root / "opencv.yaml", "opencv")
    path = root / "short.yaml"
    path.write_text(
        "name: short\nstart: [0.0, -1.0, 0.0]\nsegments:\n"
        "  - {kind: straight, length_m: 0.6}\n  - {kind: arc, radius_m: 1.5, angle_deg: 25}\n"
    )
    (root / "straight.yaml").write_text("name: straight\nsegments:\n  - {kind: straight, length_m: 2.0}\n")
    rng = np.random.default_rng(0)
    landmarks = np.column_stack([rng.uniform(-4, 4, 60), -rng.uniform(0.1, 2.5, 60), rng.uniform(-1, 6, 60)])
    world = root / "points.yaml"
    world.write_text(
        "name: points\nseed: 0\nceiling_height_m: 3.0\nwalls:\n"
        "  - {points: [[-2, 0], [-2, 4], [2, 4]], height_m: 2.5, texture_seed: 1, style: bricks}\n"
        "landmarks:\n" + "".join(f"  - [{x:.2f}, {y:.2f}, {z:.2f}]\n" for x, y, z in landmarks)
    )
    teach = root / "teach.mcap"
    _visnav("simulate", "teach", "--world", "room", "--path", path, "--camera", camera, "--fps", "2", "-o", teach)
    images_memory = root / "images-memory.mcap"
    _visnav("build-memory", teach, "--min-shared", "10", "-o", images_memory)
    points_memory = root / "points-memory.mcap"
    _visnav(
        "simulate",
        "memory",
        "--world",
        world,
        "--path",
        root / "straight.yaml",
        "--camera",
        camera,
        "--spacing",
        "0.7",
        "-o",
        points_memory,
    )
    _visnav("profile", points_memory, "--d-min", "0.5", "--plot", root / "profile.png")
    files = {
        "teach": teach,
        "teach-unchunked": _remux_unchunked(teach, root / "teach-unchunked.mcap"),
        "foxglove": _foxglove_log(root / "fox.mcap", teach),
        "images-memory": images_memory,
        "points-memory": points_memory,
        "points-memory-unchunked": _remux_unchunked(points_memory, root / "points-unchunked.mcap"),
        "images-memory-unchunked": _remux_unchunked(images_memory, root / "images-unchunked.mcap"),
        "raw-unchunked": _remux_unchunked(_raw_log(root / "raw.mcap", teach), root / "raw-unchunked.mcap"),
        "world": world,
        "room": REPO_ROOT / "configs" / "worlds" / "room.yaml",
        "path": path,
        "kalibr": camera,
        "opencv": root / "opencv.yaml",
    }
    return {name: p.read_bytes() for name, p in files.items()}


# --- mutations -----------------------------------------------------------------------------
@st.composite
def mutated(draw, data: bytes) -> bytes:
    """``data`` with a few bits flipped (anywhere, or near either end where headers, the
    summary and the footer are), cut at a random length, or both."""
    n = len(data)
    offset = st.one_of(st.integers(0, n - 1), st.integers(0, min(n, 4096) - 1), st.integers(max(0, n - 4096), n - 1))
    out = bytearray(data)
    kind = draw(st.sampled_from(["flip", "truncate", "flip and truncate"]))
    if "flip" in kind:
        for position, bit in draw(st.lists(st.tuples(offset, st.integers(0, 7)), min_size=1, max_size=12)):
            out[position] ^= 1 << bit
    if "truncate" in kind:
        out = out[: draw(st.integers(0, n - 1))]
    return bytes(out)


def random_mcap() -> st.SearchStrategy[bytes]:
    """Random bytes, half of them behind the MCAP magic (so the parser gets past it)."""
    return st.one_of(st.binary(max_size=2048), st.binary(max_size=2048).map(lambda b: MAGIC + b))


YAML_CHARS = ":-[]{},'\"#&*!|>%@`?\n\t 0123456789.eE+abcnul\x00\x85\u2028"


@st.composite
def mutated_text(draw, text: str) -> bytes:
    """``text`` with YAML-significant characters inserted, replaced or deleted, or its UTF-8
    bytes with bits flipped, or cut."""
    kind = draw(st.sampled_from(["edit", "flip", "truncate"]))
    if kind == "edit":
        chars = list(text)
        for _ in range(draw(st.integers(1, 6))):
            i = draw(st.integers(0, len(chars)))
            op = draw(st.sampled_from(["insert", "replace", "delete"]))
            c = draw(st.sampled_from(YAML_CHARS))
            if op == "insert":
                chars.insert(i, c)
            elif chars and i < len(chars):
                chars[i : i + 1] = [c] if op == "replace" else []
        return "".join(chars).encode("utf-8")
    return (
        draw(mutated(text.encode("utf-8")))
        if kind == "flip"
        else text.encode("utf-8")[: draw(st.integers(0, len(text)))]
    )


def _outcome(read: Callable[[Path], object], path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` and read it: a result or a VisnavError, nothing else."""
    path.write_bytes(data)
    try:
        read(path)
    except VisnavError as e:
        assert str(e) and "\n" not in str(e), repr(e)  # one line for the user


def _read_log(path: Path) -> None:
    """Everything a command reads of a log: summary, images, every message, attachments, metadata."""
    summary = summarize(path)
    stats = ReadStats()
    if any(t.msgtype.endswith("Image") for t in summary.topics):
        list(iter_images(path, None, stats))
    ros2 = [t.topic for t in summary.topics if t.encoding == "cdr"]
    if ros2:
        list(iter_messages(path, ros2, stats))
    read_attachments(path, stats)
    read_metadata(path, stats)
    stats.warnings()


# --- the fuzz tests ----------------------------------------------------------------------------
def _text(data: bytes) -> st.SearchStrategy[bytes]:
    return mutated_text(data.decode("utf-8"))


#: seed -> (what reads it, how it is mutated)
TARGETS: dict[str, tuple[Callable[[Path], object], Callable[[bytes], st.SearchStrategy[bytes]]]] = {
    **dict.fromkeys(("teach", "teach-unchunked", "foxglove", "raw-unchunked"), (_read_log, mutated)),
    **dict.fromkeys(
        ("images-memory", "images-memory-unchunked", "points-memory", "points-memory-unchunked"), (read_memory, mutated)
    ),
    **{world: (lambda p: load(WorldSpec, p), _text) for world in ("world", "room")},
    "path": (lambda p: load(PathSpec, p), _text),
    **dict.fromkeys(("kalibr", "opencv"), (read_camera, _text)),
}


@pytest.fixture
def scratch(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("fuzz") / "input"


@pytest.mark.parametrize("seed", list(TARGETS))
def test_readers_survive_mutations(seeds, seed, scratch):
    read, mutate = TARGETS[seed]

    @FUZZ
    @given(data=mutate(seeds[seed]))
    def run(data: bytes) -> None:
        _outcome(read, scratch, data)

    run()


def test_log_reader_survives_random_bytes(scratch):
    @FUZZ
    @given(data=random_mcap())
    def run(data: bytes) -> None:
        _outcome(_read_log, scratch, data)

    run()


# --- regressions found by the fuzzing above ----------------------------------------------------
def _first_chunk_length_offset(data: bytes, path: Path) -> int:
    """Offset of the first chunk's ``records`` length field (MCAP spec: opcode, record length,
    start and end times, uncompressed size, CRC, compression string, then that field)."""
    path.write_bytes(data)
    with open(path, "rb") as stream:
        start = min(c.chunk_start_offset for c in SeekingReader(stream).get_summary().chunk_indexes)
    (compression_length,) = struct.unpack_from("<I", data, start + 1 + 8 + 8 + 8 + 8 + 4)
    return start + 1 + 8 + 8 + 8 + 8 + 4 + 4 + compression_length


@pytest.mark.parametrize(("seed", "read"), [("teach", _read_log), ("images-memory", read_memory)])
def test_a_chunk_claiming_a_terabyte_is_damage_not_a_memory_error(seeds, seed, read, scratch):
    """Found by fuzzing: a flipped bit in a chunk's length made mcap allocate 1 TB (MemoryError)."""
    data = bytearray(seeds[seed])
    at = _first_chunk_length_offset(bytes(data), scratch)
    data[at : at + 8] = struct.pack("<Q", 2**40)
    _outcome(read, scratch, bytes(data))


def test_a_control_character_in_yaml_is_a_one_line_error(scratch):
    """Found by fuzzing: PyYAML's reader error spans two lines."""
    scratch.write_text("cam\x10:\n  camera_model: omni\n")
    with pytest.raises(VisnavError, match="invalid YAML: unacceptable character #x0010") as info:
        read_camera(scratch)
    assert "\n" not in str(info.value)


#: Found by fuzzing: OpenCV's FileStorage parser dies on this ("double free or corruption"),
#: taking the process with it; and raises SystemError on ``:`` before ``%YAML``.
OPENCV_CRASHERS = (
    "%YAML 1.2\n---\ncamera_+m&odel:omni\nimage_width: 160\nimage_height: 120\nK: !!opencv-matrix\n   rows: 3\n"
    "   cols: 3\n   dt: d\n   data: [ 90., 0.5, 79.5, 0., 91., 59.5, 0., ., 1. ]\nxi: 1.2\nD: !!opencv-matrix\n"
    "   rows: 1\n   cols: 4\n   dt: dn\n   data: [ -0.1000000000000001, 0.01, 0., 0. ]\n",
    ":%YAML 1.2\n---\nK: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [ 1, 0, 0, 0, 1, 0, 0, 0, 1 ]\n",
)


@pytest.mark.parametrize("text", OPENCV_CRASHERS)
def test_opencv_files_that_crash_opencv_are_camera_errors(text, scratch):
    scratch.write_text(text)
    with pytest.raises(VisnavError, match="invalid YAML at line"):
        read_camera(scratch)


def test_a_schema_encoding_with_a_line_break_is_quoted(scratch):
    """Found by fuzzing: the reader's message quoted a damaged schema encoding verbatim."""
    with open(scratch, "wb") as stream:
        writer = McapWriter(stream, use_chunking=False)
        writer.start("ros2", "fuzz")
        schema = writer.register_schema("geometry_msgs/msg/Twist", "ros2msg\nstd_msgs", b"")
        writer.add_message(writer.register_channel("/cmd_vel", "cdr", schema), 0, b"", 0)
        writer.finish()
    with pytest.raises(VisnavError, match="is not ROS 2") as info:
        iter_messages(scratch, ["/cmd_vel"])
    assert "\n" not in str(info.value)


def test_a_memory_with_an_undecodable_key_image_is_damaged(seeds, scratch):
    """A key PNG damaged where no CRC guards it (an unchunked memory) is a damaged memory, not a
    feature error about a missing image."""
    data = bytearray(seeds["images-memory-unchunked"])
    png = data.index(b"\x89PNG\r\n\x1a\n")
    data[png : png + 16] = bytes(16)  # the signature and the header chunk's length and type
    scratch.write_bytes(bytes(data))
    with pytest.raises(MemoryBuildError, match="is a damaged memory \\(key 0's image cannot be decoded\\)"):
        read_memory(scratch)


def test_a_memory_whose_messages_lack_a_field_is_damaged(seeds, scratch):
    """Found by fuzzing: a damaged KeyFeatures definition in an unchunked memory gave messages
    without ``shared`` (AttributeError)."""
    source = scratch.with_name("memory.mcap")
    source.write_bytes(seeds["points-memory"])
    without_shared = msgdef(KEY_FEATURES).replace("int32 shared\n", "").encode()
    _remux_unchunked(source, scratch, {KEY_FEATURES: without_shared})
    with pytest.raises(VisnavError, match="is a damaged memory"):
        read_memory(scratch)


# --- the other layouts: bags, EuRoC / TUM-VI folders, plain folders of images ---------------------
#: layout -> (the file of the layout that is mutated, relative to its folder; what is read; --fps)
LAYOUTS = {
    "rosbag1": ("log.bag", "log.bag", None),
    "rosbag2-sqlite3": ("bag/bag.db3", "bag", None),
    "bare-db3": ("bag/bag.db3", "bag/bag.db3", None),
    "rosbag2-mcap": ("mcap-bag/mcap-bag.mcap", "mcap-bag", None),
    "rosbag2-metadata": ("bag/metadata.yaml", "bag", None),
    "euroc-csv": ("euroc/mav0/cam0/data.csv", "euroc", None),
    "euroc-png": ("euroc/mav0/cam0/data/1000000000.png", "euroc", None),
    "folder-jpeg": ("images/frame_0001.jpg", "images", 5.0),
}


@pytest.fixture(scope="module")
def layouts(seeds, tmp_path_factory) -> Path:
    """Each layout of three quarter-size frames of the teach log, with its /odom, truth and
    camera_info (bags), in one folder."""
    root = tmp_path_factory.mktemp("layouts")
    teach = root / "teach.mcap"
    teach.write_bytes(seeds["teach"])
    grays = [f.gray[::4, ::4].copy() for _, f in zip(range(3), iter_images(teach))]
    frames = [((i + 1) * NS, (i + 1) * NS, gray) for i, gray in enumerate(grays)]
    by_topic: dict[str, int] = {}
    messages = []  # a few of each copied topic
    for m in teach_messages(teach):
        by_topic[m[0]] = by_topic.get(m[0], 0) + 1
        if by_topic[m[0]] <= 3:
            messages.append(m)
    write_bag(root / "log.bag", frames, "rosbag1", "mono8", messages)
    write_bag(root / "bag", frames, "rosbag2-sqlite3", "png", messages)
    write_bag(root / "mcap-bag", frames, "rosbag2-mcap", "jpeg", messages)
    write_euroc(root / "euroc", frames)
    write_folder(root / "images", frames, ".jpg")
    return root


def _read_image_log(path: Path, fps: float | None) -> None:
    """What build-memory reads of a log: its camera attachment, pose tables and every frame."""
    log = open_teach_log(path, None, fps)
    stats = ReadStats()
    for _ in teach_frames(log, stats):
        pass
    stats.warnings()


@pytest.mark.parametrize("layout", list(LAYOUTS))
def test_image_log_readers_survive_mutations(layouts, layout, tmp_path):
    mutated_file, read, fps = LAYOUTS[layout]
    folder = tmp_path / "layouts"
    shutil.copytree(layouts, folder)
    target = folder / mutated_file
    original = target.read_bytes()
    mutate = _text if target.suffix in (".yaml", ".csv") else mutated
    _read_image_log(folder / read, fps)  # the seed itself reads

    @FUZZ
    @given(data=mutate(original))
    def run(data: bytes) -> None:
        _outcome(lambda _: _read_image_log(folder / read, fps), target, data)

    run()
