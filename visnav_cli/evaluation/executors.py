"""Where a sweep's tasks run: in this process, a local pool of worker processes, or Ray.

An executor maps a function over argument tuples and yields ``(index, outcome)`` as the tasks
end, in any order: the function's value, or a :class:`Failure` when it raised anything but a
:class:`~visnav_cli.errors.VisnavError`, when its process died or when it ran past the timeout.
A VisnavError is bad input (a grid value no run can use): it stops the map and reaches the
caller. ``share(value)`` hands a value to many tasks: itself locally, an object in Ray's object
store with Ray (a task's argument that is one arrives as the value).

Ray is an optional extra, imported by :class:`RayExecutor` only: nothing else here needs it.
"""

from __future__ import annotations

import logging
import math
import multiprocessing
import multiprocessing.connection
import re
import signal
import socket
import time
from collections import deque
from collections.abc import Callable, Iterator, Sequence
from contextlib import suppress
from dataclasses import dataclass
from typing import Any, Protocol

from visnav_cli.errors import ConfigError, VisnavError

#: How to install the optional Ray extra.
RAY_HINT = "pip install 'visnav[ray]'"
#: The environment of the Ray workers: one BLAS thread, as the ``visnav`` entry point sets it.
WORKER_ENV = {"env_vars": {"OPENBLAS_NUM_THREADS": "1"}}


@dataclass(frozen=True)
class Failure:
    """A task that crashed, died or timed out: why, in one line."""

    error: str


@dataclass(frozen=True)
class _Raised:
    """A VisnavError raised in a worker, carried back to be raised again in the caller."""

    error: VisnavError


def one_line_error(error: BaseException) -> str:
    """``Type: message`` on one line (the first line of a multi-line message)."""
    text = str(error).strip().splitlines()
    return f"{type(error).__name__}: {text[0]}" if text else type(error).__name__


def _call(fn: Callable[..., Any], args: Sequence[Any]) -> Any:
    """``fn(*args)``, a crash turned into a :class:`Failure` and a VisnavError into a :class:`_Raised`."""
    try:
        return fn(*args)
    except VisnavError as error:
        return _Raised(error)
    except Exception as error:  # a crash of one task: recorded, the others go on
        return Failure(one_line_error(error))


def _outcome(value: Any) -> Any:
    if isinstance(value, _Raised):
        raise value.error
    return value


class Executor(Protocol):
    """What a sweep needs from where its tasks run."""

    #: Whether the tasks see the caller's files (a cache folder the workers can read).
    shared_files: bool

    def share(self, value: Any) -> Any: ...

    def map(self, fn: Callable[..., Any], args: Sequence[tuple[Any, ...]]) -> Iterator[tuple[int, Any]]: ...

    def close(self) -> None: ...


