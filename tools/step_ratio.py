"""CPU time of a points-mode control step, this checkout against another commit (issue 11's
"no step more than 20 % slower"):

    python tools/step_ratio.py REF [--repeats N]

Checks REF out into a temporary git worktree and runs the replay of ``bench/bench_replay.py``'s
points mode (Simulation 1, RT+) in both trees at once, one process of each on each core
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
#: Run inside each tree (cwd and PYTHONPATH the tree): the replay's imports moved with the
#: package layout, so either layout is tried.
PROBE = """
import sys, time
sys.path.insert(0, "bench")
import numpy as np, bench_replay
try:
    from visnav_cli.control.profile import ProfileConfig
    from visnav_cli.evaluation.replay import ReplayConfig, replay
    from visnav_cli.memory.profiling import profile_memory
    from visnav_cli.sim.points import points_memory
except ImportError:  # the layout before issue 12
    from visnav_cli.control import ProfileConfig
    from visnav_cli.memory import points_memory, profile_memory
    from visnav_cli.replay import ReplayConfig, replay
from visnav_cli.io.camera_files import read_camera
world, path = bench_replay.WORLD, bench_replay.PATH
memory = points_memory(world, path, read_camera("paper-sim"), 1.0, 0.0, np.random.default_rng(0),
                       build={"camera_height_m": "1.0"})
memory = profile_memory(memory, ProfileConfig(d_min=0.8), memory.make_frontend(), np.random.default_rng(0))
cpu = []
for _ in range(int(sys.argv[1])):
    start = time.process_time()
    result, _ = replay(memory, world, path, ReplayConfig(), 0)
    cpu.append((time.process_time() - start) / len(result.steps))
print(f"{1e3 * float(np.median(cpu)):.4f}")
"""


def _launch(tree: Path, core: int, repeats: int) -> subprocess.Popen:
    env = {**os.environ, "PYTHONPATH": str(tree), "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}
    command = ["taskset", "-c", str(core), sys.executable, "-c", PROBE, str(repeats)]
    return subprocess.Popen(command, cwd=tree, env=env, stdout=subprocess.PIPE, text=True)


def _ms(process: subprocess.Popen) -> float:
    out, _ = process.communicate()
    if process.returncode != 0 or not re.fullmatch(r"[0-9.]+\s*", out):
        raise SystemExit(f"step_ratio: a replay failed (exit {process.returncode})")
    return float(out)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("ref", help="the commit to compare with, e.g. c0fd071^")
    parser.add_argument("--repeats", type=int, default=4, help="replays per process (default 4)")
    args = parser.parse_args()
    cores = sorted(os.sched_getaffinity(0))[:2]
    with tempfile.TemporaryDirectory() as folder:
        other = Path(folder) / "ref"
        subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", str(other), args.ref], check=True)
        try:
            runs = {(tree, core): _launch(tree, core, args.repeats) for core in cores for tree in (ROOT, other)}
            ms = {key: _ms(process) for key, process in runs.items()}
        finally:
            subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(other)], check=False)
    for core in cores:
        this, ref = ms[(ROOT, core)], ms[(other, core)]
        print(f"core {core}: this {this:.3f} ms, {args.ref} {ref:.3f} ms of CPU per step: ratio {this / ref:.3f}")


if __name__ == "__main__":
    main()
