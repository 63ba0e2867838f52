"""``visnav report RUN.mcap [more.mcap ...] -o DIR``: the figures of replay runs, overlaid."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Annotated

import typer

from visnav_cli.cli.app import app
from visnav_cli.cli.common import check_not_input, progress, reports_errors
from visnav_cli.io.atomic import output_folder


def run_labels(paths: Sequence[Path]) -> list[str]:
    """Legend labels: the files' stems, else (when stems repeat, e.g. DIR/run.mcap) their
    folders' names, else the paths as given."""
    for label in (lambda p: p.stem, lambda p: p.parent.name or p.stem, str):
        labels = [label(p) for p in paths]
        if len(set(labels)) == len(labels):
            return labels
    return [f"{i}: {p}" for i, p in enumerate(paths)]


@app.command("report")
@reports_errors
def report_cmd(
    runs: Annotated[
        list[Path], typer.Argument(metavar="RUN...", help="Run MCAPs written by visnav replay or visnav evaluate.")
    ],
    output: Annotated[Path, typer.Option("--output", "-o", help="Folder for the PNGs (created if needed).")],
) -> None:
    """Draw the figures of one or more runs, overlaid.

    The top view, velocities, epipole, image error and key errors (the paper's Fig. 5 to 7),
    one PNG each in the output folder; for open-loop evaluations (visnav evaluate) also the
    lateral offset with the command, and the key index against the key nearest by pose.

    \b
    Example:
      visnav report run.mcap -o figures
      visnav report rt.mcap rtplus.mcap -o compare
      visnav report eval-left.mcap eval-right.mcap -o open-loop
    """
    from visnav_cli.evaluation.open_loop_file import is_evaluation, read_evaluation
    from visnav_cli.evaluation.report import FIGURES, OPEN_LOOP_FIGURES, write_open_loop_report, write_report
    from visnav_cli.evaluation.run_file import read_run

    check_not_input(
        [("--output", output), *((f"--output's {name}", output / name) for name in FIGURES + OPEN_LOOP_FIGURES)],
        [("RUN", path) for path in runs],
    )

    evaluated = [is_evaluation(path) for path in runs]  # open-loop evaluations (visnav evaluate) have more figures
    figures = len(FIGURES) + (len(OPEN_LOOP_FIGURES) if any(evaluated) else 0)
    with progress(len(runs) + figures, "report") as advance:
        records, evaluations = [], []
        labels = run_labels(runs)
        for label, path, is_open_loop in zip(labels, runs, evaluated):  # every input is read before anything is written
            records.append(read_run(path))
            evaluation = read_evaluation(path) if is_open_loop else None
            if evaluation is not None:
                evaluations.append((label, records[-1], *evaluation))
            advance(1)
        written = write_report(list(zip(labels, records)), output_folder(output), advance)
        if evaluations:
            written += write_open_loop_report(evaluations, output, advance)
    for label, record in zip(labels, records):
        s = record.summary
        typer.echo(
            f"{label}: {s.controller} {s.mode}, {s.status}, keys {s.keys_reached}/{s.n_keys}, "
            f"lateral RMS {100 * s.lateral_rms_m:.2f} cm, max {100 * s.lateral_max_m:.2f} cm"
        )
    typer.echo(f"wrote {len(written)} figures to {output}/: {', '.join(p.name for p in written)}")
