"""Entry point of the ``visnav`` console script: imports every command module."""

from __future__ import annotations

import os

# One BLAS thread: on 2 cores a threaded OpenBLAS product leaves its spinning workers
# competing with the OpenCV calls that follow (cornerHarris 3 ms -> 20 ms). Must precede numpy.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import visnav_cli.cli.calibrate_cmd
import visnav_cli.cli.evaluate_cmd
import visnav_cli.cli.inspect_cmd
import visnav_cli.cli.memory_cmd
import visnav_cli.cli.presets_cmd
import visnav_cli.cli.replay_cmd
import visnav_cli.cli.report_cmd
import visnav_cli.cli.scenario_cmd
import visnav_cli.cli.simulate_cmd  # noqa: F401
from visnav_cli.cli.app import app

__all__ = ["app", "main"]


def main() -> None:
    app(prog_name="visnav")  # exits with the command's code (VisnavGroup.main)


if __name__ == "__main__":
    main()
