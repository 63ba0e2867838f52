"""``visnav sweep`` over a grid: the table and summary whatever the number of workers, the
inputs built once per cell, a sweep interrupted and resumed, a run that raises, --keep-runs,
and the seeds and values as given."""

from __future__ import annotations

import csv
import json
import signal
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

import pytest
from cli_asserts import assert_one_line_error
from typer.testing import CliRunner

import visnav_cli.cli.scenario_cmd  # noqa: F401  (registers the commands)
import visnav_cli.evaluation.sweep as sweep_module
from visnav_cli.cli.main import app
from visnav_cli.evaluation.run_file import read_run
from visnav_cli.evaluation.scenario import PointsRecipe
from visnav_cli.evaluation.sweep import _split_values, parse_seeds
from visnav_cli.io.config import load

#: A grid of 4 runs: 2 values of d_min (each its own memory) x 2 controllers (sharing it), 1 seed.
GRID = ("--seeds", "3-3", "--set", "profile.d_min=0.3,0.4", "--set", "replay.controller.kind=rt+,rt")


def visnav(*args: object):
    return CliRunner().invoke(app, [str(a) for a in args])


@pytest.fixture(scope="module")
def grid_run(sweep_scenario, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("grid") / "j1"
    result = visnav("sweep", sweep_scenario, *GRID, "-j", "1", "-o", out)
    assert result.exit_code == 0, result.output
    assert "4 run(s) run, 0 found done" in result.stdout
    return out


def _rows(folder: Path) -> list[dict[str, str]]:
    with (folder / "runs.csv").open(newline="") as f:
        return list(csv.DictReader(f))


def test_the_grid_is_the_product_of_the_settings_and_the_seeds(grid_run):
    rows = _rows(grid_run)
    assert [(r["cell"], r["profile.d_min"], r["replay.controller.kind"], r["seed"]) for r in rows] == [
        ("0", "0.3", "rt+", "3"),
        ("1", "0.3", "rt", "3"),
        ("2", "0.4", "rt+", "3"),
        ("3", "0.4", "rt", "3"),
    ]
    assert all(r["status"] == "completed" and r["keys_reached"] == r["n_keys"] == "3" for r in rows)
    assert len({r["lateral_rms_m"] for r in rows}) == 4  # every cell its own run
    # the inputs: one memory per d_min, shared by both controllers; one stored result per run
    assert len(list((grid_run / "cache").glob("memory-*.mcap"))) == 2
    assert len(list((grid_run / "cache").glob("run-*.json"))) == 4
    summary = (grid_run / "summary.md").read_text()
    assert "| cell | profile.d_min | replay.controller.kind | runs | completed |" in summary
    rms = float(rows[1]["lateral_rms_m"])
    assert f"| 1 | 0.3 | rt | 1 | 100% | 0 | {100 * rms:.2f} | {100 * rms:.2f} | {100 * rms:.2f} |" in summary
    names = {p.name for p in grid_run.iterdir()}
    assert names == {
        "cache",
        "runs.csv",
        "summary.md",
        "box-profile-d_min.png",
        "box-replay-controller-kind.png",
        "heatmap.png",
    }
    assert all((grid_run / name).read_bytes().startswith(b"\x89PNG") for name in names if name.endswith(".png"))


def test_the_table_is_the_same_bytes_with_any_number_of_workers(grid_run, sweep_scenario, tmp_path):
    out = tmp_path / "j2"
    result = visnav("sweep", sweep_scenario, *GRID, "-j", "2", "-o", out)
    assert result.exit_code == 0, result.output
    for name in ("runs.csv", "summary.md"):
        assert (out / name).read_bytes() == (grid_run / name).read_bytes()


def test_a_one_cell_sweep_keeps_its_sweep_json_and_the_same_runs(grid_run, sweep_scenario, tmp_path):
    """Without --set, a sweep writes sweep.json and runs/seed-N.json as before; its runs are the
    grid's runs of the scenario's own values."""
    out = tmp_path / "one"
    result = visnav("sweep", sweep_scenario, "--seeds", "1", "--first-seed", "3", "-o", out)
    assert result.exit_code == 0, result.output
    sweep = json.loads((out / "sweep.json").read_text())
    assert sweep["seeds"] == [3] and "failed" not in sweep
    assert json.loads((out / "runs" / "seed-3.json").read_text())["status"] == "completed"
    # d_min 0.4 and rt+ are the scenario's own: cell 2 of the grid
    assert _rows(out)[0]["lateral_rms_m"] == _rows(grid_run)[2]["lateral_rms_m"]


def _records(cache: Path) -> dict[str, int]:
    return {p.name: p.stat().st_mtime_ns for p in cache.glob("run-*.json")}


def test_ctrl_c_stops_a_sweep_and_keeps_the_results_it_stored(sweep_scenario, tmp_path):
    out = tmp_path / "stopped"
    command = [sys.executable, "-m", "visnav_cli.cli.main", "sweep", str(sweep_scenario), *GRID, "-o", str(out)]
    # Ctrl-C as at a terminal: the default disposition, whatever the test process inherited
    restore = lambda: signal.signal(signal.SIGINT, signal.SIG_DFL)  # noqa: E731
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=restore)
    deadline = time.monotonic() + 120
    while not (out / "cache").exists() and process.poll() is None and time.monotonic() < deadline:
        time.sleep(0)
    process.send_signal(signal.SIGINT)  # once the sweep has begun: its inputs are being built
    _, stderr = process.communicate(timeout=60)
    assert process.returncode == 130 and stderr.strip().endswith("visnav: interrupted"), stderr
    assert len(_records(out / "cache")) < 4 and not (out / "runs.csv").exists()


