"""``visnav calibrate`` (camera intrinsics from chessboard images) and ``visnav simulate
calibration`` (chessboard views rendered through a known camera)."""

from __future__ import annotations

import os
import re
import shutil
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from visnav_cli.cli.app import app, simulate_app
from visnav_cli.cli.common import check_not_input, preset_file, progress, reports_errors, warn
from visnav_cli.errors import ConfigError, OutputError
from visnav_cli.io.atomic import atomic_path, check_output_folder, check_output_path

if TYPE_CHECKING:
    import numpy as np

    from visnav_cli.camera.calibrate import CalibrationResult

#: The calibration models and camera-file formats (``camera.calibrate.Model``,
#: ``io.camera_files.CameraFormat``; tests/cli/test_calibrate_cmd.py checks they agree), spelled
#: out so that the command's options need neither OpenCV nor the YAML reader to be imported.
MODELS = ("omni", "pinhole", "fisheye")
FORMATS = ("kalibr", "opencv")


#: The parameters ``format_report`` prints for each model, one line per tuple.
_REPORTED = {
    "omni": (("xi", "fx", "fy", "cx", "cy", "skew"), ("k1", "k2", "p1", "p2")),  # and pinhole (k3 fixed at 0)
    "fisheye": (("fx", "fy", "cx", "cy"), ("k1", "k2", "k3", "k4")),
}


def parse_pattern(text: str) -> tuple[int, int]:
    """``"8x6"`` -> ``(8, 6)``: inner corners, columns x rows."""
    match = re.fullmatch(r"\s*(\d+)\s*[xX]\s*(\d+)\s*", text)
    if not match:
        raise ConfigError(f"--pattern must be COLUMNSxROWS inner corners, e.g. 8x6; got {text!r}")
    return int(match[1]), int(match[2])


def format_report(result: CalibrationResult) -> str:
    """One line per input (used with its error, left out and why, or no board and why), then
    the RMS error and the parameters."""
    errors = dict(zip(result.used, result.view_errors_px))
    dropped = dict(result.dropped)
    lines = []
    for index, d in enumerate(result.detections):
        if index in errors:
            lines.append(f"{d.name}: used, {errors[index]:.3f} px ({d.note})")
        elif index in dropped:
            lines.append(f"{d.name}: left out, {dropped[index]}")
        else:
            lines.append(f"{d.name}: {d.note}")
    c = result.camera
    without = sum(not d.found for d in result.detections)
    lines.append(
        f"{result.model} model from {len(result.used)} of {len(result.detections)} images "
        f"({len(result.dropped)} left out, {without} without a board): "
        f"RMS reprojection error {result.rms_px:.3f} px"
    )
    for names in _REPORTED.get(result.model, _REPORTED["omni"]):
        lines.append("  " + "  ".join(f"{name} {getattr(c, name):.6g}" for name in names))
    return "\n".join(lines)


def _png(image: np.ndarray) -> bytes:
    import cv2

    return cv2.imencode(".png", image)[1].tobytes()


def _check_format(fmt: str) -> None:
    if fmt not in FORMATS:
        raise ConfigError(f"unknown --format {fmt!r} (supported: {', '.join(FORMATS)})")


