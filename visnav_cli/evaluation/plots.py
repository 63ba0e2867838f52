"""Figures of a memory (matplotlib, Agg backend); imported by the CLI only."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

from visnav_cli.errors import MemoryBuildError
from visnav_cli.io.atomic import atomic_path
from visnav_cli.memory.visual_memory import VisualMemory


def plot_profile(memory: VisualMemory, path: Path) -> None:
    """PNG of the profile against the key index: e_m, v (12) and omega_bar (13), written atomically.

    The file carries no software-version metadata, so the same profile gives the same bytes.
    """
    if memory.profile is None:
        raise MemoryBuildError("the memory has no profile yet")
    p, c = memory.profile, memory.profile_config
    assert c is not None  # a memory's profile comes with its configuration (VisualMemory checks it)
    keys = range(len(memory))
    fig, axes = plt.subplots(3, 1, sharex=True, figsize=(8, 7), constrained_layout=True)
    try:
        for ax, values, label in (
            (axes[0], p.e_m, "e_m (consecutive-key epipole)"),
            (axes[1], p.v, "v (m/s), (12)"),
            (axes[2], p.omega_bar, "omega_bar (rad/s), (13)"),
        ):
            ax.plot(keys, values, marker=".", linewidth=1)
            ax.set_ylabel(label)
            ax.grid(True, alpha=0.3)
        axes[0].axhline(0.0, color="0.5", linewidth=0.5)
        axes[1].set_ylim(c.v_min - 0.02, c.v_max + 0.02)
        axes[2].set_xlabel("key index")
        axes[0].set_title(
            f"velocity profile: v in [{c.v_min:g}, {c.v_max:g}] m/s, sigma {c.sigma:g}, "
            f"d_min {c.d_min:g} m, k_m {c.k_m:g}"
        )
        with atomic_path(path) as tmp:
            fig.savefig(tmp, format="png", dpi=100, metadata={"Software": None})
    finally:
        plt.close(fig)
