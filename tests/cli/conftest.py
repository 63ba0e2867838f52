"""Small inputs for CLI tests: a short path in the room world through a small camera."""

from __future__ import annotations

from pathlib import Path

import pytest

from visnav_cli.camera.unified import UnifiedCamera
from visnav_cli.io.camera_files import write_camera


@pytest.fixture
def small_camera(tmp_path: Path) -> Path:
    """A 160x120 fisheye-like camera file (xi 1.2) that renders fast."""
    path = tmp_path / "small-camera.yaml"
    write_camera(UnifiedCamera(160, 120, 1.2, 90.0, 90.0, 79.5, 59.5), path)
    return path


@pytest.fixture
def short_path(tmp_path: Path) -> Path:
    """1.5 m inside the room world: a straight and a gentle left arc."""
    path = tmp_path / "short.yaml"
    path.write_text(
        "name: short\nstart: [0.0, -1.0, 0.0]\nsegments:\n"
        "  - {kind: straight, length_m: 0.8}\n  - {kind: arc, radius_m: 1.5, angle_deg: 25}\n"
    )
    return path


@pytest.fixture(scope="session")
def sweep_scenario(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A points-mode scenario of a fraction of a second a run: the 1.5 m path in the room world,
    landmarks drawn around it, keys every 0.5 m, 0.5 px of noise."""
    folder = tmp_path_factory.mktemp("sweep-scenario")
    (folder / "short.yaml").write_text(
        "name: short\nstart: [0.0, -1.0, 0.0]\nsegments:\n"
        "  - {kind: straight, length_m: 0.8}\n  - {kind: arc, radius_m: 1.5, angle_deg: 25}\n"
    )
    scenario = folder / "tiny.yaml"
    scenario.write_text(
        f"name: tiny\nworld: room\npath: {folder / 'short.yaml'}\ncamera: paper-sim\n"
        "points: {spacing_m: 0.5, noise_px: 0.5, landmarks: around-path}\n"
        "profile: {v_min: 0.2, v_max: 0.4, d_min: 0.4}\nreplay: {controller: {kind: rt+}}\n"
    )
    return scenario
