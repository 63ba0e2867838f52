"""Relocalisation: where along the memory a view was taken, from the view alone; at the start
of a run placed part-way, and after tracking is lost, to resume instead of ending the run.

The view is related to keys (the caller does that, with its perception); the key nearest to
the view is the one with the least de-rotated parallax (0 for a view taken at the key itself)
among the keys that share at least half as many features with it as the best one, and the
robot heads for the key after it. After a loss the stopped robot searches the keys around the
last target first (:func:`search_order`), then the whole memory; a key found is taken only
when the view's measurement against it would pass the controller's gate
(:func:`~visnav_cli.control.supervisor.supports`). Pure: no I/O.
"""

from __future__ import annotations

import numpy as np

#: After a loss, the keys this far either side of the last target are searched first.
NEAR_KEYS = 3


def next_after_nearest(parallax_rad: np.ndarray, n_shared: np.ndarray, min_shared: int = 1) -> int | None:
    """The key to head for: the one after the key nearest to the view (least parallax; the
    earliest on a tie) among the keys sharing at least half the best count of features and at
    least ``min_shared``; the last key heads for itself. None when no key shares enough.
    Keys not related carry ``n_shared`` 0."""
    enough = max(0.5 * float(n_shared.max()), min_shared)
    if n_shared.max() < enough:
        return None
    parallax = np.where(n_shared >= enough, parallax_rad, np.inf)
    return min(int(np.argmin(parallax)) + 1, len(parallax_rad) - 1)


def search_order(last_key: int, n_keys: int) -> tuple[tuple[int, ...], tuple[int, ...]]:
    """(the keys around ``last_key``, within NEAR_KEYS, and the rest of the memory)."""
    near = tuple(range(max(last_key - NEAR_KEYS, 0), min(last_key + NEAR_KEYS + 1, n_keys)))
    return near, tuple(k for k in range(n_keys) if k not in near)
