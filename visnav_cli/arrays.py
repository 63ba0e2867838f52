"""Array helpers the core shares."""

from __future__ import annotations

import functools
from collections.abc import Callable, Hashable
from typing import TypeVar, cast

import numpy as np

A = TypeVar("A")
R = TypeVar("R")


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


def keep_last(function: Callable[[A], R]) -> Callable[[A], R]:
    """``function`` of one value (a frozen dataclass) with its last result kept: a call with an
    equal value returns that same result. For read-only results that are costly to make and asked
    for again (a camera's lifted pixels, a world's textures); an unhashable argument is computed
    each time."""
    kept = functools.lru_cache(maxsize=1)(cast(Callable[[Hashable], R], function))

    @functools.wraps(function)
    def call(value: A) -> R:
        try:
            hash(value)
        except TypeError:  # not a value (or a frozen dataclass holding something unhashable)
            return function(value)
        return kept(cast(Hashable, value))

    return call
