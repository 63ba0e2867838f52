"""Figures of replay runs, several overlaid, like the paper's Fig. 5 to 7 (matplotlib, Agg).

:func:`write_report` draws, from :class:`~visnav_cli.evaluation.run.RunResult` records, one PNG per
figure of :data:`FIGURES`, every run in its own colour with a legend:

- ``top_view.png``: the taught path, the replayed (true) paths, their starts, where a lost run
  stopped and the key images' true positions, in the REP-103 map frame the run MCAP's poses
  use (x forward at the start, y to the left; Foxglove's 3D view seen from above);
- ``velocities.png``: omega and v over time, key switches marked;
- ``epipole.png``: the measured epipole e_c against the reference e_d (8), and the tracking
  error e_c - e_d (6);
- ``image_error.png``: the image error (14) over time, key switches marked;
- ``key_errors.png``: the lateral error to the taught path at each key passage.

For open-loop evaluations (``visnav evaluate``), :func:`write_open_loop_report` draws
:data:`OPEN_LOOP_FIGURES`:

- ``open_loop_offset.png``: the lateral offset from the taught path along the run, and the
  commanded omega with the frames whose command turns toward the path marked (and away);
- ``open_loop_keys.png``: the key index against the key nearest by pose.

The true poses drawn here are the simulator's, for figures only. PNGs carry no software or
date metadata, so the same runs give the same bytes.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.ticker import MaxNLocator

from visnav_cli.errors import ConfigError
from visnav_cli.evaluation.open_loop import OpenLoopSummary, PoseMetrics
from visnav_cli.evaluation.run import RunResult
from visnav_cli.frames import paper2ros_xy
from visnav_cli.io.atomic import atomic_path

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

#: An RGBA colour of a run (the tab10 colour map's).
Colour = tuple[float, float, float, float]
#: The (label, run) pairs of a report, overlaid in order.
Runs = Sequence[tuple[str, RunResult]]

#: The figures :func:`write_report` writes, in order.
FIGURES = ("top_view.png", "velocities.png", "epipole.png", "image_error.png", "key_errors.png")
#: The figures :func:`write_open_loop_report` writes, in order.
OPEN_LOOP_FIGURES = ("open_loop_offset.png", "open_loop_keys.png")
#: The (label, run, summary, metrics) of an open-loop report, overlaid in order.
Evaluations = Sequence[tuple[str, RunResult, OpenLoopSummary, PoseMetrics | None]]
_DPI = 100


def _time_s(run: RunResult) -> np.ndarray:
    """(T,) seconds since the run's first step."""
    stamps = run.steps.stamp_ns.astype(np.int64)
    return (stamps - stamps[0]) / 1e9 if len(stamps) else np.zeros(0)


def _mark_switches(ax: Axes, run: RunResult, colour: Colour) -> None:
    """Thin vertical lines at the steps that switched key."""
    for t in _time_s(run)[run.steps.switched.astype(bool)]:
        ax.axvline(t, color=colour, linewidth=0.8, alpha=0.6, linestyle=":")


def _top_view(fig: Figure, runs: Runs, colours: Sequence[Colour]) -> None:
    """Drawn in the REP-103 map frame, as Foxglove's 3D view shows the run: x_map = z, y_map = -x."""
    ax = fig.subplots()
    taught = np.stack(paper2ros_xy(runs[0][1].taught_xz[:, 0], runs[0][1].taught_xz[:, 1]), axis=1)
    ax.plot(taught[:, 0], taught[:, 1], color="0.6", linewidth=3, alpha=0.5, label="taught path")
    drawn: list[np.ndarray] = []  # key sets already drawn (runs of one memory share them)
    for (label, run), colour in zip(runs, colours):
        xy = np.stack(paper2ros_xy(run.steps.pose_true[:, 0], run.steps.pose_true[:, 1]), axis=1)
        ax.plot(xy[:, 0], xy[:, 1], color=colour, linewidth=1.1, label=f"{label} ({run.summary.status})")
        if len(xy):  # on top of the keys: the start, and where a lost run stopped
            ax.plot(
                *xy[0],
                marker="o",
                markerfacecolor="none",
                markeredgecolor=colour,
                markersize=11,
                markeredgewidth=1.6,
                zorder=5,
            )
            if run.summary.status == "lost":
                ax.plot(*xy[-1], marker="X", color=colour, markeredgecolor="k", markersize=11, zorder=5)
        keys = run.key_poses_true
        if not any(k.shape == keys.shape and np.array_equal(k, keys, equal_nan=True) for k in drawn):
            drawn.append(keys)
            key_xy = paper2ros_xy(keys[:, 0], keys[:, 1])
            ax.scatter(*key_xy, marker="^", s=36, color=colour, alpha=0.8, edgecolors="k", linewidths=0.4, zorder=3)
    ax.scatter([], [], marker="^", s=36, color="0.5", edgecolors="k", linewidths=0.4, label="key images (true)")
    ax.plot(
        [],
        [],
        marker="o",
        markerfacecolor="none",
        markeredgecolor="0.3",
        linestyle="none",
        markersize=11,
        label="start",
    )
    if any(run.summary.status == "lost" for _, run in runs):
        ax.plot(
            [], [], marker="X", color="0.5", markeredgecolor="k", linestyle="none", markersize=11, label="tracking lost"
        )
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x (m, map frame)")
    ax.set_ylabel("y (m, map frame)")
    ax.set_title("top view: taught and replayed paths (keys in the colour of their first run)")


