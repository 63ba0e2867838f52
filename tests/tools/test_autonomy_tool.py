"""tools/autonomy.py on a small part: runs until the distance is driven, resumes from its cache,
measures each run from its file, and writes its table, figure and document section."""

from __future__ import annotations

import csv
import importlib.util
import sys

import pytest

from visnav_cli.evaluation.autonomy import AutonomyPart, Fault, PathChoice
from visnav_cli.evaluation.executors import LocalExecutor
from visnav_cli.evaluation.run_file import read_run
from visnav_cli.io.config import REPO_ROOT

sys.path.insert(0, str(REPO_ROOT / "tools"))
_spec = importlib.util.spec_from_file_location("autonomy_tool", REPO_ROOT / "tools" / "autonomy.py")
autonomy = importlib.util.module_from_spec(_spec)
sys.modules["autonomy_tool"] = autonomy  # (its dataclasses look their module up)
_spec.loader.exec_module(autonomy)

SCENARIO = """\
name: small
world: corridor
path: room-loop
camera: paper-sim
points: {spacing_m: 1.0, noise_px: 0.5, landmarks: around-path}
profile: {v_min: 0.3, v_max: 0.4, d_min: 0.8}
replay:
  controller: {kind: rt+}
  noise_px: 0.5
"""


@pytest.fixture(scope="module")
def ran(tmp_path_factory):
    folder = tmp_path_factory.mktemp("autonomy")
    (folder / "small.yaml").write_text(SCENARIO)
    part = AutonomyPart(
        name="small",
        scenario=str(folder / "small.yaml"),
        km=0.025,
        paths=(PathChoice("room-loop"),),
        generated_share=0.5,
        generated_length_m=(8.0, 10.0),
        start_left_m=0.2,
        start_heading_deg=5.0,
        faults=(Fault("outliers", 0.5, {"replay.faults.outlier_fraction": (0.0, 0.2)}),),
    )
    executor = LocalExecutor(1)
    draws, distances, records = autonomy.run_part(part, folder / "out", executor, None)
    return part, folder / "out", executor, draws, distances, records


def test_runs_are_added_until_the_distance_is_driven(ran):
    part, out, _, draws, distances, records = ran
    driven = [d.driven_m for d in distances]
    assert sum(driven) >= 25.0 > sum(driven[:-1])  # the last one was needed (no run fails here)
    assert [r["seed"] for r in records] == [d.seed for d in draws] == list(range(len(draws)))
    assert sorted(p.name for p in (out / "scenarios").iterdir()) == sorted(f"run-{d.seed}.yaml" for d in draws)
    generated = [d for d in draws if d.generated is not None]
    assert all((out / "inputs" / f"generated-{d.generated}.yaml").exists() for d in generated)


def test_each_run_is_measured_from_its_file(ran):
    _, out, _, draws, distances, _ = ran
    for i, d in enumerate(distances):
        run = read_run(out / "runs" / f"cell-{i}-seed-{draws[i].seed}.mcap")
        assert d.status == run.summary.status
        assert d.lateral_max_m == pytest.approx(run.summary.lateral_max_m, abs=0.005)
        assert (d.remaining_m == 0.0) == run.summary.completed
        if run.summary.completed:  # it drove about its path (it started up to 0.2 m off it)
            path_m = float(((run.taught_xz[1:] - run.taught_xz[:-1]) ** 2).sum(axis=1).__pow__(0.5).sum())
            assert d.driven_m == pytest.approx(path_m, rel=0.1)


def test_a_resumed_part_runs_nothing_again(ran):
    part, out, executor, draws, distances, _ = ran
    stamps = {p.name: p.stat().st_mtime_ns for p in (out / "runs").iterdir()}
    again = autonomy.run_part(part, out, executor, None)
    assert again[0] == draws and again[1] == distances
    assert {p.name: p.stat().st_mtime_ns for p in (out / "runs").iterdir()} == stamps


def test_the_table_figure_and_section(ran, tmp_path):
    part, _, _, draws, distances, _ = ran
    autonomy.runs_csv(draws, distances, tmp_path / "runs.csv")
    rows = list(csv.DictReader((tmp_path / "runs.csv").open()))
    assert [int(r["seed"]) for r in rows] == [d.seed for d in draws]
    assert [float(r["driven_m"]) for r in rows] == pytest.approx([d.driven_m for d in distances], abs=1e-3)
    pooled = autonomy.pool(part, draws, distances)
    autonomy.figure(part, pooled, tmp_path / "small.png")
    assert (tmp_path / "small.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    text = autonomy.section(part, "points", pooled, 12.0, "small.png")
    a = pooled.autonomy
    assert a.runs == len(draws) and f"| {a.runs} | {a.completed} |" in text
    assert "![small.png](autonomy/small.png)" in text and "| outliers |" in text
