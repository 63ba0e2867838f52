"""prefetch.py: the items of an iterator made on a worker thread, ahead of the caller."""

from __future__ import annotations

import gc
import threading
import weakref

import pytest

from visnav_cli.prefetch import prefetched


def test_items_in_order_made_on_another_thread():
    threads = []

    def items():
        for i in range(50):
            threads.append(threading.current_thread())
            yield i

    assert list(prefetched(items(), depth=3)) == list(range(50))
    assert set(threads) == {threads[0]} and threads[0] is not threading.current_thread()


def test_an_error_of_the_items_is_raised_where_it_would_have_been():
    def items():
        yield 1
        yield 2
        raise ValueError("damaged at the third")

    got = []
    with pytest.raises(ValueError, match="damaged at the third"):
        for item in prefetched(items()):
            got.append(item)
    assert got == [1, 2]


def test_an_error_of_the_items_is_freed_with_the_callers_handler():
    """No reference cycle keeps it (and the frames its traceback holds: a caller's keys, a nested
    reader's thread) alive until the garbage collector runs."""

    class Damaged(Exception):
        pass

    def items():
        yield 1
        raise Damaged("damaged at the second")

    gc.disable()
    try:
        try:
            list(prefetched(items()))
        except Damaged as caught:
            error = weakref.ref(caught)
        assert error() is None
    finally:
        gc.enable()


def test_leaving_early_stops_the_worker_and_closes_the_items():
    made, closed = [], threading.Event()

    def items():
        try:
            for i in range(10_000):
                made.append(i)
                yield i
        finally:
            closed.set()

    stream = prefetched(items(), depth=2)
    assert [next(stream) for _ in range(3)] == [0, 1, 2]
    stream.close()  # returns once the worker has stopped
    assert closed.is_set() and len(made) <= 3 + 2 + 1
