"""Figures of runs: every PNG written, valid, deterministic, and several runs overlaid."""

from __future__ import annotations

from dataclasses import replace

import cv2
import numpy as np
import pytest

from visnav_cli.errors import ConfigError
from visnav_cli.evaluation.report import FIGURES, write_open_loop_report, write_report
from visnav_cli.evaluation.run import RunResult, RunSummary, StepTable


def synthetic_run(offset_m: float, controller: str, n_keys: int = 6, steps_per_key: int = 20) -> RunResult:
    """A run along the straight z axis that starts ``offset_m`` to the side and converges,
    switching key every ``steps_per_key`` steps (a record as the replay writes it)."""
    n = n_keys * steps_per_key
    t = np.arange(n) * 0.1
    z = 0.3 * t
    x = offset_m * np.exp(-t / 3)
    rows = []
    for k in range(n):
        rows.append(
            {
                "stamp_ns": int(round(t[k] * 1e9)),
                "pose_true": (x[k], z[k], 0.01 * np.sin(t[k])),
                "v": 0.3,
                "omega": 0.05 * np.sin(t[k]),
                "key_index": 1 + k // steps_per_key,
                "e_c": 0.1 * np.exp(-t[k]),
                "e_d": 0.1 * np.exp(-1.2 * t[k]),
                "tracking_error": 0.1 * (np.exp(-t[k]) - np.exp(-1.2 * t[k])),
                "omega_t": 0.0,
                "omega_bar": 0.0,
                "image_error_px": 5.0 - (k % steps_per_key) * 0.2,
                "derotated_error_rad": 0.01,
                "parallax_rad": 0.1,
                "n_inliers": 50,
                "guard": False,
                "switched": (k % steps_per_key == steps_per_key - 1),
                "usable": True,
                "recovered": False,
                "relocalised": False,
            }
        )
    rows[3]["e_c"] = np.nan  # a step without a measurement
    key_z = np.arange(n_keys) * 0.3 * 0.1 * steps_per_key
    passage = tuple(float(offset_m * np.exp(-kz / 0.9)) for kz in key_z)
    summary = RunSummary(
        status="completed",
        keys_reached=n_keys,
        n_keys=n_keys,
        lateral_mean_m=float(np.mean(x)),
        lateral_rms_m=float(np.sqrt(np.mean(x**2))),
        lateral_max_m=float(np.max(np.abs(x))),
        key_passage_error_m=passage,
        max_domega_switch=0.001,
        max_domega_elsewhere=0.002,
        max_abs_omega=0.05,
        duration_s=float(t[-1]),
        controller=controller,
        mode="points",
        seed=0,
    )
    taught = np.stack([np.zeros(50), np.linspace(0, z[-1], 50)], axis=1)
    keys = np.stack([np.zeros(n_keys), key_z, np.zeros(n_keys)], axis=1)
    return RunResult(StepTable.from_rows(rows), summary, taught, keys, {"controller": controller})


def _png_shape(path):
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    image = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_COLOR)
    assert image is not None
    return image.shape


def test_report_writes_every_figure_for_one_run(tmp_path):
    written = write_report([("rt", synthetic_run(0.3, "rt"))], tmp_path)
    assert [p.name for p in written] == list(FIGURES)
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(FIGURES)  # no temporary files left
    for path in written:
        height, width, _ = _png_shape(path)
        assert height >= 500 and width >= 700
        image = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
        assert image.min() < 100  # something was drawn, not a blank page


def test_report_overlays_runs_and_is_deterministic(tmp_path):
    runs = [("rt", synthetic_run(0.3, "rt")), ("rt+", synthetic_run(-0.1, "rt+", n_keys=8))]
    one, two, again = tmp_path / "one", tmp_path / "two", tmp_path / "again"
    for d in (one, two, again):
        d.mkdir()
    write_report(runs[:1], one)
    write_report(runs, two)
    write_report(runs, again)
    for name in FIGURES:
        _png_shape(two / name)
        assert (two / name).read_bytes() == (again / name).read_bytes()
        assert (two / name).read_bytes() != (one / name).read_bytes()  # the second run is drawn too


def test_report_needs_a_run(tmp_path):
    with pytest.raises(ConfigError, match="at least one run"):
        write_report([], tmp_path)
    assert list(tmp_path.iterdir()) == []
    with pytest.raises(ConfigError, match="an open-loop report needs at least one evaluation"):
        write_open_loop_report([], tmp_path)
    assert list(tmp_path.iterdir()) == []


def test_top_view_is_in_the_map_frame_with_start_and_lost_markers_on_top(monkeypatch, tmp_path):
    """The figures as Foxglove shows the run (x_map = z, y_map = -x); markers above the keys;
    whole-number key ticks; legends of the time series beside the plot."""
    import matplotlib.pyplot as plt

    figures = {}
    monkeypatch.setattr(plt, "close", lambda fig: figures.setdefault(len(figures), fig))
    ok = synthetic_run(0.2, "rt+")
    lost = synthetic_run(-0.1, "rt")
    lost = RunResult(
        lost.steps, replace(lost.summary, status="lost"), lost.taught_xz, lost.key_poses_true, lost.settings
    )
    write_report([("ok", ok), ("lost", lost)], tmp_path)
    top, *others = (figures[i] for i in range(len(FIGURES)))
    ax = top.axes[0]
    taught = ax.lines[0]
    np.testing.assert_allclose(taught.get_xdata(), ok.taught_xz[:, 1])  # x_map = z
    np.testing.assert_allclose(taught.get_ydata(), -ok.taught_xz[:, 0])  # y_map = -x
    assert ax.get_xlabel() == "x (m, map frame)" and ax.get_ylabel() == "y (m, map frame)"
    keys_z = max(c.get_zorder() for c in ax.collections)
    markers = {
        line.get_marker(): line for line in ax.lines if line.get_marker() in ("o", "X") and len(line.get_xdata())
    }
    assert set(markers) == {"o", "X"} and all(m.get_zorder() > keys_z for m in markers.values())
    end = lost.steps.pose_true[-1]
    assert (markers["X"].get_xdata()[0], markers["X"].get_ydata()[0]) == (end[1], -end[0])  # where it stopped
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert "start" in labels and "tracking lost" in labels
    key_errors = others[FIGURES.index("key_errors.png") - 1].axes[0]
    assert all(float(t).is_integer() for t in key_errors.get_xticks())
    for fig in others:  # the legend sits right of the axes, not over the data
        assert fig.axes[0].get_legend().get_bbox_to_anchor().x0 > fig.axes[0].get_window_extent().x1 - 1
