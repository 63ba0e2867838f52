"""tools/paper_results.py: docs/results.md from run.json and sweep.json files, PASS/MISS from the numbers."""

from __future__ import annotations

import importlib.util
import json
import shutil
import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest

from tests.evaluation.run_rows import blind_row
from visnav_cli.evaluation.pipeline import sweep_document
from visnav_cli.evaluation.run import RunSummary
from visnav_cli.evaluation.run_file import write_summary_json
from visnav_cli.evaluation.scenario import Scenario, sweep_stats
from visnav_cli.io.config import REPO_ROOT, load

_spec = importlib.util.spec_from_file_location("paper_results", REPO_ROOT / "tools" / "paper_results.py")
paper_results = sys.modules.setdefault("paper_results", importlib.util.module_from_spec(_spec))
_spec.loader.exec_module(paper_results)

BASE = RunSummary(
    status="completed",
    keys_reached=55,
    n_keys=55,
    lateral_mean_m=0.005,
    lateral_rms_m=0.01,
    lateral_max_m=0.03,
    key_passage_error_m=(0.0,) * 55,
    max_domega_switch=0.005,
    max_domega_elsewhere=0.02,
    max_abs_omega=0.6,
    duration_s=170.0,
    controller="rt+",
    mode="points",
    seed=0,
)


def write_runs(results, **changes: dict) -> None:
    for name, fields in changes.items():
        (results / name).mkdir(parents=True, exist_ok=True)
        write_summary_json(results / name / "run.json", replace(BASE, **fields))


def write_sweep(results, name: str, statuses: list[str], folder: str = "sweeps", **fields) -> None:
    where = "heldout/" if folder == "heldout" else ""
    scenario = load(Scenario, REPO_ROOT / "configs" / "scenarios" / f"{where}{name}.yaml")
    summaries = [
        replace(BASE, seed=i, status=s, lateral_rms_m=0.01 + 0.001 * i, **fields) for i, s in enumerate(statuses)
    ]
    stats = sweep_stats(name, range(len(statuses)), summaries)
    (results / folder / name).mkdir(parents=True)
    (results / folder / name / "sweep.json").write_text(json.dumps(sweep_document(scenario, stats, summaries)))


def result_of(text: str, claim: str, scenario: str | None = None) -> str:
    claim = claim.replace("|", "\\|")  # escaped in the table
    rows = [
        line
        for line in text.splitlines()
        if line.startswith(f"| {claim} |") and (scenario is None or f"| {scenario} |" in line)
    ]
    assert len(rows) == 1, (claim, rows)
    return rows[0].rstrip(" |").rsplit("| ", 1)[1]


@pytest.mark.parametrize(
    "value, limit, at_least, expected",
    [
        (0.02, 0.02, False, "PASS"),
        (0.0200001, 0.02, False, "MISS"),
        (0.0199, 0.02, False, "PASS"),
        (10.0, 10.0, True, "PASS"),
        (9.9999, 10.0, True, "MISS"),
        (float("nan"), 1.0, False, "MISS"),
        (None, 1.0, False, "NOT RUN"),
    ],
)
def test_verdict(value, limit, at_least, expected):
    assert paper_results.verdict(value, limit, at_least) == expected


