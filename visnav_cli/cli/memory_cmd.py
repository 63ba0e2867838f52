"""``visnav build-memory``, ``visnav profile`` and ``visnav simulate memory``: the learning stage."""

from __future__ import annotations

from contextlib import nullcontext
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Literal

import typer

from visnav_cli.cli.app import app, simulate_app
from visnav_cli.cli.common import (
    CameraOption,
    EndOption,
    MountOption,
    PathOption,
    SeedOption,
    StartOption,
    check_not_input,
    flag_names,
    preset_file,
    progress,
    reports_errors,
    warn,
)
from visnav_cli.errors import ConfigError
from visnav_cli.io.atomic import atomic_path, check_output_path

if TYPE_CHECKING:
    from visnav_cli.memory.visual_memory import VisualMemory

#: evaluation.pipeline.Landmarks and vision.features.FeatureKind, spelled out so that the
#: options need no numpy or OpenCV import (a test checks they agree).
Landmarks = Literal["world", "around-path"]
FeatureKind = Literal["harris-zncc", "orb"]


def _print_keys(memory: VisualMemory) -> None:
    """The table of keys (index, time since key 0, spacing, shared matches) and the spacing statistics."""
    spacing, label = memory.known_spacing() or (None, "")
    typer.echo(f"{'key':>4}  {'t_s':>8}  {'spacing_m':>9}  {'shared':>6}")
    first_ns = memory.keys[0].stamp_ns
    for key in memory.keys:
        gap = "-" if spacing is None or key.index == 0 else f"{spacing[key.index]:.3f}"
        shared = "-" if key.index == 0 else str(key.shared)
        typer.echo(f"{key.index:>4}  {(key.stamp_ns - first_ns) / 1e9:>8.3f}  {gap:>9}  {shared:>6}")
    line = f"{len(memory)} keys"
    if spacing is not None:
        gaps = spacing[1:]
        line += f"; spacing ({label}) mean {gaps.mean():.2f} m, min {gaps.min():.2f} m, max {gaps.max():.2f} m"
    typer.echo(line)


@app.command("build-memory")
@reports_errors
def build_memory_cmd(
    teach: Annotated[
        Path,
        typer.Argument(
            metavar="TEACH",
            help="Teach log: MCAP (ROS 2 or Foxglove images), rosbag2 folder or .db3, ROS 1 .bag, "
            "EuRoC / TUM-VI folder (mav0/camN), a folder of images (with --fps) or a video (MP4, MKV, MOV, AVI, "
            "with --camera; stamps from its own timestamps).",
        ),
    ],
    output: Annotated[Path, typer.Option("--output", "-o", help="The memory MCAP to write.")],
    camera: Annotated[
        str | None, typer.Option(help="Camera file (Kalibr or OpenCV YAML) or preset; default: the log's camera.yaml.")
    ] = None,
    topic: Annotated[
        str | None,
        typer.Option(help="Image topic, or camera (cam1) of a EuRoC folder (needed when there are several)."),
    ] = None,
    fps: Annotated[
        float | None, typer.Option(help="Frame rate of a plain folder of images (their stamps: index / fps).")
    ] = None,
    start: StartOption = None,
    end: EndOption = None,
    min_shared: Annotated[
        int | None,
        typer.Option(
            help="N_min: a new key when the next frame would share fewer RANSAC inliers [default: 80, lowered "
            "where the frames share fewer: half of what a key shares with the frame after it, at least 20; and "
            "a new key where the view turned more than 30 deg from the last]; given, it is kept fixed, without "
            "the turn bound (the paper's rule)."
        ),
    ] = None,
    features: Annotated[FeatureKind, typer.Option(help="harris-zncc (the paper's) or orb.")] = "harris-zncc",
    seed: Annotated[int, typer.Option(help="Seed of RANSAC.")] = 0,
    mount: MountOption = None,
) -> None:
    """Select the key images of a teach log: the memory.

    A new key image when the next frame would share fewer than --min-shared RANSAC inliers
    with the last key (by default fewer in a scene poor in features: half of what the key
    shares with the frame after it, and also when the view turned more than 30 deg from the
    key, which a 360 deg camera needs on a bend); the memory (MCAP) holds the keys, their
    features and the camera with its mounting (--mount, else the log's /tf_static, else the
    camera file's T_base_cam), which profile, replay and evaluate then use.

    \b
    Example:
      visnav build-memory datasets/paper-loop-teach.mcap -o memory.mcap
      visnav build-memory MH_01_easy --topic cam0 --camera euroc-cam0.yaml -o memory.mcap
      visnav build-memory teach.mp4 --camera cam.yaml --start 5 --end 65 -o memory.mcap
      visnav build-memory teach.mcap --mount 0,10,3 -o memory.mcap
    """
    from visnav_cli.evaluation.pipeline import memory_from_log
    from visnav_cli.io.camera_files import parse_mount
    from visnav_cli.io.memory_file import write_memory

    check_not_input([("--output", output)], [("TEACH", teach), ("--camera", preset_file(camera, "cameras"))])
    check_output_path(output)
    with flag_names({"min_shared": "--min-shared"}):
        built = memory_from_log(
            teach,
            camera=camera,
            topic=topic,
            fps=fps,
            start_s=start,
            end_s=end,
            min_shared=min_shared,
            features=features,
            seed=seed,
            mount=parse_mount(mount),
            progress=progress,
            warn=warn,
        )
    memory = built.memory
    write_memory(memory, output)
    _print_keys(memory)
    typer.echo(f"wrote {output}: {len(memory)} key images from {built.decoded} frames of {built.topic}")


