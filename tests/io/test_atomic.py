"""Outputs appear whole or not at all; an existing output survives a failure."""

from __future__ import annotations

import os

import pytest

from visnav_cli.errors import OutputError
from visnav_cli.io.atomic import atomic_path, check_output_path


def test_success_renames_and_failure_keeps_the_old_file(tmp_path):
    target = tmp_path / "out.txt"
    with atomic_path(target) as tmp:
        assert tmp.parent == tmp_path and tmp.suffix == ".txt"
        tmp.write_text("first")
    assert target.read_text() == "first"
    with pytest.raises(RuntimeError), atomic_path(target) as tmp:
        tmp.write_text("half")
        raise RuntimeError("boom")
    assert target.read_text() == "first"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.txt"]


def test_bad_output_paths(tmp_path):
    with pytest.raises(OutputError, match="output folder does not exist"):
        check_output_path(tmp_path / "nope" / "out.txt")
    with pytest.raises(OutputError, match="output is a directory"):
        check_output_path(tmp_path)


@pytest.mark.skipif(os.geteuid() == 0, reason="root can write to read-only folders")
def test_unwritable_folder(tmp_path):
    locked = tmp_path / "locked"
    locked.mkdir(mode=0o500)
    with pytest.raises(OutputError, match="not writable"):
        check_output_path(locked / "out.txt")
