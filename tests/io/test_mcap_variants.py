"""Every layout the ``mcap`` writer offers, read by every reader path of visnav (issue 29, item 6).

The grid is that of the MCAP project's conformance generator, on ROS 2 messages: chunked or not,
chunk and message indexes, repeated channels and schemas, statistics, summary offsets, and
attachments and metadata absent, present, or present and indexed. Each file is read as
``visnav inspect`` reads it, as build-memory and evaluate read a teach or repeat log (the
images, the odometry), and by topic, with the counts of what was written. A file whose
statistics record disagrees with its records is a one-line error.
"""

from __future__ import annotations

import itertools
import re
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import pytest
from mcap.data_stream import RecordBuilder
from mcap.reader import make_reader
from mcap.records import Chunk, Footer, MessageIndex
from mcap.stream_reader import StreamReader
from mcap.writer import CompressionType, IndexType
from mcap.writer import Writer as McapWriter
from typer.testing import CliRunner

import visnav_cli.cli.inspect_cmd  # noqa: F401  (registers the command)
from tests.io.mcap_logs import NS, cdr_payloads, write_long_log
from visnav_cli.cli.app import app
from visnav_cli.errors import McapError
from visnav_cli.io import mcap_records, mcap_summary
from visnav_cli.io.mcap_read import iter_images, iter_messages
from visnav_cli.io.mcap_records import ReadStats
from visnav_cli.io.mcap_summary import list_topics, read_attachments, read_metadata, summarize
from visnav_cli.io.mcap_write import mono8_image, odometry
from visnav_cli.io.memory_file import open_teach_log, read_memory, teach_frames, write_memory
from visnav_cli.io.ros_msgs import IMAGE, ODOMETRY, msgdef

