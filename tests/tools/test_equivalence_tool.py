"""tools/equivalence.py: issue 29's rule, row by row, on sweep files written as visnav sweep writes them."""

from __future__ import annotations

import importlib.util
import json
import sys

import pytest

from visnav_cli.io.config import REPO_ROOT

_spec = importlib.util.spec_from_file_location("equivalence", REPO_ROOT / "tools" / "equivalence.py")
equivalence = sys.modules.setdefault("equivalence", importlib.util.module_from_spec(_spec))
_spec.loader.exec_module(equivalence)


def _sweeps(out, completed=20, rms=0.02, domega=0.1):
    """A sweep.json per sweep of the rule under ``out`` (make's out/), every one with these figures."""
    for path in equivalence._sweeps(out):
        path.parent.mkdir(parents=True, exist_ok=True)
        runs = 20 if "paper" in path.parts else 10
        spread = {"lateral_rms_m": {"median": rms}, "max_domega": {"median": domega}}
        sweep = {"scenario": path.parent.name, "seeds": list(range(runs)), "n_completed": min(completed, runs)}
        path.write_text(json.dumps({**sweep, "spread": spread}), encoding="utf-8")


def test_every_sweep_of_the_rule_is_recorded(tmp_path):
    _sweeps(tmp_path)
    rows = equivalence.record(tmp_path)["rows"]
    names = [r["scenario"] for r in rows]
    faults = sorted(p.stem for p in (REPO_ROOT / "configs" / "scenarios" / "faults").glob("images-*.yaml"))
    assert names == ["sim1-rtplus-noise", "sim1-rt-noise", "sim1-images-rtplus", *faults] and len(faults) >= 10
    assert rows[0] == {
        "scenario": "sim1-rtplus-noise",
        "runs": 20,
        "completed": 20,
        "rms_median_m": 0.02,
        "domega_median": 0.1,
    }


def test_a_missing_sweep_is_named(tmp_path):
    _sweeps(tmp_path)
    (tmp_path / "paper" / "sweeps" / "sim1-rt-noise" / "sweep.json").unlink()
    with pytest.raises(SystemExit, match="sim1-rt-noise/sweep.json: missing; run make -j2 equivalence first"):
        equivalence.record(tmp_path)


@pytest.mark.parametrize(
    ("after", "holds"),
    [
        ({}, True),
        ({"rms": 0.02 * 1.04, "domega": 0.1 * 1.04}, True),  # within 5 %
        ({"completed": 30, "rms": 0.01}, True),  # better
        ({"completed": 9}, False),  # a run fewer
        ({"rms": 0.02 * 1.06}, False),
        ({"domega": 0.1 * 1.06}, False),
    ],
)
def test_the_rule_holds_only_within_its_bounds(tmp_path, after, holds):
    _sweeps(tmp_path / "before", completed=20)
    _sweeps(tmp_path / "after", **{"completed": 20, **after})
    table, ok = equivalence.compare(equivalence.record(tmp_path / "before"), equivalence.record(tmp_path / "after"))
    assert ok is holds
    assert table.count("| PASS |") == (16 if holds else 0) and table.count("| MISS |") == (0 if holds else 16)


def test_a_sweep_of_other_seeds_is_not_compared(tmp_path):
    _sweeps(tmp_path / "before")
    _sweeps(tmp_path / "after")
    before, after = equivalence.record(tmp_path / "before"), equivalence.record(tmp_path / "after")
    before["rows"][0]["runs"] = 5
    table, ok = equivalence.compare(before, after)
    assert not ok and "| sim1-rtplus-noise | not in before with 20 runs | | | NOT RUN |" in table


def test_a_sweep_missing_after_and_medians_without_runs(tmp_path):
    _sweeps(tmp_path / "before", rms=float("nan"))
    _sweeps(tmp_path / "after", rms=float("nan"))
    before, after = equivalence.record(tmp_path / "before"), equivalence.record(tmp_path / "after")
    table, ok = equivalence.compare(before, after)
    assert ok and "| nan -> nan |" in table  # no finite run either time: alike
    after["rows"].pop(0)
    table, ok = equivalence.compare(before, after)
    assert not ok and "| sim1-rtplus-noise | not in after | | | NOT RUN |" in table
