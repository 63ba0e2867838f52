"""Where a run's key switches (14) happened along the path: for each switch, the robot's true
position past the key it switched from, along that key's heading (m; negative: before the key).

A diagnostic of the switching rule, from the run's logged true poses and its memory's key poses
(metrics only, never fed back; the keys' true poses, as the simulator's memories have them: a
memory with only odometry poses puts them in another frame, one with none is refused): without
noise a switch comes a few centimetres past its key; under pixel noise the
switching signal sits on its noise floor near the key and early switches show here (on a bend
an early switch cuts the corner, the lateral error says only that it grew)::

    python tools/switch_positions.py RUN.mcap [RUN.mcap ...] [--early 0.1]

Prints one line per run: the switches, the median and the 10th and 90th percentiles of the
offsets, and how many came more than ``--early`` metres before their key.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from visnav_cli.errors import VisnavError
from visnav_cli.evaluation.run import RunResult
from visnav_cli.evaluation.run_file import read_run


def switch_offsets_m(run: RunResult) -> np.ndarray:
    """(S,) the signed offsets (m) of the run's switch steps past the key each switched from,
    along the key's heading: the unicycle (1) heads (-sin phi, cos phi) in the (x, z) plane."""
    steps, keys = run.steps, run.key_poses_true
    at = np.flatnonzero(steps.switched)
    key_x, key_z, key_phi = keys[steps.key_index[at]].T
    dx, dz = steps.pose_true[at, 0] - key_x, steps.pose_true[at, 1] - key_z
    return -np.sin(key_phi) * dx + np.cos(key_phi) * dz


def describe(offsets_m: np.ndarray, early_m: float) -> str:
    """``switches S, offset median M m (p10 A, p90 B), E more than early_m m early``."""
    if offsets_m.size == 0:
        return "no switch"
    p10, median, p90 = np.percentile(offsets_m, [10, 50, 90])
    early = int(np.count_nonzero(offsets_m < -early_m))
    return (
        f"switches {offsets_m.size}, offset median {median:+.3f} m (p10 {p10:+.3f}, p90 {p90:+.3f}), "
        f"{early} more than {early_m:g} m early"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", type=Path, nargs="+")
    parser.add_argument("--early", type=float, default=0.1, help="metres before the key that count as early")
    args = parser.parse_args()
    for path in args.runs:
        try:
            run = read_run(path)
        except VisnavError as e:
            parser.exit(2, f"switch_positions.py: error: {e}\n")
        if not np.all(np.isfinite(run.key_poses_true)):
            parser.exit(2, f"switch_positions.py: error: {path}'s memory has no key poses to measure against\n")
        print(f"{path}: {describe(switch_offsets_m(run), args.early)}")


if __name__ == "__main__":
    main()
