"""The figures of a replay run (:class:`~visnav_cli.evaluation.run.RunSummary`) from its steps, the taught
path and the key poses. The true pose is used here only, to measure (never to steer).

Lateral error: the signed distance (positive to the left) from the robot's true position to
the taught path. A nearly closed loop passes its start again near its end, where the global
closest point (:meth:`TaughtPath.project`) may snap to the wrong end; so every position is projected
onto the stretch of path between the keys the step was heading for: the key arc lengths are
found one after the other along the path (:func:`key_arc_lengths_on`) and a step targeting
key k searches ``[s_(k-1) - margin, s_k + margin]`` (:func:`lateral_errors`).
"""

from __future__ import annotations

import numpy as np

from visnav_cli.evaluation.run import RunSummary, Status, StepTable
from visnav_cli.sim.paths import TaughtPath

#: Arc length (m) searched beyond the keys around a step (covers starts off the path).
WINDOW_MARGIN_M = 1.0
_CHUNK = 256


def project_in_windows(
    path: TaughtPath, xz: np.ndarray, s_low: np.ndarray, s_high: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Closest path point of each position within its own arc-length window.

    xz (M, 2) paper (x, z) in m; s_low, s_high (M,) window bounds in m (clipped to the path).
    Returns (s_m (M,), signed lateral error (M,), positive to the left of the path's direction).
    """
    xz = np.asarray(xz, dtype=float).reshape(-1, 2)
    low = np.clip(np.broadcast_to(np.asarray(s_low, dtype=float), len(xz)), 0.0, path.length_m)
    high = np.clip(np.broadcast_to(np.asarray(s_high, dtype=float), len(xz)), low, path.length_m)
    table = np.stack([path.x_m, path.z_m], axis=1)[::10]  # 1 cm resolution, refined below
    s_table = path.s_m[::10]
    s_best = np.empty(len(xz))
    for start in range(0, len(xz), _CHUNK):
        block = slice(start, start + _CHUNK)
        # only the table rows some window of the block covers (consecutive steps: a short stretch)
        cols = slice(
            np.searchsorted(s_table, low[block].min() - 0.01),
            np.searchsorted(s_table, high[block].max() + 0.01, side="right"),
        )
        d2 = np.sum((xz[block, None, :] - table[None, cols, :]) ** 2, axis=2)
        s_cols = s_table[cols]
        outside = (s_cols[None, :] < low[block, None] - 0.01) | (s_cols[None, :] > high[block, None] + 0.01)
        s_best[block] = s_cols[np.argmin(np.where(outside, np.inf, d2), axis=1)]
    pose = path.poses_at(s_best)  # refine by projecting onto the tangent
    tangent = np.stack([-np.sin(pose[:, 2]), np.cos(pose[:, 2])], axis=1)
    s_best = np.clip(s_best + np.sum((xz - pose[:, :2]) * tangent, axis=1), low, high)
    pose = path.poses_at(s_best)
    left = np.stack([-np.cos(pose[:, 2]), -np.sin(pose[:, 2])], axis=1)  # the tangent turned +90 deg
    return s_best, np.sum((xz - pose[:, :2]) * left, axis=1)


def key_arc_lengths_on(path: TaughtPath, key_xz: np.ndarray) -> np.ndarray | None:
    """Arc lengths (n,) of the keys along ``path``, found in order: key 0 near the start, each
    next key ahead of the previous one by at most twice their distance; None unless every key
    position is finite."""
    key_xz = np.asarray(key_xz, dtype=float).reshape(-1, 2)
    if not np.all(np.isfinite(key_xz)):
        return None
    s = np.empty(len(key_xz))
    low, high = 0.0, WINDOW_MARGIN_M
    for i, xz in enumerate(key_xz):
        s[i] = project_in_windows(path, xz, np.array([low]), np.array([high]))[0][0]
        if i + 1 < len(key_xz):
            low, high = s[i], s[i] + 2.0 * np.linalg.norm(key_xz[i + 1] - xz) + 0.1
    return s


def lateral_errors(steps: StepTable, path: TaughtPath, key_poses: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(s_m (T,), signed lateral error (T,)) of every step's true position, each searched around
    the keys it was heading for (the whole path when the key poses are unknown)."""
    s_key = key_arc_lengths_on(path, np.asarray(key_poses)[:, :2])
    if s_key is None:
        low, high = np.zeros(len(steps)), np.full(len(steps), path.length_m)
    else:
        k = np.clip(steps.key_index, 1, len(s_key) - 1)
        low, high = s_key[k - 1] - WINDOW_MARGIN_M, s_key[k] + WINDOW_MARGIN_M
    return project_in_windows(path, steps.pose_true[:, :2], low, high)


def _max_or_nan(values: np.ndarray) -> float:
    return float(np.max(values)) if values.size else float("nan")


def summarize(
    steps: StepTable,
    path: TaughtPath | None,
    key_poses: np.ndarray,
    status: Status,
    controller: str,
    mode: str,
    seed: int,
    lateral: np.ndarray | None = None,
) -> RunSummary:
    """The RunSummary of a run's steps against the taught ``path`` and the keys' poses (n, 3).

    ``lateral`` (T,): the steps' signed lateral errors (m) where the caller measured them
    otherwise (NaN where unknown; ``path`` may then be None); by default
    :func:`lateral_errors`.

    - keys reached: the keys up to the start (the key before the first target: key 0, or
      where a relocalised run starts) and one per switch, the last key's included, plus the
      keys a key recovery or a relocalisation moved on by (less those it moved back);
    - ``key_passage_error_m[i]``: the signed lateral error at the step closest to key i among
      the steps heading for key i or, after the switch, key i + 1 (NaN for keys not reached);
    - |delta omega| between consecutive commands: "at switches" are the deltas into a switch
      step and into the step after it; the stop at the end of a completed run is neither
      (it ends the run, it is not a switch between keys);
    - duration: from the first to the last step.
    """
    n_keys = len(key_poses)
    if lateral is None:
        assert path is not None  # documented: a path, or the lateral errors themselves
        _, lateral = lateral_errors(steps, path, key_poses)
    abs_lateral = np.abs(lateral)
    first_key = int(steps.key_index[0]) if len(steps) else 1
    # a recovery changes the next step's target, a relocalisation its own: by the keys moved on (or back)
    recovered, resumed = np.flatnonzero(steps.recovered[:-1]), np.flatnonzero(steps.relocalised[1:]) + 1
    jumps = int(np.sum(steps.key_index[recovered + 1] - steps.key_index[recovered]))
    jumps += int(np.sum(steps.key_index[resumed] - steps.key_index[resumed - 1]))
    keys_reached = min(first_key + int(np.count_nonzero(steps.switched)) + jumps, n_keys)
    xz = steps.pose_true[:, :2]
    passage = np.full(n_keys, np.nan)
    for i in range(first_key - 1, keys_reached):
        near = np.flatnonzero((steps.key_index == max(i, 1)) | (steps.key_index == i + 1))
        if near.size and np.all(np.isfinite(key_poses[i, :2])):
            passage[i] = lateral[near[np.argmin(np.linalg.norm(xz[near] - key_poses[i, :2], axis=1))]]
    domega = np.abs(np.diff(steps.omega))
    at_switch = steps.switched[1:] | steps.switched[:-1]
    engages = np.flatnonzero(steps.guard[1:] & ~steps.guard[:-1]) + 1  # the first guarded step of a key
    at_guard = np.zeros(domega.size, dtype=bool)
    at_guard[engages - 1] = True
    at_guard[engages[engages < domega.size]] = True
    counted = np.ones(domega.size, dtype=bool)
    if status == "completed" and domega.size:
        counted[-1] = False
    period_s = float(np.median(np.diff(steps.stamp_ns))) / 1e9 if len(steps) > 1 else float("nan")
    return RunSummary(
        status=status,
        keys_reached=keys_reached,
        n_keys=n_keys,
        lateral_mean_m=float(np.mean(abs_lateral)),
        lateral_rms_m=float(np.sqrt(np.mean(lateral**2))),
        lateral_max_m=float(np.max(abs_lateral)),
        key_passage_error_m=tuple(float(e) for e in passage),
        max_domega_switch=_max_or_nan(domega[at_switch & counted]),
        max_domega_elsewhere=_max_or_nan(domega[~at_switch & counted]),
        max_abs_omega=float(np.max(np.abs(steps.omega))),
        max_domega=_max_or_nan(domega[counted]),
        max_domega_guard=_max_or_nan(domega[at_guard & counted]),
        max_alpha_radps2=_max_or_nan(domega[counted]) / period_s,
        duration_s=float(steps.stamp_ns[-1] - steps.stamp_ns[0]) / 1e9,
        controller=controller,
        mode=mode,
        seed=seed,
        recoveries=int(np.count_nonzero(steps.recovered)),
    )
