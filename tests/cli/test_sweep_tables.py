"""The comparison of two sweeps' tables (tests/cli/sweep_tables.py) on a real sweep's outputs:
it lets the figures' last bits move, not the runs."""

from __future__ import annotations

import csv
import io
from pathlib import Path

import pytest
from sweep_tables import MEASURED, assert_same_runs_csv, assert_same_summary, assert_same_tables
from typer.testing import CliRunner

import visnav_cli.cli.scenario_cmd  # noqa: F401  (registers the commands)
from visnav_cli.cli.main import app


@pytest.fixture(scope="module")
def tables(sweep_scenario, tmp_path_factory) -> tuple[str, str]:
    out = tmp_path_factory.mktemp("tables") / "out"
    result = CliRunner().invoke(app, ["sweep", str(sweep_scenario), "--seeds", "0-1", "-o", str(out)])
    assert result.exit_code == 0, result.output
    return (out / "runs.csv").read_text(), (out / "summary.md").read_text()


def _edited(text: str, row: int, column: str, edit) -> str:
    rows = list(csv.DictReader(io.StringIO(text)))
    rows[row][column] = edit(rows[row][column])
    out = io.StringIO()
    writer = csv.DictWriter(out, fieldnames=list(rows[0]), lineterminator="\n")
    writer.writeheader()
    writer.writerows(rows)
    return out.getvalue()


def test_a_table_whose_figures_moved_in_their_last_bits_is_the_same(tables):
    runs, _ = tables
    moved = runs
    for column in MEASURED:
        moved = _edited(moved, 1, column, lambda v: repr(float(v) * (1 + 1e-8)) if v else v)
    assert moved != runs
    assert_same_runs_csv(moved, runs)


@pytest.mark.parametrize(
    ("column", "edit"),
    [
        ("lateral_rms_m", lambda v: repr(float(v) * (1 + 1e-4))),
        ("max_domega", lambda v: repr(float(v) + 1e-6)),
        ("status", lambda v: "lost"),
        ("keys_reached", lambda v: str(int(v) - 1)),
        ("duration_s", lambda v: repr(float(v) + 0.1)),
        ("seed", lambda v: str(int(v) + 2)),
        ("lateral_max_m", lambda v: ""),
    ],
)
def test_a_table_of_other_runs_is_not(tables, column, edit):
    runs, _ = tables
    with pytest.raises(AssertionError, match=column):
        assert_same_runs_csv(_edited(runs, 0, column, edit), runs)


def test_a_table_with_a_run_less_is_not(tables):
    runs, _ = tables
    with pytest.raises(AssertionError):
        assert_same_runs_csv("".join(runs.splitlines(keepends=True)[:-1]), runs)


def test_a_summary_is_the_same_within_its_printed_digits(tables):
    _, summary = tables
    row = next(line for line in summary.splitlines() if line.startswith("| 0 |"))
    cells = row.split(" | ")
    rms = cells[4]  # the RMS median (cm), printed with 2 decimals
    one_up = f"{float(rms) + 0.01:.2f}"
    two_up = f"{float(rms) + 0.02:.2f}"
    assert_same_summary(summary.replace(row, " | ".join([*cells[:4], one_up, *cells[5:]])), summary)
    with pytest.raises(AssertionError):
        assert_same_summary(summary.replace(row, " | ".join([*cells[:4], two_up, *cells[5:]])), summary)
    with pytest.raises(AssertionError):
        assert_same_summary(summary.replace("0 failed", "1 failed"), summary)
    with pytest.raises(AssertionError):
        assert_same_summary(summary.replace("| 100% |", "| 50% |"), summary)


def test_the_tables_are_read_from_their_folders(tables, tmp_path: Path):
    runs, summary = tables
    for name in ("a", "b"):
        (tmp_path / name).mkdir()
        (tmp_path / name / "runs.csv").write_text(runs)
        (tmp_path / name / "summary.md").write_text(summary)
    assert_same_tables(tmp_path / "a", tmp_path / "b")
    (tmp_path / "b" / "summary.md").write_text(summary.replace("completed", "done"))
    with pytest.raises(AssertionError):
        assert_same_tables(tmp_path / "a", tmp_path / "b")
