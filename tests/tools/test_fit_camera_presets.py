"""tools/fit_camera_presets.py: the bundled Kannala-Brandt, double sphere and EUCM presets are
its output (within the fit's own precision), and put the rays of fisheye-748x480 where their
headers say."""

from __future__ import annotations

import copy
import importlib.util
import re

import numpy as np
import pytest
import yaml

from visnav_cli.io.camera_files import read_camera
from visnav_cli.io.config import REPO_ROOT

pytestmark = pytest.mark.numeric  # the fit is an optimiser on LAPACK solves

_spec = importlib.util.spec_from_file_location("fit_camera_presets", REPO_ROOT / "tools" / "fit_camera_presets.py")
fit_camera_presets = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(fit_camera_presets)

NAMES = ["kannala-brandt-748x480", "double-sphere-748x480", "eucm-748x480"]


#: The fit stops where a step lowers the cost by less than 1e-12 of it, so its parameters are
#: fixed only to where the cost is that flat, and the last bits of its LAPACK solves and BLAS
#: products are the OpenBLAS kernel's: run here under the SkylakeX (this machine's default),
#: Haswell, Zen, Sandybridge, Nehalem, Core2, Prescott, Atom, Barcelona and Bulldozer kernels,
#: every parameter was within 2.1e-8 of its value in the committed presets (made on another
#: machine; the worst, the Kannala-Brandt k3, under Nehalem), and no run gave their exact text.
#: 1e-6 is about 50 times that.
FIT_REL = 1e-6
_DECIMAL = re.compile(r"-?\d+\.(\d+)")


def _header_and_body(text: str) -> tuple[str, object]:
    """A preset's comment lines (the header) and the YAML of the rest, read."""
    lines = text.splitlines(keepends=True)
    header = "".join(line for line in lines if line.startswith("#"))
    return header, yaml.safe_load("".join(line for line in lines if not line.startswith("#")))


def _assert_header_matches(header: str, expected: str) -> None:
    """The same words and integers; each decimal figure within 1.5 units of its last printed
    digit: a value that moves by far less than a unit can still round to the next one."""
    assert _DECIMAL.sub("#", header) == _DECIMAL.sub("#", expected)
    for got, want in zip(_DECIMAL.finditer(header), _DECIMAL.finditer(expected), strict=True):
        unit = 10.0 ** -len(want[1])
        assert float(got[0]) == pytest.approx(float(want[0]), abs=1.5 * unit), (got[0], want[0])


def _assert_numbers_match(value: object, expected: object, where: str) -> None:
    """The same structure, names and integers; floats within FIT_REL of their value."""
    assert type(value) is type(expected), where
    if isinstance(expected, dict):
        assert list(value) == list(expected), where
        for key in expected:
            _assert_numbers_match(value[key], expected[key], f"{where}.{key}")
    elif isinstance(expected, list):
        assert len(value) == len(expected), where
        for i, (v, e) in enumerate(zip(value, expected)):
            _assert_numbers_match(v, e, f"{where}[{i}]")
    elif isinstance(expected, float):
        assert value == pytest.approx(expected, rel=FIT_REL), where
    else:
        assert value == expected, where


def test_the_presets_are_the_tools_output(tmp_path, capsys):
    fit_camera_presets.main(tmp_path)
    for name in NAMES:
        header, body = _header_and_body((tmp_path / f"{name}.yaml").read_text())
        want_header, want_body = _header_and_body((REPO_ROOT / "configs" / "cameras" / f"{name}.yaml").read_text())
        _assert_header_matches(header, want_header)
        _assert_numbers_match(body, want_body, name)


def test_the_comparison_tells_a_refit_from_another_fit():
    """The tolerances above let the last bits move, not the fit: a parameter off by 1e-5 of its
    value, a figure of the header off by two units, or a changed word fails."""
    text = (REPO_ROOT / "configs" / "cameras" / "kannala-brandt-748x480.yaml").read_text()
    header, body = _header_and_body(text)
    moved = copy.deepcopy(body)
    moved["cam0"]["intrinsics"][0] *= 1 + 1e-5
    with pytest.raises(AssertionError):
        _assert_numbers_match(moved, body, "kannala-brandt")
    with pytest.raises(AssertionError):
        _assert_header_matches(header.replace("0.420 px RMS", "0.422 px RMS"), header)
    with pytest.raises(AssertionError):
        _assert_header_matches(header.replace("4417 rays", "4418 rays"), header)
    _assert_header_matches(header.replace("0.420 px RMS", "0.421 px RMS"), header)
    _assert_numbers_match(copy.deepcopy(body), body, "kannala-brandt")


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
