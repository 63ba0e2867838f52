"""``visnav report``: the PNGs of one run and of two runs overlaid, labels, one-line errors."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest
from typer.testing import CliRunner

import visnav_cli.cli.report_cmd
import visnav_cli.cli.scenario_cmd  # noqa: F401
from visnav_cli.cli.main import app
from visnav_cli.cli.report_cmd import run_labels
from visnav_cli.evaluation.report import FIGURES
from visnav_cli.io.config import REPO_ROOT

runner = CliRunner()


def visnav(*args: object):
    return runner.invoke(app, [str(a) for a in args])


@pytest.fixture(scope="module")
def runs(tmp_path_factory) -> list[Path]:
    """Two real runs of the room scenario, seeds 0 and 1, as seed0/run.mcap and seed1/run.mcap."""
    root = tmp_path_factory.mktemp("runs")
    out = []
    for seed in (0, 1):
        folder = root / f"seed{seed}"
        result = visnav(
            "scenario",
            "run",
            REPO_ROOT / "configs" / "scenarios" / "room.yaml",
            "-o",
            folder,
            "--seed",
            seed,
            "--cache",
            root,
        )
        assert result.exit_code == 0, result.output
        out.append(folder / "run.mcap")
    return out


def assert_pngs(folder: Path) -> dict[str, bytes]:
    assert sorted(p.name for p in folder.iterdir()) == sorted(FIGURES)
    data = {}
    for name in FIGURES:
        data[name] = (folder / name).read_bytes()
        image = cv2.imdecode(np.frombuffer(data[name], np.uint8), cv2.IMREAD_COLOR)
        assert data[name][:8] == b"\x89PNG\r\n\x1a\n" and image is not None and image.shape[0] >= 500
    return data


def test_report_of_one_run(runs, tmp_path):
    result = visnav("report", runs[0], "-o", tmp_path / "one")
    assert result.exit_code == 0, result.output
    assert_pngs(tmp_path / "one")
    assert result.stdout.startswith("run: rt+ points, completed, keys ")
    assert f"wrote {len(FIGURES)} figures to {tmp_path / 'one'}/" in result.stdout


def test_report_overlays_two_runs_labelled_by_their_folders(runs, tmp_path):
    result = visnav("report", *runs, "-o", tmp_path / "two")
    assert result.exit_code == 0, result.output
    two = assert_pngs(tmp_path / "two")
    assert "seed0: rt+ points" in result.stdout and "seed1: rt+ points" in result.stdout
    assert visnav("report", runs[0], "-o", tmp_path / "one").exit_code == 0
    one = assert_pngs(tmp_path / "one")
    assert all(two[name] != one[name] for name in FIGURES)
    assert visnav("report", *runs, "-o", tmp_path / "two").exit_code == 0  # into an existing folder
    assert assert_pngs(tmp_path / "two") == two  # the same bytes again


def test_run_labels():
    assert run_labels([Path("a/rt.mcap"), Path("b/rtplus.mcap")]) == ["rt", "rtplus"]
    assert run_labels([Path("out/sim1-rt/run.mcap"), Path("out/sim1-pose/run.mcap")]) == ["sim1-rt", "sim1-pose"]
    assert run_labels([Path("a/x/run.mcap"), Path("b/x/run.mcap")]) == ["a/x/run.mcap", "b/x/run.mcap"]
    assert run_labels([Path("r.mcap"), Path("r.mcap")]) == ["0: r.mcap", "1: r.mcap"]


def test_report_errors_are_one_line(runs, tmp_path):
    out = tmp_path / "figures"
    not_a_run = tmp_path / "notes.mcap"
    not_a_run.write_text("hello")
    for args, message in (
        ((runs[0], not_a_run), str(not_a_run)),
        ((tmp_path / "missing.mcap",), "missing.mcap"),
    ):
        result = visnav("report", *args, "-o", out)
        assert result.exit_code == 2, result.output
        assert result.stderr.startswith("visnav: error: ") and result.stderr.count("\n") == 1, result.stderr
        assert message in result.stderr and "Traceback" not in result.stderr
        assert not out.exists()  # every run is read before the folder is made
    result = visnav("report", runs[0], "-o", tmp_path / "no" / "figures")
    assert result.exit_code == 2 and "parent does not exist" in result.stderr
    result = visnav("report", runs[0], "-o", not_a_run)
    assert result.exit_code == 2 and "output exists and is not a folder" in result.stderr