def _velocities(fig: Figure, runs: Runs, colours: Sequence[Colour]) -> None:
    ax_w, ax_v = fig.subplots(2, 1, sharex=True)
    for (label, run), colour in zip(runs, colours):
        t = _time_s(run)
        ax_w.plot(t, run.steps.omega, color=colour, linewidth=1, label=label)
        ax_v.plot(t, run.steps.v, color=colour, linewidth=1, label=label)
        for ax in (ax_w, ax_v):
            _mark_switches(ax, run, colour)
    ax_w.set_ylabel("omega (rad/s)")
    ax_v.set_ylabel("v (m/s)")
    ax_v.set_xlabel("time (s)")
    ax_w.set_title("commands (dotted: key switches)")


def _robust_limit(values: list[np.ndarray]) -> float | None:
    """A symmetric y limit that keeps the bulk of ``values`` and clips the spikes of the
    epipole right at a key (it diverges there): 1.3 times the 95th percentile of |value|."""
    finite = np.abs(np.concatenate([v[np.isfinite(v)] for v in values]))
    return 1.3 * float(np.percentile(finite, 95)) if finite.size and np.percentile(finite, 95) > 0 else None


def _epipole(fig: Figure, runs: Runs, colours: Sequence[Colour]) -> None:
    ax_e, ax_z = fig.subplots(2, 1, sharex=True)
    for (label, run), colour in zip(runs, colours):
        t = _time_s(run)
        ax_e.plot(t, run.steps.e_c, color=colour, linewidth=1, label=f"{label} e_c")
        ax_e.plot(t, run.steps.e_d, color=colour, linewidth=1, linestyle="--", label=f"{label} e_d (8)")
        ax_z.plot(t, run.steps.tracking_error, color=colour, linewidth=1, label=label)
    for ax, field in ((ax_e, "e_c"), (ax_z, "tracking_error")):
        limit = _robust_limit([getattr(run.steps, field) for _, run in runs])
        if limit is not None:
            ax.set_ylim(-limit, limit)
    ax_e.set_ylabel("epipole x (normalised)")
    ax_z.set_ylabel("tracking error e_c - e_d (6)")
    ax_z.set_xlabel("time (s)")
    ax_e.set_title("reference tracking: measured epipole e_c against the reference e_d (spikes at the keys clipped)")


def _image_error(fig: Figure, runs: Runs, colours: Sequence[Colour]) -> None:
    ax = fig.subplots()
    for (label, run), colour in zip(runs, colours):
        ax.plot(_time_s(run), run.steps.image_error_px, color=colour, linewidth=1, label=label)
        _mark_switches(ax, run, colour)
    ax.set_ylabel("image error (14) (px)")
    ax.set_xlabel("time (s)")
    ax.set_title("image error to the current key (dotted: key switches)")


def _key_errors(fig: Figure, runs: Runs, colours: Sequence[Colour]) -> None:
    ax = fig.subplots()
    for (label, run), colour in zip(runs, colours):
        errors_cm = 100 * np.asarray(run.summary.key_passage_error_m, dtype=float)
        ax.plot(np.arange(len(errors_cm)), errors_cm, color=colour, marker=".", linewidth=1, label=label)
    ax.axhline(0.0, color="0.5", linewidth=0.5)
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))  # keys are whole numbers
    ax.set_xlabel("key index")
    ax.set_ylabel("lateral error at the key (cm)")
    ax.set_title("lateral error to the taught path at each key passage")