def test_an_interrupted_sweep_resumed_runs_only_what_is_left(grid_run, sweep_scenario, tmp_path):
    """A sweep stopped after 2 of its 4 runs (the state Ctrl-C leaves: the stored results of the
    runs that ended, no table) runs only the other 2 when it is started again."""
    out = tmp_path / "resumed"
    assert visnav("sweep", sweep_scenario, *GRID, "-o", out).exit_code == 0
    stored = sorted(_records(out / "cache"))
    for name in stored[2:]:
        (out / "cache" / name).unlink()
    for name in ("runs.csv", "summary.md"):
        (out / name).unlink()
    done = _records(out / "cache")
    result = visnav("sweep", sweep_scenario, *GRID, "-o", out)
    assert result.exit_code == 0, result.output
    assert "2 run(s) run, 2 found done" in result.stdout
    after = _records(out / "cache")
    assert len(after) == 4 and all(after[name] == stamp for name, stamp in done.items())  # not run again
    assert (out / "runs.csv").read_bytes() == (grid_run / "runs.csv").read_bytes()


def test_a_run_that_raises_is_recorded_as_failed_and_the_sweep_finishes(sweep_scenario, tmp_path, monkeypatch):
    real = sweep_module.replay_scenario

    def crashes_on_seed_1(scenario, scene, cache, seed, *args):
        if seed == 1:
            raise RuntimeError("injected crash")
        return real(scenario, scene, cache, seed, *args)

    monkeypatch.setattr(sweep_module, "replay_scenario", crashes_on_seed_1)
    out = tmp_path / "out"
    result = visnav("sweep", sweep_scenario, "--seeds", "0-2", "-o", out)
    assert result.exit_code == 1, result.output
    assert result.stderr == (
        "visnav: error: 1 of 3 runs failed (cell 0 seed 1: RuntimeError: injected crash); runs.csv has each one's error\n"
    )
    rows = _rows(out)
    assert [(r["seed"], r["status"], r["error"]) for r in rows] == [
        ("0", "completed", ""),
        ("1", "failed", "RuntimeError: injected crash"),
        ("2", "completed", ""),
    ]
    assert rows[1]["lateral_rms_m"] == "" and rows[0]["lateral_rms_m"] != ""
    assert "- cell 0, seed 1: RuntimeError: injected crash" in (out / "summary.md").read_text()
    sweep = json.loads((out / "sweep.json").read_text())
    assert sweep["seeds"] == [0, 2] and sweep["failed"] == [{"seed": 1, "error": "RuntimeError: injected crash"}]
    assert sorted(p.name for p in (out / "runs").iterdir()) == ["seed-0.json", "seed-2.json"]
    monkeypatch.setattr(sweep_module, "replay_scenario", real)  # the crash fixed: the next sweep runs seed 1 only
    result = visnav("sweep", sweep_scenario, "--seeds", "0-2", "-o", out)
    assert result.exit_code == 0, result.output
    assert "1 run(s) run, 2 found done" in result.stdout
    assert [r["status"] for r in _rows(out)] == ["completed"] * 3


def test_a_task_past_the_timeout_is_recorded_as_failed(sweep_scenario, tmp_path):
    """The pool's workers: a task longer than --run-timeout is stopped and its runs recorded as
    failed, its worker replaced, and the other runs go on. The 54 m paper loop's memory and run
    together take several seconds, so its task is stopped in one stage or the other (which one
    depends on the machine); the short path's memory and run take a fraction of a second."""
    out, short = tmp_path / "out", sweep_scenario.parent / "short.yaml"
    paths = f"path=paper-loop,{short}"
    result = visnav(
        "sweep", sweep_scenario, "--seeds", "0-0", "--set", paths, "--run-timeout", "2", "-j", "2", "-o", out
    )
    assert result.exit_code == 1, result.output
    rows = _rows(out)
    assert [(r["path"], r["seed"], r["status"]) for r in rows] == [
        ("paper-loop", "0", "failed"),
        (str(short), "0", "completed"),
    ]
    assert rows[0]["error"] in ("building its memory: timed out after 2 s", "timed out after 2 s")
    assert result.stderr == (
        f"visnav: error: 1 of 2 runs failed (cell 0 seed 0: {rows[0]['error']}); runs.csv has each one's error\n"
    )