N_IMAGES, N_ODOM, N_NOTES = 6, 4, 2
IMAGE_NS = [(i + 1) * NS for i in range(N_IMAGES)]
ODOM_NS = [(i + 1) * NS + NS // 2 for i in range(N_ODOM)]
NOTES_NS = [(i + 1) * NS + NS // 4 for i in range(N_NOTES)]
ATTACHMENTS = {"notes.txt": (b"taught on a dry day\n", "text/plain", 3 * NS), "extra.bin": (bytes(range(40)), "", 0)}
METADATA = {"run": {"seed": "7"}, "versions": {"visnav": "test"}}
#: What every variant holds, as :func:`summarize` reports it: (topic, type, encoding, count, first, last).
TOPICS = [
    ("/cam", IMAGE, "cdr", N_IMAGES, IMAGE_NS[0], IMAGE_NS[-1]),
    ("/notes", "", "json", N_NOTES, NOTES_NS[0], NOTES_NS[-1]),  # a channel without a schema
    ("/odom", ODOMETRY, "cdr", N_ODOM, ODOM_NS[0], ODOM_NS[-1]),
]


@dataclass(frozen=True)
class Variant:
    """One layout; ``attachments`` and ``metadata``: "" absent, "a"/"md" present, "ax"/"mdx" indexed."""

    chunked: bool
    chunk_index: bool
    message_index: bool
    repeat_channels: bool
    repeat_schemas: bool
    statistics: bool
    summary_offsets: bool
    attachments: str
    metadata: str

    @property
    def name(self) -> str:
        """The conformance generator's name of the layout (``ch-chx-mx-rch-rsh-st-sum-ax-mdx``)."""
        flags = [
            ("ch", self.chunked),
            ("chx", self.chunk_index),
            ("mx", self.message_index),
            ("rch", self.repeat_channels),
            ("rsh", self.repeat_schemas),
            ("st", self.statistics),
            ("sum", self.summary_offsets),
            (self.attachments, bool(self.attachments)),
            (self.metadata, bool(self.metadata)),
        ]
        return "-".join(name for name, on in flags if on) or "plain"

    @property
    def indexed(self) -> bool:
        """Whether the summary holds all that the fast path of :func:`summarize` needs."""
        return (
            self.chunked
            and self.chunk_index
            and self.message_index
            and self.repeat_channels
            and self.repeat_schemas
            and self.statistics
            and self.attachments != "a"
            and self.metadata != "md"
        )

    def index_types(self) -> IndexType:
        index = IndexType.NONE
        for flag, on in (
            (IndexType.CHUNK, self.chunk_index),
            (IndexType.MESSAGE, self.message_index),
            (IndexType.ATTACHMENT, self.attachments == "ax"),
            (IndexType.METADATA, self.metadata == "mdx"),
        ):
            if on:
                index |= flag
        return index


def _variants() -> list[Variant]:
    """Every layout: an unchunked file has no chunk or message index to write (the writer's
    flags then only add empty summary groups), an absent attachment or metadata record no index."""
    grid = itertools.product(
        [True, False], [True, False], [True, False], [True, False], [True, False], [True, False],
        [True, False], ["", "a", "ax"], ["", "md", "mdx"],
    )  # fmt: skip
    return [Variant(*values) for values in grid if values[0] or not (values[1] or values[2])]


VARIANTS = _variants()
#: The writer's other options, taken in turn along the grid: a chunk per message or per file, each
#: compression (chunked files only use it).
CHUNK_SIZES = (64, 1 << 20)
COMPRESSIONS = (CompressionType.ZSTD, CompressionType.LZ4, CompressionType.NONE)


def gray(i: int) -> np.ndarray:
    return np.full((3, 4), 10 * i + 5, np.uint8)


@pytest.fixture(scope="module")
def payloads(tmp_path_factory) -> dict[str, list[bytes]]:
    folder = tmp_path_factory.mktemp("payloads")
    return {
        "/cam": cdr_payloads(folder, IMAGE, [mono8_image(t, gray(i)) for i, t in enumerate(IMAGE_NS)]),
        "/odom": cdr_payloads(
            folder, ODOMETRY, [odometry(t, float(i), 0.5, 0.0, 0.2, 0.0) for i, t in enumerate(ODOM_NS)]
        ),
        "/notes": [b'{"note": %d}' % i for i in range(N_NOTES)],
    }


def write_variant(path: Path, v: Variant, turn: int, payloads: dict[str, list[bytes]]) -> Path:
    """The messages interleaved by log time, an attachment and a metadata record in the middle
    and one of each at the end (when the variant has them)."""
    with open(path, "wb") as stream:
        writer = McapWriter(
            stream,
            chunk_size=CHUNK_SIZES[turn % 2],
            compression=COMPRESSIONS[turn % 3],
            index_types=v.index_types(),
            repeat_channels=v.repeat_channels,
            repeat_schemas=v.repeat_schemas,
            use_chunking=v.chunked,
            use_statistics=v.statistics,
            use_summary_offsets=v.summary_offsets,
            enable_data_crcs=turn % 2 == 1,
        )
        writer.start(profile="ros2", library="test")
        cam = writer.register_channel("/cam", "cdr", writer.register_schema(IMAGE, "ros2msg", msgdef(IMAGE).encode()))
        notes = writer.register_channel("/notes", "json", 0)
        odom = writer.register_channel(
            "/odom", "cdr", writer.register_schema(ODOMETRY, "ros2msg", msgdef(ODOMETRY).encode())
        )
        messages = sorted(
            [(t, cam, d) for t, d in zip(IMAGE_NS, payloads["/cam"])]
            + [(t, odom, d) for t, d in zip(ODOM_NS, payloads["/odom"])]
            + [(t, notes, d) for t, d in zip(NOTES_NS, payloads["/notes"])]
        )
        records = list(zip(ATTACHMENTS.items(), METADATA.items()))
        for i, (t, channel, data) in enumerate(messages):
            if i in (len(messages) // 2, len(messages) - 1):
                (name, (data_, media_type, log_time)), (meta_name, values) = records.pop(0)
                if v.attachments:
                    writer.add_attachment(0, log_time, name, media_type, data_)
                if v.metadata:
                    writer.add_metadata(meta_name, values)
            writer.add_message(channel, t, data, t)
        writer.finish()
    return path


@pytest.fixture(scope="module")
def written(tmp_path_factory, payloads) -> dict[str, tuple[Variant, Path]]:
    folder = tmp_path_factory.mktemp("variants")
    return {v.name: (v, write_variant(folder / f"{v.name}.mcap", v, turn, payloads)) for turn, v in enumerate(VARIANTS)}


def expected_attachments(v: Variant) -> dict[str, bytes]:
    return {name: data for name, (data, _, _) in ATTACHMENTS.items()} if v.attachments else {}


def expected_metadata(v: Variant) -> dict[str, dict[str, str]]:
    return METADATA if v.metadata else {}


def test_the_grid_is_every_layout():
    assert len(VARIANTS) == len({v.name for v in VARIANTS}) == 16 * 9 * (4 + 1)
    # the variants of issue 29: chunked, indexed, with statistics, no channel or schema repeated
    assert "ch-chx-mx-st" in {v.name for v in VARIANTS} and "ch-chx-mx-st-sum-ax-mdx" in {v.name for v in VARIANTS}
    assert len(MESSAGE_VARIANTS) == 3 * (32 + 8)  # chunked: chx, mx, rch, rsh, st; unchunked: rch, rsh, st


@pytest.mark.parametrize("name", [v.name for v in VARIANTS])
def test_what_every_layout_holds(written, name):
    v, path = written[name]
    s = summarize(path)  # what visnav inspect shows
    assert [(t.topic, t.msgtype, t.encoding, t.count, t.first_ns, t.last_ns) for t in s.topics] == TOPICS
    assert s.message_count == N_IMAGES + N_ODOM + N_NOTES and s.damage is None
    assert s.scanned is None if v.indexed else s.scanned.startswith("read linearly: ")
    sizes = {a.name: a.size for a in s.attachments}
    assert sizes == {name: len(data) for name, data in expected_attachments(v).items()}
    assert s.metadata == expected_metadata(v)
    assert list_topics(path) == {t[0]: t[1] for t in TOPICS}  # the topics build-memory, read_memory check
    assert read_attachments(path) == expected_attachments(v) and read_metadata(path) == expected_metadata(v)


#: The layouts the message passes are checked on: summary offsets are read by no visnav path
#: (the summary is read from its start), and attachments and metadata are taken together (each
#: of them is checked on its own above); 120 of the 720, as the passes cost 30 ms a file.
MESSAGE_VARIANTS = [
    v.name
    for v in VARIANTS
    if v.summary_offsets and (v.attachments, v.metadata) in (("", ""), ("a", "md"), ("ax", "mdx"))
]


@pytest.mark.parametrize("name", MESSAGE_VARIANTS)
def test_every_layout_read_as_a_log(written, name):
    v, path = written[name]
    stats, attachments = ReadStats(), {}
    odom = list(iter_messages(path, ["/odom"], stats, attachments))  # a memory's or run's reading
    assert [m.msg.pose.pose.position.x for m in odom] == [float(i) for i in range(N_ODOM)]
    assert attachments == expected_attachments(v) and stats.problems() == []

    stats = ReadStats()
    frames = list(iter_images(path, None, stats))
    assert [(f.stamp_ns, f.gray.tolist()) for f in frames] == [(t, gray(i).tolist()) for i, t in enumerate(IMAGE_NS)]
    assert stats.decoded == N_IMAGES and stats.problems() == []

    log = open_teach_log(path)  # build-memory's and evaluate's reading of a log
    assert (log.topic, log.n_images, log.attachments, log.metadata) == (
        "/cam",
        N_IMAGES,
        expected_attachments(v),
        expected_metadata(v),
    )
    assert log.odom is not None and log.odom[0].tolist() == ODOM_NS
    stats = ReadStats()
    assert [f.stamp_ns for f in teach_frames(log, stats)] == IMAGE_NS and stats.problems() == []


def no_linear_pass(monkeypatch) -> None:
    """Make every linear pass of a file fail: a reader that still answers took the summary."""

    def refused(*_args: object, **_kwargs: object):
        raise AssertionError("read linearly")

    monkeypatch.setattr(mcap_records, "iter_records", refused)
    monkeypatch.setattr(mcap_summary, "iter_records", refused)


@pytest.mark.parametrize("name", [v.name for v in VARIANTS if v.indexed])
def test_a_fully_indexed_layout_is_read_from_its_summary_alone(written, monkeypatch, name):
    """The fast path stays the path of an indexed file (the fallbacks must not cost it)."""
    v, path = written[name]
    no_linear_pass(monkeypatch)
    assert summarize(path).scanned is None and summarize(path).message_count == N_IMAGES + N_ODOM + N_NOTES
    assert list_topics(path) == {t[0]: t[1] for t in TOPICS}
    assert read_attachments(path) == expected_attachments(v) and read_metadata(path) == expected_metadata(v)


def test_visnav_s_own_files_are_read_from_their_summary_alone(memory_file, tmp_path, monkeypatch):
    """What visnav writes (a teach log's layout, a memory) is what the fast path reads: its
    summary and indexes are complete, so inspect, the topic checks, attachments and metadata
    read no message (the paper-loop teach log: summarize 3.5 ms, as before the fallbacks)."""
    log = tmp_path / "log.mcap"
    write_long_log(log, n=3)
    no_linear_pass(monkeypatch)
    s = summarize(log)
    assert s.scanned is None and [(t.topic, t.count) for t in s.topics] == [("/cam", 3), ("/odom", 3)]
    assert list_topics(log) == {"/cam": IMAGE, "/odom": ODOMETRY}
    assert read_attachments(log) == {"notes.txt": b"hello"} and read_metadata(log) == {"run": {"seed": "0"}}
    memory = summarize(memory_file)
    assert memory.scanned is None and memory.message_count > 0 and list_topics(memory_file)
    assert read_metadata(memory_file) and read_attachments(memory_file) is not None


@pytest.mark.parametrize(
    ("name", "why"),
    [
        ("ch-chx-mx-st", "its summary repeats no channel records"),
        ("ch-chx-mx-st-sum", "its summary repeats no channel records"),
        ("ch-chx-mx-rsh-st-ax-mdx", "its summary repeats no channel records"),
        ("ch-chx-mx-rch-st-a", "its summary repeats no schema records"),
    ],
)
def test_inspect_reports_the_messages_of_a_summary_without_channels_or_schemas(written, name, why):
    _, path = written[name]
    result = CliRunner().invoke(app, ["inspect", str(path)])
    assert result.exit_code == 0, result.output
    assert f"messages:   {N_IMAGES + N_ODOM + N_NOTES} on 3 topic(s)" in result.stdout.splitlines()
    rows = {line.split()[0]: line.split()[1:3] for line in result.stdout.splitlines() if line.startswith("/")}
    assert rows["/cam"] == [IMAGE, str(N_IMAGES)] and rows["/odom"] == [ODOMETRY, str(N_ODOM)]
    assert result.stderr == f"visnav: warning: {path}: read linearly: {why}\n"  # one line says so


# --- files inconsistent with their statistics -------------------------------------------------
def with_summary(
    source: Path, out: Path, channels: tuple[int, ...] = (), schemas: tuple[int, ...] = (), **statistics: object
) -> Path:
    """``source`` with its summary section written again, without the records of the channel
    and schema ids ``channels`` and ``schemas`` and with its statistics record's fields changed:
    a file whose records are whole and readable but whose summary lacks some or lies."""
    data = source.read_bytes()
    with open(source, "rb") as stream:
        reader = make_reader(stream)
        summary = reader.get_summary()
        stream.seek(0)
        [footer] = [r for r in StreamReader(stream).records if isinstance(r, Footer)]
    builder = RecordBuilder()
    for record in [
        *(schema for schema in summary.schemas.values() if schema.id not in schemas),
        *(channel for channel in summary.channels.values() if channel.id not in channels),
        replace(summary.statistics, **statistics),
        *summary.chunk_indexes,
        *summary.attachment_indexes,
        *summary.metadata_indexes,
    ]:
        record.write(builder)
    Footer(summary_start=footer.summary_start, summary_offset_start=0, summary_crc=0).write(builder)
    out.write_bytes(data[: footer.summary_start] + builder.end() + data[-8:])  # the closing magic
    return out


def without_a_chunk(source: Path, out: Path) -> Path:
    """``source`` without its second chunk and that chunk's message indexes: a file cut and
    rejoined, every remaining record whole, the summary (now misplaced) counting the lost messages."""
    data = source.read_bytes()
    with open(source, "rb") as stream:
        reader = make_reader(stream)
        chunk = reader.get_summary().chunk_indexes[1]
    end = chunk.chunk_start_offset + chunk.chunk_length + chunk.message_index_length
    out.write_bytes(data[: chunk.chunk_start_offset] + data[end:])
    return out


def record_kinds(path: Path) -> list[type]:
    with open(path, "rb") as stream:
        return [type(r) for r in StreamReader(stream, emit_chunks=True).records]


READERS = {
    "summarize": summarize,
    "list_topics": list_topics,
    "read_attachments": read_attachments,
    "read_metadata": read_metadata,
    "iter_images": lambda path: list(iter_images(path)),
    "iter_messages": lambda path: list(iter_messages(path, ["/odom"])),
    "open_teach_log": lambda path: list(teach_frames(open_teach_log(path), ReadStats())),
}


#: The layout with every index and repeated record: a summary :func:`summarize` reads alone.
FULL = "ch-chx-mx-rch-rsh-st-sum-ax-mdx"


@pytest.mark.parametrize(
    ("change", "message", "unaffected"),
    [
        (
            {"message_count": N_IMAGES + N_ODOM + N_NOTES + 1},
            "counts 13 message record(s), the file holds 12",
            ("list_topics", "read_attachments", "read_metadata"),  # read from the summary, no message read
        ),
        (
            {"channel_message_counts": {1: N_IMAGES + 1, 2: N_NOTES, 3: N_ODOM - 1}},
            "counts 7 message(s) on channel 1, the file holds 6",
            ("list_topics", "read_attachments", "read_metadata"),
        ),
        (
            {"attachment_count": 3},
            "counts 3 attachment record(s), the file holds 2",
            ("list_topics", "read_metadata"),  # the message passes meet the attachments too
        ),
        ({"metadata_count": 1}, "counts 1 metadata record(s), the file holds 2", ("list_topics", "read_attachments")),
    ],
)
def test_statistics_that_disagree_with_the_records_are_a_one_line_error(written, tmp_path, change, message, unaffected):
    source = written[FULL][1]
    path = with_summary(source, tmp_path / "lying.mcap", **change)
    same = with_summary(source, tmp_path / "same.mcap")
    assert same.read_bytes() != path.read_bytes() and summarize(same).scanned is None  # the rewriting alone: fine
    for name, read in READERS.items():
        if name in unaffected:
            read(path)
            continue
        with pytest.raises(
            McapError, match=rf"lying.mcap is inconsistent: its statistics record {re.escape(message)}$"
        ):
            read(path)


@pytest.mark.parametrize(
    ("channels", "schemas", "channel_count", "why"),
    [
        ((3,), (), 3, "its summary repeats 2 of its 3 channel records"),
        ((3,), (), 2, "its summary lacks the channel record of channel 3"),  # its statistics count 2 channels
        ((), (2,), 3, "its summary lacks the schema record of /odom"),  # schema 2: Odometry's
    ],
)
def test_a_summary_lacking_a_channel_or_a_schema_is_read_linearly(
    written, tmp_path, channels, schemas, channel_count, why
):
    path = with_summary(written[FULL][1], tmp_path / "partial.mcap", channels, schemas, channel_count=channel_count)
    s = summarize(path)
    assert s.scanned == f"read linearly: {why}" and s.damage is None
    assert [(t.topic, t.msgtype, t.encoding, t.count, t.first_ns, t.last_ns) for t in s.topics] == TOPICS
    assert list_topics(path) == {t[0]: t[1] for t in TOPICS}
    assert [m.msg.pose.pose.position.x for m in iter_messages(path, ["/odom"])] == [float(i) for i in range(N_ODOM)]


def test_a_file_missing_a_chunk_is_a_one_line_error(written, tmp_path):
    v, source = written[FULL]
    kinds = record_kinds(source)
    assert kinds.count(Chunk) > 2 and MessageIndex in kinds
    path = without_a_chunk(source, tmp_path / "spliced.mcap")
    # the attachments and metadata are whole, and all the statistics count: read, chunks unopened
    assert read_attachments(path) == expected_attachments(v) and read_metadata(path) == expected_metadata(v)
    for name, read in READERS.items():
        if name in ("read_attachments", "read_metadata"):
            continue
        with pytest.raises(McapError, match=r"spliced.mcap is inconsistent: its statistics record counts 12 message"):
            read(path)
    result = CliRunner().invoke(app, ["inspect", str(path)])
    assert result.exit_code == 2 and result.stdout == ""
    assert result.stderr.startswith("visnav: error: ") and result.stderr.count("\n") == 1
    assert "is inconsistent: its statistics record counts 12 message record(s), the file holds" in result.stderr


# --- a visnav memory in every layout ----------------------------------------------------------
@pytest.fixture(scope="module")
def memory_file(tmp_path_factory) -> Path:
    from visnav_cli.io.camera_files import read_camera
    from visnav_cli.sim.paths import PathSpec, Segment, build_path
    from visnav_cli.sim.points import points_memory
    from visnav_cli.sim.world import WorldSpec

    rng = np.random.default_rng(2)
    points = np.column_stack([rng.uniform(-4, 4, 200), -rng.uniform(0.1, 2.5, 200), rng.uniform(1, 8, 200)])
    world = WorldSpec(name="pts", seed=0, ceiling_height_m=3.0, landmarks=tuple(map(tuple, points)))
    path = build_path(PathSpec(start=(0.0, 0.0, 200.0), segments=(Segment("arc", radius_m=3.0, angle_deg=-40.0),)))
    memory = points_memory(world, path, read_camera("paper-sim"), 0.6, 0.5, np.random.default_rng(3))
    out = tmp_path_factory.mktemp("memory") / "memory.mcap"
    write_memory(memory, out)
    return out


def rewrite(source: Path, out: Path, **options: object) -> Path:
    """Every record of ``source`` written again by the mcap writer with ``options``."""
    with open(source, "rb") as stream, open(out, "wb") as target:
        reader = make_reader(stream)
        writer = McapWriter(target, **options)
        writer.start(profile=reader.get_header().profile, library="test")
        schemas: dict[int, int] = {}
        channels: dict[int, int] = {}
        for schema, channel, message in reader.iter_messages(log_time_order=False):
            if schema is not None and schema.id not in schemas:
                schemas[schema.id] = writer.register_schema(schema.name, schema.encoding, schema.data)
            if channel.id not in channels:
                schema_id = schemas[schema.id] if schema is not None else 0
                channels[channel.id] = writer.register_channel(channel.topic, channel.message_encoding, schema_id)
            writer.add_message(channels[channel.id], message.log_time, message.data, message.publish_time)
        for a in reader.iter_attachments():
            writer.add_attachment(a.create_time, a.log_time, a.name, a.media_type, a.data)
        for m in reader.iter_metadata():
            writer.add_metadata(m.name, m.metadata)
        writer.finish()
    return out


@pytest.mark.parametrize("repeat", [(True, True), (True, False), (False, True), (False, False)])
@pytest.mark.parametrize("chunked", [True, False])
@pytest.mark.parametrize("index_types", [IndexType.ALL, IndexType.NONE])
def test_a_memory_in_every_layout_reads_as_written(memory_file, tmp_path, repeat, chunked, index_types):
    path = rewrite(
        memory_file,
        tmp_path / "memory.mcap",
        repeat_channels=repeat[0],
        repeat_schemas=repeat[1],
        use_chunking=chunked,
        index_types=index_types,
        chunk_size=4096,
    )
    memory, again = read_memory(memory_file), read_memory(path)
    assert len(again) == len(memory) > 2 and again.camera == memory.camera
    assert dict(again.build) == dict(memory.build) and dict(again.attachments) == dict(memory.attachments)
    for x, y in zip(memory.keys, again.keys):
        assert (x.index, x.stamp_ns, x.odom_pose, x.true_pose) == (y.index, y.stamp_ns, y.odom_pose, y.true_pose)
        np.testing.assert_array_equal(x.view.ids, y.view.ids)
        np.testing.assert_array_equal(x.view.uv_px, y.view.uv_px)
