"""``visnav scenario run SCENARIO.yaml -o DIR`` and ``visnav sweep SCENARIO.yaml -o DIR``:
the paper's experiments (``configs/scenarios/``) as one command each.

A run makes the scenario's memory (points mode: :func:`visnav_cli.scenario.make_points_memory`;
images mode: ``visnav simulate teach`` then ``visnav build-memory`` and ``visnav profile``),
caches it in the cache folder (DIR/cache by default) under a digest of its recipe, files, seed
and visnav's own source (:func:`code_digest`), replays it and writes DIR/run.mcap, DIR/run.json and the figures of ``visnav report``. A
sweep repeats the run over seeds and writes DIR/runs/seed-N.json and DIR/sweep.json. A run
that ends lost or on timeout is a result, not an error: its status is in run.json.
"""

from __future__ import annotations

import functools
import hashlib
import json
import math
from collections.abc import Iterator
from contextlib import contextmanager, suppress
from dataclasses import asdict
from pathlib import Path
from typing import Annotated, Any, cast

import numpy as np
import typer

import visnav_cli
from visnav_cli.cli.app import CONTEXT, app
from visnav_cli.cli.common import check_not_input, progress, reports_errors
from visnav_cli.cli.memory_cmd import build_memory_cmd
from visnav_cli.cli.report_cmd import output_folder
from visnav_cli.cli.simulate_cmd import teach as teach_cmd
from visnav_cli.errors import ConfigError, VisnavError
from visnav_cli.io.atomic import atomic_path
from visnav_cli.io.config import load, resolve_preset
from visnav_cli.io.memory_file import read_memory, write_memory
from visnav_cli.io.run_file import write_run, write_summary_json
from visnav_cli.io.scene import Scene, load_scene
from visnav_cli.memory import VisualMemory, profile_memory
from visnav_cli.run import RunResult, RunSummary
from visnav_cli.scenario import (
    SPREAD_FIELDS,
    Scenario,
    SweepStats,
    cache_key,
    make_points_memory,
    run_scenario,
    scenario_world,
    sweep_stats,
)
from visnav_cli.sim.paths import TaughtPath, build_path
from visnav_cli.sim.world import WorldSpec

scenario_app = typer.Typer(
    help="Run the experiments of configs/scenarios/.",
    no_args_is_help=True,
    rich_markup_mode=None,
    context_settings=CONTEXT,
)
app.add_typer(scenario_app, name="scenario")

ScenarioArg = Annotated[
    Path, typer.Argument(metavar="SCENARIO", help="Scenario file, or the name of a bundled one ('visnav presets').")
]
CacheOpt = Annotated[Path | None, typer.Option(help="Folder of cached teach logs and memories [default: DIR/cache].")]


@functools.cache
def code_digest(package: Path = Path(visnav_cli.__file__).parent) -> str:
    """A digest (16 hex digits) of the package's source files: the cache keys include it, so
    that a changed visnav never reuses a teach log or memory an older one built."""
    digest = hashlib.sha256()
    for source in sorted(package.rglob("*.py")):
        digest.update(source.relative_to(package).as_posix().encode("utf-8") + b"\0" + source.read_bytes())
    return digest.hexdigest()[:16]


def _images_memory(scenario: Scenario, scene: Scene, cache: Path, seed: int) -> VisualMemory:
    """The profiled images-mode memory: the teach log and the memory through the commands
    ``visnav simulate teach`` and ``visnav build-memory``, each cached."""
    recipe, mseed = scenario.images, scenario.memory_seed_for(seed)
    assert recipe is not None  # an images-mode scenario
    teach_key = cache_key(
        "teach",
        scene.texts,
        recipe.fps,
        recipe.speed_mps,
        recipe.image_noise,
        recipe.image_encoding,
        mseed,
        code_digest(),
    )
    teach = cache / f"teach-{teach_key}.mcap"
    if not teach.exists():
        teach_cmd(
            world=scenario.world,
            path=scenario.path,
            camera=scenario.camera,
            output=teach,
            fps=recipe.fps,
            speed=recipe.speed_mps,
            seed=mseed,
            image_encoding=recipe.image_encoding,
            image_noise=recipe.image_noise,
        )
    keys_key = cache_key("keys", teach.name, recipe.min_shared, recipe.features, mseed, code_digest())
    built = cache / f"keys-{keys_key}.mcap"
    if not built.exists():
        build_memory_cmd(teach=teach, output=built, min_shared=recipe.min_shared, features=recipe.features, seed=mseed)
    memory = read_memory(built)
    return profile_memory(memory, scenario.profile, memory.make_frontend(), np.random.default_rng(mseed))