@app.command("profile")
@reports_errors
def profile_cmd(
    memory_path: Annotated[Path, typer.Argument(metavar="MEMORY", help="The memory MCAP (updated in place).")],
    v_min: Annotated[float, typer.Option(help="Lowest translational velocity (m/s).")] = 0.2,
    v_max: Annotated[float, typer.Option(help="Highest translational velocity (m/s).")] = 0.4,
    sigma: Annotated[float, typer.Option(help="Spread of the velocity mapping (12).")] = 0.15,
    d_min: Annotated[
        float | None,
        typer.Option(
            help="Minimum distance between key images (m) [default: 0.8 x the median key spacing, from the odometry "
            "or the keys' recorded poses; 0.8 m without either]."
        ),
    ] = None,
    k_m: Annotated[float, typer.Option(help="Gain of the nominal rotational velocity (13), < 0.")] = -1.0,
    output: Annotated[Path | None, typer.Option("--output", "-o", help="Profile table, .csv or .yaml.")] = None,
    plot: Annotated[Path | None, typer.Option(help="PNG of the profile [default: MEMORY-profile.png].")] = None,
    seed: Annotated[int, typer.Option(help="Seed of RANSAC.")] = 0,
) -> None:
    """Compute a memory's velocity profile (stored in it).

    The translational velocities (12) and nominal rotational velocity (13) from the epipoles
    between consecutive keys; written into the memory, as a plot and optionally as a table.

    \b
    Example:
      visnav profile memory.mcap -o profile.csv --plot profile.png
    """
    from visnav_cli.control.profile import ProfileConfig
    from visnav_cli.evaluation.pipeline import profile_with_defaults
    from visnav_cli.io.memory_file import check_profile_path, read_memory, write_memory, write_profile_table

    plot = plot or memory_path.with_name(f"{memory_path.stem}-profile.png")
    check_not_input([("--output", output), ("--plot", plot)], [("MEMORY", memory_path)])
    with flag_names({name: "--" + name.replace("_", "-") for name in ("v_min", "v_max", "sigma", "d_min", "k_m")}):
        config = ProfileConfig(
            v_min=v_min, v_max=v_max, sigma=sigma, k_m=k_m, d_min=ProfileConfig.d_min if d_min is None else d_min
        )
    if output is not None:
        check_profile_path(output)
    plot = check_output_path(plot)
    memory = read_memory(memory_path)
    warnings: list[str] = []  # said after the table
    with progress(len(memory) - 1, "profile") as advance:
        memory, how = profile_with_defaults(memory, config, seed, d_min is not None, advance, warnings.append)
    if how:
        typer.echo(how)
    from visnav_cli.evaluation.plots import plot_profile

    # Every output is staged first; the memory is replaced last, only when the others are ready.
    with atomic_path(plot) as plot_tmp, nullcontext() if output is None else atomic_path(output) as table_tmp:
        plot_profile(memory, plot_tmp)
        if table_tmp is not None:
            write_profile_table(memory, table_tmp)
        write_memory(memory, memory_path)
    p = memory.profile
    assert p is not None  # profile_memory's
    typer.echo(f"{'key':>4}  {'e_m':>8}  {'v':>6}  {'omega_bar':>9}  {'tau':>6}  {'k_c':>6}")
    for i in range(len(memory)):
        row = f"{p.e_m[i]:>8.4f}  {p.v[i]:>6.3f}  {p.omega_bar[i]:>9.4f}  {p.tau[i]:>6.2f}  {p.k_c[i]:>6.2f}"
        typer.echo(f"{i:>4}  {row}")
    for line in warnings:
        warn(line)
    written = ", ".join(str(f) for f in (memory_path, output, plot) if f is not None)
    typer.echo(f"wrote {written}")


