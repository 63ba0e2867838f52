"""tools/step_ratio.py: its errors are one line (the measurement itself runs for minutes and
is quoted in the notes, not tested)."""

from __future__ import annotations

import importlib.util
import sys

import pytest

from visnav_cli.io.config import REPO_ROOT

_spec = importlib.util.spec_from_file_location("step_ratio", REPO_ROOT / "tools" / "step_ratio.py")
step_ratio = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(step_ratio)


def test_images_mode_without_the_teach_log_says_how_to_make_it(monkeypatch, tmp_path):
    monkeypatch.setattr(step_ratio, "TEACH_LOG", tmp_path / "paper-loop-teach.mcap")
    monkeypatch.setattr(sys, "argv", ["step_ratio.py", "HEAD", "--mode", "images"])
    with pytest.raises(
        SystemExit, match=r"^step_ratio: images mode reads .*paper-loop-teach\.mcap; run make demo first$"
    ):
        step_ratio.main()


def test_a_failed_replay_is_one_line(tmp_path):
    failing = step_ratio._launch(
        tmp_path, sorted(step_ratio.os.sched_getaffinity(0))[0], "points", 1
    )  # no bench/ there
    with pytest.raises(SystemExit, match=r"^step_ratio: a replay failed \(exit 1\)$"):
        step_ratio._ms(failing)
