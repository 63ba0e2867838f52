"""Every ``--camera`` command takes the Kannala-Brandt, double sphere, EUCM and equirectangular models: a teach
log rendered through each, a memory built from it and replayed in images mode, a points
memory replayed, chessboard views through Kannala-Brandt calibrated with ``--model fisheye``;
a camera model that is not central is one line and exit 2."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

from tests.cli.cli_asserts import assert_one_line_error
from visnav_cli.camera.equirectangular import EquirectangularCamera
from visnav_cli.camera.kannala_brandt import KannalaBrandtCamera
from visnav_cli.camera.unified import ray_disagreement_px
from visnav_cli.cli.main import app
from visnav_cli.evaluation.run_file import read_run
from visnav_cli.io.camera_files import read_camera, write_camera
from visnav_cli.io.config import load, resolve_preset, to_plain
from visnav_cli.io.mcap_read import camera_from_camera_info, iter_images, iter_messages
from visnav_cli.io.memory_file import read_memory
from visnav_cli.sim.paths import PathSpec, build_path
from visnav_cli.sim.world import WorldSpec
from visnav_cli.sim.worldgen import landmarks_around_path

pytestmark = pytest.mark.numeric  # images-mode pipelines and a calibration through each model

MODELS = ["kannala-brandt", "double-sphere", "eucm", "equirectangular"]


def visnav(*args: object):
    return CliRunner().invoke(app, [str(a) for a in args])


def small(name: str, path: Path) -> Path:
    """The model's 748x480 preset scaled to 160x104 (the same field of view), written to ``path``;
    the equirectangular preset at 256x128 (the whole sphere)."""
    if name == "equirectangular":
        write_camera(EquirectangularCamera(256, 128), path)
        return path
    camera, s = read_camera(f"{name}-748x480"), 160 / 748
    write_camera(
        replace(camera, width=160, height=104, fx=camera.fx * s, fy=camera.fy * s, cx=camera.cx * s, cy=camera.cy * s),
        path,
    )  # type: ignore[type-var]
    return path


@pytest.mark.parametrize("name", MODELS)
def test_teach_renders_through_the_model_and_build_memory_and_replay_take_it(tmp_path, short_path, name):
    camera_file = small(name, tmp_path / f"{name}.yaml")
    teach, memory, run = tmp_path / "teach.mcap", tmp_path / "memory.mcap", tmp_path / "run.mcap"
    args = (
        "--world",
        "room",
        "--path",
        short_path,
        "--camera",
        camera_file,
        "-o",
        teach,
        "--fps",
        "3",
        "--image-encoding",
        "png",
    )
    result = visnav("simulate", "teach", *args)
    assert result.exit_code == 0, result.output
    camera = read_camera(camera_file)
    [info, *_] = [m.msg for m in iter_messages(teach, ["/camera/camera_info"])]
    assert camera_from_camera_info(info) == camera
    mask = camera.valid_mask()
    frames = list(iter_images(teach))
    assert len(frames) >= 10
    for frame in frames[::4]:  # the world inside the model's image, black outside it
        assert frame.gray.shape == mask.shape and frame.gray[mask].std() > 10.0
        assert frame.gray[~mask].max(initial=0) == 0
    result = visnav("build-memory", teach, "-o", memory, "--camera", camera_file, "--min-shared", "20")
    assert result.exit_code == 0, result.output
    built = read_memory(memory)
    assert built.camera == camera and len(built.keys) >= 2
    assert visnav("profile", memory, "--d-min", "0.3").exit_code == 0
    result = visnav("replay", memory, "-o", run)  # images mode: rendered through the model, matched, steered
    assert result.exit_code == 0, result.output
    summary = read_run(run).summary
    assert summary.mode == "images" and summary.completed and summary.lateral_rms_m < 0.05


@pytest.fixture(scope="module")
def landmarks(tmp_path_factory) -> Path:
    room_loop = build_path(load(PathSpec, resolve_preset("room-loop", "paths")))
    points = landmarks_around_path(room_loop, np.random.default_rng(0))
    path = tmp_path_factory.mktemp("world") / "world.yaml"
    path.write_text(
        yaml.safe_dump(to_plain(WorldSpec("room-points", 0, 2.6, landmarks=tuple(map(tuple, points.tolist())))))
    )
    return path


@pytest.mark.parametrize("name", MODELS)
def test_points_memory_and_replay_through_the_model_complete(tmp_path, landmarks, name):
    camera_file, memory, run = small(name, tmp_path / f"{name}.yaml"), tmp_path / "memory.mcap", tmp_path / "run.mcap"
    result = visnav(
        "simulate", "memory", "--world", landmarks, "--path", "room-loop", "--camera", camera_file, "-o", memory
    )
    assert result.exit_code == 0, result.output
    assert read_memory(memory).camera == read_camera(camera_file)
    result = visnav("replay", memory, "-o", run)
    assert result.exit_code == 0, result.output
    summary = read_run(run).summary
    assert summary.mode == "points" and summary.completed and summary.lateral_rms_m < 0.1


def test_a_camera_model_that_is_not_central_is_one_line(tmp_path, short_path):
    camera_file, out = tmp_path / "cam.yaml", tmp_path / "teach.mcap"
    camera_file.write_text("cam0:\n  camera_model: scaramuzza\n  intrinsics: [1, 2, 3]\n  resolution: [160, 120]\n")
    assert_one_line_error(
        visnav("simulate", "teach", "--world", "room", "--path", short_path, "--camera", camera_file, "-o", out),
        "unsupported camera_model 'scaramuzza' (visnav takes the central models omni, pinhole, ds, eucm, equirectangular)",
        out,
    )


def test_simulate_calibration_through_kannala_brandt_and_calibrate_model_fisheye(tmp_path):
    views, out = tmp_path / "views", tmp_path / "camera.yaml"
    result = visnav("simulate", "calibration", "--camera", "kannala-brandt-748x480", "-o", views, "--views", "10")
    assert result.exit_code == 0, result.output
    assert "--model fisheye" in result.stdout
    truth = read_camera(views / "true-camera.yaml")
    assert truth == read_camera("kannala-brandt-748x480")
    result = visnav(
        "calibrate", *sorted(views.glob("view_*.png")), "--model", "fisheye", "--format", "opencv", "-o", out
    )
    assert result.exit_code == 0, result.output
    assert "fisheye model from" in result.stdout and "  fx " in result.stdout and "  k1 " in result.stdout
    assert "camera_model: fisheye" in out.read_text()
    found = read_camera(out)
    assert isinstance(found, KannalaBrandtCamera) and (tmp_path / "camera.coverage.png").exists()
    assert ray_disagreement_px(truth, found) < 0.1
