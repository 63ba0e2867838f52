"""The inputs of a simulation: world, path and camera files (or presets), with their texts."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TypeVar

import yaml

from visnav_cli.camera.model import CentralCamera
from visnav_cli.errors import ConfigError, VisnavError
from visnav_cli.io.camera_files import MountSpec, load_camera, with_mount
from visnav_cli.io.config import build, load_preset, parse_yaml, to_plain
from visnav_cli.memory.visual_memory import VisualMemory
from visnav_cli.sim.paths import PathSpec
from visnav_cli.sim.world import WorldSpec


@dataclass(frozen=True)
class Scene:
    """A world, a path and a camera, and the files' texts keyed ``world.yaml``, ``path.yaml``,
    ``camera.yaml`` (logs attach them so that they are self-contained)."""

    world: WorldSpec
    path: PathSpec
    camera: CentralCamera
    texts: dict[str, str]


def load_scene(world: str, path: str, camera: str, mount: MountSpec = None) -> Scene:
    """Load each of ``world``, ``path`` and ``camera`` from a file or a ``configs/`` preset; the
    camera remounted by ``mount`` (``--mount``) when given, its text then saying so."""
    world_spec, world_text = load_preset(WorldSpec, world, "worlds")
    path_spec, path_text = load_preset(PathSpec, path, "paths")
    cam, camera_text = with_mount(*load_camera(camera), mount, camera)
    texts = {"world.yaml": world_text, "path.yaml": path_text, "camera.yaml": camera_text}
    return Scene(world_spec, path_spec, cam, texts)


def spec_text(spec: WorldSpec | PathSpec) -> str:
    """A world or path file's text for ``spec`` (it reads back as the same spec)."""
    return yaml.safe_dump(to_plain(spec), sort_keys=False, default_flow_style=None, width=10**6)


def memory_scene(
    memory: VisualMemory, memory_path: Path, world: str | None = None, path: str | None = None
) -> tuple[WorldSpec, PathSpec, list[str]]:
    """The world and the taught path a memory repeats in: ``world`` and ``path`` (files or
    presets) where given, else the memory's ``world.yaml`` and ``path.yaml`` attachments.

    Returns them with a warning line for each given one that differs from the attachment (the
    memory was made elsewhere). Raises ConfigError when neither is there.
    """
    warnings: list[str] = []
    world_spec = _from_memory(WorldSpec, world, "worlds", memory, memory_path, "--world", warnings)
    path_spec = _from_memory(PathSpec, path, "paths", memory, memory_path, "--path", warnings)
    return world_spec, path_spec, warnings


def memory_path_spec(memory: VisualMemory, memory_path: Path) -> PathSpec | None:
    """The taught path of the memory's ``path.yaml`` attachment; None when it has none (a memory
    of a real robot's log). Raises ConfigError when the attachment does not read."""
    if "path.yaml" not in memory.attachments:
        return None
    return _from_memory(PathSpec, None, "paths", memory, memory_path, "--path", [])


#: A spec a memory records as an attachment.
Spec = TypeVar("Spec", WorldSpec, PathSpec)


def _from_memory(
    cls: type[Spec],
    given: str | None,
    kind: str,
    memory: VisualMemory,
    memory_path: Path,
    option: str,
    warnings: list[str],
) -> Spec:
    """A world or path spec from ``given`` (file or preset), else from the memory's attachment;
    a given one that differs from the attachment adds a line to ``warnings``."""
    name = f"{kind[:-1]}.yaml"
    source = f"{memory_path} ({name} attachment)"

    def recorded() -> Spec:
        text = memory.attachments[name].decode("utf-8", errors="replace")
        return build(cls, parse_yaml(text, source), source)

    if given is None:
        if name not in memory.attachments:
            raise ConfigError(f"{memory_path} has no {name} attachment: pass {option}")
        return recorded()
    spec = load_preset(cls, given, kind)[0]
    try:  # an option replaces an attachment that does not read: nothing to compare with
        made_in = recorded() if name in memory.attachments else spec
    except VisnavError:
        made_in = spec
    if spec != made_in:
        other = f"{made_in.name!r}" if made_in.name != spec.name else f"also {spec.name!r}, but other contents"
        warnings.append(
            f"{option} {given} is not the {kind[:-1]} the memory was made in ({other}, its {name} "
            f"attachment): the replay ran in {spec.name!r}, and its errors are against this {kind[:-1]}"
        )
    return spec
