"""The shared array helpers."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from visnav_cli.arrays import read_only, row_norms


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 300), st.integers(1, 4), st.integers(-6, 6), st.integers(0, 2**32 - 1))
def test_row_norms_are_numpys_bit_for_bit(n, k, scale, seed):
    x = np.random.default_rng(seed).normal(size=(n, k)) * 10.0**scale
    x[::5, 0] = np.nan
    assert np.array_equal(row_norms(x), np.linalg.norm(x, axis=1), equal_nan=True)
    assert np.array_equal(row_norms(x, keepdims=True), np.linalg.norm(x, axis=1, keepdims=True), equal_nan=True)


def test_read_only():
    assert not read_only(np.zeros(3)).flags.writeable
