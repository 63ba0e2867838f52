"""Shared test set-up: the same single-threaded BLAS as the ``visnav`` entry point, and property
tests that draw the same examples on every machine and run (derandomized hypothesis: a CI run
does not pass or fail on the examples it happened to draw)."""

import os

from hypothesis import settings

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
settings.register_profile("visnav", derandomize=True)
settings.load_profile("visnav")
