"""tools/autonomy.py on a small part: runs until the distance is driven, resumes from its cache,
measures each run from its file, and writes its table, figure and document section."""

from __future__ import annotations

import csv
import importlib.util
import sys

import numpy as np
import pytest

from visnav_cli.evaluation.autonomy import AutonomyPart, Fault, PathChoice
from visnav_cli.evaluation.executors import LocalExecutor
from visnav_cli.evaluation.run_file import read_run
from visnav_cli.io.config import REPO_ROOT

sys.path.insert(0, str(REPO_ROOT / "tools"))
_spec = importlib.util.spec_from_file_location("autonomy_tool", REPO_ROOT / "tools" / "autonomy.py")
autonomy = importlib.util.module_from_spec(_spec)
sys.modules["autonomy_tool"] = autonomy  # (its dataclasses look their module up)
_spec.loader.exec_module(autonomy)

SCENARIO = """\
name: small
world: corridor
path: room-loop
camera: paper-sim
points: {spacing_m: 1.0, noise_px: 0.5, landmarks: around-path}
profile: {v_min: 0.3, v_max: 0.4, d_min: 0.8}
replay:
  controller: {kind: rt+}
  noise_px: 0.5
"""


@pytest.fixture(scope="module")
def ran(tmp_path_factory):
    folder = tmp_path_factory.mktemp("autonomy")
    (folder / "small.yaml").write_text(SCENARIO)
    part = AutonomyPart(
        name="small",
        scenario=str(folder / "small.yaml"),
        km=0.025,
        paths=(PathChoice("room-loop"),),
        generated_share=0.5,
        generated_length_m=(8.0, 10.0),
        start_left_m=0.2,
        start_heading_deg=5.0,
        faults=(
            Fault("outliers", 0.5, {"replay.faults.outlier_fraction": (0.0, 0.2)}),
            # every frame after the first dropped: a loss within the first metre, its path left to a person
            Fault("blackout", 0.3, {"replay.faults.drop_rate": (1.0, 1.0)}),
        ),
    )
    executor = LocalExecutor(1)
    draws, distances, records = autonomy.run_part(part, folder / "out", executor, None)
    return part, folder / "out", executor, draws, distances, records


def test_runs_are_added_until_the_distance_is_driven(ran):
    part, out, _, draws, distances, records = ran
    driven = [d.driven_m for d in distances]
    assert sum(driven) >= 25.0 > sum(driven[:-1])  # the last one was needed (no run crashes here)
    assert [r["seed"] for r in records] == [d.seed for d in draws] == list(range(len(draws)))
    assert sorted(p.name for p in (out / "scenarios").iterdir()) == sorted(f"run-{d.seed}.yaml" for d in draws)
    generated = [d for d in draws if d.generated is not None]
    assert all((out / "inputs" / f"generated-{d.generated}.yaml").exists() for d in generated)


def nearest_on_polyline(xz, polyline, s_high=np.inf):
    """Brute force, independent of visnav_cli.evaluation.metrics: the distance (T,) from each
    position to the polyline (P, 2) and the arc length (T,) of its nearest point, among the
    segments that begin at most ``s_high`` along it."""
    a, b = polyline[:-1], polyline[1:]
    length = np.linalg.norm(b - a, axis=1)
    s0 = np.concatenate([[0.0], np.cumsum(length)])[:-1]
    keep = s0 <= s_high
    a, b, length, s0 = a[keep], b[keep], length[keep], s0[keep]
    u = np.clip(np.einsum("tpk,pk->tp", xz[:, None, :] - a[None], b - a) / length**2, 0.0, 1.0)
    d = np.linalg.norm(xz[:, None, :] - (a[None] + u[..., None] * (b - a)[None]), axis=2)
    best = np.argmin(d, axis=1)
    rows = np.arange(len(xz))
    return d[rows, best], s0[best] + u[rows, best] * length[best]


