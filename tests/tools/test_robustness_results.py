"""tools/robustness_results.py: the faults table and the long-run block of docs/robustness.md."""

from __future__ import annotations

import importlib.util
import json
import sys

import pytest

from visnav_cli.io.config import REPO_ROOT

_spec = importlib.util.spec_from_file_location("robustness_results", REPO_ROOT / "tools" / "robustness_results.py")
robustness_results = sys.modules.setdefault("robustness_results", importlib.util.module_from_spec(_spec))
_spec.loader.exec_module(robustness_results)

HEAD = "world: w\npath: p\ncamera: c\npoints: {spacing_m: 1.0}\n"


def run(status, rms, max_m, switch, elsewhere):
    return {
        "status": status,
        "lateral_rms_m": rms,
        "lateral_max_m": max_m,
        "max_domega_switch": switch,
        "max_domega_elsewhere": elsewhere,
    }


def test_the_table_counts_the_runs_and_names_the_level(tmp_path):
    scenarios, results = tmp_path / "faults", tmp_path / "out"
    scenarios.mkdir()
    (scenarios / "points-none.yaml").write_text(
        HEAD + 'name: points-none\ndescription: "points mode: no fault"\nreplay:\n  controller: {kind: rt+}\n'
    )
    (scenarios / "points-drop.yaml").write_text(
        HEAD + 'name: points-drop\ndescription: "points mode: dropped frames"\n'
        "replay:\n  controller: {kind: rt+}\n  faults: {drop_rate: 0.3}\n"
    )
    sweep = results / "sweeps" / "points-drop" / "sweep.json"
    sweep.parent.mkdir(parents=True)
    sweep.write_text(
        json.dumps(
            {
                "runs": [
                    run("completed", 0.02, 0.10, 0.1, 0.5),
                    run("lost", 0.04, 0.30, None, 0.7),
                    run("completed", 0.03, 0.20, 0.2, 0.3),
                ]
            }
        )
    )
    table = robustness_results.faults_table(results, scenarios).splitlines()
    assert table[0] == robustness_results.FAULTS_BEGIN and table[-1] == robustness_results.FAULTS_END
    drop = next(line for line in table if line.startswith("| `points-drop`"))
    assert drop == (
        "| `points-drop` | dropped frames | faults.drop_rate 0.3 | 2/3 | 1/3 | 3.0 / 4.0 | 20.0 / 30.0 | 0.70 |"
    )
    none = next(line for line in table if line.startswith("| `points-none`"))
    assert "| (none) | NOT RUN |" in none


def test_main_replaces_only_the_marked_blocks(tmp_path, monkeypatch):
    doc = tmp_path / "robustness.md"
    r = robustness_results
    doc.write_text(f"intro\n{r.FAULTS_BEGIN}\nold\n{r.FAULTS_END}\nmiddle\n{r.LONG_BEGIN}\nold\n{r.LONG_END}\nend\n")
    empty = tmp_path / "faults"
    empty.mkdir()
    monkeypatch.setattr(
        sys, "argv", ["robustness_results.py", str(tmp_path / "out"), "--scenarios", str(empty), "-o", str(doc)]
    )
    r.main()
    text = doc.read_text()
    assert text.startswith("intro\n") and "\nmiddle\n" in text and text.endswith("end\n") and "old" not in text
    assert "NOT RUN: `make robustness` writes out/robustness/long-run.json." in text
    assert f"\nMachine: {r.machine()}.\n{r.FAULTS_END}" in text  # with the lock's digest


def test_main_refuses_a_document_that_is_not_there(tmp_path, monkeypatch, capsys):
    missing = tmp_path / "robustness.md"
    monkeypatch.setattr(sys, "argv", ["robustness_results.py", str(tmp_path / "out"), "-o", str(missing)])
    with pytest.raises(SystemExit) as stop:
        robustness_results.main()
    assert stop.value.code == 2 and not missing.exists()
    err = capsys.readouterr().err
    assert f"{missing} is not a file: this tool fills the marked tables" in err and err.count("\n") == 1


