"""bench/raycast.py, the plain per-pixel ray cast bench_render times the renderer against: it
draws the renderer's image of the same world (to the texture level picked per pixel)."""

from __future__ import annotations

import sys

import numpy as np
import pytest

from visnav_cli.camera.unified import UnifiedCamera
from visnav_cli.io.config import REPO_ROOT, load
from visnav_cli.sim.paths import PathSpec, build_path
from visnav_cli.sim.render import Renderer
from visnav_cli.sim.world import WorldSpec

sys.path.insert(0, str(REPO_ROOT / "bench"))
from raycast import PlainRayCast


@pytest.mark.parametrize("s_m", [0.0, 17.0, 40.0])
def test_the_plain_cast_draws_the_renderers_image(s_m):
    world = load(WorldSpec, REPO_ROOT / "configs" / "worlds" / "paper-loop.yaml")  # walls, boxes with lids
    pose = build_path(load(PathSpec, REPO_ROOT / "configs" / "paths" / "paper-loop.yaml")).poses_at(np.array([s_m]))[0]
    camera = UnifiedCamera(200, 150, 1.2, 80.0, 80.0, 99.5, 74.5)
    ours, plain = Renderer(world, camera).render(pose), PlainRayCast(world, camera).render(pose)
    mask = camera.valid_mask()
    diff = np.abs(ours.astype(int) - plain.astype(int))[mask]
    assert np.mean(diff <= 10) >= 0.95 and np.median(diff) <= 2
    assert np.all(plain[~mask] == 0) and plain[mask].std() > 10  # a textured image, black off the mask