def scenario_inputs(
    scenario: Scenario, scene: Scene, cache: Path, seed: int
) -> tuple[VisualMemory, WorldSpec, TaughtPath]:
    """The profiled memory of a run with ``seed`` (from the cache, made and cached first when
    it is not there), the world and the taught path."""
    path = build_path(scene.path)
    world = scenario_world(scenario, scene.world, path)
    mseed = scenario.memory_seed_for(seed)
    recipe = scenario.points or scenario.images
    memory_key = cache_key(scenario.mode, recipe, scenario.profile, scene.texts, mseed, code_digest())
    cached = cache / f"memory-{memory_key}.mcap"
    if cached.exists():
        return read_memory(cached), world, path
    if scenario.mode == "points":
        attachments = {name: text.encode("utf-8") for name, text in scene.texts.items()}
        memory = make_points_memory(scenario, world, path, scene.camera, seed, attachments)
    else:
        memory = _images_memory(scenario, scene, cache, seed)
    write_memory(memory, cached)
    return read_memory(cached), world, path  # as read back: a cached run replays the same memory


@contextmanager
def _prepared(scenario_file: Path, output: Path, cache: Path | None) -> Iterator[tuple[Scenario, Scene, Path]]:
    """The scenario, its scene and the cache folder (DIR/cache by default), the output and cache
    folders created; a run that fails removes the folders it created that are still empty, so
    that it leaves no output (a memory it cached stays)."""
    scenario = load(Scenario, scenario_file, "scenario file")
    try:
        scene = load_scene(scenario.world, scenario.path, scenario.camera)
    except VisnavError as e:  # a missing or bad world, path or camera: say which scenario names it
        raise type(e)(f"{scenario_file}: {e}") from None
    cache = cache or output / "cache"
    made = [folder for folder in (output, cache) if not folder.exists()]
    try:
        output_folder(output)
        yield scenario, scene, output_folder(cache)
    except BaseException:
        for folder in reversed(made):
            with suppress(OSError):  # not there, or not empty
                folder.rmdir()
        raise


def _check_outputs(scenario_file: Path, output: Path, cache: Path | None, names: tuple[str, ...]) -> None:
    """No output folder, cache folder or file written into them (``names``) is the scenario file."""
    check_not_input(
        [("--output", output), ("--cache", cache), *((f"--output's {name}", output / name) for name in names)],
        [("SCENARIO", scenario_file)],
    )


def _replay(scenario: Scenario, scene: Scene, cache: Path, seed: int) -> RunResult:
    memory, world, path = scenario_inputs(scenario, scene, cache, seed)
    with progress(len(memory) - 1, f"{scenario.name} seed {seed}") as advance:
        return run_scenario(scenario, memory, world, path, seed, advance)


def _summary_line(name: str, s: RunSummary) -> str:
    return (
        f"{name} seed {s.seed}: {s.controller} {s.mode}, {s.status}, keys {s.keys_reached}/{s.n_keys}, "
        f"lateral mean {100 * s.lateral_mean_m:.2f} cm, RMS {100 * s.lateral_rms_m:.2f} cm, "
        f"max {100 * s.lateral_max_m:.2f} cm, |d omega| at switches {s.max_domega_switch:.4f} rad/s "
        f"(elsewhere {s.max_domega_elsewhere:.4f}), {s.duration_s:.1f} s"
        + "".join(f"; {text}" for text in (s.end_reason, s.warning and f"warning: {s.warning}") if text)
    )


@scenario_app.command("run")
@reports_errors
def scenario_run_cmd(
    scenario_file: ScenarioArg,
    output: Annotated[Path, typer.Option("--output", "-o", help="Output folder (created if needed).")],
    seed: Annotated[int | None, typer.Option(help="Seed of the run [default: the scenario's].")] = None,
    cache: CacheOpt = None,
) -> None:
    """Run one experiment: memory, replay and figures.

    Makes the scenario's memory (cached), replays it and writes DIR/run.mcap, DIR/run.json
    and the figures of 'visnav report'. A run that ends lost or on timeout is a result: its
    status is in run.json.

    \b
    Example:
      visnav scenario run sim1-rtplus -o out/sim1
      visnav scenario run configs/scenarios/sim1-rtplus.yaml -o out/sim1
    """
    from visnav_cli.report import FIGURES, write_report  # matplotlib: imported only by the commands that draw

    scenario_file = resolve_preset(scenario_file, "scenarios")
    _check_outputs(scenario_file, output, cache, ("run.mcap", "run.json", *FIGURES))
    if seed is not None and seed < 0:
        raise ConfigError(f"--seed must be >= 0, got {seed}")
    with _prepared(scenario_file, output, cache) as (scenario, scene, cache):
        run = _replay(scenario, scene, cache, scenario.seed if seed is None else seed)
        write_run(output / "run.mcap", run)
        write_summary_json(output / "run.json", run.summary)
        figures = write_report([(scenario.name, run)], output)
    typer.echo(_summary_line(scenario.name, run.summary))
    typer.echo(f"wrote {output}/run.mcap, run.json and {len(figures)} figures")


