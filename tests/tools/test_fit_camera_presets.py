"""tools/fit_camera_presets.py: the bundled Kannala-Brandt, double sphere and EUCM presets are
its output, and put the rays of fisheye-748x480 where their headers say."""

from __future__ import annotations

import importlib.util
import re

import numpy as np
import pytest

from visnav_cli.io.camera_files import read_camera
from visnav_cli.io.config import REPO_ROOT

_spec = importlib.util.spec_from_file_location("fit_camera_presets", REPO_ROOT / "tools" / "fit_camera_presets.py")
fit_camera_presets = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(fit_camera_presets)

NAMES = ["kannala-brandt-748x480", "double-sphere-748x480", "eucm-748x480"]


def test_the_presets_are_the_tools_output(tmp_path, capsys):
    fit_camera_presets.main(tmp_path)
    for name in NAMES:
        assert (tmp_path / f"{name}.yaml").read_text() == (
            REPO_ROOT / "configs" / "cameras" / f"{name}.yaml"
        ).read_text()


@pytest.mark.parametrize("name", NAMES)
def test_each_preset_projects_the_fisheye_rays_as_its_header_says(name):
    source, camera = read_camera("fisheye-748x480"), read_camera(name)
    text = (REPO_ROOT / "configs" / "cameras" / f"{name}.yaml").read_text()
    rms, worst = map(float, re.search(r"it projects them ([\d.]+) px RMS, at most ([\d.]+) px", text).groups())
    grid = source.pixel_grid().reshape(480, 748, 2)[::8, ::8].reshape(-1, 2)
    rays, valid = source.lift(grid)
    valid[valid] &= rays[valid, 2] > np.cos(np.radians(120.0))
    uv, projected = camera.project(rays[valid])
    assert projected.all()
    distance = np.linalg.norm(uv - grid[valid], axis=1)
    assert np.sqrt(np.mean(distance**2)) == pytest.approx(rms, abs=5e-4)
    assert distance.max() == pytest.approx(worst, abs=5e-3) and rms < 2.0
    assert (camera.width, camera.height) == (748, 480)
