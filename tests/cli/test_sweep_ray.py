"""``visnav sweep --executor ray`` against a Ray started here (2 CPUs): the same table as the local
executor's, with the memories handed over through the object store or through a cache folder the
workers share. The same runs, their figures within the tolerances of :mod:`sweep_tables`: a
cluster's machines need not give the same last bits (and the workers' own cache folder may hold
memories that another OpenBLAS kernel or OpenCV build made)."""

from __future__ import annotations

import logging
import subprocess
import sys
from pathlib import Path

import pytest
from sweep_tables import assert_same_runs_csv, assert_same_tables
from typer.testing import CliRunner

import visnav_cli.cli.scenario_cmd  # noqa: F401  (registers the commands)
from visnav_cli.cli.main import app

pytestmark = pytest.mark.numeric  # the tables' figures pass through LAPACK

ray = pytest.importorskip("ray", reason="Ray is not installed (pip install -e '.[ray]'): the ray executor is untested")

#: 2 values of d_min x 2 seeds: 4 runs, each with a memory of its own.
GRID = ("--seeds", "0-1", "--set", "profile.d_min=0.3,0.4")


def visnav(*args: object):
    return CliRunner().invoke(app, [str(a) for a in args])


@pytest.fixture(scope="module")
def local_ray():
    """One Ray for the module (its start-up takes seconds); the sweeps join it as it is."""
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False, logging_level=logging.ERROR)
    yield
    ray.shutdown()


@pytest.fixture(scope="module")
def local_table(sweep_scenario, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("local") / "out"
    result = visnav("sweep", sweep_scenario, *GRID, "-o", out)
    assert result.exit_code == 0, result.output
    return out


def test_ray_gives_the_local_table_through_the_object_store(local_ray, local_table, sweep_scenario, tmp_path):
    out = tmp_path / "ray"
    result = visnav("sweep", sweep_scenario, *GRID, "--executor", "ray", "-o", out)
    assert result.exit_code == 0, result.output
    assert "4 run(s) run, 0 found done" in result.stdout
    assert_same_tables(out, local_table)
    # the workers do not see DIR/cache: the memories went through the object store, the results are stored here
    assert not list((out / "cache").glob("memory-*.mcap")) and len(list((out / "cache").glob("run-*.json"))) == 4


def test_ray_with_a_shared_cache_builds_the_memories_there(local_ray, local_table, sweep_scenario, tmp_path):
    out, cache = tmp_path / "ray", tmp_path / "shared"
    cache.mkdir()
    result = visnav("sweep", sweep_scenario, *GRID, "--executor", "ray", "-j", "2", "--cache", cache, "-o", out)
    assert result.exit_code == 0, result.output
    assert_same_runs_csv((out / "runs.csv").read_text(), (local_table / "runs.csv").read_text())
    assert len(list(cache.glob("memory-*.mcap"))) == 4


def test_a_lost_workers_task_is_retried_once(local_ray, tmp_path):
    """A task whose worker process dies runs once more; one that kills its worker both times is
    a Failure (and the map goes on)."""
    from visnav_cli.evaluation.executors import Failure, RayExecutor

    def dies_first(attempts: str, deaths: int) -> int:  # defined here: Ray ships it by value
        import os
        from pathlib import Path

        with Path(attempts).open("a") as f:
            f.write("x")
        if len(Path(attempts).read_text()) <= deaths:
            os._exit(1)
        return len(Path(attempts).read_text())

    executor = RayExecutor()
    once, always = tmp_path / "once", tmp_path / "always"
    outcomes = dict(executor.map(dies_first, [(str(once), 1), (str(always), 2)]))
    executor.close()  # the module's Ray stays: the executor did not start it
    assert outcomes[0] == 2 and once.read_text() == "xx"  # died, retried, returned
    assert isinstance(outcomes[1], Failure) and "died" in outcomes[1].error.lower(), outcomes[1]
    assert always.read_text() == "xx"  # retried once, not more
    assert ray.is_initialized()


def test_a_sweep_joins_the_cluster_at_address(local_ray, local_table, sweep_scenario, tmp_path):
    """Another process joins this test's Ray by its address, as it would join 'ray start --head'."""
    out = tmp_path / "joined"
    address = ray.get_runtime_context().gcs_address
    command = [sys.executable, "-m", "visnav_cli.cli.main", "sweep", str(sweep_scenario), *GRID, "-o", str(out)]
    done = subprocess.run(
        [*command, "--executor", "ray", "--address", address], capture_output=True, text=True, timeout=300
    )
    assert done.returncode == 0, done.stderr
    assert_same_runs_csv((out / "runs.csv").read_text(), (local_table / "runs.csv").read_text())
