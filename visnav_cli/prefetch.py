"""Reading ahead on a worker thread: the next items of an iterator (e.g. the frames of a log, read,
CDR-decoded and JPEG-decoded; ``cv2.imdecode`` releases the GIL) are made while the caller works
on the current one. The items, their order and the exceptions are those of the iterator."""

from __future__ import annotations

import queue
import threading
from collections.abc import Iterator
from typing import TypeVar

T = TypeVar("T")

#: Items made ahead of the caller at most (frames of 748x480: about 1.4 MB).
DEPTH = 4
_POLL_S = 0.1


def prefetched(items: Iterator[T], depth: int = DEPTH) -> Iterator[T]:
    """``items`` iterated on a worker thread, at most ``depth`` ahead of the caller.

    The worker starts at the first ``next``; an exception of ``items`` is raised in the caller
    where it would have been. Leaving the iteration early (``close``, an exception in the caller's
    loop) stops the worker and closes ``items`` on it before this generator returns.
    """
    ahead: queue.Queue[tuple[bool, T | BaseException | None]] = queue.Queue(depth)  # (last, item or error)
    stop = threading.Event()

    def put(entry: tuple[bool, T | BaseException | None]) -> bool:
        while not stop.is_set():
            try:
                ahead.put(entry, timeout=_POLL_S)
                return True
            except queue.Full:
                continue
        return False

    def work() -> None:
        try:
            for item in items:
                if not put((False, item)):
                    return
            put((True, None))
        except BaseException as error:  # handed to the caller, raised there
            put((True, error))
        finally:
            close = getattr(items, "close", None)
            if close is not None:
                close()

    worker = threading.Thread(target=work, name="visnav-prefetch", daemon=True)
    worker.start()
    try:
        while True:
            last, value = ahead.get()
            if last:
                if isinstance(value, BaseException):
                    try:
                        raise value
                    finally:
                        del value  # its traceback holds this frame: no cycle keeps the caller's frames alive
                return
            yield value  # type: ignore[misc]  # not last: an item of items
    finally:
        stop.set()
        worker.join()
