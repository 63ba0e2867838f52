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
from typing import TYPE_CHECKING, Annotated

import typer

from visnav_cli.cli.app import CONTEXT, app
from visnav_cli.cli.common import check_not_input, progress, reports_errors, warn
from visnav_cli.errors import ConfigError
from visnav_cli.io.atomic import atomic_path, output_folder

if TYPE_CHECKING:
    from visnav_cli.evaluation.run import RunSummary
    from visnav_cli.evaluation.scenario import SweepStats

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
        run = replay_scenario(scenario, scene, cache, scenario.seed if seed is None else seed, progress, warn)
        write_run(output / "run.mcap", run)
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
    from visnav_cli.evaluation.pipeline import prepared, replay_scenario, sweep_document
    from visnav_cli.evaluation.run_file import write_summary_json
    from visnav_cli.evaluation.scenario import sweep_stats
    from visnav_cli.io.config import resolve_preset

    scenario_file = resolve_preset(scenario_file, "scenarios")
    _check_outputs(scenario_file, output, cache, ("sweep.json", "runs"))
    if seeds is not None and seeds < 1:
        raise ConfigError(f"--seeds must be at least 1, got {seeds}")
    if first_seed is not None and first_seed < 0:
        raise ConfigError(f"--first-seed must be >= 0, got {first_seed}")
    with prepared(scenario_file, output, cache) as (scenario, scene, cache):
        first = scenario.seed if first_seed is None else first_seed
        seed_list = list(range(first, first + (scenario.sweep_seeds if seeds is None else seeds)))
        summaries = [replay_scenario(scenario, scene, cache, seed, progress, warn).summary for seed in seed_list]
        stats = sweep_stats(scenario.name, seed_list, summaries)
        runs_dir = output_folder(output / "runs")  # every seed ran: no seed's file without the others'
        for seed, summary in zip(seed_list, summaries):
            write_summary_json(runs_dir / f"seed-{seed}.json", summary)
            typer.echo(_summary_line(scenario.name, summary))
        with atomic_path(output / "sweep.json") as tmp:
            tmp.write_text(json.dumps(sweep_document(scenario, stats, summaries), indent=2) + "\n", encoding="utf-8")
    _print_sweep(stats)
    typer.echo(f"wrote {output}/sweep.json")
