"""tools/switch_positions.py: the switches' offsets past their keys, on a short real run."""

from __future__ import annotations

import importlib.util
import sys
from types import SimpleNamespace

import numpy as np
import pytest
from typer.testing import CliRunner

from visnav_cli.cli.main import app
from visnav_cli.evaluation.run_file import read_run
from visnav_cli.io.config import REPO_ROOT

_spec = importlib.util.spec_from_file_location("switch_positions", REPO_ROOT / "tools" / "switch_positions.py")
switch_positions = sys.modules.setdefault("switch_positions", importlib.util.module_from_spec(_spec))
_spec.loader.exec_module(switch_positions)


def test_a_noise_free_run_switches_just_past_each_key(tmp_path, capsys, monkeypatch):
    path = tmp_path / "straight.yaml"
    # heading 90 deg (left of the paper's z axis): a sign error in the along-heading offset shows
    path.write_text("name: straight\nstart: [0.0, 0.0, 90.0]\nsegments:\n  - {kind: straight, length_m: 4.0}\n")
    scenario = tmp_path / "scenario.yaml"
    scenario.write_text(
        f"name: s\nworld: paper-loop\npath: {path}\ncamera: paper-sim\n"
        "points: {spacing_m: 1.0, landmarks: around-path}\nprofile: {v_min: 0.2, v_max: 0.4, d_min: 0.8}\n"
        "replay:\n  controller: {kind: rt+}\n"
    )
    result = CliRunner().invoke(app, ["scenario", "run", str(scenario), "-o", str(tmp_path / "out")])
    assert result.exit_code == 0, result.output
    run_path = tmp_path / "out" / "run.mcap"
    run = read_run(run_path)
    offsets = switch_positions.switch_offsets_m(run)
    assert offsets.size == np.count_nonzero(run.steps.switched) >= 3
    assert np.all((offsets > 0.0) & (offsets < 0.15)), offsets  # past the key, by a few centimetres
    assert switch_positions.describe(offsets, 0.1).endswith("0 more than 0.1 m early")
    assert switch_positions.describe(np.array([-0.3, 0.02, 0.03]), 0.1).endswith("1 more than 0.1 m early")

    monkeypatch.setattr(sys, "argv", ["switch_positions.py", str(run_path), str(tmp_path / "missing.mcap")])
    with pytest.raises(SystemExit) as stop:
        switch_positions.main()
    out, err = capsys.readouterr()
    assert out.startswith(f"{run_path}: switches {offsets.size}, offset median +0.0")
    assert stop.value.code == 2 and err.startswith("switch_positions.py: error: ") and err.count("\n") == 1


def test_a_run_without_key_poses_is_refused(tmp_path, capsys, monkeypatch):
    no_poses = SimpleNamespace(key_poses_true=np.full((3, 3), np.nan))  # a memory without true or odometry poses
    monkeypatch.setattr(switch_positions, "read_run", lambda path: no_poses)
    monkeypatch.setattr(sys, "argv", ["switch_positions.py", str(tmp_path / "run.mcap")])
    with pytest.raises(SystemExit) as stop:
        switch_positions.main()
    err = capsys.readouterr().err
    assert stop.value.code == 2 and "run.mcap's memory has no key poses to measure against" in err
