"""Two sweeps' tables (``runs.csv``, ``summary.md``) compared as the same runs wherever each ran
(importable: pytest puts this folder on sys.path).

A run's figures pass through LAPACK (the RANSAC's and the profile's solves), OpenCV and the
closed loop, so a worker with another OpenBLAS kernel or without OpenCV's AVX2/FMA3 code gives
other last bits: the tables are compared within tolerances on those figures, exactly on the
rest (which runs, their grid values, seeds, status, key counts, durations and messages).
"""

from __future__ import annotations

import csv
import io
import re
from pathlib import Path

import pytest

from visnav_cli.evaluation.sweep import TABLE_FIGURES

#: Tolerances of the figures of runs.csv that are measured (m, rad/s, rad/s^2). Over the 20 runs
#: of the tiny scenario's grid (seeds 0-9 x d_min 0.3, 0.4) under the SkylakeX, Haswell,
#: Sandybridge, Nehalem and Prescott OpenBLAS kernels and with OPENCV_CPU_DISABLE=AVX2,FMA3, they
#: spread by up to 2.4e-7 of their value (6.2e-10 m of lateral error, 5.8e-9 rad/s of omega):
#: 1e-5 relative is 40 times that. The 1e-9 floor is for a figure near zero.
FIGURE_REL, FIGURE_ABS = 1e-5, 1e-9
#: The figures that are counts (keys) or a whole number of control periods (the duration): a
#: different value is a different run, not other last bits.
COUNTED = ("keys_reached", "n_keys", "duration_s")
MEASURED = tuple(name for name in TABLE_FIGURES if name not in COUNTED)
_DECIMAL = re.compile(r"-?\d+\.(\d+)")


def _rows(text: str) -> list[dict[str, str]]:
    return list(csv.DictReader(io.StringIO(text)))


def assert_same_runs_csv(text: str, expected: str) -> None:
    """The same columns and rows; MEASURED figures within the tolerances above (both empty or
    neither), every other value the same text."""
    rows, want = _rows(text), _rows(expected)
    assert text.splitlines()[0] == expected.splitlines()[0]  # the same columns, in order
    assert len(rows) == len(want)
    for i, (row, expected_row) in enumerate(zip(rows, want)):
        for column, value in expected_row.items():
            where = f"row {i}, {column}: {row[column]!r} against {value!r}"
            if column in MEASURED and value and row[column]:
                assert float(row[column]) == pytest.approx(float(value), rel=FIGURE_REL, abs=FIGURE_ABS), where
            else:
                assert row[column] == value, where


def assert_same_summary(text: str, expected: str) -> None:
    """The same words and whole numbers (counts, rates); each figure printed with decimals within
    1.5 units of its last digit: a value that moves by far less than a unit can still round to
    the next one."""
    assert _DECIMAL.sub("#", text) == _DECIMAL.sub("#", expected)
    for got, want in zip(_DECIMAL.finditer(text), _DECIMAL.finditer(expected), strict=True):
        unit = 10.0 ** -len(want[1])
        assert float(got[0]) == pytest.approx(float(want[0]), abs=1.5 * unit), (got[0], want[0])


def assert_same_tables(folder: Path, expected: Path) -> None:
    """The sweep outputs in ``folder`` are those in ``expected``: the same runs, their figures
    within the tolerances above."""
    assert_same_runs_csv((folder / "runs.csv").read_text(), (expected / "runs.csv").read_text())
    assert_same_summary((folder / "summary.md").read_text(), (expected / "summary.md").read_text())
