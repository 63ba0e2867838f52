"""The local executor: every task's outcome once, whatever the order they end in; a task that
raises or whose worker process dies is a Failure and the others go on; a VisnavError stops the
map; in this process (one job) and in the pool the values are the same."""

from __future__ import annotations

import os
import time

import pytest

from visnav_cli.errors import ConfigError
from visnav_cli.evaluation.executors import Failure, LocalExecutor


def square(x: int) -> int:
    time.sleep(0.01 * (3 - x % 3))  # later tasks end first
    return x * x


def faulty(x: int) -> int:
    if x == 1:
        raise ZeroDivisionError("division by zero in task 1")
    if x == 2:
        os._exit(7)  # the worker process dies
    return x


def worker_pid(x: int) -> int:
    time.sleep(0.05)
    return os.getpid()


def bad_input(x: int) -> int:
    if x == 0:
        raise ConfigError("no run can use this value")
    return x


def _run(executor: LocalExecutor, fn, n: int) -> dict[int, object]:
    try:
        outcomes = dict(executor.map(fn, [(x,) for x in range(n)]))
    finally:
        executor.close()
    assert sorted(outcomes) == list(range(n))  # each task once
    return outcomes


def test_the_pool_keeps_its_workers_from_one_map_to_the_next():
    executor = LocalExecutor(2, timeout_s=60.0)
    try:
        first = sorted(dict(executor.map(worker_pid, [(x,) for x in range(4)])).values())
        second = sorted(dict(executor.map(worker_pid, [(x,) for x in range(4)])).values())
    finally:
        executor.close()
    assert set(first) == set(second) and len(set(first)) <= 2 and os.getpid() not in first


def test_the_pool_and_this_process_give_the_same_values():
    assert _run(LocalExecutor(1), square, 6) == _run(LocalExecutor(2), square, 6) == {x: x * x for x in range(6)}


def test_a_task_that_raises_or_dies_is_a_failure_and_the_others_go_on():
    outcomes = _run(LocalExecutor(2), faulty, 5)
    assert outcomes[1] == Failure("ZeroDivisionError: division by zero in task 1")
    assert outcomes[2] == Failure("the worker process died (exit code 7)")
    assert [outcomes[x] for x in (0, 3, 4)] == [0, 3, 4]  # the dead worker was replaced
    assert LocalExecutor(1).map(faulty, [(1,)]).__next__() == (
        0,
        Failure("ZeroDivisionError: division by zero in task 1"),
    )


@pytest.mark.parametrize("jobs", [1, 2])
def test_bad_input_stops_the_map(jobs):
    with pytest.raises(ConfigError, match="no run can use this value"):
        _run(LocalExecutor(jobs), bad_input, 3)
