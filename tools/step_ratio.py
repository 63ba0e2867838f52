"""CPU time of a control step, this checkout against another commit (issue 11's
"no step more than 20 % slower"):

    python tools/step_ratio.py REF [--mode points|images] [--repeats N]

Checks REF out into a temporary git worktree and runs the replay of ``bench/bench_replay.py``
(Simulation 1, RT+; points mode, or images mode from the memory of ``make demo``'s teach log
as each tree builds it) in both trees at once, one process of each on each core
(``taskset``), so that the two share whatever load the machine has. Each process reports the
median over N replays of its CPU time per step (``time.process_time``, which the waits for the
core do not count). Prints each process's figure and, per core, the ratio this / REF.
"""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
#: Run inside each tree (cwd and PYTHONPATH the tree), on the names its own
#: ``bench/bench_replay.py`` imports (the package layout moved with issue 12).
PROBE = """
import sys, time
sys.path.insert(0, "bench")
import numpy as np
import bench_replay as b
mode, repeats = sys.argv[1], int(sys.argv[2])
if mode == "points":
    memory = b.points_memory(b.WORLD, b.PATH, b.read_camera("paper-sim"), 1.0, 0.0, np.random.default_rng(0),
                             build={"camera_height_m": "1.0"})
    profile = b.ProfileConfig(d_min=0.8)
else:
    log = b.open_teach_log(sys.argv[3])
    camera = b.parse_camera(log.attachments["camera.yaml"].decode(), "camera.yaml")
    build = {f"teach_{k}": v for k, v in log.metadata.get("visnav", {}).items()}
    memory = b.build_memory(b.teach_frames(log, b.ReadStats()), camera, b.FrontendConfig(), b.DEFAULT_MIN_SHARED,
                            np.random.default_rng(0), odom=log.odom, truth=log.truth, build=build)
    profile = b.ProfileConfig()
memory = b.profile_memory(memory, profile, memory.make_frontend(), np.random.default_rng(0))
cpu = []
for _ in range(repeats):
    start = time.process_time()
    result, _ = b.replay(memory, b.WORLD, b.PATH, b.ReplayConfig(), 0)
    cpu.append((time.process_time() - start) / len(result.steps))
print(f"{1e3 * float(np.median(cpu)):.4f}")
"""
#: The images mode's teach log (``make demo`` writes it).
TEACH_LOG = ROOT / "datasets" / "paper-loop-teach.mcap"


def _launch(tree: Path, core: int, mode: str, repeats: int) -> subprocess.Popen:
    env = {**os.environ, "PYTHONPATH": str(tree), "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}
    command = ["taskset", "-c", str(core), sys.executable, "-c", PROBE, mode, str(repeats), str(TEACH_LOG)]
    return subprocess.Popen(command, cwd=tree, env=env, stdout=subprocess.PIPE, text=True)


def _ms(process: subprocess.Popen) -> float:
    out, _ = process.communicate()
    if process.returncode != 0 or not re.fullmatch(r"[0-9.]+\s*", out):
        raise SystemExit(f"step_ratio: a replay failed (exit {process.returncode})")
    return float(out)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("ref", help="the commit to compare with, e.g. c0fd071^")
    parser.add_argument("--mode", choices=("points", "images"), default="points")
    parser.add_argument("--repeats", type=int, default=None, help="replays per process (default 4 points, 1 images)")
    args = parser.parse_args()
    repeats = args.repeats or (4 if args.mode == "points" else 1)
    if args.mode == "images" and not TEACH_LOG.is_file():
        raise SystemExit(f"step_ratio: images mode reads {TEACH_LOG}; run make demo first")
    cores = sorted(os.sched_getaffinity(0))[:2]
    with tempfile.TemporaryDirectory() as folder:
        other = Path(folder) / "ref"
        subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", str(other), args.ref], check=True)
        try:
            runs = {(tree, core): _launch(tree, core, args.mode, repeats) for core in cores for tree in (ROOT, other)}
            ms = {key: _ms(process) for key, process in runs.items()}
        finally:
            subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(other)], check=False)
    for core in cores:
        this, ref = ms[(ROOT, core)], ms[(other, core)]
        print(
            f"{args.mode}, core {core}: this {this:.3f} ms, {args.ref} {ref:.3f} ms of CPU per step: ratio {this / ref:.3f}"
        )


if __name__ == "__main__":
    main()