def test_each_run_is_measured_from_its_file(ran):
    """Distance, envelope, distance left and lateral max against a computation of their own
    from the run file's true poses and taught path."""
    _, out, _, draws, distances, _ = ran
    assert any(d.status == "lost" for d in distances) and any(d.status == "completed" for d in distances)
    for i, d in enumerate(distances):
        run = read_run(out / "runs" / f"cell-{i}-seed-{draws[i].seed}.mcap")
        xz, taught = run.steps.pose_true[:, :2], run.taught_xz
        travelled = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(xz, axis=0).T))])
        path_m = float(np.hypot(*np.diff(taught, axis=0).T).sum())
        # the robot is never farther along its path than it drove (these runs start at its start, at
        # most 0.2 m off): the segments beyond that are the far end of a loop, not where it is
        off_m, s_m = nearest_on_polyline(xz, taught, travelled[-1] + 1.0)
        out_at = np.flatnonzero((travelled > 5.0) & (off_m > 0.5))
        last = int(out_at[0]) if out_at.size else len(xz) - 1
        assert d.status == run.summary.status
        assert d.driven_m == pytest.approx(travelled[-1], rel=1e-12)
        assert d.envelope_exit_m == (travelled[last] if out_at.size else None)
        assert d.autonomous_m == pytest.approx(travelled[last], rel=1e-12)
        # metrics projects onto the same polyline resampled every 1 mm, then steps along the
        # leg's tangent: exact on a leg, and a step past a vertex errs by far less than 1 um at
        # these 5 cm legs (0 was seen on every run here)
        assert d.lateral_max_m == pytest.approx(off_m[: last + 1].max(), abs=1e-6)
        if run.summary.completed and not out_at.size:
            assert d.remaining_m == 0.0 and d.driven_m == pytest.approx(path_m, rel=0.1)  # about its path
        else:  # the rest of the path from where it stopped (the same projection as above)
            assert d.remaining_m == pytest.approx(path_m - s_m[last], abs=1e-6)


def test_a_resumed_part_runs_nothing_again(ran):
    part, out, executor, draws, distances, _ = ran
    stamps = {p.name: p.stat().st_mtime_ns for p in (out / "runs").iterdir()}
    again = autonomy.run_part(part, out, executor, None)
    assert again[0] == draws and again[1] == distances
    assert {p.name: p.stat().st_mtime_ns for p in (out / "runs").iterdir()} == stamps


def test_the_table_figure_and_section(ran, tmp_path):
    part, _, _, draws, distances, _ = ran
    autonomy.runs_csv(draws, distances, tmp_path / "runs.csv")
    rows = list(csv.DictReader((tmp_path / "runs.csv").open()))
    assert [int(r["seed"]) for r in rows] == [d.seed for d in draws]
    assert [float(r["driven_m"]) for r in rows] == pytest.approx([d.driven_m for d in distances], abs=1e-3)
    assert [float(r["autonomous_m"]) for r in rows] == pytest.approx([d.autonomous_m for d in distances], abs=1e-3)
    assert [r["envelope_exit_m"] for r in rows] == [
        "" if d.envelope_exit_m is None else f"{d.envelope_exit_m:.3f}" for d in distances
    ]
    pooled = autonomy.pool(part, draws, distances)
    # the share and the distance left, summed here from the runs' own figures
    autonomous_m = sum(min(d.driven_m, d.envelope_exit_m or np.inf) for d in distances)
    left_m = sum(d.remaining_m for d in distances)
    a = pooled.autonomy
    assert a.autonomous_km == pytest.approx(autonomous_m / 1000) and a.remaining_km == pytest.approx(left_m / 1000)
    assert a.share == pytest.approx(autonomous_m / (autonomous_m + left_m)) and a.share < 1.0  # the blackouts
    assert a.losses == sum(d.status != "completed" or d.envelope_exit_m is not None for d in distances)
    autonomy.figure(part, pooled, tmp_path / "small.png")
    assert (tmp_path / "small.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    text = autonomy.section(part, "points", pooled, 12.0, "small.png")
    assert a.runs == len(draws) and f"| {a.runs} | {a.completed} | {a.left_envelope} |" in text
    assert f"| {a.autonomous_km:.2f} | {a.remaining_km:.2f} | {100 * a.share:.1f} % |" in text
    assert "![small.png](autonomy/small.png)" in text and "| outliers |" in text


def test_the_section_counts_a_run_out_of_the_envelope_as_a_loss(ran):
    part, _, _, draws, _, _ = ran
    from visnav_cli.evaluation.autonomy import RunDistance

    # completed by its status, but out of the envelope at 30 m of the 50 m it drove, 20 m of its path left
    out = RunDistance("completed", "", 50.0, 20.0, 30.0 * 0.1**2, 0.55, envelope_exit_m=30.0)
    inside = RunDistance("completed", "", 40.0, 0.0, 40.0 * 0.01**2, 0.2, pauses=1, paused_s=2.0)
    pooled = autonomy.pool(part, draws[:2], [out, inside])
    text = autonomy.section(part, "points", pooled, 1.0, "small.png")
    # runs, completed inside the envelope, left it, km driven, km autonomously, km left, share, losses
    assert "| 2 | 1 | 1 | 0.09 | 0.07 | 0.02 | 77.8 % | 1 | 14.29 | 1 (14.29 per km; 2.0 s) |" in text
    assert "- left the 0.5 m envelope: 1" in text
