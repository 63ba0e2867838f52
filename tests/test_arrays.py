"""The shared array helpers."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from visnav_cli.arrays import keep_last, read_only, row_norms


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 300), st.integers(1, 4), st.integers(-6, 6), st.integers(0, 2**32 - 1))
def test_row_norms_are_numpys_bit_for_bit(n, k, scale, seed):
    x = np.random.default_rng(seed).normal(size=(n, k)) * 10.0**scale
    x[::5, 0] = np.nan
    assert np.array_equal(row_norms(x), np.linalg.norm(x, axis=1), equal_nan=True)
    assert np.array_equal(row_norms(x, keepdims=True), np.linalg.norm(x, axis=1, keepdims=True), equal_nan=True)


def test_read_only():
    assert not read_only(np.zeros(3)).flags.writeable


@dataclass(frozen=True)
class _Value:
    x: object


def test_keep_last_returns_the_last_result_for_an_equal_value():
    calls = []

    @keep_last
    def make(value: _Value) -> list[object]:
        calls.append(value)
        if value.x == "bad":
            raise ValueError("bad value")
        return [value.x]

    first = make(_Value(1))
    assert make(_Value(1)) is first and len(calls) == 1  # an equal value, another object
    assert make(_Value(2)) == [2] and make(_Value(1)) is not first  # only the last is kept
    assert len(calls) == 3
    for _ in range(2):  # an error is not kept
        with pytest.raises(ValueError, match="bad value"):
            make(_Value("bad"))
    assert len(calls) == 5
    unhashable = _Value([1])  # a frozen dataclass holding a list: made each time
    assert make(unhashable) == [[1]] and make(unhashable) is not make(unhashable)
