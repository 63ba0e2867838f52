"""io/mcap_summary.py: what a log holds (topics, summary figures, attachments, metadata), through
the summary and its indexes or, without them, a linear pass that says so."""

from __future__ import annotations

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap.records import Footer
from mcap.stream_reader import StreamReader
from mcap.writer import IndexType
from mcap.writer import Writer as McapWriter

from tests.io.mcap_logs import (
    NS,
    encode,
    images,
    textured,
    write_long_log,
)
from visnav_cli.errors import McapError
from visnav_cli.io.mcap_read import iter_images
from visnav_cli.io.mcap_summary import list_image_topics, read_attachments, read_metadata, select_image_topic, summarize
from visnav_cli.io.mcap_write import Ros2McapWriter, compressed_image, mono8_image, twist
from visnav_cli.io.ros_msgs import COMPRESSED_IMAGE, IMAGE, TWIST


def test_topic_selection(tmp_path):
    path = tmp_path / "two.mcap"
    with Ros2McapWriter(path) as out:
        out.write("/left", IMAGE, mono8_image(1, textured(1)), 1)
        out.write("/right", COMPRESSED_IMAGE, compressed_image(2, encode(textured(2), ".png"), "png"), 2)
        out.write("/cmd_vel", TWIST, twist(0.1, 0.0), 3)
    assert list_image_topics(path) == {"/left": IMAGE, "/right": COMPRESSED_IMAGE}
    with pytest.raises(McapError, match="several image topics, choose one: /left, /right"):
        iter_images(path)  # raised before iterating
    assert select_image_topic(path, "/right") == "/right"
    frames, _ = images(path, "/right")
    assert [f.topic for f in frames] == ["/right"]
    np.testing.assert_array_equal(frames[0].gray, textured(2))
    with pytest.raises(McapError, match=r"no image topic /cmd_vel \(image topics: /left, /right\)"):
        iter_images(path, "/cmd_vel")


def test_no_image_topic(tmp_path):
    path = tmp_path / "none.mcap"
    with Ros2McapWriter(path) as out:
        out.write("/cmd_vel", TWIST, twist(0.1, 0.0), 3)
    assert list_image_topics(path) == {}
    with pytest.raises(McapError, match="has no image topic"):
        iter_images(path)


def test_summary_without_the_summary_section_matches_the_full_one(tmp_path):
    full = tmp_path / "full.mcap"
    write_long_log(full, n=3)
    with open(full, "rb") as stream:
        [footer] = [r for r in StreamReader(stream).records if isinstance(r, Footer)]
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(full.read_bytes()[: footer.summary_start])  # every record of the data section is there
    whole, partial = summarize(full), summarize(cut)
    assert whole.damage is None and partial.damage is not None
    assert whole.scanned is None and partial.scanned == "read linearly: its summary section cannot be read"
    assert partial.topics == whole.topics and partial.attachments == whole.attachments
    assert partial.metadata == whole.metadata


@pytest.mark.parametrize(
    ("index_types", "why"),
    [
        (IndexType.CHUNK | IndexType.ATTACHMENT | IndexType.METADATA, "its chunks have no message indexes"),
        (IndexType.NONE, "it has no chunk indexes"),
    ],
)
def test_a_summary_without_message_indexes_is_read_linearly_and_says_so(tmp_path, index_types, why):
    full = tmp_path / "full.mcap"
    write_long_log(full, n=3)
    plain = tmp_path / "plain.mcap"
    with open(full, "rb") as source, open(plain, "wb") as stream:
        reader = make_reader(source)
        writer = McapWriter(stream, index_types=index_types, chunk_size=4096)
        writer.start(profile="ros2", library="test")
        ids = {}
        for schema, channel, message in reader.iter_messages(log_time_order=False):
            if channel.id not in ids:
                ids[channel.id] = writer.register_channel(
                    channel.topic,
                    channel.message_encoding,
                    writer.register_schema(schema.name, schema.encoding, schema.data),
                )
            writer.add_message(ids[channel.id], message.log_time, message.data, message.publish_time)
        for m in reader.iter_metadata():
            writer.add_metadata(m.name, m.metadata)
        for a in reader.iter_attachments():
            writer.add_attachment(a.create_time, a.log_time, a.name, a.media_type, a.data)
        writer.finish()
    indexed, scanned = summarize(full), summarize(plain)
    assert indexed.scanned is None and scanned.scanned == f"read linearly: {why}" and scanned.damage is None
    assert scanned.topics == indexed.topics and scanned.metadata == indexed.metadata
    assert scanned.attachments == indexed.attachments


def test_summary_values(tmp_path):
    path = tmp_path / "s.mcap"
    with Ros2McapWriter(path) as out:
        for i in range(11):
            out.write("/cmd_vel", TWIST, twist(0.1, 0.0), 2 * NS + i * NS // 10)
        for i in range(3):
            out.write("/cam", IMAGE, mono8_image(0, textured(i, (4, 4))), 3 * NS + i * NS // 2)
        out.attach("camera.yaml", b"abcdef", "text/yaml", 5)
        out.metadata("run", {"a": "1", "b": "2"})
    s = summarize(path)
    assert (s.profile, s.damage, s.message_count) == ("ros2", None, 14)
    assert [(t.topic, t.msgtype, t.encoding, t.count) for t in s.topics] == [
        ("/cam", IMAGE, "cdr", 3),
        ("/cmd_vel", TWIST, "cdr", 11),
    ]
    assert s.topics[1].rate_hz == pytest.approx(10.0) and s.topics[0].rate_hz == pytest.approx(2.0)
    assert (s.start_ns, s.end_ns, s.duration_ns) == (2 * NS, 4 * NS, 2 * NS)
    assert [(a.name, a.media_type, a.size, a.log_time_ns) for a in s.attachments] == [
        ("camera.yaml", "text/yaml", 6, 5)
    ]
    assert s.metadata == {"run": {"a": "1", "b": "2"}}


def test_attachments_and_metadata(tmp_path):
    path = tmp_path / "a.mcap"
    with Ros2McapWriter(path) as out:
        out.write("/cmd_vel", TWIST, twist(0.2, 0.3), 1)
        out.attach("camera.yaml", b"xi: 1.2\n", "text/yaml", 2)
        out.attach("memory.npz", bytes(range(256)), "application/octet-stream", 3)
        out.metadata("run", {"seed": "7"})
        out.metadata("versions", {"visnav": "0.1.0"})
    assert read_attachments(path) == {"camera.yaml": b"xi: 1.2\n", "memory.npz": bytes(range(256))}
    assert read_metadata(path) == {"run": {"seed": "7"}, "versions": {"visnav": "0.1.0"}}
