"""The inputs of a simulation: world, path and camera files (or presets), with their texts."""

from __future__ import annotations

from dataclasses import dataclass

import yaml

from visnav_cli.camera.unified import UnifiedCamera
from visnav_cli.io.camera_files import load_camera
from visnav_cli.io.config import load_preset, to_plain
from visnav_cli.sim.paths import PathSpec
from visnav_cli.sim.world import WorldSpec


@dataclass(frozen=True)
class Scene:
    """A world, a path and a camera, and the files' texts keyed ``world.yaml``, ``path.yaml``,
    ``camera.yaml`` (logs attach them so that they are self-contained)."""

    world: WorldSpec
    path: PathSpec
    camera: UnifiedCamera
    texts: dict[str, str]


def load_scene(world: str, path: str, camera: str) -> Scene:
    """Load each of ``world``, ``path`` and ``camera`` from a file or a ``configs/`` preset."""
    world_spec, world_text = load_preset(WorldSpec, world, "worlds")
    path_spec, path_text = load_preset(PathSpec, path, "paths")
    cam, camera_text = load_camera(camera)
    texts = {"world.yaml": world_text, "path.yaml": path_text, "camera.yaml": camera_text}
    return Scene(world_spec, path_spec, cam, texts)


def world_text(world: WorldSpec) -> str:
    """A world file's text for ``world`` (it reads back as the same WorldSpec)."""
    return yaml.safe_dump(to_plain(world), sort_keys=False, default_flow_style=None, width=10**6)
