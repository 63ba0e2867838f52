"""Same command, same inputs, same seed: byte-identical outputs.

The whole pipeline of writing commands runs twice, each step as its own ``visnav`` process,
in two folders (``a`` and ``b``) that hold the same input files, at different times and with
different ``PYTHONHASHSEED`` values (so an iteration over a set or a hash-ordered mapping
would show). Every file the runs write is then compared byte for byte: no wall-clock stamp,
no absolute path, no unordered iteration may leak into an output.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from visnav_cli.camera.unified import UnifiedCamera
from visnav_cli.io.camera_files import write_camera

BOARD = ("--pattern", "5x4", "--square", "0.1")
#: The pipeline, run in each folder: (command line, files it writes).
STEPS: tuple[tuple[tuple[str, ...], tuple[str, ...]], ...] = (
    (
        (
            "simulate",
            "teach",
            "--world",
            "room",
            "--path",
            "short.yaml",
            "--camera",
            "camera.yaml",
            "--fps",
            "5",
            "-o",
            "teach.mcap",
        ),
        ("teach.mcap",),
    ),
    (("build-memory", "teach.mcap", "--min-shared", "40", "-o", "memory.mcap"), ("memory.mcap",)),
    (
        (
            "simulate",
            "memory",
            "--world",
            "points.yaml",
            "--path",
            "straight.yaml",
            "--camera",
            "paper-sim",
            "--random-spacing",
            "0.8,1.2",
            "--noise-px",
            "0.5",
            "--seed",
            "3",
            "-o",
            "points.mcap",
        ),
        ("points.mcap",),
    ),
    (
        ("profile", "points.mcap", "--d-min", "0.5", "-o", "profile.csv"),
        ("points.mcap", "profile.csv", "points-profile.png"),
    ),
    (
        ("profile", "points.mcap", "--v-max", "0.35", "-o", "profile.yaml", "--plot", "again.png"),
        ("points.mcap", "profile.yaml", "again.png"),
    ),
    (
        ("simulate", "calibration", "--camera", "camera.yaml", "--views", "6", *BOARD, "-o", "views"),
        ("views/true-camera.yaml", *(f"views/view_{i:02d}.png" for i in range(6))),
    ),
    (
        ("calibrate", "views/view_*.png", *BOARD, "-o", "calibrated.yaml"),
        ("calibrated.yaml", "calibrated.coverage.png"),
    ),
    (
        ("replay", "points.mcap", "--start", "0.05,0,-3", "--noise-px", "0.5", "--seed", "2", "-o", "run.mcap"),
        ("run.mcap", "run.json"),
    ),
)
OUTPUTS = sorted({name for _, names in STEPS for name in names})


def _inputs(folder: Path) -> None:
    folder.mkdir()
    write_camera(UnifiedCamera(160, 120, 1.2, 90.0, 90.0, 79.5, 59.5), folder / "camera.yaml")
    (folder / "short.yaml").write_text(
        "name: short\nstart: [0.0, -1.0, 0.0]\nsegments:\n"
        "  - {kind: straight, length_m: 0.8}\n  - {kind: arc, radius_m: 1.5, angle_deg: 25}\n"
    )
    (folder / "straight.yaml").write_text("name: straight\nsegments:\n  - {kind: straight, length_m: 4.0}\n")
    rng = np.random.default_rng(0)
    landmarks = np.column_stack([rng.uniform(-4, 4, 300), -rng.uniform(0.1, 2.5, 300), rng.uniform(-1, 7, 300)])
    (folder / "points.yaml").write_text(
        yaml.safe_dump(
            {"name": "points", "seed": 0, "ceiling_height_m": 3.0, "landmarks": np.round(landmarks, 3).tolist()}
        )
    )


def _visnav(folder: Path, args: tuple[str, ...], hash_seed: str) -> None:
    env = {**os.environ, "PYTHONHASHSEED": hash_seed, "OPENBLAS_NUM_THREADS": "1"}
    done = subprocess.run(
        [sys.executable, "-m", "visnav_cli.cli.main", *args],
        cwd=folder,
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 0, f"visnav {' '.join(args)} in {folder}:\n{done.stderr}"


@pytest.fixture(scope="module")
def runs(tmp_path_factory) -> tuple[Path, Path]:
    root = tmp_path_factory.mktemp("determinism")
    folders = root / "a", root / "b"
    for folder in folders:
        _inputs(folder)
    for args, _ in STEPS:  # interleaved: the two runs of a step are apart in time
        for folder, hash_seed in zip(folders, ("1", "2")):
            _visnav(folder, args, hash_seed)
    return folders


def test_the_runs_write_the_same_files(runs):
    a, b = runs
    listing = [sorted(str(p.relative_to(folder)) for p in folder.rglob("*")) for folder in runs]
    assert listing[0] == listing[1]
    assert set(OUTPUTS) <= set(listing[0])


@pytest.mark.parametrize("name", OUTPUTS)
def test_output_is_byte_identical(runs, name):
    a, b = (folder / name for folder in runs)
    assert a.stat().st_size > 0
    assert a.read_bytes() == b.read_bytes(), f"{name} differs between two identical runs"
