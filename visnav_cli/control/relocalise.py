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


def candidate_parallax(parallax_rad: np.ndarray, n_shared: np.ndarray, min_shared: int = 1) -> np.ndarray:
    """The keys' parallax, inf for the keys that share fewer than half the best count of
    features with the view or fewer than ``min_shared`` (keys not related carry ``n_shared`` 0)."""
    return np.where(n_shared >= max(0.5 * float(n_shared.max()), min_shared), parallax_rad, np.inf)


def next_after_nearest(parallax_rad: np.ndarray, n_shared: np.ndarray, min_shared: int = 1) -> int | None:
    """The key to head for: the one after the key nearest to the view (least parallax; the
    earliest on a tie) among the :func:`candidate_parallax` keys; the last key heads for
    itself. None when no key shares enough."""
    parallax = candidate_parallax(parallax_rad, n_shared, min_shared)
    if np.all(np.isinf(parallax)):
        return None
    return min(int(np.argmin(parallax)) + 1, len(parallax_rad) - 1)


def search_order(last_key: int, n_keys: int) -> tuple[tuple[int, ...], tuple[int, ...]]:
    """(the keys around ``last_key``, within NEAR_KEYS, and the rest of the memory)."""
    near = tuple(range(max(last_key - NEAR_KEYS, 0), min(last_key + NEAR_KEYS + 1, n_keys)))
    return near, tuple(k for k in range(n_keys) if k not in near)
