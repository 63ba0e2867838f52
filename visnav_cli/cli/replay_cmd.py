"""``visnav replay``: the closed loop of the repeat stage against the simulated robot.

Exit codes: 0 the run completed, 3 tracking was lost, 4 the time ran out (the outputs are
written in every one of these cases), 2 bad input (nothing is written).
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Literal, cast

import typer

from visnav_cli.cli.app import app
from visnav_cli.cli.common import (
    check_not_input,
    flag_names,
    parse_floats,
    preset_file,
    progress,
    reports_errors,
    warn,
)
from visnav_cli.errors import ConfigError, OutputError
from visnav_cli.io.atomic import check_output_path

if TYPE_CHECKING:
    from visnav_cli.evaluation.run import RunResult
    from visnav_cli.sim.faults import FaultConfig

#: Exit code of a run that ran out of time (3, tracking lost, is errors.py's).
EXIT_LOST, EXIT_TIMEOUT = 3, 4
#: memory.visual_memory.Mode and control.supervisor's Kind, Distance and Switching, spelled out so
#: that the options need neither vision nor numpy imported (a test checks they agree).
Mode = Literal["images", "points"]
Kind = Literal["rt", "rt+", "centroid", "pose"]
Distance = Literal["none", "ramp", "oracle"]
Switching = Literal["image-error", "derotated"]
#: The flags that set ReplayConfig's and its parts' fields: errors name the flag.
FLAGS = {
    "control_period_s": "--control-period",
    "max_time_s": "--max-time",
    "start_at_m": "--start-at",
    "noise_px": "--noise-px",
    "camera_height_m": "--camera-height",
    "robot slip_fraction": "--slip",
    "slip_fraction": "--slip",
}


def parse_start(text: str) -> tuple[float, float, float]:
    """``"x,z,deg"`` (metres, metres, degrees, the paper's frame) -> a finite triple."""
    return cast(
        tuple[float, float, float], parse_floats(text, 3, "--start", "X,Z,DEG (metres, metres, degrees)", "5.3,-5,-10")
    )


def parse_faults(items: list[str]) -> FaultConfig:
    """``["drop_rate=0.3", "gain=0.6"]`` -> the FaultConfig (values read as YAML scalars or lists)."""
    from visnav_cli.io.config import build, parse_yaml
    from visnav_cli.sim.faults import FaultConfig

    data = {}
    for item in items:
        name, sep, value = item.partition("=")
        if not sep or not name:
            raise ConfigError(f"--fault must be NAME=VALUE, e.g. drop_rate=0.3; got {item!r}")
        if name.strip() in data:
            raise ConfigError(f"--fault {name.strip()} is given twice")
        data[name.strip()] = parse_yaml(value, f"--fault {name.strip()}") if value.strip() else None
    return build(FaultConfig, data, "--fault")


def _print_summary(result: RunResult, outputs: list[Path]) -> None:
    s = result.summary
    cm = 100.0
    rows = [
        ("status", s.status),
        ("keys reached", f"{s.keys_reached} / {s.n_keys}"),
        (
            "lateral error (cm)",
            f"mean {s.lateral_mean_m * cm:.2f}  RMS {s.lateral_rms_m * cm:.2f}  max {s.lateral_max_m * cm:.2f}",
        ),
        ("max |d omega| (rad/s)", f"at switches {s.max_domega_switch:.4f}  elsewhere {s.max_domega_elsewhere:.4f}"),
        ("max |omega| (rad/s)", f"{s.max_abs_omega:.4f}"),
        ("duration (s)", f"{s.duration_s:.1f}"),
        ("controller, mode, seed", f"{s.controller}, {s.mode}, {s.seed}"),
    ]
    for label, value in rows:
        typer.echo(f"{label:<24}{value}")
    typer.echo("lateral error at each key passage (cm, + left):")
    passages = [f"{e * cm:6.2f}" for e in s.key_passage_error_m]
    for start in range(0, len(passages), 10):
        typer.echo(f"  {start:>3}: {' '.join(passages[start : start + 10])}")
    typer.echo(f"wrote {', '.join(map(str, outputs))}")


@app.command("replay")
@reports_errors
def replay_cmd(
    memory_path: Annotated[Path, typer.Argument(metavar="MEMORY", help="The memory MCAP to repeat.")],
    output: Annotated[
        Path, typer.Option("--output", "-o", help="The run MCAP to write (the summary goes beside it as .json).")
    ],
    controller: Annotated[Kind, typer.Option(help="The controller: rt, rt+ (the paper's), centroid or pose.")] = "rt+",
    mode: Annotated[
        Mode | None, typer.Option(help="Images or points [default: the memory's; no other is possible].")
    ] = None,
    world: Annotated[str | None, typer.Option(help="World file or preset [default: the memory's world.yaml].")] = None,
    path: Annotated[
        str | None, typer.Option(help="Taught path file or preset, for the metrics [default: the memory's path.yaml].")
    ] = None,
    start: Annotated[
        str | None,
        typer.Option(
            metavar="X,Z,DEG", help="Start pose X,Z,DEG in the paper's frame [default: the first key's pose]."
        ),
    ] = None,
    noise_px: Annotated[float, typer.Option(help="Gaussian noise of the projected points (px), points mode.")] = 0.0,
    seed: Annotated[int, typer.Option(help="Seed of every random draw.")] = 0,
    control_period: Annotated[float, typer.Option(help="Control period (s).")] = 0.1,
    distance: Annotated[
        Distance,
        typer.Option(
            help="The distance to the key in RT's law, d in (10): none (drop that term), ramp (shrinking with time), or "
            "oracle (ablation: the simulator's true distance)."
        ),
    ] = "none",
    switching: Annotated[
        Switching,
        typer.Option(
            help="When to switch keys: derotated (the rotation-free image error) or image-error (the paper's, (14))."
        ),
    ] = "derotated",
    max_time: Annotated[
        float | None, typer.Option(help="Time limit (s) [default: 3 x the profile's time + 30 s].")
    ] = None,
    camera_height: Annotated[float | None, typer.Option(help="Camera height (m) [default: the memory's].")] = None,
    record_images: Annotated[
        bool, typer.Option("--record-images", help="Write the rendered views (images mode).")
    ] = False,
    start_at: Annotated[
        float | None, typer.Option(help="Start on the taught path this far along it (m), instead of --start.")
    ] = None,
    start_offset: Annotated[
        str | None,
        typer.Option(
            metavar="LEFT,DEG", help="Move the start LEFT,DEG: metres to the left of the heading, degrees turned left."
        ),
    ] = None,
    relocalise: Annotated[
        bool,
        typer.Option(
            "--relocalise", help="Find the first key from the first view (for a start part-way along the path)."
        ),
    ] = False,
    fault: Annotated[
        list[str] | None,
        typer.Option(
            metavar="NAME=VALUE",
            help="A fault NAME=VALUE (repeatable), e.g. drop_rate=0.3, gain=0.6; see docs/robustness.md.",
        ),
    ] = None,
    slip: Annotated[float, typer.Option(help="Wheel slip: the share of the wheel motion the body loses.")] = 0.0,
) -> None:
    """Repeat a memory in closed loop against the simulated robot.

    Writes the run (MCAP) and its summary (.json beside it). Exit code 3: tracking was lost, 4: the time ran out
    (the outputs are written in both cases).

    \b
    Example:
      visnav replay memory.mcap --controller rt+ -o run.mcap
      visnav replay memory.mcap --start-at 20 --relocalise --fault drop_rate=0.3 -o faulty.mcap
    """
    from visnav_cli.control.supervisor import ControllerConfig
    from visnav_cli.evaluation.pipeline import replay_memory
    from visnav_cli.evaluation.replay import ReplayConfig
    from visnav_cli.evaluation.run_file import encode_image, write_run, write_summary_json
    from visnav_cli.io.memory_file import read_memory
    from visnav_cli.sim.robot import RobotConfig

    outputs = [output, output.with_suffix(".json")]
    check_not_input(
        [("--output", output), ("--output's summary", outputs[1])],
        [("MEMORY", memory_path), ("--world", preset_file(world, "worlds")), ("--path", preset_file(path, "paths"))],
    )
    if output.suffix != ".mcap":
        raise OutputError(f"the run file must end in .mcap, got {output.name}")
    if start is not None and start_at is not None:
        raise ConfigError("give --start (a pose) or --start-at (a distance along the path), not both")
    offset = (
        (0.0, 0.0)
        if start_offset is None
        else cast(
            tuple[float, float], parse_floats(start_offset, 2, "--start-offset", "LEFT,DEG (metres, degrees)", "0.5,20")
        )
    )
    with flag_names(FLAGS):
        cc = ControllerConfig(kind=controller, distance=distance, switching=switching, control_period_s=control_period)
        config = ReplayConfig(
            controller=cc,
            mode=mode,
            start=None if start is None else parse_start(start),
            noise_px=noise_px,
            max_time_s=max_time,
            camera_height_m=camera_height,
            record_images=record_images,
            start_at_m=start_at,
            start_offset=offset,
            relocalise=relocalise,
            faults=parse_faults(fault or []),
            robot=RobotConfig(slip_fraction=slip),
        )
    for out in outputs:
        check_output_path(out)
    memory = read_memory(memory_path)
    images: list[tuple[int, bytes]] = []
    with flag_names(FLAGS):
        result = replay_memory(
            memory,
            memory_path,
            config,
            seed,
            world,
            path,
            progress,
            lambda stamp_ns, gray: images.append((stamp_ns, encode_image(gray))),
            warn,
        )
    write_run(output, result, images or None, memory.camera)
    write_summary_json(outputs[1], result.summary)
    _print_summary(result, outputs)
    s = result.summary
    if s.warning:
        typer.echo(f"visnav: warning: {s.warning}", err=True)
    if s.status in ("lost", "timeout"):
        typer.echo(f"visnav: {s.end_reason}", err=True)
        raise typer.Exit(EXIT_LOST if s.status == "lost" else EXIT_TIMEOUT)