def test_results_md_from_runs_and_sweeps(tmp_path):
    results, figures = tmp_path / "out", tmp_path / "docs" / "figures"
    write_runs(
        results,
        **{
            "sim1-rtplus": {"lateral_rms_m": 0.0151, "lateral_max_m": 0.06, "max_domega": 0.1},  # RMS just above
            "sim1-rt": {
                "controller": "rt",
                "key_passage_error_m": (0.0, -0.2, -0.049) + (0.0,) * 52,
                "max_domega": 0.05,
            },
            "sim1-rtplus-noise": {"lateral_rms_m": 0.029},
            "sim2-rt": {"status": "lost", "lateral_rms_m": 0.05, "controller": "rt"},
            "sim2-rtplus": {"lateral_rms_m": 0.0501},
            "sim1-rt-none": {"max_domega_switch": 0.01, "max_domega": 0.06, "controller": "rt"},
            "sim1-centroid": {"max_domega": 0.5, "controller": "centroid"},
        },
    )
    write_sweep(results, "sim1-rtplus", ["completed"] * 19 + ["lost"])
    write_sweep(results, "sim1-images-rtplus", ["completed"] * 3)
    write_sweep(results, "heldout-mixed-tight", ["completed"] * 20, folder="heldout")
    write_sweep(results, "sim1-rt-noise", ["completed"] * 20, max_domega=0.2)
    (figures / "sim1").mkdir(parents=True)
    (figures / "sim1" / "top_view.png").write_bytes(b"png")
    output = tmp_path / "docs" / "results.md"
    assert (
        paper_results.main(
            [
                str(results),
                "--figures",
                str(figures),
                "--scenarios",
                str(REPO_ROOT / "configs" / "scenarios"),
                "-o",
                str(output),
            ]
        )
        == 0
    )
    text = output.read_text()
    assert f"\nMachine: {paper_results.machine()}.\n" in text.split("## Targets")[0]  # with the lock's digest
    assert result_of(text, "Simulation 1, RT+, no noise: lateral RMS") == "MISS"
    assert "lateral RMS: 1.51 cm" in text and "<= 1.5 cm" in text  # shown with the digits that make it a miss
    assert (
        paper_results.show(0.0200001, "cm") == "2.00001 cm"
        and paper_results.show(0.0100001, "rad/s") == "0.0100001 rad/s"
    )
    expected = {
        "Simulation 1, RT+, no noise: lateral max": "PASS",
        "Simulation 1, RT on the path, no noise: lateral RMS": "PASS",
        "RT from the off-path start: within 5 cm of the path by the third key": "PASS",
        "Simulation 1, RT (off-path start), no noise: largest |delta omega| anywhere": "PASS",
        "Simulation 1, RT on the path, no noise: largest |delta omega| anywhere": "MISS",
        "Simulation 1, RT+, no noise: largest |delta omega| anywhere": "PASS",
        "Centroid baseline's largest |delta omega| at least 10 times RT's (both anywhere, Simulation 1)": "PASS",
        "RT, distance none: |delta omega| at key switches": "PASS",
        "Simulation 1, 0.5 px noise, RT+: lateral RMS": "PASS",
        "Simulation 2, RT: completes": "MISS",
        "Simulation 2, RT: lateral RMS": "PASS",
        "Simulation 2, RT+: completes": "PASS",
        "Simulation 2, RT+: lateral RMS": "MISS",
        "Paper: RT+ tracks better than RT at fixed spacing (Simulation 1, both on the path)": "MISS",  # 0.01 / 0.0151
        "Paper: RT+ is more sensitive to long random spacing (Simulation 2 against 1)": "MISS",  # 1.002 / 1.51
        "Images mode, RT+: completes": "NOT RUN",
        "Images mode, RT+: lateral RMS": "NOT RUN",
    }
    for claim, verdict in expected.items():
        assert result_of(text, claim) == verdict, claim
    assert result_of(text, "20 seeds: 100% completion", "sim1-rtplus") == "MISS"
    assert "19/20 completed (95%)" in text
    # fewer seeds than asked: NOT RUN, whatever they show
    assert result_of(text, "20 seeds: 100% completion (3 seeds, fewer than 20)", "sim1-images-rtplus") == "NOT RUN"
    assert result_of(text, "20 seeds: 100% completion", "sim1-rt-noise") == "PASS"
    assert result_of(text, "20 seeds: median lateral RMS", "sim1-rt-noise") == "PASS"  # 1.95 cm
    assert result_of(text, "20 seeds: median of the largest |delta omega|", "sim1-rt-noise") == "MISS"  # 0.2
    held_out = text.split("## Held-out scenarios (issue 11)")[1].split("## Runs")[0]
    assert "| 20 seeds: median lateral RMS | heldout-mixed-tight |" in held_out and "PASS" in held_out
    assert "**14 of 26 targets met**; 8 missed, 4 not run." in text  # v follows the curvature: no run MCAP
    assert "| sim2-rt | rt | points | lost | 55/55 |" in text
    assert "![sim1: top view](figures/sim1/top_view.png)" in text
    assert "velocities.png" not in text and "### Simulation 2" not in text  # only the figures drawn
    assert "| sim1-images-rtplus | Simulation 1 in images mode" in text  # the scenarios' descriptions
    write_runs(results, **{"sim1-rt": {"max_domega": 0.0, "controller": "rt"}})
    paper_results.main([str(results), "--figures", str(figures), "-o", str(output)])
    text = output.read_text()
    claim = "Centroid baseline's largest |delta omega| at least 10 times RT's (both anywhere, Simulation 1)"
    assert result_of(text, claim) == "MISS" and "centroid / RT: - |" in text  # no ratio over an exact 0
    again = tmp_path / "again.md"
    paper_results.main([str(results), "--figures", str(figures), "-o", str(again)])
    assert again.read_text().split("## Figures")[0] == text.split("## Figures")[0]  # deterministic


def test_missing_results_folder(tmp_path, capsys):
    assert paper_results.main([str(tmp_path / "none"), "-o", str(tmp_path / "r.md")]) == 2
    assert "no results folder" in capsys.readouterr().err and not (tmp_path / "r.md").exists()


