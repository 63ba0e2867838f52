"""The grid of a sweep: every seed of every cell, or paired (cell i with seed i only)."""

from __future__ import annotations

import pytest

from visnav_cli.errors import ConfigError
from visnav_cli.evaluation.scenario import Scenario
from visnav_cli.evaluation.sweep import Cell, Grid
from visnav_cli.io.config import REPO_ROOT, load
from visnav_cli.io.scene import load_scene

SCENARIO = load(Scenario, REPO_ROOT / "configs" / "scenarios" / "sim1-rtplus.yaml")
SCENE = load_scene(SCENARIO.world, SCENARIO.path, SCENARIO.camera)
CELLS = tuple(Cell(i, (), SCENARIO, SCENE) for i in range(3))


def test_a_grid_runs_every_seed_of_every_cell():
    runs = Grid("g", (), CELLS[:2], (5, 6)).runs()
    assert [(c.index, s) for c, s in runs] == [(0, 5), (0, 6), (1, 5), (1, 6)]


def test_a_paired_grid_runs_each_cell_with_its_own_seed():
    runs = Grid("g", (), CELLS, (7, 3, 9), paired=True).runs()
    assert [(c.index, s) for c, s in runs] == [(0, 7), (1, 3), (2, 9)]
    with pytest.raises(ConfigError, match="a paired grid needs a seed per cell, got 2 for 3"):
        Grid("g", (), CELLS, (7, 3), paired=True)
