"""The core (camera, vision, control, memory and the shared frames, arrays, errors, compiled
(numba's kernels) and prefetch) imports neither the simulator, the evaluation, the I/O and CLI layers, nor typer, mcap or
yaml: it runs on a robot as it is. Inside it the arrows run one way: camera <- vision <- control <-
memory."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

import visnav_cli

PACKAGE = Path(visnav_cli.__file__).parent
CORE = ("camera", "vision", "control", "memory", "arrays.py", "compiled.py", "errors.py", "frames.py", "prefetch.py")
FORBIDDEN = (
    "visnav_cli.sim",
    "visnav_cli.evaluation",
    "visnav_cli.io",
    "visnav_cli.cli",
    "typer",
    "mcap",
    "mcap_ros2",
    "yaml",
    "rosbags",
)
#: What each core package may not import: the packages downstream of it.
DOWNSTREAM = {
    "camera": ("visnav_cli.vision", "visnav_cli.control", "visnav_cli.memory"),
    "vision": ("visnav_cli.control", "visnav_cli.memory"),
    "control": ("visnav_cli.memory",),
    "memory": (),
}


def _modules(entry: str) -> list[Path]:
    path = PACKAGE / entry
    return sorted(path.rglob("*.py")) if path.is_dir() else [path]


def _imports(source: Path) -> set[str]:
    tree = ast.parse(source.read_text(encoding="utf-8"))
    names = set()
    for node in ast.walk(tree):  # function-level imports count too
        if isinstance(node, ast.Import):
            names |= {alias.name for alias in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module:
            names.add(node.module)
    return names


def _bad(source: Path, forbidden: tuple[str, ...]) -> list[str]:
    return sorted(n for n in _imports(source) if any(n == f or n.startswith(f + ".") for f in forbidden))


@pytest.mark.parametrize("entry", CORE)
def test_the_core_does_not_import_the_edges(entry):
    for source in _modules(entry):
        assert not _bad(source, FORBIDDEN), f"{source.relative_to(PACKAGE)} imports {_bad(source, FORBIDDEN)}"


@pytest.mark.parametrize("package", DOWNSTREAM)
def test_the_core_packages_import_only_upstream(package):
    for source in _modules(package):
        bad = _bad(source, DOWNSTREAM[package])
        assert not bad, f"{source.relative_to(PACKAGE)} imports {bad}, downstream of {package}"


#: The edge layers: the simulator stands in for the robot and its world (the core's user, never
#: the evaluation's or the files'), and nothing below the CLI imports it.
EDGES = {
    "sim": ("visnav_cli.evaluation", "visnav_cli.io", "visnav_cli.cli"),
    "io": ("visnav_cli.evaluation", "visnav_cli.cli"),
    "evaluation": ("visnav_cli.cli",),
}


@pytest.mark.parametrize("package", EDGES)
def test_the_edges_import_only_downwards(package):
    for source in _modules(package):
        bad = _bad(source, EDGES[package])
        assert not bad, f"{source.relative_to(PACKAGE)} imports {bad}"


def test_every_module_is_in_a_layer():
    edges = {"sim", "evaluation", "io", "cli", "presets", "__init__.py"}
    top = {p.name for p in PACKAGE.iterdir() if p.name != "__pycache__" and (p.is_dir() or p.suffix == ".py")}
    assert top <= set(CORE) | edges, sorted(top - set(CORE) - edges)
