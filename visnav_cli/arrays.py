"""Array helpers the core shares."""

from __future__ import annotations

import numpy as np


def read_only(array: np.ndarray) -> np.ndarray:
    """``array`` made read-only in place and returned: the arrays of frozen results cannot change
    under them."""
    array.flags.writeable = False
    return array


def row_norms(x: np.ndarray, keepdims: bool = False) -> np.ndarray:
    """Euclidean norms of the rows of a float array (N, k): (N,), or (N, 1) with ``keepdims``.

    ``np.linalg.norm(x, axis=1)``'s own sum of squares and square root (the same numbers),
    without its generic dispatch, which costs as much as the arithmetic at a thousand rows.
    """
    norms: np.ndarray = np.sqrt((x * x).sum(axis=1, keepdims=keepdims))
    return norms
