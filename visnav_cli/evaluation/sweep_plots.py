"""Figures of a sweep (matplotlib, Agg backend): the lateral RMS error of the runs per value of
each setting (box plots) and, for a grid of two settings, its median per cell (a heat map)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure

from visnav_cli.evaluation.sweep import FAILED, SweepResult, cell_stats, summary_of
from visnav_cli.io.atomic import atomic_path


def _save(fig: Figure, path: Path) -> None:
    try:
        with atomic_path(path) as tmp:
            fig.savefig(tmp, format="png", dpi=100, metadata={"Software": None})
    finally:
        plt.close(fig)


def _file_key(key: str) -> str:
    return key.replace(".", "-")


def plot_sweep(result: SweepResult, folder: Path) -> list[str]:
    """Write ``box-KEY.png`` for each setting (KEY's dots as dashes) and ``heatmap.png`` for a
    two-setting grid into ``folder``; returns the file names (none without settings)."""
    grid = result.grid
    names = []
    for k, key in enumerate(grid.keys):
        values = list(dict.fromkeys(cell.texts[k] for cell in grid.cells))
        groups: list[list[float]] = [[] for _ in values]
        failed = [0 for _ in values]
        for r in result.records:
            at = values.index(r["grid"][key])
            s = summary_of(r)
            if s is not None and np.isfinite(s.lateral_rms_m):
                groups[at].append(100 * s.lateral_rms_m)
            failed[at] += r["status"] == FAILED
        fig, ax = plt.subplots(figsize=(max(5.5, 1.2 * len(values) + 2), 4), constrained_layout=True)
        ax.boxplot([g or [np.nan] for g in groups], showfliers=True)
        ax.set_xticks(
            range(1, len(values) + 1), [f"{v}" + (f"\n({n} failed)" if n else "") for v, n in zip(values, failed)]
        )
        ax.set_xlabel(key)
        ax.set_ylabel("lateral RMS error (cm)")
        ax.set_title(f"{grid.name}: {len(grid.seeds)} seed(s) a cell, the other settings pooled", fontsize=10)
        ax.grid(True, axis="y", alpha=0.3)
        names.append(f"box-{_file_key(key)}.png")
        _save(fig, folder / names[-1])
    if len(grid.keys) == 2:
        rows = list(dict.fromkeys(cell.texts[0] for cell in grid.cells))
        cols = list(dict.fromkeys(cell.texts[1] for cell in grid.cells))
        median = np.full((len(rows), len(cols)), np.nan)
        completion = np.zeros((len(rows), len(cols)))
        for c in cell_stats(result):
            ij = rows.index(c.cell.texts[0]), cols.index(c.cell.texts[1])
            completion[ij] = c.completion_rate
            if c.stats is not None:
                median[ij] = 100 * c.stats.spread["lateral_rms_m"].median
        fig, ax = plt.subplots(figsize=(1.3 * len(cols) + 3, 1.0 * len(rows) + 2), constrained_layout=True)
        image = ax.imshow(median, cmap="viridis", aspect="auto")
        fig.colorbar(image, ax=ax, label="median lateral RMS (cm)")
        bright = np.nanmin(median) + 0.6 * (np.nanmax(median) - np.nanmin(median)) if np.isfinite(median).any() else 0
        for (i, j), value in np.ndenumerate(median):
            text = ("-" if np.isnan(value) else f"{value:.2f} cm") + f"\n{100 * completion[i, j]:.0f}% done"
            ax.text(j, i, text, ha="center", va="center", color="k" if value > bright else "w", fontsize=8)
        ax.set_xticks(range(len(cols)), cols)
        ax.set_yticks(range(len(rows)), rows)
        ax.set_xlabel(grid.keys[1])
        ax.set_ylabel(grid.keys[0])
        ax.set_title(f"{grid.name}: median lateral RMS and completion per cell", fontsize=10)
        names.append("heatmap.png")
        _save(fig, folder / names[-1])
    return names
