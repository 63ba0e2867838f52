"""tools/default_matrix.py: the default pipeline, no options, on the bundled presets (issue 16).

The full matrix (every images-mode pair at 10 fps) is in the README; here it runs small: the
room loop through the fisheye with the teach log at 5 fps, and every points-mode path.
"""

from __future__ import annotations

import importlib.util
import sys

import pytest

from visnav_cli.io.config import REPO_ROOT

_spec = importlib.util.spec_from_file_location("default_matrix", REPO_ROOT / "tools" / "default_matrix.py")
default_matrix = sys.modules.setdefault("default_matrix", importlib.util.module_from_spec(_spec))
_spec.loader.exec_module(default_matrix)


def test_images_default_pipeline_completes_in_the_room(tmp_path):
    row = default_matrix.run_images("room", "room-loop", "fisheye-748x480", tmp_path, fps=5.0)
    assert row.ok, row  # completed, lateral RMS <= 5 cm
    assert (tmp_path / "run.json").exists() and (tmp_path / "memory.mcap").exists()


@pytest.mark.parametrize(("world", "path", "camera"), default_matrix.POINTS)
def test_points_default_pipeline_completes(tmp_path, world, path, camera):
    row = default_matrix.run_points(world, path, camera, tmp_path)
    assert row.ok, row


def test_a_failed_command_is_a_failed_row_with_its_error(tmp_path):
    (tmp_path / "run.json").write_text("{}")  # an earlier invocation's summary is not taken for this one's
    row = default_matrix.run_points("room", "no-such-path", "paper-sim", tmp_path)
    assert row.status == "failed" and not row.ok and "no-such-path" in row.note
    assert "| points | room, no-such-path | paper-sim | failed |" in default_matrix.table([row])
    assert "0 of 1 runs complete" in default_matrix.table([row])
    assert default_matrix.table([row]).endswith(f"\nMachine: {default_matrix.machine()}.")  # with the lock's digest