PAPER_LOOP = REPO_ROOT / "configs" / "paths" / "paper-loop.yaml"


def curvature_run(target, drive: str) -> None:
    """A run file on the paper loop whose robot moves s += speed * 0.1 s along the path each
    period: ``drive`` "follows" slows for the bends of the next metre (and commands what it
    drives), "random" drives and commands random speeds, "commanded" commands the slowing but
    drives at a constant speed (a robot that never obeyed the profile)."""

    from visnav_cli.evaluation.run import RunResult, StepTable
    from visnav_cli.evaluation.run_file import write_run
    from visnav_cli.sim.paths import PathSpec, build_path

    path = build_path(load(PathSpec, PAPER_LOOP))

    def ahead(s):
        return np.abs(path.curvature_at(s + np.linspace(0.0, 1.0, 11))).mean()

    rng, s, rows = np.random.default_rng(0), [0.0], []
    keys_s = np.arange(0.0, path.length_m, 1.0)  # a key every metre, the step heading for the next
    while s[-1] < path.length_m - 1.0:
        slowing = 0.4 - 0.2 * ahead(s[-1])
        commanded = rng.uniform(0.2, 0.4) if drive == "random" else slowing
        driven = 0.3 if drive == "commanded" else commanded
        rows.append((commanded, min(int(np.searchsorted(keys_s, s[-1], side="right")), len(keys_s) - 1)))
        s.append(s[-1] + 0.1 * driven)
    poses = path.poses_at(np.array(s[:-1]))
    step_rows = [blind_row(k, tuple(pose), float(v), key) for k, (pose, (v, key)) in enumerate(zip(poses, rows))]
    run = RunResult(StepTable.from_rows(step_rows), BASE, path.sample(0.1)[:, :2], path.poses_at(keys_s), {})
    target.parent.mkdir(parents=True, exist_ok=True)
    write_run(target, run)


@pytest.mark.parametrize("drive", ["follows", "random", "commanded"])
def test_v_follows_the_curvature_is_measured_on_the_driven_speed(tmp_path, drive):
    """A robot that slows for the bends ahead gives a rank correlation near -1 (it passes the
    -0.5 target); one whose speed ignores them (random) gives one near 0, and one commanded to
    slow that drives at a constant speed (the command is not what is measured) none at all (NaN):
    both miss."""
    curvature_run(tmp_path / "run.mcap", drive)
    rho = paper_results.v_curvature_correlation(tmp_path / "run.mcap", PAPER_LOOP)
    assert paper_results.verdict(rho, -0.5) == ("PASS" if drive == "follows" else "MISS")
    if drive == "follows":
        assert rho < -0.95
    elif drive == "random":
        assert abs(rho) < 0.2
    else:
        assert np.isnan(rho)


def test_the_curvature_target_takes_the_worst_of_every_noisy_run(tmp_path, monkeypatch):
    """The noisy scenario's run and one kept run per seed of its sweep: the least negative
    correlation is the one measured, so one run that ignores the bends is a miss, and a run
    asked for that is not there (a sweep that kept no runs) is NOT RUN, saying how many."""
    results = tmp_path / "out"
    write_runs(results, **{paper_results.CURVATURE_RUN: {}})
    claim = next(t.claim for t in paper_results.TARGETS if t.claim.startswith("Paper: v follows the curvature"))
    quantity = "rank correlation of the driven speed with the true path's \\|curvature\\| over the next metre: "

    def measured() -> tuple[str, str]:
        text = paper_results.render(
            results, tmp_path / "figures", REPO_ROOT / "configs" / "scenarios", tmp_path / "r.md"
        )
        [row] = [line for line in text.splitlines() if line.startswith(f"| {claim} |")]
        cell = row.split(" | ")[2]
        assert cell.startswith(quantity)
        return cell.removeprefix(quantity), result_of(text, claim)

    assert measured() == ("-", "NOT RUN")  # no run file: nothing measured
    curvature_run(results / paper_results.CURVATURE_RUN / "run.mcap", "follows")
    assert measured() == (
        "- (1 of the 21 runs asked: the scenario's and one per seed of its sweep, which keeps them with visnav "
        "sweep --keep-runs)",
        "NOT RUN",
    )  # the run alone is not the 21 (20 seeds and the run) the target is measured on
    monkeypatch.setattr(paper_results, "SWEEP_SEEDS", 3)  # a sweep of 3 seeds is the whole sweep from here
    write_sweep(results, paper_results.CURVATURE_RUN, ["completed"] * 3)
    kept = results / "sweeps" / paper_results.CURVATURE_RUN / "runs"
    kept.mkdir()
    for seed in (0, 2):
        shutil.copy(results / paper_results.CURVATURE_RUN / "run.mcap", kept / f"seed-{seed}.mcap")
    cell, result = measured()
    assert result == "NOT RUN" and cell.startswith("- (3 of the 4 runs asked")  # seed 1's is missing
    curvature_run(kept / "seed-1.mcap", "follows")
    cell, result = measured()
    rho, rest = cell.split(" ", 1)
    assert result == "PASS" and float(rho) < -0.95 and rest == "rho (the least negative of 4 runs)"
    curvature_run(kept / "seed-1.mcap", "random")
    cell, result = measured()
    assert result == "MISS" and abs(float(cell.split()[0])) < 0.2  # the random one's