def test_the_targets_need_the_seeds_asked_and_lost_runs_near_the_path(tmp_path):
    results = tmp_path / "out"

    def sweep(name, runs):
        (results / "sweeps" / name).mkdir(parents=True)
        (results / "sweeps" / name / "sweep.json").write_text(json.dumps({"runs": runs}))

    sweep("points-outliers-30", [run("completed", 0.02, 0.1, 0.1, 0.1)] * 20)  # 20/20, median 2 cm: PASS
    sweep("points-outliers-60", [run("completed", 0.02, 0.1, 0.1, 0.1)] * 10)  # 10 of the 20 seeds: NOT RUN
    sweep("images-none", [run("completed", 0.02, 0.1, 0.1, 0.1)] * 9 + [run("lost", 0.05, 0.6, 0.1, 0.1)])
    sweep("points-start-mid-blind", [run("lost", 9.0, 15.0, 0.0, 0.0)])  # an ablation: not held to 0.5 m
    rows = {}
    for line in robustness_results.target_rows(results):
        if line.startswith("| ") and "`" in line:
            cells = [c.strip() for c in line.strip("|").split("|")]
            rows[cells[0], cells[1]] = cells[-1]
    assert rows["at least 20 of 20 seeds complete", "`points-outliers-30`"] == "PASS"
    assert rows["median lateral RMS at most 3 cm", "`points-outliers-30`"] == "PASS"
    assert rows["at least 20 of 20 seeds complete", "`points-outliers-60`"] == "NOT RUN"
    assert rows["at least 9 of 10 seeds complete", "`images-none`"] == "PASS"
    assert rows["at least 9 of 10 seeds complete", "`images-dark`"] == "NOT RUN"
    lost = next(line for line in robustness_results.target_rows(results) if "does not complete" in line)
    assert "1 such runs, worst 60.0 cm (`images-none` seed ?)" in lost and lost.endswith("| MISS |")


def lost_row(results):
    rows = [line for line in robustness_results.target_rows(results) if "does not complete" in line]
    assert len(rows) == 1
    return rows[0]


def test_lost_runs_that_never_drove_are_not_counted_and_a_missing_max_fails(tmp_path):
    results = tmp_path / "out"

    def sweep(name, runs, passages):
        """``runs`` of sweep.json, each with its seed, and its runs/seed-N.json's key passages."""
        (results / "sweeps" / name / "runs").mkdir(parents=True)
        runs = [{**r, "seed": seed} for seed, r in enumerate(runs)]
        (results / "sweeps" / name / "sweep.json").write_text(json.dumps({"runs": runs}))
        for seed, p in enumerate(passages):
            (results / "sweeps" / name / "runs" / f"seed-{seed}.json").write_text(
                json.dumps({"key_passage_error_m": p})
            )

    # a blackout: lost at the start, 0 m off, only the start key's passage: never drove
    sweep("points-blackout", [run("lost", 0.0, 0.0, None, 0.0)] * 3, [[0.0, None, None]] * 3)
    assert lost_row(results).endswith("| NOT RUN |")  # no run that drove was lost: nothing measured
    assert "0 such runs; 3 more never passed a key after their start, within 50 cm (not counted)" in lost_row(results)
    # lost after driving past keys: held to the limit, the worst named
    sweep("points-drop-70", [run("lost", 0.02, 0.07, 0.1, 0.1), run("lost", 0.02, 0.3, 0.1, 0.1)], [[0.0, 0.01]] * 2)
    row = lost_row(results)
    assert "2 such runs, worst 30.0 cm (`points-drop-70` seed 1); 3 more never passed" in row and row.endswith(
        "| PASS |"
    )
    # a run without its lateral max (null in sweep.json) is a failure, not a 0
    sweep("points-starve-60", [run("lost", None, None, None, 0.1)], [[0.0, 0.02, 0.01]])
    row = lost_row(results)
    assert "3 such runs, worst 30.0 cm" in row and "1 without a lateral max (a failure)" in row
    assert row.endswith("| MISS |")


