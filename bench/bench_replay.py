"""Closed-loop replay speed: the paper's Simulation 1 in both modes, against issue 14's targets.

1. Points mode (replay at most 2 s): a points memory of the paper-loop world, keys every 1 m
   through the paper-sim camera, profiled with d_min 0.8 m; RT+ from the first key; median
   of repeats of :func:`visnav_cli.evaluation.replay.replay` (making the memory is not timed).
2. Images mode (replay at most 15 s; a step at most 8 ms, render 3 ms, perception 4.5 ms): a memory built from the paper-loop teach log (fisheye
   748x480, default N_min) and profiled with the defaults (not timed); one RT+ replay that
   renders, detects and matches every control period.

Each prints the run's status and lateral error, the median time per control step split into
render (the view), perception (features or points -> view, matching, RANSAC) and control
(controller + robot), and the total. Uses ``datasets/paper-loop-teach.mcap`` when present
(``make demo`` writes it), else simulates it into a temporary folder first (about 40 s).
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import numpy as np
from bench_memory import teach_log
from targets import check, one_thread

from visnav_cli.control.profile import ProfileConfig
from visnav_cli.evaluation.pipeline import DEFAULT_MIN_SHARED
from visnav_cli.evaluation.replay import ReplayConfig, replay
from visnav_cli.io.camera_files import parse_camera, read_camera
from visnav_cli.io.config import load, resolve_preset
from visnav_cli.io.mcap_records import ReadStats
from visnav_cli.io.memory_file import open_teach_log, teach_frames
from visnav_cli.memory.build import build_memory
from visnav_cli.memory.profiling import profile_memory
from visnav_cli.memory.visual_memory import VisualMemory
from visnav_cli.sim.paths import PathSpec, build_path
from visnav_cli.sim.points import points_memory
from visnav_cli.sim.world import WorldSpec
from visnav_cli.vision.perception import FrontendConfig

REPEATS = 3
WORLD = load(WorldSpec, resolve_preset("paper-loop", "worlds"))
PATH = build_path(load(PathSpec, resolve_preset("paper-loop", "paths")))


def report(label: str, totals: list[float], result, timing) -> dict[str, float]:
    s = result.summary
    print(
        f"{label}: {len(result.steps)} steps, {s.status}, keys {s.keys_reached}/{s.n_keys}, lateral RMS "
        f"{s.lateral_rms_m * 100:.2f} cm, max {s.lateral_max_m * 100:.2f} cm"
    )
    per_step = {
        name: 1e3 * float(np.median(getattr(timing, f"{name}_s"))) for name in ("render", "perception", "control")
    }
    print("  per step (median ms): " + ", ".join(f"{k} {v:.2f}" for k, v in per_step.items()))
    print(f"  total {np.median(totals):.2f} s (median of {len(totals)})")
    return {**per_step, "total": float(np.median(totals))}


def bench_points() -> None:
    memory = points_memory(
        WORLD, PATH, read_camera("paper-sim"), 1.0, 0.0, np.random.default_rng(0), build={"camera_height_m": "1.0"}
    )
    memory = profile_memory(memory, ProfileConfig(d_min=0.8), memory.make_frontend(), np.random.default_rng(0))
    totals = []
    for _ in range(REPEATS):
        t0 = time.perf_counter()
        result, timing = replay(memory, WORLD, PATH, ReplayConfig(), 0)
        totals.append(time.perf_counter() - t0)
    figures = report("points mode, Simulation 1 (54 m, keys every 1 m, RT+)", totals, result, timing)
    check("points-mode replay of Simulation 1", figures["total"], "s", 2.0)


def images_memory() -> VisualMemory:
    """The profiled memory of the images-mode bench: built from the paper-loop teach log with the
    default N_min, profiled with the default profile (neither is timed)."""
    with tempfile.TemporaryDirectory() as folder:
        log = open_teach_log(teach_log(Path(folder)))
        camera = parse_camera(log.attachments["camera.yaml"].decode(), "camera.yaml")
        build = {f"teach_{k}": v for k, v in log.metadata.get("visnav", {}).items()}
        memory = build_memory(
            teach_frames(log, ReadStats()),
            camera,
            FrontendConfig(),
            DEFAULT_MIN_SHARED,
            np.random.default_rng(0),
            odom=log.odom,
            truth=log.truth,
            build=build,
        )
    return profile_memory(memory, ProfileConfig(), memory.make_frontend(), np.random.default_rng(0))


def bench_images() -> None:
    memory = images_memory()
    t0 = time.perf_counter()
    result, timing = replay(memory, WORLD, PATH, ReplayConfig(), 0)
    figures = report(
        f"images mode, paper-loop teach memory ({len(memory)} keys, fisheye 748x480, RT+)",
        [time.perf_counter() - t0],
        result,
        timing,
    )
    step_ms = figures["render"] + figures["perception"] + figures["control"]
    check("images-mode control step, render + perception + control (medians)", step_ms, "ms", 8.0)
    check("images-mode render (median)", figures["render"], "ms", 3.0)
    check("images-mode perception (median)", figures["perception"], "ms", 4.5)
    check("images-mode replay of Simulation 1", figures["total"], "s", 15.0)


if __name__ == "__main__":
    one_thread()
    bench_points()
    bench_images()
