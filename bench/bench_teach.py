"""Teach-log speed: the default paper-loop teach log (4 fps) through the fisheye (issue 14: at most 15 s).

Writes the log to a temporary folder and prints the wall time, the frame count and the time
per frame (rendering, JPEG encoding, CDR and MCAP writing included).
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import numpy as np
from targets import check, one_thread

from visnav_cli.io.camera_files import load_camera
from visnav_cli.io.config import load_preset
from visnav_cli.io.teach_log import write_teach_log
from visnav_cli.sim.paths import PathSpec, build_path
from visnav_cli.sim.teach import TeachConfig, simulate_teach
from visnav_cli.sim.world import WorldSpec


def main() -> None:
    world, world_text = load_preset(WorldSpec, "paper-loop", "worlds")
    path_spec, path_text = load_preset(PathSpec, "paper-loop", "paths")
    camera, camera_text = load_camera("fisheye-748x480")
    config = TeachConfig()
    attachments = {"world.yaml": world_text, "path.yaml": path_text, "camera.yaml": camera_text}
    with tempfile.TemporaryDirectory() as folder:
        out = Path(folder) / "teach.mcap"
        start = time.perf_counter()
        steps = simulate_teach(world, build_path(path_spec), camera, config, np.random.default_rng(0))
        frames = write_teach_log(out, steps, camera, config.camera_height_m, "jpeg", attachments, {"kind": "teach"})
        seconds = time.perf_counter() - start
        size_mb = out.stat().st_size / 1e6
    print(
        f"teach log  paper-loop, fisheye-748x480, {config.fps:g} fps, jpeg: {frames} frames in {seconds:.1f} s "
        f"({1000 * seconds / frames:.1f} ms/frame, {size_mb:.0f} MB)"
    )
    check("teach log of the paper-loop", seconds, "s", 15.0)


if __name__ == "__main__":
    one_thread()
    main()
