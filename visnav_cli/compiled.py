"""numba's compilation of visnav's inner loops (the renderer's and the planar RANSAC's kernels).

Importing numba takes about 0.3 s: only the kernel modules import this one, and only where their
loops run. The compiled code is cached on disk (numba's ``cache=True``, in ``__pycache__`` beside
the kernel's module, or numba's user cache where that is not writable); the first call of a
process loads it, or compiles it once per machine and numba version.
"""

from __future__ import annotations

import functools
import warnings
from collections.abc import Callable
from typing import Any, TypeVar, cast

from numba import njit

from visnav_cli.errors import VisnavWarning

F = TypeVar("F", bound=Callable[..., Any])


def compiled(function: F) -> F:
    """``function`` compiled by numba (the GIL released, numpy's error model: a division by zero
    gives inf or nan, as in numpy, instead of raising), its machine code cached on disk; where numba
    finds no writable folder for the cache (a read-only install and home), compiled in each process
    instead, with a :class:`~visnav_cli.errors.VisnavWarning`."""
    options: dict[str, Any] = {"nogil": True, "error_model": "numpy"}
    try:
        return cast(F, njit(cache=True, **options)(function))
    except RuntimeError as error:  # numba's "cannot cache function ...: no locator available"
        if "no locator available" not in str(error):
            raise
        _warn_no_cache()
        return cast(F, njit(**options)(function))


@functools.cache  # once per process, for every kernel module (numba's import resets the warnings' registry)
def _warn_no_cache() -> None:
    warnings.warn(
        "numba has no writable folder to cache visnav's compiled code in: it compiles it in "
        "every process (a few seconds); set NUMBA_CACHE_DIR to a writable folder",
        VisnavWarning,
        stacklevel=3,
    )
