"""``visnav simulate teach``: a recorded teach run of the simulated robot, as ROS 2 MCAP."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Literal, cast

import typer

from visnav_cli.cli.app import simulate_app
from visnav_cli.cli.common import (
    CameraOption,
    MountOption,
    PathOption,
    SeedOption,
    WorldOption,
    check_not_input,
    parse_floats,
    preset_file,
    progress,
    reports_errors,
    warn,
)
from visnav_cli.io.atomic import check_output_path

#: io.teach_log.ImageEncoding, spelled out so that the options need no MCAP import (a test
#: checks they agree).
ImageEncoding = Literal["jpeg", "png", "mono8"]


@simulate_app.command("teach")
@reports_errors
def teach(
    world: WorldOption,
    path: PathOption,
    camera: CameraOption,
    output: Annotated[
        Path,
        typer.Option(
            "--output",
            "-o",
            help="The MCAP log to write; or a video of the images alone (.mkv: lossless FFV1, .avi: MJPG, .mp4 / "
            ".mov: MPEG-4), no camera or poses in it.",
        ),
    ],
    mount: MountOption = None,
    fps: Annotated[float, typer.Option(help="Camera frame rate (Hz): 4 Hz at 0.3 m/s is a frame every 7.5 cm.")] = 4.0,
    speed: Annotated[float, typer.Option(help="Driving speed (m/s).")] = 0.3,
    seed: SeedOption = 0,
    image_encoding: Annotated[
        ImageEncoding | None,
        typer.Option(help="jpeg or png (CompressedImage), mono8 (Image); an MCAP log's only.", show_default="jpeg"),
    ] = None,
    image_noise: Annotated[float, typer.Option(help="Gaussian pixel noise (grey levels).")] = 1.0,
    offset: Annotated[
        str | None,
        typer.Option(
            metavar="LEFT,DEG",
            help="Drive the whole path moved LEFT metres to the left and turned DEG degrees left: a repeat run's log.",
        ),
    ] = None,
) -> None:
    """Record a teach run of the simulated robot.

    The robot drives along the path while the camera records: a ROS 2 MCAP log of images,
    odometry and the true poses, like the one 'ros2 bag record' writes, or a video of the images
    (read back with --camera). With --offset it drives beside the path (a repeat run to evaluate
    with 'visnav evaluate'). The images are rendered through the camera as --mount (or the camera
    file's T_base_cam) mounts it; an MCAP log's /tf_static and camera.yaml say how (a video
    holds neither: give its memory --camera and --mount).

    \b
    Example:
      visnav simulate teach --world paper-loop --path paper-loop --camera fisheye-748x480 -o teach.mcap
      visnav simulate teach --world corridor --path corridor-s --camera fisheye-748x480 --offset -0.25,0 -o repeat.mcap
      visnav simulate teach --world paper-loop --path paper-loop --camera fisheye-748x480 -o teach.mkv
    """
    from visnav_cli.evaluation.pipeline import record_teach
    from visnav_cli.io.camera_files import parse_mount
    from visnav_cli.io.scene import load_scene

    check_not_input(
        [("--output", output)],
        [
            ("--world", preset_file(world, "worlds")),
            ("--path", preset_file(path, "paths")),
            ("--camera", preset_file(camera, "cameras")),
        ],
    )
    moved = (
        (0.0, 0.0) if offset is None else parse_floats(offset, 2, "--offset", "LEFT,DEG (metres, degrees)", "-0.25,0")
    )
    check_output_path(output)
    frames, route = record_teach(
        output,
        load_scene(world, path, camera, parse_mount(mount)),
        path,
        fps=fps,
        speed_mps=speed,
        seed=seed,
        image_encoding=image_encoding,
        image_noise=image_noise,
        offset=cast(tuple[float, float], moved),
        progress=progress,
        warn=warn,
    )
    typer.echo(f"wrote {output}: {frames} images over {route.length_m:.2f} m ({route.name or path})")