def _open_loop_offset(fig: Figure, evaluations: Evaluations, colours: Sequence[Colour]) -> None:
    ax_y, ax_w = fig.subplots(2, 1, sharex=True)
    for (label, run, _, metrics), colour in zip(evaluations, colours):
        t = _time_s(run)
        ax_w.plot(t, run.steps.omega, color=colour, linewidth=1, label=label)
        if metrics is None:
            continue
        ax_y.plot(t, 100 * metrics.lateral_m, color=colour, linewidth=1, label=label)
        toward, away = metrics.counted & metrics.toward, metrics.counted & ~metrics.toward
        ax_w.plot(
            t[toward], run.steps.omega[toward], "o", color=colour, markersize=3, label=f"{label}: toward the path"
        )
        ax_w.plot(t[away], run.steps.omega[away], "x", color=colour, markersize=5, label=f"{label}: away")
    ax_y.axhline(0.0, color="0.5", linewidth=0.5)
    ax_w.axhline(0.0, color="0.5", linewidth=0.5)
    ax_w.legend(fontsize="small", loc="upper left", bbox_to_anchor=(1.01, 1.0))
    ax_y.set_ylabel("lateral offset (cm, + left)")
    ax_w.set_ylabel("commanded omega (rad/s)")
    ax_w.set_xlabel("time (s)")
    shares = ", ".join(
        f"{label} {100 * s.toward_share:.0f} %" for label, _, s, metrics in evaluations if metrics is not None
    )
    ax_y.set_title(
        "open loop: the offset from the taught path and the command" + (f" (toward: {shares})" if shares else "")
    )


def _open_loop_keys(fig: Figure, evaluations: Evaluations, colours: Sequence[Colour]) -> None:
    ax = fig.subplots()
    for (label, run, _, metrics), colour in zip(evaluations, colours):
        t = _time_s(run)
        ax.step(t, run.steps.key_index, where="post", color=colour, linewidth=1.2, label=f"{label}: target key")
        if metrics is not None:
            nearest = np.where(metrics.nearest_key >= 0, metrics.nearest_key, np.nan)
            ax.step(
                t, nearest, where="post", color=colour, linewidth=1, linestyle="--", label=f"{label}: nearest by pose"
            )
    ax.yaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_xlabel("time (s)")
    ax.set_ylabel("key index")
    ax.set_title("open loop: the key visnav heads for against the key nearest by pose")


_DRAW = dict(zip(FIGURES, (_top_view, _velocities, _epipole, _image_error, _key_errors)))
_DRAW_OPEN_LOOP = dict(zip(OPEN_LOOP_FIGURES, (_open_loop_offset, _open_loop_keys)))


def write_report(
    runs: Sequence[tuple[str, RunResult]], out_dir: Path, progress: Callable[[int], None] | None = None
) -> list[Path]:
    """Write the PNGs of :data:`FIGURES` into ``out_dir`` (an existing folder), each written
    atomically; ``runs`` are (label, run) pairs, overlaid in order. Returns the paths written."""
    if not runs:
        raise ConfigError("a report needs at least one run")
    return _write(_DRAW, runs, out_dir, progress)


def write_open_loop_report(
    evaluations: Evaluations, out_dir: Path, progress: Callable[[int], None] | None = None
) -> list[Path]:
    """Write the PNGs of :data:`OPEN_LOOP_FIGURES` into ``out_dir`` (an existing folder), each
    atomically; ``evaluations`` are (label, run, summary, metrics), overlaid in order. Returns the
    paths written."""
    if not evaluations:
        raise ConfigError("an open-loop report needs at least one evaluation")
    return _write(_DRAW_OPEN_LOOP, evaluations, out_dir, progress)


def _write(
    draws: Mapping[str, Callable[[Figure, Any, Sequence[Colour]], None]],
    items: Sequence[Any],
    out_dir: Path,
    progress: Callable[[int], None] | None,
) -> list[Path]:
    """Each figure of ``draws`` of ``items`` (in the colours of their order), as a PNG in ``out_dir``."""
    colours = [plt.get_cmap("tab10")(i % 10) for i in range(len(items))]
    written = []
    for name, draw in draws.items():
        fig = plt.figure(figsize=(8, 8) if name == "top_view.png" else (10, 6), constrained_layout=True)
        try:
            draw(fig, items, colours)
            for ax in fig.axes:
                ax.grid(True, alpha=0.3)
            labelled = bool(fig.axes[0].get_legend_handles_labels()[0])  # not in an evaluation without poses
            if labelled and name == "top_view.png":
                fig.axes[0].legend(fontsize="small", loc="best")
            elif labelled:  # beside the plot: over the time series it would hide data
                fig.axes[0].legend(fontsize="small", loc="upper left", bbox_to_anchor=(1.01, 1.0))
            path = Path(out_dir) / name
            with atomic_path(path) as tmp:
                fig.savefig(tmp, format="png", dpi=_DPI, metadata={"Software": None})
            written.append(path)
        finally:
            plt.close(fig)
        if progress is not None:
            progress(1)
    return written
