"""docs/performance.md: ``make bench``'s figures against issue 14's targets, on this machine,
with the profile of the images-mode control step:

    python tools/performance_doc.py [-o docs/performance.md]

Runs every ``bench/bench_*.py`` as ``make bench`` does (one core: ``OPENBLAS_NUM_THREADS=1``,
OpenCV's threads 1), keeps their output, their ``target |`` and ``floor |`` lines, then replays
Simulation 1 in images mode once under ``cProfile`` (the memory of ``bench/bench_replay.py``) and
lists where a control step's time goes, function by function. Every number in the document is
this run's.
"""

from __future__ import annotations

import argparse
import cProfile
import hashlib
import importlib.metadata
import io
import os
import platform
import pstats
import subprocess
import sys
from pathlib import Path

from visnav_cli.io.atomic import atomic_path

ROOT = Path(__file__).resolve().parents[1]
BENCH = ROOT / "bench"
#: The exact versions ``make setup`` installs (``make lock`` writes them).
LOCK = ROOT / "requirements-lock.txt"
#: Functions listed in the profile: the heaviest by their own time.
TOP = 20


def lock_digest(lock: Path | None = None) -> str:
    """The lock file by the first 12 hex digits of its sha256, and every pin of it that this
    environment's installed version differs from (a document made outside ``make setup``'s venv)."""
    lock = LOCK if lock is None else lock
    if not lock.is_file():
        return f"no {lock.name}"
    text = lock.read_bytes()
    differ = []
    for line in text.decode("utf-8").splitlines():
        name, sep, pinned = line.partition("==")
        if not sep or line.startswith("#"):
            continue
        try:
            installed = importlib.metadata.version(name.strip())
        except importlib.metadata.PackageNotFoundError:
            installed = "none"
        if installed != pinned.strip():
            differ.append(f"{name.strip()} {installed} (locked {pinned.strip()})")
    digest = f"{lock.name} sha256 {hashlib.sha256(text).hexdigest()[:12]}"
    return f"{digest}, but installed: {', '.join(differ)}" if differ else digest


def machine() -> str:
    """One line: CPU model, cores, memory, Python and library versions, the lock's digest."""
    import cv2
    import numba
    import numpy as np

    model = platform.processor() or platform.machine()
    cpuinfo = Path("/proc/cpuinfo")
    if cpuinfo.is_file():
        names = [line.split(":", 1)[1].strip() for line in cpuinfo.read_text().splitlines() if "model name" in line]
        model = names[0] if names else model
    memory = ""
    if hasattr(os, "sysconf") and "SC_PHYS_PAGES" in os.sysconf_names:
        memory = f", {os.sysconf('SC_PAGE_SIZE') * os.sysconf('SC_PHYS_PAGES') / 2**30:.0f} GiB"
    return (
        f"{model}, {os.cpu_count()} cores{memory}; {platform.system()} {platform.release()}; "
        f"Python {platform.python_version()}, numpy {np.__version__}, OpenCV {cv2.__version__}, numba {numba.__version__}; "
        f"{lock_digest()}"
    )


def run_benches() -> str:
    """Every bench's output."""
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1"}
    outputs = []
    for script in sorted(BENCH.glob("bench_*.py")):
        done = subprocess.run(
            [sys.executable, str(script)], cwd=ROOT, env=env, capture_output=True, text=True, check=False
        )
        if done.returncode != 0:
            raise SystemExit(f"performance_doc: {script.name} failed (exit {done.returncode})")
        outputs.append(done.stdout.rstrip())
    return "\n".join(outputs)


def tagged(text: str, tag: str) -> list[str]:
    """The benches' lines ``tag | ...``, without the tag."""
    return [line.split(f"{tag} |", 1)[1].strip() for line in text.splitlines() if f"{tag} |" in line]


def profile_images_step() -> tuple[int, str]:
    """(steps, Markdown table): one images-mode replay of Simulation 1 under cProfile."""
    sys.path.insert(0, str(BENCH))
    import bench_replay as b
    from targets import one_thread

    one_thread()
    memory = b.images_memory()
    profiler = cProfile.Profile()
    result, _ = profiler.runcall(b.replay, memory, b.WORLD, b.PATH, b.ReplayConfig(), 0)
    steps = len(result.steps)
    stats = pstats.Stats(profiler, stream=io.StringIO())
    # stats: (file, line, name) -> (primitive calls, calls, own time, time with callees, callers)
    rows = sorted(stats.stats.items(), key=lambda item: item[1][2], reverse=True)[:TOP]
    lines = ["| function | calls per step | own time per step (ms) | with callees (ms) |", "|---|---|---|---|"]
    for (file, line, name), (_, calls, own, total, _) in rows:
        where = "built-in" if file == "~" else f"{Path(file).name}:{line}"
        lines.append(
            f"| `{name}` ({where}) | {calls / steps:.2f} | {1e3 * own / steps:.3f} | {1e3 * total / steps:.3f} |"
        )
    return steps, "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("-o", "--output", type=Path, default=ROOT / "docs" / "performance.md")
    args = parser.parse_args()
    bench_text = run_benches()
    targets, floors = tagged(bench_text, "target"), tagged(bench_text, "floor")
    steps, profile = profile_images_step()
    met = sum(t.endswith("PASS") for t in targets)
    doc = (
        f"""# Performance

Generated by `python tools/performance_doc.py` (`make performance`); do not edit by hand. Every
number is this run's, on this machine: {machine()}. Each bench runs on one core
(`OPENBLAS_NUM_THREADS=1`, OpenCV's threads 1). The machine is shared: the absolute figures move
with its load (from one run to the next by up to a factor of two), the ratios much less.

## Targets (issue 14)

{met} of {len(targets)} met.

| figure, as measured (target) | result |
|---|---|
"""
        + "\n".join(f"| {t.rsplit(':', 1)[0]} | {t.rsplit(':', 1)[1].strip()} |" for t in targets)
        + """

## Floors: the least time with the same bytes

What the library calls take whose bytes the outputs are made of (`bench/bench_floors.py`: the
texture atlas's `cv2.remap` and the pixel noise's `rng.standard_normal`, `cv2.cornerHarris`, the
ZNCC products' `cv2.gemm`, the RANSAC's LAPACK calls, the JPEG decoding), recorded while the real
code runs and timed alone. Other code for any of them gives other bits, and every result
downstream changes, unless it copies their arithmetic bit for bit (the copies of `cv2.remap` and
of the noise draw written so far were slower than the calls). A floor beyond its target means the
target cannot be met while these calls make the outputs' bytes; one within it bounds nothing (the
rest of the time is our own code).

"""
        + "\n".join(f"- {f}" for f in floors)
        + f"""

## Where an images-mode control step goes

One RT+ replay of Simulation 1 in images mode (the memory of `bench/bench_replay.py`, fisheye
748x480), {steps} control steps, under `cProfile` (which slows it): the {TOP} functions with the
most time of their own, per step (the replay's set-up, the renderer's pixel rays, is spread over
the steps).

{profile}

## The benches' output

```
{bench_text}
```
"""
    )
    with atomic_path(args.output) as tmp:
        tmp.write_text(doc, encoding="utf-8")
    print(f"wrote {args.output}: {met} of {len(targets)} targets met")


if __name__ == "__main__":
    main()
