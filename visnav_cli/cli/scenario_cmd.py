"""``visnav scenario run SCENARIO.yaml -o DIR`` and ``visnav sweep SCENARIO.yaml -o DIR``:
the paper's experiments (``configs/scenarios/``) as one command each.

A run makes the scenario's memory and caches it in the cache folder (DIR/cache by default),
replays it (:mod:`visnav_cli.evaluation.pipeline`) and writes DIR/run.mcap, DIR/run.json and the
figures of ``visnav report``. A sweep repeats the run over seeds and writes DIR/runs/seed-N.json
and DIR/sweep.json. A run that ends lost or on timeout is a result, not an error: its status is
in run.json.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Literal

import typer

from visnav_cli.cli.app import CONTEXT, app
from visnav_cli.cli.common import check_not_input, progress, reports_errors, warn
from visnav_cli.errors import ConfigError
from visnav_cli.io.atomic import atomic_path, output_folder

if TYPE_CHECKING:
    from visnav_cli.evaluation.run import RunSummary
    from visnav_cli.evaluation.scenario import SweepStats
    from visnav_cli.evaluation.sweep import SweepResult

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


def _check_outputs(scenario_file: Path, output: Path, cache: Path | None, names: tuple[str, ...]) -> None:
    """No output folder, cache folder or file written into them (``names``) is the scenario file."""
    check_not_input(
        [("--output", output), ("--cache", cache), *((f"--output's {name}", output / name) for name in names)],
        [("SCENARIO", scenario_file)],
    )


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
    from visnav_cli.evaluation.pipeline import prepared, replay_scenario
    from visnav_cli.evaluation.report import FIGURES, write_report
    from visnav_cli.evaluation.run_file import write_run, write_summary_json
    from visnav_cli.io.config import resolve_preset

    scenario_file = resolve_preset(scenario_file, "scenarios")
    _check_outputs(scenario_file, output, cache, ("run.mcap", "run.json", *FIGURES))
    if seed is not None and seed < 0:
        raise ConfigError(f"--seed must be >= 0, got {seed}")
    with prepared(scenario_file, output, cache) as (scenario, scene, cache):
        run, memory = replay_scenario(scenario, scene, cache, scenario.seed if seed is None else seed, progress, warn)
        write_run(output / "run.mcap", run, camera=memory.camera)
        write_summary_json(output / "run.json", run.summary)
        figures = write_report([(scenario.name, run)], output)
    typer.echo(_summary_line(scenario.name, run.summary))
    typer.echo(f"wrote {output}/run.mcap, run.json and {len(figures)} figures")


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


Executor = Literal["local", "ray"]


@app.command("sweep")
@reports_errors
def sweep_cmd(
    scenario_file: ScenarioArg,
    output: Annotated[Path, typer.Option("--output", "-o", help="Output folder (created if needed).")],
    seeds: Annotated[
        str | None,
        typer.Option(help="Seeds: a count N (from --first-seed) or a range A-B [default: the scenario's sweep_seeds]."),
    ] = None,
    first_seed: Annotated[
        int | None, typer.Option(help="First seed of a count [default: the scenario's seed].")
    ] = None,
    settings: Annotated[
        list[str] | None,
        typer.Option(
            "--set", metavar="KEY=V1,V2", help="A grid key: a dotted scenario key and its values (repeatable)."
        ),
    ] = None,
    executor: Annotated[Executor, typer.Option(help="Where the runs run: local processes or a Ray cluster.")] = "local",
    address: Annotated[
        str | None, typer.Option(help="Ray: the cluster's address ('auto': this machine's) [default: start a Ray].")
    ] = None,
    jobs: Annotated[
        int | None, typer.Option("--jobs", "-j", help="Runs at once [default: 1 locally, the cluster's CPUs on Ray].")
    ] = None,
    run_timeout: Annotated[
        float | None, typer.Option(help="Seconds a run may take before it is recorded as failed [default: no limit].")
    ] = None,
    keep_runs: Annotated[bool, typer.Option(help="Keep each run's MCAP in DIR/runs.")] = False,
    cache: CacheOpt = None,
) -> None:
    """Repeat a scenario over seeds, and over a grid of settings.

    The grid is the product of the seeds and of every --set's values; each run is a task for
    the executor. Writes DIR/runs.csv (one row per run), DIR/summary.md (the spread per grid
    cell), box plots per setting and a heat map for two settings; without --set also
    DIR/sweep.json and DIR/runs/seed-N.json, and prints the completion rate and the spread of
    the lateral RMS and max error and of |delta omega| at key switches.

    Each result is stored in the cache as it ends: the same command again runs only what is
    not done. A run that crashes or times out is recorded as failed and the others go on (exit
    1 at the end); bad input stops the sweep (exit 2).

    \b
    Example:
      visnav sweep configs/scenarios/sim1-rtplus.yaml --seeds 10 -o out/sim1-sweep
      visnav sweep sim1-rtplus --seeds 0-99 --set profile.k_m=-0.5,-1,-1.5 --set profile.d_min=0.6,0.8,1.0 -j 2 -o out/grid
      visnav sweep sim1-rtplus --seeds 0-99 --executor ray --address auto -o out/grid
    """
    from visnav_cli.evaluation.executors import LocalExecutor, RayExecutor
    from visnav_cli.evaluation.pipeline import prepared, sweep_document
    from visnav_cli.evaluation.run_file import write_summary_json
    from visnav_cli.evaluation.scenario import sweep_stats
    from visnav_cli.evaluation.sweep import (
        FAILED,
        make_grid,
        parse_seeds,
        parse_setting,
        run_sweep,
        summary_markdown,
        summary_of,
        table_csv,
    )
    from visnav_cli.evaluation.sweep_plots import plot_sweep
    from visnav_cli.io.config import resolve_preset

    scenario_file = resolve_preset(scenario_file, "scenarios")
    _check_outputs(scenario_file, output, cache, ("sweep.json", "runs", "runs.csv", "summary.md"))
    grid_settings = [parse_setting(text) for text in settings or ()]
    if jobs is not None and jobs < 1:
        raise ConfigError(f"--jobs must be at least 1, got {jobs}")
    if run_timeout is not None and not run_timeout > 0:
        raise ConfigError(f"--run-timeout must be > 0, got {run_timeout}")
    if address is not None and executor != "ray":
        raise ConfigError("--address is the Ray cluster's: give it with --executor ray")
    with prepared(scenario_file, output, cache) as (scenario, scene, cache_dir):
        grid = make_grid(scenario_file, scenario, scene, grid_settings, parse_seeds(seeds, scenario, first_seed))
        runner = RayExecutor(address, jobs, run_timeout) if executor == "ray" else LocalExecutor(jobs or 1, run_timeout)
        runs_dir = output / "runs"
        try:
            result = run_sweep(
                grid,
                runner,
                cache_dir,
                runner.shared_files or cache is not None,
                output_folder(runs_dir) if keep_runs else None,
                progress,
                warn,
            )
        finally:
            runner.close()
        with atomic_path(output / "runs.csv") as tmp:
            tmp.write_text(table_csv(result), encoding="utf-8")
        with atomic_path(output / "summary.md") as tmp:
            tmp.write_text(summary_markdown(result, scenario_file.name), encoding="utf-8")
        figures = plot_sweep(result, output)
        failed = [r for r in result.records if r["status"] == FAILED]
        if len(grid.cells) == 1:
            ended = [(r["seed"], s) for r in result.records if (s := summary_of(r)) is not None]
            if ended:
                seed_list, summaries = [seed for seed, _ in ended], [s for _, s in ended]
                stats = sweep_stats(scenario.name, seed_list, summaries)
                output_folder(runs_dir)  # every seed ended: no seed's file without the others'
                for seed, summary in ended:
                    write_summary_json(runs_dir / f"seed-{seed}.json", summary)
                    typer.echo(_summary_line(scenario.name, summary))
                document = sweep_document(grid.cells[0].scenario, stats, summaries)
                if failed:
                    document["failed"] = [{"seed": r["seed"], "error": r["error"]} for r in failed]
                with atomic_path(output / "sweep.json") as tmp:
                    tmp.write_text(json.dumps(document, indent=2) + "\n", encoding="utf-8")
                _print_sweep(stats)
        else:
            _print_cells(result)
    typer.echo(
        f"{result.ran} run(s) run, {result.skipped} found done; wrote {output}/runs.csv, summary.md"
        + (", sweep.json" if len(grid.cells) == 1 and len(failed) < len(result.records) else "")
        + (f" and {len(figures)} figure(s)" if figures else "")
    )
    if failed:
        first = failed[0]
        typer.echo(
            f"visnav: error: {len(failed)} of {len(result.records)} runs failed (cell {first['cell']} seed "
            f"{first['seed']}: {first['error']}); runs.csv has each one's error",
            err=True,
        )
        raise typer.Exit(1)


def _print_cells(result: SweepResult) -> None:
    from visnav_cli.evaluation.sweep import cell_stats

    for c in cell_stats(result):
        line = f"cell {c.cell.index} ({result.grid.label(c.cell)}): {c.n_runs} runs, {100 * c.completion_rate:.0f}% completed"
        if c.stats is not None:
            s = c.stats.spread["lateral_rms_m"]
            line += f", lateral RMS median {100 * s.median:.2f} cm, p90 {100 * s.p90:.2f}, max {100 * s.max:.2f}"
        typer.echo(line + (f", {c.n_failed} failed" if c.n_failed else ""))
