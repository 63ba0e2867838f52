"""The default pipeline, with no options, on every bundled world/path and camera (issue 16).

Images mode: ``visnav simulate teach``, ``build-memory``, ``profile``, ``replay``.
Points mode: ``visnav simulate memory``, ``replay``. Every command runs with its defaults: only
the inputs and outputs are named. Prints a Markdown table (the README quotes it):

    python tools/default_matrix.py [--out DIR] [--fps HZ] [-j N] [--camera NAME ...]

``--fps`` lowers the teach log's frame rate (the one option a shorter test may set);
``--camera`` keeps only the rows of those cameras.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from performance_doc import machine

#: Each bundled path with the world it was drawn in (mixed-tight is a points-mode path: it
#: crosses the corridor's walls, so only its drawn landmarks image it).
IMAGES = [
    (world, path, camera)
    for world, path in (
        ("room", "room-loop"),
        ("corridor", "corridor-s"),
        ("paper-loop", "paper-loop"),
        ("living-room", "living-room"),
    )
    # paper-sim, the paper's point camera, images the world in a disc 160 px across: not an image camera
    for camera in ("fisheye-748x480", "pinhole-640x480", "fisheye185-640x480")
] + [
    # the 360 deg camera and the mounted presets (their files' T_base_cam): on the paper's loop
    ("paper-loop", "paper-loop", camera)
    for camera in ("equirectangular-1920x960", "fisheye-748x480-pitch10-yaw3", "catadioptric-up-640")
]
POINTS = [
    (world, path, "paper-sim")
    for world, path in (
        ("room", "room-loop"),
        ("corridor", "corridor-s"),
        ("corridor", "mixed-tight"),
        ("paper-loop", "paper-loop"),
        ("living-room", "living-room"),
    )
]
#: The matrix's bar: every run completes with a lateral RMS of at most 5 cm.
MAX_RMS_M = 0.05


@dataclass(frozen=True)
class Row:
    mode: str
    world: str
    path: str
    camera: str
    status: str
    keys: str
    rms_m: float
    max_m: float
    note: str = ""

    @property
    def ok(self) -> bool:
        return self.status == "completed" and self.rms_m <= MAX_RMS_M


def _visnav(*args: object) -> subprocess.CompletedProcess:
    exe = Path(sys.executable).with_name("visnav")
    return subprocess.run([str(exe), *map(str, args)], capture_output=True, text=True, check=False)


def _row(mode: str, world: str, path: str, camera: str, run: Path, failed: subprocess.CompletedProcess | None) -> Row:
    if failed is not None:
        last = (failed.stderr.strip().splitlines() or ["?"])[-1]
        return Row(mode, world, path, camera, "failed", "-", float("nan"), float("nan"), last)
    s = json.loads(run.with_suffix(".json").read_text())
    note = s.get("end_reason", "") if s["status"] != "completed" else ""
    return Row(
        mode,
        world,
        path,
        camera,
        s["status"],
        f"{s['keys_reached']}/{s['n_keys']}",
        s["lateral_rms_m"],
        s["lateral_max_m"],
        note,
    )


def _run(mode: str, world: str, path: str, camera: str, run: Path, commands: list[tuple]) -> Row:
    """Run ``commands`` in order; the last is the replay, whose exit codes 3 (lost) and 4 (timed
    out) still write the run. A summary left by an earlier invocation is removed first."""
    run.with_suffix(".json").unlink(missing_ok=True)
    for args in commands:
        done = _visnav(*args)
        if done.returncode != 0 and not (args[0] == "replay" and done.returncode in (3, 4)):
            return _row(mode, world, path, camera, run, done)
    return _row(mode, world, path, camera, run, None)


def run_images(world: str, path: str, camera: str, out: Path, fps: float | None = None) -> Row:
    """simulate teach, build-memory, profile, replay with their defaults, in ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    teach, memory, run = out / "teach.mcap", out / "memory.mcap", out / "run.mcap"
    rate = [] if fps is None else ["--fps", fps]
    return _run(
        "images",
        world,
        path,
        camera,
        run,
        [
            ("simulate", "teach", "--world", world, "--path", path, "--camera", camera, "-o", teach, *rate),
            ("build-memory", teach, "-o", memory),
            ("profile", memory),
            ("replay", memory, "-o", run),
        ],
    )


def run_points(world: str, path: str, camera: str, out: Path) -> Row:
    """simulate memory, replay with their defaults, in ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    memory, run = out / "memory.mcap", out / "run.mcap"
    return _run(
        "points",
        world,
        path,
        camera,
        run,
        [
            ("simulate", "memory", "--world", world, "--path", path, "--camera", camera, "-o", memory),
            ("replay", memory, "-o", run),
        ],
    )


def table(rows: list[Row]) -> str:
    lines = [
        "| mode | world, path | camera | status | keys | lateral RMS (cm) | max (cm) | note |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r.mode} | {r.world}, {r.path} | {r.camera} | {r.status} | {r.keys} | "
            f"{100 * r.rms_m:.2f} | {100 * r.max_m:.2f} | {r.note} |"
        )
    ok = sum(r.ok for r in rows)
    lines.append(f"\n{ok} of {len(rows)} runs complete with a lateral RMS of at most {100 * MAX_RMS_M:g} cm.")
    lines.append(f"Machine: {machine()}.")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("out/default-matrix"))
    parser.add_argument("--fps", type=float, default=None)
    parser.add_argument("-j", type=int, default=1, help="runs at once")
    parser.add_argument("--camera", action="append", help="only the rows of this camera (repeatable)")
    args = parser.parse_args(argv)
    keep = (lambda row: row[2] in args.camera) if args.camera else (lambda row: True)
    with ThreadPoolExecutor(args.j) as pool:  # each run is its own visnav processes
        jobs = [
            pool.submit(run_images, w, p, c, args.out / f"images-{w}-{p}-{c}", args.fps)
            for w, p, c in filter(keep, IMAGES)
        ]
        jobs += [pool.submit(run_points, w, p, c, args.out / f"points-{w}-{p}-{c}") for w, p, c in filter(keep, POINTS)]
        rows = [job.result() for job in jobs]
    print(table(rows))
    return 0 if all(r.ok for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
