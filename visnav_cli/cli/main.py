"""Entry point of the ``visnav`` console script: imports every command module."""

from __future__ import annotations

import os

# One BLAS thread: on 2 cores a threaded OpenBLAS product leaves its spinning workers
# competing with the OpenCV calls that follow (cornerHarris 3 ms -> 20 ms). Must precede numpy.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import visnav_cli.cli.calibrate_cmd  # noqa: E402,F401  (each import registers its commands)
import visnav_cli.cli.inspect_cmd  # noqa: E402,F401
import visnav_cli.cli.memory_cmd  # noqa: E402,F401
import visnav_cli.cli.presets_cmd  # noqa: E402,F401
import visnav_cli.cli.replay_cmd  # noqa: E402,F401
import visnav_cli.cli.report_cmd  # noqa: E402,F401
import visnav_cli.cli.scenario_cmd  # noqa: E402,F401
import visnav_cli.cli.simulate_cmd  # noqa: E402,F401
from visnav_cli.cli.app import app  # noqa: E402

__all__ = ["app", "main"]


def main() -> None:
    app(prog_name="visnav")  # exits with the command's code (VisnavGroup.main)


if __name__ == "__main__":
    main()