def test_a_memory_that_fails_to_build_fails_the_runs_that_need_it(sweep_scenario, tmp_path, monkeypatch):
    """A memory's building that raises: every run on that memory is recorded as failed, its error
    naming the stage, and the runs on other memories go on."""
    real = sweep_module.scenario_inputs

    def fails_for_d_min_03(scenario, *args):
        if scenario.profile.d_min == 0.3:
            raise RuntimeError("injected build failure")
        return real(scenario, *args)

    monkeypatch.setattr(sweep_module, "scenario_inputs", fails_for_d_min_03)
    out = tmp_path / "out"
    result = visnav("sweep", sweep_scenario, "--seeds", "0-1", "--set", "profile.d_min=0.3,0.4", "-o", out)
    assert result.exit_code == 1, result.output
    error = "building its memory: RuntimeError: injected build failure"
    assert f"2 of 4 runs failed (cell 0 seed 0: {error})" in result.stderr
    assert [(r["cell"], r["seed"], r["status"], r["error"]) for r in _rows(out)] == [
        ("0", "0", "failed", error),
        ("0", "1", "failed", error),
        ("1", "0", "completed", ""),
        ("1", "1", "completed", ""),
    ]


def test_keep_runs_writes_each_run_file(sweep_scenario, tmp_path):
    out = tmp_path / "out"
    result = visnav(
        "sweep", sweep_scenario, "--seeds", "0-1", "--set", "profile.d_min=0.3,0.4", "--keep-runs", "-o", out
    )
    assert result.exit_code == 0, result.output
    rows = _rows(out)
    files = sorted(p.name for p in (out / "runs").iterdir())
    assert files == [f"cell-{c}-seed-{s}.mcap" for c in (0, 1) for s in (0, 1)]
    run = read_run(out / "runs" / "cell-1-seed-0.mcap")
    assert repr(run.summary.lateral_rms_m) == rows[2]["lateral_rms_m"] and run.summary.seed == 0
    (out / "runs" / "cell-1-seed-0.mcap").unlink()  # a kept run lost: run again, the others found done
    result = visnav(
        "sweep", sweep_scenario, "--seeds", "0-1", "--set", "profile.d_min=0.3,0.4", "--keep-runs", "-o", out
    )
    assert "1 run(s) run, 3 found done" in result.stdout and (out / "runs" / "cell-1-seed-0.mcap").exists()


def test_ray_not_installed_is_one_line(sweep_scenario, tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)  # import ray raises ImportError
    out = tmp_path / "out"
    result = visnav("sweep", sweep_scenario, "--seeds", "1", "--executor", "ray", "-o", out)
    assert_one_line_error(result, "--executor ray needs Ray, which is not installed: pip install 'visnav[ray]'", out)


def test_seeds_are_a_count_or_a_range(sweep_scenario):
    scenario = load(sweep_module.Scenario, sweep_scenario)
    assert parse_seeds(None, scenario, None) == tuple(range(20))  # sweep_seeds from the scenario's seed
    assert parse_seeds("3", scenario, 5) == (5, 6, 7)
    assert parse_seeds("0-99", scenario, None) == tuple(range(100))
    assert parse_seeds("4-4", scenario, None) == (4,)


def test_values_split_at_the_commas_outside_brackets():
    assert _split_values("-0.5,-1, -1.5") == ["-0.5", "-1", "-1.5"]
    assert _split_values("[0.1, 5],[0, 0]") == ["[0.1, 5]", "[0, 0]"]
    assert _split_values("{kind: rt}, {kind: rt+}") == ["{kind: rt}", "{kind: rt+}"]


def test_an_images_grid_records_its_teach_log_once_for_every_profile(tmp_path, small_camera, short_path):
    """Two values of d_min: two memories, profiled from one teach log and its key images, built
    by one task (so that two workers never record the same log)."""
    scenario = tmp_path / "tiny.yaml"
    scenario.write_text(
        f"name: tiny\nworld: room\npath: {short_path}\ncamera: {small_camera}\n"
        "images: {fps: 5.0, min_shared: 40}\nprofile: {d_min: 0.1}\nmemory_seed: 0\n"
    )
    out = tmp_path / "out"
    result = visnav("sweep", scenario, "--seeds", "0-0", "--set", "profile.d_min=0.1,0.2", "-j", "2", "-o", out)
    assert result.exit_code == 0, result.output
    kinds = sorted(p.name.split("-")[0] for p in (out / "cache").glob("*.mcap"))
    assert kinds == ["keys", "memory", "memory", "teach"]
    assert [(r["status"] != "failed", r["error"]) for r in _rows(out)] == [(True, ""), (True, "")]  # both ran
    scenario_ = load(sweep_module.Scenario, scenario)
    scene = sweep_module.load_scene(scenario_.world, scenario_.path, scenario_.camera)
    tasks = [
        sweep_module.RunTask(replace(scenario_, profile=replace(scenario_.profile, d_min=d)), scene, 0, None, False, "")
        for d in (0.1, 0.2)
    ]
    assert [len(g) for g in sweep_module.build_groups(tasks)] == [2]
    points = [replace(t, scenario=replace(t.scenario, images=None, points=PointsRecipe())) for t in tasks]
    assert [len(g) for g in sweep_module.build_groups(points)] == [1, 1]  # a points memory shares nothing
