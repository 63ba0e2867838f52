"""The grid of a sweep: every seed of every cell, or paired (cell i with seed i only); the keys its
results are stored under."""

from __future__ import annotations

import os
import subprocess
import sys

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


#: The names a sweep stores a run's result and its memory under, printed by a process of its own.
_KEYS = (
    "from pathlib import Path; "
    "from visnav_cli.evaluation.pipeline import memory_file; "
    "from visnav_cli.evaluation.scenario import Scenario; "
    "from visnav_cli.evaluation.sweep import RunTask, run_key; "
    "from visnav_cli.io.config import REPO_ROOT, load; "
    "from visnav_cli.io.scene import load_scene; "
    "s = load(Scenario, REPO_ROOT / 'configs' / 'scenarios' / 'sim1-rtplus.yaml'); "
    "scene = load_scene(s.world, s.path, s.camera); "
    "print(run_key(RunTask(s, scene, 3, None, False, 'seed 3')), memory_file(s, scene, Path(), 3).name)"
)


def test_the_stored_results_keys_are_the_same_on_any_cpu():
    """A sweep finds a run's stored result, and a worker its memory, by a key of the scenario, its
    files' text, the seed and visnav's source: nothing a machine computes, so a process with
    another OpenBLAS kernel and without OpenCV's AVX2/FMA3 code names them alike (a resumed sweep
    reads back what other machines ran, whatever their last bits). Both names come from fresh
    processes, one a moment after the other: this process's code digest is the source as it was
    when first asked (functools.cache), and the files may have changed since."""
    settings = ("OPENBLAS_CORETYPE", "OPENCV_CPU_DISABLE")
    plain = {k: v for k, v in os.environ.items() if k not in settings}
    names = [
        subprocess.run(
            [sys.executable, "-c", _KEYS], capture_output=True, text=True, env=env, check=True, timeout=120
        ).stdout.split()
        for env in (plain, {**plain, "OPENBLAS_CORETYPE": "Sandybridge", "OPENCV_CPU_DISABLE": "AVX2,FMA3"})
    ]
    assert len(names[0]) == 2 and names[0][1].endswith(".mcap"), names[0]
    assert names[1] == names[0]
