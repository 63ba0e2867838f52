"""``visnav inspect``: what a person sees for a good, a truncated and a bad MCAP file."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from typer.testing import CliRunner

import visnav_cli.cli.inspect_cmd  # noqa: F401  (registers the command)
from tests.io.bag_logs import write_bag
from visnav_cli.cli.app import app
from visnav_cli.cli.inspect_cmd import format_summary
from visnav_cli.io.mcap_summary import McapSummary
from visnav_cli.io.mcap_write import Ros2McapWriter, mono8_image, twist
from visnav_cli.io.ros_msgs import IMAGE, TWIST

NS = 1_000_000_000


def write_log(path: Path) -> Path:
    """21 images at 10 Hz from t = 100 s, 3 twists at 1 Hz, an attachment and metadata."""
    rng = np.random.default_rng(0)
    with Ros2McapWriter(path) as out:
        for i in range(21):
            t = 100 * NS + i * NS // 10
            out.write("/camera/image_raw", IMAGE, mono8_image(t, rng.integers(0, 256, (300, 400), dtype=np.uint8)), t)
        for i in range(3):
            out.write("/cmd_vel", TWIST, twist(0.1, 0.0), 100 * NS + i * NS)
        out.attach("camera.yaml", b"camera_model: omni\n", "text/yaml", 0)
        out.metadata("run", {"seed": "3", "preset": "paper-sim"})
    return path


def run(*args: str):
    return CliRunner().invoke(app, ["inspect", *args])


def test_inspect_prints_topics_span_attachments_metadata(tmp_path):
    path = write_log(tmp_path / "log.mcap")
    result = run(str(path))
    assert result.exit_code == 0, result.stderr
    assert result.stderr == ""
    lines = result.stdout.splitlines()
    assert "messages:   24 on 2 topic(s)" in lines
    assert "start:      100.000000000 s" in lines and "end:        102.000000000 s" in lines
    assert "duration:   2.000 s" in lines
    rows = {line.split()[0]: line.split()[1:] for line in lines if line.startswith("/")}
    assert rows == {"/camera/image_raw": [IMAGE, "21", "10.00"], "/cmd_vel": [TWIST, "3", "1.00"]}
    assert "camera.yaml  text/yaml  19 bytes" in result.stdout
    at = lines.index("  run:")  # metadata: one key: value per line
    assert lines[at + 1 : at + 3] == ["    seed: 3", "    preset: paper-sim"]


def test_inspect_truncated_file_warns_and_shows_what_is_readable(tmp_path):
    full = write_log(tmp_path / "log.mcap")
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(full.read_bytes()[: full.stat().st_size // 2])
    result = run(str(cut))
    assert result.exit_code == 0
    assert result.stderr.startswith("visnav: warning: ") and "truncated or damaged" in result.stderr
    rows = {line.split()[0]: line.split()[1:] for line in result.stdout.splitlines() if line.startswith("/")}
    assert 0 < int(rows["/camera/image_raw"][1]) < 21


def test_inspect_missing_file_is_one_line_error(tmp_path):
    result = run(str(tmp_path / "nope.mcap"))
    assert result.exit_code == 2
    assert result.stdout == ""
    assert result.stderr == f"visnav: error: no such file: {tmp_path / 'nope.mcap'}\n"


def test_inspect_non_mcap_file_is_one_line_error(tmp_path):
    path = tmp_path / "notes.mcap"
    path.write_text("not a log\n")
    result = run(str(path))
    assert result.exit_code == 2
    assert result.stdout == ""
    assert result.stderr == f"visnav: error: {path} is not an MCAP file\n"


def test_inspect_json_is_one_document(tmp_path):
    path = write_log(tmp_path / "log.mcap")
    result = run(str(path), "--json")
    assert result.exit_code == 0 and result.stderr == "", result.stderr
    doc = json.loads(result.stdout)
    assert doc["message_count"] == 24 and doc["duration_s"] == 2.0 and doc["damage"] is None
    assert doc["start_ns"] == 100 * NS and doc["end_ns"] == 102 * NS
    topics = {t["topic"]: (t["msgtype"], t["count"], t["rate_hz"]) for t in doc["topics"]}
    assert topics == {"/camera/image_raw": (IMAGE, 21, 10.0), "/cmd_vel": (TWIST, 3, 1.0)}
    assert doc["attachments"] == [{"name": "camera.yaml", "media_type": "text/yaml", "size": 19, "log_time_ns": 0}]
    assert doc["metadata"] == {"run": {"seed": "3", "preset": "paper-sim"}}


def test_inspect_json_of_a_truncated_file_warns_on_stderr_only(tmp_path):
    full = write_log(tmp_path / "log.mcap")
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(full.read_bytes()[: full.stat().st_size // 2])
    result = run(str(cut), "--json")
    assert result.exit_code == 0 and "truncated or damaged" in result.stderr
    assert "truncated or damaged" in json.loads(result.stdout)["damage"]


def test_inspect_wraps_long_metadata_values():
    """A 2,000-character value (a memory's front-end config) is wrapped and indented, one
    key per line, no line longer than 100 characters."""
    long = ", ".join(f"setting_{i}: {i}" for i in range(150))
    summary = McapSummary("ros2", "test", (), (), {"visnav_frontend": {"config": long, "mode": "points"}}, None)
    lines = format_summary("memory.mcap", summary).splitlines()
    at = lines.index("  visnav_frontend:")
    assert lines[at + 1] == "    config:"
    wrapped = lines[at + 2 : -1]
    assert len(wrapped) > 10 and all(line.startswith(" " * 8) and len(line) <= 100 for line in wrapped)
    assert " ".join(line.strip() for line in wrapped) == long
    assert lines[-1] == "    mode: points"


def test_a_bag_is_one_line_naming_the_commands_that_read_bags(tmp_path):
    """inspect reads MCAP files; a ROS 1 bag, a rosbag2 folder and a bare .db3 say which commands read them."""
    frames = [(100 * NS + i * NS // 10, 100 * NS + i * NS // 10, np.full((8, 8), i, np.uint8)) for i in range(2)]
    bags = {
        "a ROS 1 bag": write_bag(tmp_path / "log.bag", frames, "rosbag1", "mono8"),
        "a rosbag2 bag": write_bag(tmp_path / "log2", frames, "rosbag2-sqlite3", "mono8"),
    }
    bags["a rosbag2 sqlite3 file"] = next(bags["a rosbag2 bag"].glob("*.db3"))
    for kind, bag in bags.items():
        result = run(str(bag))
        assert result.exit_code == 2
        assert kind in result.stderr and "build-memory, calibrate --log and evaluate read bags" in result.stderr
        assert len(result.stderr.strip().splitlines()) == 1