def test_the_curvature_target_is_measured_under_noise_on_what_make_paper_keeps(tmp_path):
    """The target's scenario draws pixel noise in its memory and its replay, on the path it is
    measured against; and make paper's recipes write its run and keep its sweep's runs (visnav
    sweep --keep-runs) where the tool reads them."""
    scenario = load(Scenario, REPO_ROOT / "configs" / "scenarios" / f"{paper_results.CURVATURE_RUN}.yaml")
    assert (
        scenario.points.noise_px > 0 and scenario.replay.noise_px > 0 and scenario.path == paper_results.CURVATURE_PATH
    )
    if shutil.which("make") is None:
        pytest.skip("needs make to read make paper's recipes")
    out = tmp_path / "paper"
    targets = [
        out / paper_results.CURVATURE_RUN / "run.json",
        out / "sweeps" / paper_results.CURVATURE_RUN / "sweep.json",
    ]
    recipes = subprocess.run(
        ["make", "-n", "-C", str(REPO_ROOT), f"PAPER_OUT={out}", *map(str, targets)],
        capture_output=True,
        text=True,
        check=True,
    ).stdout.splitlines()
    [run] = [line.split() for line in recipes if " scenario run " in line]
    [sweep] = [line.split() for line in recipes if " sweep " in line]
    assert run[run.index("-o") + 1] == str(out / paper_results.CURVATURE_RUN)  # its run.mcap
    assert "--keep-runs" in sweep and sweep[sweep.index("-o") + 1] == str(targets[1].parent)
    asked = paper_results.curvature_runs(out, {"seeds": [0, 1]})
    assert asked == [
        out / paper_results.CURVATURE_RUN / "run.mcap",
        *(targets[1].parent / "runs" / f"seed-{s}.mcap" for s in (0, 1)),
    ]


def test_a_sweep_whose_seeds_change_nothing_is_shown_as_one_run(tmp_path):
    results = tmp_path / "out"
    scenario = load(Scenario, REPO_ROOT / "configs" / "scenarios" / "sim1-rt.yaml")
    same = [replace(BASE, seed=i) for i in range(20)]  # 20 seeds, every figure equal
    (results / "sweeps" / "sim1-rt").mkdir(parents=True)
    (results / "sweeps" / "sim1-rt" / "sweep.json").write_text(
        json.dumps(sweep_document(scenario, sweep_stats("sim1-rt", range(20), same), same))
    )
    write_sweep(results, "sim1-rt-noise", ["completed"] * 20)  # the seeds differ (lateral RMS)
    text = paper_results.render(results, tmp_path / "figures", REPO_ROOT / "configs" / "scenarios", tmp_path / "r.md")
    label = "1 run: no random draw; 20 seeds give the same run"
    assert result_of(text, f"{label}: completes", "sim1-rt") == "PASS"
    assert "| 20 seeds: 100% completion | sim1-rt |" not in text
    assert result_of(text, "20 seeds: 100% completion", "sim1-rt-noise") == "PASS"
    assert f"| sim1-rt | {label} | completed | 1 | 3 | " in text  # one value, not a spread over seeds
    assert "| sim1-rt-noise | 20 | 20 (100%) |" in text
    lost = [replace(BASE, seed=i, status="lost") for i in range(3)]
    (results / "sweeps" / "sim1-rt" / "sweep.json").write_text(
        json.dumps(sweep_document(scenario, sweep_stats("sim1-rt", range(3), lost), lost))
    )
    text = paper_results.render(results, tmp_path / "figures", REPO_ROOT / "configs" / "scenarios", tmp_path / "r.md")
    assert result_of(text, "1 run: no random draw; 3 seeds give the same run: completes", "sim1-rt") == "MISS"


LIVING_ROOM = REPO_ROOT / "configs" / "paths" / "living-room.yaml"


