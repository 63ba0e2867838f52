"""tools/study.py: the cells it reads from a sweep's runs.csv, its verdict on the paper's setting,
and the sweep command of a part."""

from __future__ import annotations

import argparse
import importlib.util
import sys

from visnav_cli.io.config import REPO_ROOT

sys.path.insert(0, str(REPO_ROOT / "tools"))
_spec = importlib.util.spec_from_file_location("study", REPO_ROOT / "tools" / "study.py")
study = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(study)

HEADER = "cell,profile.d_min,seed,status,keys_reached,n_keys,lateral_rms_m,max_domega,end_reason\n"


def table(tmp_path, rows: list[str]):
    path = tmp_path / "runs.csv"
    path.write_text(HEADER + "".join(r + "\n" for r in rows))
    return study.cells(path, ["profile.d_min"])


def test_cells_take_the_medians_of_the_completed_runs(tmp_path):
    found = table(
        tmp_path,
        [
            "0,0.8,0,completed,55,55,0.02,0.08,",
            "0,0.8,1,completed,55,55,0.04,0.10,",
            "0,0.8,2,lost,30,55,0.30,0.20,tracking lost",
            "1,1.0,0,failed,,,,,",
        ],
    )
    assert [c["completed"] for c in found] == [2, 0] and [c["runs"] for c in found] == [3, 1]
    assert found[0]["rms_median"] == 0.03 and found[0]["domega_median"] == 0.09
    assert found[0]["others"] == ["lost at key 30 of 55"] and found[1]["others"] == ["failed"]


def test_the_paper_setting_is_near_the_best_only_within_the_bound(tmp_path):
    part = {"default": {"profile.d_min": 0.8}}
    close = table(tmp_path, ["0,0.8,0,completed,55,55,0.0105,0.1,", "1,1.0,0,completed,55,55,0.0100,0.1,"])
    assert study.verdict(part, close)[1] is True
    far = table(tmp_path, ["0,0.8,0,completed,55,55,0.0120,0.1,", "1,1.0,0,completed,55,55,0.0100,0.1,"])
    text, near = study.verdict(part, far)
    assert near is False and "the best is profile.d_min 1.0 (1 of 1, 1.00 cm)" in text
    fewer = table(tmp_path, ["0,0.8,0,lost,3,55,0.5,0.1,", "1,1.0,0,completed,55,55,0.0100,0.1,"])
    assert study.verdict(part, fewer)[1] is False
    assert study.verdict({}, close)[1] is None


def test_the_sweep_command_of_a_part(tmp_path):
    part = {"scenario": "random-spacing.yaml", "set": {"profile.d_min": [0.6, 1.0], "replay.controller.kind": ["rt"]}}
    args = argparse.Namespace(jobs=2, executor="ray", address="auto")
    command = study.sweep_command(part, REPO_ROOT / "configs" / "studies" / "s.yaml", "0-4", tmp_path, args)
    assert command[:5] == ["visnav", "sweep", "configs/studies/random-spacing.yaml", "--seeds", "0-4"]
    assert command[5:9] == ["--set", "profile.d_min=0.6,1.0", "--set", "replay.controller.kind=rt"]
    assert command[-4:] == ["--executor", "ray", "--address", "auto"]


def test_the_paper_setting_is_compared_at_each_value_of_the_other_keys(tmp_path):
    """A default that fixes one key of two is compared with the best at each value of the other:
    RT+ is near RT at 1 px, not at 0 px, so not near overall; no cell at 2 px completes."""
    path = tmp_path / "runs.csv"
    path.write_text(
        "cell,replay.controller.kind,replay.noise_px,seed,status,keys_reached,n_keys,lateral_rms_m,max_domega\n"
        "0,rt,0.0,0,completed,55,55,0.010,0.1\n1,rt,1.0,0,completed,55,55,0.050,0.1\n2,rt,2.0,0,lost,1,55,0.5,0.1\n"
        "3,rt+,0.0,0,completed,55,55,0.015,0.1\n4,rt+,1.0,0,completed,55,55,0.051,0.1\n5,rt+,2.0,0,lost,1,55,0.5,0.1\n"
    )
    found = study.cells(path, ["replay.controller.kind", "replay.noise_px"])
    text, near = study.verdict({"default": {"replay.controller.kind": "rt+"}}, found)
    assert near is False
    assert "at replay.noise_px 0.0: replay.controller.kind rt+ (1 of 1, 1.50 cm), the best is" in text
    assert "at replay.noise_px 1.0: replay.controller.kind rt+ (1 of 1, 5.10 cm), the best is" in text
    assert "at replay.noise_px 2.0: replay.controller.kind rt+ (0 of 1, no run completed)" in text
    assert text.count(", near") == 2 and text.count("not near") == 1
