"""``check_not_input``: an output that is an input, however it is named, and no false alarm."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from visnav_cli.cli.common import check_not_input, preset_file
from visnav_cli.errors import ConfigError


def test_the_same_file_named_otherwise_is_refused(tmp_path, monkeypatch):
    (tmp_path / "sub").mkdir()
    (tmp_path / "teach.mcap").write_bytes(b"log")
    monkeypatch.chdir(tmp_path)
    for output in (Path("teach.mcap"), tmp_path / "teach.mcap", Path("sub/../teach.mcap"), Path("./teach.mcap")):
        with pytest.raises(ConfigError, match=r"^--output would overwrite the input TEACH \(output is the input\)"):
            check_not_input([("--output", output)], [("TEACH", Path("teach.mcap"))])


def test_a_link_to_the_input_is_refused_and_says_what_it_is(tmp_path):
    teach = tmp_path / "teach.mcap"
    teach.write_bytes(b"log")
    (tmp_path / "soft.mcap").symlink_to(teach)
    os.link(teach, tmp_path / "hard.mcap")
    os.symlink(tmp_path, tmp_path / "folder-link")
    for output in ("soft.mcap", "hard.mcap", "folder-link/teach.mcap"):
        with pytest.raises(ConfigError, match=f"{output} is {teach}$"):
            check_not_input([("-o", tmp_path / output)], [("TEACH", teach)])


def test_other_files_missing_inputs_and_preset_names_pass(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "teach.mcap").write_bytes(b"log")
    check_not_input(
        [("--output", Path("memory.mcap")), ("--plot", None)], [("TEACH", Path("teach.mcap")), ("--camera", None)]
    )
    # '--world room' is the preset configs/worlds/room.yaml, not a file 'room' here
    world = preset_file("room", "worlds")
    assert world is not None and world.name == "room.yaml"
    check_not_input([("--output", Path("room"))], [("--world", world)])
    assert preset_file("no-such-preset", "worlds") is None  # reading it reports that, later