def _serve(conn: multiprocessing.connection.Connection) -> None:
    """A pool worker: run each ``(fn, args)`` received, say when it starts and send its outcome."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the caller's: it stops the workers
    while (task := conn.recv()) is not None:  # unpickling the task imports what it needs
        conn.send("started")
        conn.send(_call(*task))


class _Worker:
    """One worker process of the pool and the task it runs."""

    def __init__(self, context: Any) -> None:
        self.conn, child = context.Pipe()
        self.process = context.Process(target=_serve, args=(child,), daemon=True)
        self.process.start()
        child.close()
        self.index: int | None = None
        self.deadline = math.inf

    def give(self, index: int, task: tuple[Callable[..., Any], Sequence[Any]]) -> None:
        self.conn.send(task)
        self.index, self.deadline = index, math.inf  # the clock starts when the worker says it started

    def stop(self) -> None:
        with suppress(OSError, ValueError):
            self.conn.send(None)
        self.process.join(timeout=1.0)
        if self.process.is_alive():
            self.process.kill()
            self.process.join()
        self.conn.close()


class LocalExecutor:
    """``jobs`` worker processes on this machine; with one job and no timeout the tasks run in
    this process, one after the other. ``timeout_s``: the longest a task may run."""

    shared_files = True

    def __init__(self, jobs: int = 1, timeout_s: float | None = None) -> None:
        self.jobs, self.timeout_s = jobs, timeout_s
        self._context = multiprocessing.get_context("spawn")  # no state forked from the caller
        self._workers: list[_Worker] = []  # started by the first map, kept for the next ones

    def share(self, value: Any) -> Any:
        return value

    def close(self) -> None:
        for worker in self._workers:
            worker.stop()
        self._workers = []

    def map(self, fn: Callable[..., Any], args: Sequence[tuple[Any, ...]]) -> Iterator[tuple[int, Any]]:
        if self.jobs == 1 and self.timeout_s is None:
            for index, task_args in enumerate(args):
                yield index, _outcome(_call(fn, task_args))
            return
        yield from self._pool(fn, args)

    def _pool(self, fn: Callable[..., Any], args: Sequence[tuple[Any, ...]]) -> Iterator[tuple[int, Any]]:
        todo = deque(enumerate(args))
        workers = self._workers
        workers += [_Worker(self._context) for _ in range(min(self.jobs, len(todo)) - len(workers))]
        try:
            while True:
                for worker in workers:
                    if worker.index is None and todo:
                        index, task_args = todo.popleft()
                        worker.give(index, (fn, task_args))
                busy = [w for w in workers if w.index is not None]
                if not busy:
                    return
                wait_s = min(w.deadline for w in busy) - time.monotonic()
                ready = multiprocessing.connection.wait(
                    [w.conn for w in busy], None if math.isinf(wait_s) else max(wait_s, 0.0)
                )
                for slot, worker in enumerate(workers):
                    if worker.index is None:
                        continue
                    outcome: Any = None
                    lost = True  # the worker died or hangs: it is replaced
                    if worker.conn in ready:
                        try:
                            message = worker.conn.recv()
                        except (EOFError, OSError):  # the process died: a crash, a kill, out of memory
                            worker.process.join()
                            outcome = Failure(f"the worker process died (exit code {worker.process.exitcode})")
                        else:
                            if isinstance(message, str):  # "started"
                                worker.deadline = time.monotonic() + (self.timeout_s or math.inf)
                                continue
                            outcome, lost = message, False
                    elif time.monotonic() >= worker.deadline:
                        outcome = Failure(f"timed out after {self.timeout_s:g} s")
                    else:
                        continue
                    index = worker.index
                    if lost:
                        worker.process.kill()
                        worker.stop()
                        workers[slot] = _Worker(self._context)
                    else:
                        worker.index = None
                    yield index, _outcome(outcome)
        finally:  # a map left early (bad input, Ctrl-C): the workers still running are stopped
            for worker in [w for w in workers if w.index is not None]:
                worker.process.kill()
                worker.stop()
                workers.remove(worker)


class RayExecutor:
    """Ray tasks on the cluster at ``address`` (``auto``: the one ``ray start --head`` started on
    this machine), or on a Ray started here for the sweep when ``address`` is None (with ``jobs``
    CPUs); a Ray this process already joined is used as it is. At most ``jobs`` tasks (default:
    the cluster's CPUs) are in flight, each at most ``timeout_s``; a task whose worker is lost is
    retried once. The tasks see the caller's files only through a path the caller names."""

    shared_files = False

    def __init__(self, address: str | None = None, jobs: int | None = None, timeout_s: float | None = None) -> None:
        try:
            import ray
        except ImportError:
            raise ConfigError(f"--executor ray needs Ray, which is not installed: {RAY_HINT}") from None
        self._ray = ray
        self._started = not ray.is_initialized()
        if self._started:
            _check_reachable(address)
            try:
                quiet: dict[str, Any] = {
                    "log_to_driver": False,
                    "logging_level": logging.ERROR,
                    "runtime_env": WORKER_ENV,
                }
                if address is None:
                    ray.init(num_cpus=jobs, include_dashboard=False, **quiet)
                else:
                    ray.init(address=address, **quiet)
            except ConnectionError as error:
                raise ConfigError(f"cannot reach the Ray cluster at {address!r}: {one_line_error(error)}") from None
        self.jobs = jobs or max(int(ray.cluster_resources().get("CPU", 1)), 1)
        self.timeout_s = timeout_s
        self._remote = ray.remote(max_retries=1, retry_exceptions=False)(_call_remote)

    def share(self, value: Any) -> Any:
        return self._ray.put(value)

    def close(self) -> None:
        if self._started:
            self._ray.shutdown()

    def map(self, fn: Callable[..., Any], args: Sequence[tuple[Any, ...]]) -> Iterator[tuple[int, Any]]:
        ray = self._ray
        todo = deque(enumerate(args))
        running: dict[Any, tuple[int, float]] = {}  # object ref -> (index, deadline)
        try:
            while todo or running:
                while todo and len(running) < self.jobs:
                    index, task_args = todo.popleft()
                    running[self._remote.remote(fn, *task_args)] = (
                        index,
                        time.monotonic() + (self.timeout_s or math.inf),
                    )
                wait_s = min(deadline for _, deadline in running.values()) - time.monotonic()
                ready, _ = ray.wait(
                    list(running), num_returns=1, timeout=None if math.isinf(wait_s) else max(wait_s, 0.0)
                )
                for ref in ready:
                    index, _ = running.pop(ref)
                    try:
                        outcome = ray.get(ref)
                    except ray.exceptions.RayError as error:  # the worker lost twice, or the task cancelled
                        outcome = Failure(one_line_error(error))
                    yield index, _outcome(outcome)
                for ref, (index, deadline) in list(running.items()):
                    if time.monotonic() >= deadline:
                        ray.cancel(ref, force=True)
                        del running[ref]
                        yield index, Failure(f"timed out after {self.timeout_s:g} s")
        finally:
            for ref in running:
                with suppress(Exception):
                    ray.cancel(ref, force=True)


def _check_reachable(address: str | None) -> None:
    """ConfigError when the ``host:port`` of a Ray address takes no connection (Ray itself would
    retry for minutes); ``auto`` and None are Ray's to find."""
    match = re.fullmatch(r"(?:ray://)?\[?([^\]/]+?)\]?:(\d+)", address or "")
    if match is None:
        return
    try:
        socket.create_connection((match[1], int(match[2])), timeout=5.0).close()
    except OSError as error:
        raise ConfigError(f"cannot reach the Ray cluster at {address!r}: {error.strerror or error}") from None


def _call_remote(fn: Callable[..., Any], *args: Any) -> Any:
    """What a Ray task runs: the arguments arrive resolved (an object-store value as the value)."""
    return _call(fn, args)