def real_run(target, join_s: float = 15.0) -> None:
    """A run file on the living-room path at 0.1 m/s whose robot starts 0.4 m right of the path
    and closes that error linearly, reaching the path at ``join_s`` seconds: omega +0.15 rad/s
    on the way, then (from within 2 cm) exactly the path's v * curvature (and omega_bar 0.8 of
    it); image error (14) 50 px while it approaches, 2 px after."""
    from visnav_cli.evaluation.run import RunResult, StepTable
    from visnav_cli.evaluation.run_file import write_run
    from visnav_cli.sim.paths import PathSpec, build_path

    path = build_path(load(PathSpec, LIVING_ROOM))
    keys_s = np.arange(0.0, path.length_m, 1.0)
    t = np.arange(0.0, (path.length_m - 0.5) / 0.1, 0.1)
    s = 0.1 * t
    lateral = -0.4 * np.clip(1.0 - t / join_s, 0.0, 1.0)  # + left; the start is right of the path
    x, z, phi = path.poses_at(s).T
    poses = np.stack([x - lateral * np.cos(phi), z - lateral * np.sin(phi), phi], axis=1)  # left: (-cos, -sin)
    nominal = 0.1 * path.curvature_at(s)
    rows = []
    for k in range(len(t)):
        key = min(int(np.searchsorted(keys_s, s[k], side="right")), len(keys_s) - 1)
        row = blind_row(k, tuple(poses[k]), 0.1, key)
        on = abs(lateral[k]) <= paper_results.JOIN_M  # on the path
        row.update(omega=nominal[k] if on else 0.15, omega_bar=0.8 * nominal[k], image_error_px=2.0 if on else 50.0)
        rows.append(row)
    summary = replace(BASE, controller="rt", mode="images", n_keys=len(keys_s), keys_reached=len(keys_s))
    run = RunResult(StepTable.from_rows(rows), summary, path.sample(0.1)[:, :2], path.poses_at(keys_s), {})
    target.parent.mkdir(parents=True, exist_ok=True)
    write_run(target, run)


def test_the_real_experiment_section_measures_where_the_robot_joins_and_after(tmp_path):
    """Fig. 8's quantities from a run file: the join is the first period within 2 cm (0.4 m
    closed linearly over 15 s: at 14.3 s, 1.43 m along), the error after it at most that 2 cm,
    omega before it the approach's +0.15 and after it the path's shape exactly (correlation 1
    with v * curvature and with omega_bar, which is 0.8 of it), the image error per key."""
    results = tmp_path / "out"
    real_run(results / paper_results.REAL_RUN / "run.mcap")
    r = paper_results.real_experiment(results / paper_results.REAL_RUN / "run.mcap", LIVING_ROOM)
    assert r.status == "completed" and r.start_error_m == pytest.approx(-0.4, abs=1e-6)
    assert r.join_t_s == pytest.approx(14.3) and r.join_s_m == pytest.approx(1.43, abs=1e-3) and r.join_key == 2
    assert 0.0186 < r.max_after_m <= 0.02 and r.rms_after_m < r.max_after_m
    assert r.omega_before == (0.15, 0.15)
    assert r.omega_path_corr == pytest.approx(1.0) and r.omega_bar_corr == pytest.approx(1.0)
    assert r.omega_path_max_diff < 1e-6  # the robot's arc length is found again by projection, to microns
    assert [k for k, _ in r.key_image_error_px] == list(range(1, 8))
    assert dict(r.key_image_error_px)[1] == 50.0 and dict(r.key_image_error_px)[3] == 2.0
    text = paper_results.render(results, tmp_path / "figures", REPO_ROOT / "configs" / "scenarios", tmp_path / "r.md")
    assert "## The real experiment (Fig. 8), in the simulator" in text
    assert "joins it after 14.3 s, 1.43 m along the path (heading for key 2)" in text
    assert "omega goes from +0.150 to +0.150 rad/s (+: left; the start is to the right of the path)" in text
    assert "key 1 50 (before joining), key 2 2, key 3 2," in text
    never = tmp_path / "never"
    real_run(never / paper_results.REAL_RUN / "run.mcap", join_s=1e9)  # approaches, never within 2 cm
    r = paper_results.real_experiment(never / paper_results.REAL_RUN / "run.mcap", LIVING_ROOM)
    assert r.join_t_s is None and np.isnan(r.rms_after_m) and np.isnan(r.omega_path_corr)
    assert r.omega_before == (0.15, 0.15)
    assert "joins it never" in "\n".join(paper_results.real_section(never))
    assert "NOT RUN" in "\n".join(paper_results.real_section(tmp_path / "none"))