def _parse_spacing(spacing: float | None, random_spacing: str | None) -> float | tuple[float, float]:
    if spacing is not None and random_spacing is not None:
        raise ConfigError("give --spacing or --random-spacing, not both")
    if random_spacing is None:
        return 1.0 if spacing is None else spacing
    try:
        low, high = (float(v) for v in random_spacing.split(","))
    except ValueError:
        raise ConfigError(
            f"--random-spacing must be LOW,HIGH in metres (e.g. 1.40,1.95), got {random_spacing!r}"
        ) from None
    return low, high


@simulate_app.command("memory")
@reports_errors
def simulate_memory_cmd(
    world: Annotated[str, typer.Option(help="World file or preset name (configs/worlds/), with landmarks.")],
    path: PathOption,
    camera: CameraOption,
    output: Annotated[Path, typer.Option("--output", "-o", help="The memory MCAP to write.")],
    spacing: Annotated[float | None, typer.Option(help="Key spacing along the path (m) [default: 1.0].")] = None,
    random_spacing: Annotated[
        str | None, typer.Option(metavar="LOW,HIGH", help="Random key spacing LOW,HIGH (m), uniform, e.g. 1.40,1.95.")
    ] = None,
    noise_px: Annotated[float, typer.Option(help="Gaussian noise of the key points (px).")] = 0.0,
    landmarks: Annotated[
        Landmarks | None,
        typer.Option(
            help="The points: the world file's, or drawn around the path as in the paper (15 per metre on each side, "
            "1.5-3.5 m from it) with the world's seed [default: world when it has landmarks, else around-path]."
        ),
    ] = None,
    seed: SeedOption = 0,
    mount: MountOption = None,
) -> None:
    """Make a points-mode memory (the paper's simulation).

    The landmarks projected through the camera at key positions along the path. The memory's
    world attachment holds the landmarks used, so that `visnav replay` finds them.

    \b
    Example:
      visnav simulate memory --world paper-loop --path paper-loop --camera paper-sim -o memory.mcap
    """
    from visnav_cli.evaluation.pipeline import simulate_points_memory
    from visnav_cli.io.camera_files import parse_mount
    from visnav_cli.io.memory_file import write_memory
    from visnav_cli.io.scene import load_scene

    check_not_input(
        [("--output", output)],
        [
            ("--world", preset_file(world, "worlds")),
            ("--path", preset_file(path, "paths")),
            ("--camera", preset_file(camera, "cameras")),
        ],
    )
    check_output_path(output)
    key_spacing = _parse_spacing(spacing, random_spacing)
    scene = load_scene(world, path, camera, parse_mount(mount))
    memory = simulate_points_memory(scene, path, key_spacing, noise_px, landmarks, seed, warn)
    write_memory(memory, output)
    _print_keys(memory)
    typer.echo(f"wrote {output}: {len(memory)} key point sets")