def test_a_run_beyond_the_limit_counts_however_little_it_drove(tmp_path):
    results = tmp_path / "out"
    (results / "sweeps" / "points-start-off" / "runs").mkdir(parents=True)
    (results / "sweeps" / "points-start-off" / "sweep.json").write_text(
        json.dumps({"runs": [{**run("lost", 0.55, 0.6, None, 0.0), "seed": 4}]})
    )
    (results / "sweeps" / "points-start-off" / "runs" / "seed-4.json").write_text(
        json.dumps({"key_passage_error_m": [0.6, None]})
    )
    row = lost_row(results)
    assert "1 such runs, worst 60.0 cm (`points-start-off` seed 4)" in row and row.endswith("| MISS |")


def test_the_loop_targets_need_every_seed_and_hold_the_blackout_to_its_stop(tmp_path):
    results = tmp_path / "out"

    def sweep(name, runs, per_run=None):
        (results / "sweeps" / name / "runs").mkdir(parents=True)
        (results / "sweeps" / name / "sweep.json").write_text(json.dumps({"runs": runs}))
        for seed, r in enumerate(per_run or []):
            (results / "sweeps" / name / "runs" / f"seed-{seed}.json").write_text(json.dumps(r))

    def rows():
        scenarios = {n: {} for n in ("points-none", "points-drop-70", "points-blackout", "points-start-mid-blind")}
        lines = robustness_results.loop_target_rows(results, scenarios)
        return {line.split("|")[1].strip()[:40]: line for line in lines if line.startswith("| ") and "`" in line}

    good = run("completed", 0.02, 0.1, 0.1, 0.1)
    sweep("points-none", [good] * 10)
    sweep("points-drop-70", [good] * 9 + [run("lost", 0.02, 0.2, 0.1, 0.1)])
    sweep("points-start-mid-blind", [run("lost", 9.0, 15.0, 0.0, 0.0)] * 10)  # an ablation: left out
    stop = {"status": "lost", "lateral_max_m": 0.2, "max_coast_m": 1.52}
    sweep("points-blackout", [run("lost", 0.0, 0.2, None, 0.0)] * 10, [stop] * 10)
    every, drop, blackout = rows().values()
    assert "`points-drop-70` 9/10" in every and every.endswith("| MISS |")
    assert "2.00 cm over 9/10 completed" in drop and drop.endswith("| MISS |")  # a lost run fails it
    assert "10/10 stopped, worst 20.0 cm, coasted 1.52 to 1.52 m" in blackout and blackout.endswith("| PASS |")

    (results / "sweeps" / "points-drop-70" / "sweep.json").write_text(json.dumps({"runs": [good] * 10}))
    too_far = json.dumps({**stop, "max_coast_m": 1.7})
    (results / "sweeps" / "points-blackout" / "runs" / "seed-3.json").write_text(too_far)
    every, drop, blackout = rows().values()
    assert every.endswith("| PASS |") and drop.endswith("| PASS |")
    assert blackout.endswith("| MISS |")  # coasted past 1.5 m plus one period at 0.6 m/s (and the encoders' errors)
    blackout_runs = results / "sweeps" / "points-blackout" / "runs"
    for change in ({"lateral_max_m": 0.31}, {"status": "completed"}):  # too far off, or it never stopped
        (blackout_runs / "seed-3.json").write_text(json.dumps({**stop, **change}))
        assert list(rows().values())[2].endswith("| MISS |"), change
    (blackout_runs / "seed-3.json").write_text(json.dumps(stop))
    assert list(rows().values())[2].endswith("| PASS |")
    (blackout_runs / "seed-3.json").unlink()  # 9 runs' files of the 10 seeds: not measured as asked
    assert list(rows().values())[2].endswith("| NOT RUN |")
    (results / "sweeps" / "points-none" / "sweep.json").write_text(json.dumps({"runs": [good] * 3}))
    every = next(iter(rows().values()))
    assert "NOT RUN on 10 seeds: `points-none`" in every and every.endswith("| NOT RUN |")
