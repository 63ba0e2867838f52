"""The same teach run as MCAP logs and as videos: the keys ``visnav build-memory`` selects from each
(issue 30: the same keys within two). Prints a Markdown table (the README quotes it):

    python tools/video_keys.py [--world W] [--path P] [--camera C] [--fps HZ] [--out DIR]

The run is recorded twice with ``visnav simulate teach`` (the same seed, so the same rendered
frames): as a png MCAP log (lossless) and as the default jpeg one. The png log's frames are then
written as the videos ``simulate teach -o`` writes (FFV1 in .mkv, MJPG in .avi, MPEG-4 in .mp4),
and a memory is built from every file with build-memory's defaults (``--camera C`` for the
videos). A video's frame k is at k / fps, so its keys are named by frame index; the table counts
the png log's key frames each memory shares exactly, and within one and three frames.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

from visnav_cli.io.mcap_read import iter_images
from visnav_cli.io.memory_file import read_memory
from visnav_cli.io.video import write_video

VISNAV = [sys.executable, "-m", "visnav_cli.cli.main"]


def visnav(*args: object) -> None:
    subprocess.run([*VISNAV, *map(str, args)], check=True, stdout=subprocess.DEVNULL)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--world", default="paper-loop")
    parser.add_argument("--path", default="paper-loop")
    parser.add_argument("--camera", default="fisheye-748x480")
    parser.add_argument("--fps", type=float, default=4.0)
    parser.add_argument("--out", type=Path, default=Path("out/video-keys"))
    a = parser.parse_args()
    a.out.mkdir(parents=True, exist_ok=True)
    teach = ["simulate", "teach", "--world", a.world, "--path", a.path, "--camera", a.camera, "--fps", a.fps]
    logs = {"png": a.out / "teach-png.mcap", "jpeg": a.out / "teach-jpeg.mcap"}
    for encoding, log in logs.items():
        visnav(*teach, "--image-encoding", encoding, "-o", log)
    stamps = [f.stamp_ns for f in iter_images(logs["png"])]
    keys: dict[str, list[int]] = {}
    for name, log in logs.items():
        visnav("build-memory", log, "-o", a.out / f"memory-{name}.mcap")
        keys[f"MCAP, {name}"] = [stamps.index(int(s)) for s in read_memory(a.out / f"memory-{name}.mcap").stamps_ns]
    for suffix, codec in ((".mkv", "FFV1"), (".avi", "MJPG"), (".mp4", "MPEG-4")):
        video = a.out / f"teach{suffix}"
        write_video(video, (f.gray for f in iter_images(logs["png"])), a.fps)
        memory = a.out / f"memory-{suffix[1:]}.mcap"
        visnav("build-memory", video, "--camera", a.camera, "-o", memory)
        keys[f"{suffix} ({codec})"] = [round(int(s) * a.fps / 1e9) for s in read_memory(memory).stamps_ns]
    reference = keys["MCAP, png"]
    print(f"{a.world} / {a.path} through {a.camera} at {a.fps:g} fps: {len(stamps)} frames\n")
    print("| teach log | keys | key frames as the png log's | within 1 frame | within 3 frames |")
    print("|---|---|---|---|---|")
    for name, got in keys.items():
        apart = [min(abs(g - r) for g in got) for r in reference]
        counts = [sum(d <= limit for d in apart) for limit in (0, 1, 3)]
        print(f"| {name} | {len(got)} | " + " | ".join(f"{c} of {len(reference)}" for c in counts) + " |")


if __name__ == "__main__":
    main()
