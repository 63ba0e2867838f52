"""The core (camera, features, geometry, perception, memory, control, frames) imports neither the
simulator, nor the I/O and CLI layers, nor typer, mcap or yaml: it runs on a robot as it is."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

import visnav_cli

CORE = ("arrays", "camera", "control", "errors", "features", "frames", "geometry", "memory", "perception")
FORBIDDEN = ("visnav_cli.sim", "visnav_cli.io", "visnav_cli.cli", "typer", "mcap", "mcap_ros2", "yaml", "rosbags")


def _imports(module: str) -> set[str]:
    tree = ast.parse((Path(visnav_cli.__file__).parent / f"{module}.py").read_text(encoding="utf-8"))
    names = set()
    for node in ast.walk(tree):  # function-level imports count too
        if isinstance(node, ast.Import):
            names |= {alias.name for alias in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module:
            names.add(node.module)
    return names


@pytest.mark.parametrize("module", CORE)
def test_the_core_does_not_import_the_edges(module):
    bad = sorted(n for n in _imports(module) if any(n == f or n.startswith(f + ".") for f in FORBIDDEN))
    assert not bad, f"visnav_cli.{module} imports {bad}"