@app.command("calibrate")
@reports_errors
def calibrate_command(
    output: Annotated[Path, typer.Option("--output", "-o", help="Camera file to write.", show_default=False)],
    pattern: Annotated[
        str, typer.Option(metavar="COLSxROWS", help="Inner corners of the chessboard, COLUMNSxROWS.")
    ] = "8x6",
    square: Annotated[float, typer.Option(help="Side of a square (m).")] = 0.117,
    model: Annotated[
        str,
        typer.Option(
            metavar="<" + "|".join(MODELS) + ">",
            help="omni (unified model, cv2.omnidir), pinhole, or fisheye (Kannala-Brandt, cv2.fisheye).",
        ),
    ] = "omni",
    fmt: Annotated[
        str,
        typer.Option(
            "--format",
            metavar="<" + "|".join(FORMATS) + ">",
            help="kalibr (no skew: skew fixed at 0) or opencv (skew estimated).",
        ),
    ] = "kalibr",
    distortion: Annotated[
        bool,
        typer.Option(
            help="Fit the distortion: k1, k2, p1, p2, or k1..k4 of --model fisheye (--no-distortion keeps "
            "them 0, e.g. for catadioptric cameras)."
        ),
    ] = True,
    mcap: Annotated[
        Path | None,
        typer.Option(
            "--mcap",
            "--log",
            metavar="LOG",
            help="Log to take images from: MCAP, rosbag2 folder or .db3, ROS 1 .bag, EuRoC / TUM-VI folder.",
        ),
    ] = None,
    topic: Annotated[
        str | None, typer.Option(help="Image topic (or EuRoC camera, cam1) of --mcap (default: its only one).")
    ] = None,
    every: Annotated[int, typer.Option(help="Use every N-th frame of videos and of --mcap.")] = 1,
    images: Annotated[
        list[str] | None,
        typer.Argument(
            metavar="IMAGES...", help="Image files, globs ('dir/*.png') or video files.", show_default=False
        ),
    ] = None,
) -> None:
    """Calibrate a camera from chessboard images.

    Fits the unified (Mei) model, a pinhole or a Kannala-Brandt fisheye to the chessboard
    corners of image files, video frames or a log's images (MCAP, rosbag2, ROS 1 bag, EuRoC /
    TUM-VI); writes the camera file and a coverage map (OUTPUT with .coverage.png) showing
    every detected corner.

    An equirectangular (360 deg) camera needs no calibration: its model has no intrinsics
    beyond the resolution (use the equirectangular-1920x960 preset, or a copy of it with your
    image size).

    \b
    Example:
      visnav calibrate 'views/*.png' --pattern 8x6 --square 0.117 -o camera.yaml
      visnav calibrate --mcap teach.mcap --every 5 --pattern 8x6 --square 0.117 -o camera.yaml
      visnav calibrate --log calib.bag --topic /cam0/image_raw --pattern 8x6 --square 0.117 -o camera.yaml
    """
    from visnav_cli.camera.calibrate import Board, calibrate, coverage_figure
    from visnav_cli.io.camera_files import write_camera
    from visnav_cli.io.image_inputs import count_frames, counted, expand_inputs, iter_frames
    from visnav_cli.io.mcap_records import ReadStats

    _check_format(fmt)
    board = Board(*parse_pattern(pattern), square)
    if every < 1:
        raise ConfigError(f"--every must be at least 1, got {every}")
    if topic is not None and mcap is None:
        raise ConfigError("--topic needs --mcap LOG")
    coverage = output.with_name(f"{output.stem}.coverage.png")
    paths = expand_inputs(images or [])
    check_not_input(
        [("--output", output), ("--output's coverage map", coverage)],
        [*(("IMAGES", path) for path in paths), ("--mcap", mcap)],
    )
    check_output_path(output)
    check_output_path(coverage)
    if not paths and mcap is None:
        raise ConfigError("no input: give image files, a glob, a video or --mcap LOG")
    stats = ReadStats()
    with progress(count_frames(paths, mcap, topic, every), "calibrate") as advance:
        frames = counted(iter_frames(paths, mcap, topic, every, stats), advance)
        result = calibrate(frames, board, model, fmt == "kalibr", distortion)
    for line in stats.warnings():
        warn(line)
    typer.echo(format_report(result))
    png = _png(coverage_figure(result))
    with atomic_path(coverage) as tmp:  # removed again if the camera file cannot be written
        tmp.write_bytes(png)
        write_camera(result.camera, output, fmt)  # type: ignore[arg-type]
    typer.echo(f"wrote {output} ({fmt}) and {coverage}")


@simulate_app.command("calibration")
@reports_errors
def simulate_calibration(
    camera: Annotated[str, typer.Option(help="Camera file (Kalibr or OpenCV YAML) or preset name.")],
    output: Annotated[Path, typer.Option("--output", "-o", help="Folder to create (or an empty one).")],
    views: Annotated[int, typer.Option(help="Number of board views.")] = 20,
    seed: Annotated[int, typer.Option(help="Seed of the board poses.")] = 0,
    pattern: Annotated[
        str, typer.Option(metavar="COLSxROWS", help="Inner corners of the chessboard, COLUMNSxROWS.")
    ] = "8x6",
    square: Annotated[float, typer.Option(help="Side of a square (m).")] = 0.117,
) -> None:
    """Render chessboard views through a known camera.

    Writes OUTPUT/view_NN.png and the true camera as OUTPUT/true-camera.yaml, to try or test
    'visnav calibrate'.

    \b
    Example:
      visnav simulate calibration --camera fisheye-748x480 -o views
    """
    import numpy as np

    from visnav_cli.camera.calibrate import Board
    from visnav_cli.camera.kannala_brandt import KannalaBrandtCamera
    from visnav_cli.camera.mounting import unmounted
    from visnav_cli.camera.unified import UnifiedCamera
    from visnav_cli.io.camera_files import kalibr_fits, read_camera, write_camera
    from visnav_cli.sim.chessboard import calibration_views

    check_not_input([("--output", output)], [("--camera", preset_file(camera, "cameras"))])
    board = Board(*parse_pattern(pattern), square)
    if output.exists() and (not output.is_dir() or any(output.iterdir())):
        raise OutputError(f"{output} exists and is not an empty folder")
    parent = check_output_folder(output.parent if str(output.parent) else Path("."))
    cam = unmounted(read_camera(camera))[0]  # the lens: a chessboard calibrates intrinsics only
    images = calibration_views(cam, board, views, np.random.default_rng(seed))
    tmp = parent / f".{output.name}.partial-{os.getpid()}"
    try:
        tmp.mkdir()
        for index, image in enumerate(images):
            (tmp / f"view_{index:02d}.png").write_bytes(_png(image))
        write_camera(cam, tmp / "true-camera.yaml", "kalibr" if kalibr_fits(cam) else "opencv")
        if output.exists():
            output.rmdir()
        tmp.rename(output)
    except OSError as e:
        raise OutputError(f"cannot write {output}: {e.strerror or e}") from None
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    hint = " --no-distortion" if isinstance(cam, UnifiedCamera) and not cam.has_distortion else ""
    hint += " --model fisheye" if isinstance(cam, KannalaBrandtCamera) else ""
    typer.echo(
        f"wrote {views} views of the {board.size} board and the true camera to {output}/; try:\n"
        f"  visnav calibrate '{output}/view_*.png' -o camera.yaml --pattern {board.size} --square {square:g}{hint}"
    )
