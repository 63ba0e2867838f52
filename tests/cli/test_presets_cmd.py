"""``visnav presets`` and preset names on the command line: a file wins, never silently."""

from __future__ import annotations

import shutil

from typer.testing import CliRunner

from tests.cli.cli_asserts import assert_one_line_error
from visnav_cli.cli.main import app
from visnav_cli.io.config import PRESET_KINDS, preset_names, presets_dir


def visnav(*args: object):
    return CliRunner().invoke(app, [str(a) for a in args])


def test_presets_lists_every_bundled_file_by_kind():
    result = visnav("presets")
    assert result.exit_code == 0, result.output
    for kind in PRESET_KINDS:
        assert f"{kind} (" in result.stdout and str(presets_dir(kind)) in result.stdout
        for name in preset_names(kind):
            assert f"\n  {name}\n" in result.stdout
    assert "  faults/images-blur-5\n" in result.stdout and "  heldout/heldout-room-loop\n" in result.stdout


def test_a_scenario_that_is_neither_a_file_nor_a_preset_is_one_line(tmp_path):
    out = tmp_path / "out"
    assert_one_line_error(
        visnav("scenario", "run", "nonesuch", "-o", out),
        "no scenario file or preset named 'nonesuch' (presets: faults/",
        out,
    )


def test_a_file_named_like_a_preset_wins_with_a_warning(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    shutil.copy(presets_dir("cameras") / "pinhole-640x480.yaml", tmp_path / "paper-sim")
    result = visnav(
        "simulate",
        "memory",
        "--world",
        "paper-loop",
        "--path",
        "paper-loop",
        "--camera",
        "paper-sim",
        "-o",
        "memory.mcap",
    )
    assert result.exit_code == 0, result.output
    assert (
        result.stderr.count(
            "visnav: warning: paper-sim is a file here, used instead of the bundled camera preset of that name\n"
        )
        == 1
    ), result.stderr