def _plain(value: object) -> object:
    """JSON-ready: floats to 6 significant digits, NaN as null."""
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, float):
        return None if math.isnan(value) else float(f"{value:.6g}")
    return value


def sweep_document(scenario: Scenario, stats: SweepStats, summaries: list[RunSummary]) -> dict[str, Any]:
    """The content of sweep.json (read by tools/paper_results.py)."""
    runs = [
        {
            "seed": s.seed,
            "status": s.status,
            "keys_reached": s.keys_reached,
            "n_keys": s.n_keys,
            **{name: getattr(s, name) for name in SPREAD_FIELDS},
        }
        for s in summaries
    ]
    return cast(  # _plain keeps a dict a dict
        dict[str, Any],
        _plain(
            {
                "scenario": scenario.name,
                "mode": scenario.mode,
                "controller": scenario.replay.controller.kind,
                "seeds": list(stats.seeds),
                "n_completed": stats.n_completed,
                "completion_rate": stats.completion_rate,
                "spread": {name: asdict(spread) for name, spread in stats.spread.items()},
                "runs": runs,
            }
        ),
    )


def _print_sweep(stats: SweepStats) -> None:
    typer.echo(
        f"sweep {stats.scenario}: {len(stats.seeds)} seeds, {stats.n_completed} completed "
        f"({100 * stats.completion_rate:.0f}%)"
    )
    typer.echo(f"{'figure':<32}{'median':>10}{'p90':>10}{'max':>10}")
    for name, label, scale in (
        ("lateral_rms_m", "lateral RMS (cm)", 100),
        ("lateral_max_m", "lateral max (cm)", 100),
        ("max_domega_switch", "|d omega| at switches (rad/s)", 1),
    ):
        s = stats.spread[name]
        typer.echo(f"{label:<32}" + "".join(f"{scale * v:>10.4g}" for v in (s.median, s.p90, s.max)))


@app.command("sweep")
@reports_errors
def sweep_cmd(
    scenario_file: ScenarioArg,
    output: Annotated[Path, typer.Option("--output", "-o", help="Output folder (created if needed).")],
    seeds: Annotated[int | None, typer.Option(help="Number of seeds [default: the scenario's sweep_seeds].")] = None,
    first_seed: Annotated[int | None, typer.Option(help="First seed [default: the scenario's seed].")] = None,
    cache: CacheOpt = None,
) -> None:
    """Repeat a scenario over seeds.

    Prints the completion rate and the spread (median, p90, max) of the lateral RMS and max
    error and of |delta omega| at key switches; writes DIR/sweep.json and DIR/runs/seed-N.json.

    \b
    Example:
      visnav sweep configs/scenarios/sim1-rtplus.yaml --seeds 10 -o out/sim1-sweep
    """
    scenario_file = resolve_preset(scenario_file, "scenarios")
    _check_outputs(scenario_file, output, cache, ("sweep.json", "runs"))
    if seeds is not None and seeds < 1:
        raise ConfigError(f"--seeds must be at least 1, got {seeds}")
    if first_seed is not None and first_seed < 0:
        raise ConfigError(f"--first-seed must be >= 0, got {first_seed}")
    with _prepared(scenario_file, output, cache) as (scenario, scene, cache):
        first = scenario.seed if first_seed is None else first_seed
        seed_list = list(range(first, first + (scenario.sweep_seeds if seeds is None else seeds)))
        summaries = [_replay(scenario, scene, cache, seed).summary for seed in seed_list]
        stats = sweep_stats(scenario.name, seed_list, summaries)
        runs_dir = output_folder(output / "runs")  # every seed ran: no seed's file without the others'
        for seed, summary in zip(seed_list, summaries):
            write_summary_json(runs_dir / f"seed-{seed}.json", summary)
            typer.echo(_summary_line(scenario.name, summary))
        with atomic_path(output / "sweep.json") as tmp:
            tmp.write_text(json.dumps(sweep_document(scenario, stats, summaries), indent=2) + "\n", encoding="utf-8")
    _print_sweep(stats)
    typer.echo(f"wrote {output}/sweep.json")
