"""Every command that can take longer than 2 s shows a progress bar that runs to its end."""

from __future__ import annotations

from pathlib import Path

import pytest
import typer
from typer.testing import CliRunner

from visnav_cli.cli.main import app


class _Bar:
    def __init__(self, length: int, label: str, **_):
        self.length, self.label, self.done = length, label, 0

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False

    def update(self, n: int) -> None:
        self.done += n


@pytest.fixture
def bars(monkeypatch) -> list[_Bar]:
    """The progress bars the commands open, recorded instead of drawn."""
    opened: list[_Bar] = []

    def progressbar(length: int, label: str, **kwargs):
        opened.append(_Bar(length, label, **kwargs))
        return opened[-1]

    monkeypatch.setattr(typer, "progressbar", progressbar)
    return opened


def visnav(*args: object):
    result = CliRunner().invoke(app, [str(a) for a in args])
    return result


def test_the_pipeline_commands_show_a_bar_each(tmp_path, bars, small_camera, short_path):
    teach, memory, run = tmp_path / "teach.mcap", tmp_path / "memory.mcap", tmp_path / "run.mcap"
    commands = [
        ("simulate", "teach", "--world", "room", "--path", short_path, "--camera", small_camera, "-o", teach),
        ("build-memory", teach, "-o", memory, "--min-shared", "40"),
        ("profile", memory),
        ("replay", memory, "-o", run),
        ("report", run, "-o", tmp_path / "figures"),
    ]
    for args in commands:
        result = visnav(*args)
        assert result.exit_code in (0, 3), result.output  # a lost run still writes what the report draws
    assert [b.label for b in bars] == ["teach", "build-memory", "profile", "replay", "report"]
    for bar in bars:
        assert bar.length > 0 and bar.done >= 1, (bar.label, bar.length, bar.done)
    build, prof, report = bars[1], bars[2], bars[4]
    assert build.done == build.length and prof.done == prof.length and report.done == report.length == 1 + 5


def test_calibrate_shows_a_bar_over_its_inputs(tmp_path, bars):
    views = tmp_path / "views"
    assert visnav("simulate", "calibration", "--camera", "pinhole-640x480", "-o", views, "--views", "4").exit_code == 0
    images = sorted(Path(views).glob("*.png"))
    result = visnav(
        "calibrate", *images, "--pattern", "8x6", "--square", "0.117", "--model", "pinhole", "-o", tmp_path / "cam.yaml"
    )
    assert result.exit_code == 0, result.output
    (bar,) = [b for b in bars if b.label == "calibrate"]
    assert bar.length == len(images) == bar.done


def test_a_sweep_shows_one_bar_over_its_runs(tmp_path, bars, sweep_scenario):
    out = tmp_path / "sweep"
    grid = ("sweep", sweep_scenario, "--seeds", "0-1", "--set", "profile.d_min=0.3,0.4", "-o", out)
    assert visnav(*grid).exit_code == 0
    assert [(b.label, b.length, b.done) for b in bars] == [("sweep tiny", 4, 4)]
    assert visnav(*grid).exit_code == 0  # resumed: the runs found done fill the bar
    assert [(b.label, b.length, b.done) for b in bars[1:]] == [("sweep tiny", 4, 4)]
