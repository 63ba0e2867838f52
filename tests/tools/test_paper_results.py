"""tools/paper_results.py: docs/results.md from run.json and sweep.json files, PASS/MISS from the numbers."""

from __future__ import annotations

import importlib.util
import json
import sys
from dataclasses import replace

import pytest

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


@pytest.mark.parametrize("follows", [True, False])
def test_v_follows_the_curvature_is_measured_from_the_run(tmp_path, follows):
    """A run that slows for the bends ahead gives a rank correlation near -1; one whose v
    ignores them (random) gives one near 0."""
    import numpy as np

    from visnav_cli.evaluation.run import RunResult, StepTable
    from visnav_cli.evaluation.run_file import write_run
    from visnav_cli.sim.paths import PathSpec, build_path

    path_file = REPO_ROOT / "configs" / "paths" / "paper-loop.yaml"
    path = build_path(load(PathSpec, path_file))
    s_m = np.linspace(0.0, path.length_m - 1.0, 400)
    ahead = np.abs(path.curvature_at(s_m[:, None] + np.linspace(0.0, 1.0, 11))).mean(axis=1)
    v = 0.4 - 0.2 * ahead if follows else np.random.default_rng(0).uniform(0.2, 0.4, s_m.size)
    nan = float("nan")
    rows = [
        {
            "stamp_ns": k * 100_000_000,
            "pose_true": tuple(pose),
            "v": float(v[k]),
            "omega": 0.0,
            "key_index": 1,
            "e_c": nan,
            "e_d": nan,
            "tracking_error": nan,
            "omega_t": nan,
            "omega_bar": nan,
            "image_error_px": nan,
            "derotated_error_rad": nan,
            "parallax_rad": nan,
            "n_inliers": 0,
            "guard": False,
            "switched": False,
            "usable": True,
        }
        for k, pose in enumerate(path.poses_at(s_m))
    ]
    run = RunResult(StepTable.from_rows(rows), BASE, path.sample(0.1)[:, :2], np.zeros((2, 3)), {})
    write_run(tmp_path / "run.mcap", run)
    rho = paper_results.v_curvature_correlation(tmp_path / "run.mcap", path_file)
    assert rho < -0.95 if follows else abs(rho) < 0.2
