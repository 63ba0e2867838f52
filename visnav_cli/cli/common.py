"""What every command shares: error reporting, progress bars, option parsing helpers."""

from __future__ import annotations

import functools
import math
import os
import re
import sys
from collections.abc import Callable, Iterable, Iterator, Mapping
from contextlib import contextmanager
from pathlib import Path
from typing import Annotated, Any, TypeVar, cast

import typer

from visnav_cli.errors import ConfigError, VisnavError

F = TypeVar("F", bound=Callable[..., Any])


def one_line(text: str) -> str:
    """``text`` with line breaks and other control characters escaped (``\\n``): a message
    quoting a damaged file (a topic name, a schema) stays one line."""
    return "".join(c if c.isprintable() else repr(c)[1:-1] for c in text)


def reports_errors(fn: F) -> F:
    """Turn a VisnavError into one line on stderr and its exit code; never a traceback."""

    @functools.wraps(fn)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        try:
            return fn(*args, **kwargs)
        except VisnavError as e:
            typer.echo(f"visnav: error: {one_line(str(e))}", err=True)
            raise typer.Exit(e.exit_code) from None
        except KeyboardInterrupt:
            typer.echo("visnav: interrupted", err=True)
            raise typer.Exit(130) from None

    return wrapper  # type: ignore[return-value]


def same_file(a: Path, b: Path) -> bool:
    """Whether ``a`` and ``b`` are one file: the same inode when both exist (symlinks, hard
    links), else the same resolved path."""
    if os.path.exists(a) and os.path.exists(b):
        return os.path.samefile(a, b)
    return os.path.realpath(a) == os.path.realpath(b)


def check_not_input(outputs: Iterable[tuple[str, Path | None]], inputs: Iterable[tuple[str, Path | None]]) -> None:
    """ConfigError (exit 2) when an output is one of the inputs; call it before any work.

    ``outputs`` and ``inputs`` are ``(flag, path)`` pairs (a None path is skipped); an output
    folder is given as the folder and as each file the command writes in it.
    """
    inputs = [(name, Path(path)) for name, path in inputs if path is not None]
    for flag, output in outputs:
        if output is None:
            continue
        for name, given in cast(list[tuple[str, Path]], inputs):  # the None paths dropped above
            if same_file(Path(output), given):
                via = "" if os.path.normpath(output) == os.path.normpath(given) else f" is {given}"
                raise ConfigError(f"{flag} would overwrite the input {name} (output is the input): {output}{via}")


def preset_file(name_or_path: str | None, kind: str) -> Path | None:
    """The file a world, path or camera option names (a preset resolved), or None when it names
    none (the command's own reading of it reports that)."""
    from visnav_cli.io.config import resolve_preset

    if name_or_path is None:
        return None
    try:
        return resolve_preset(name_or_path, kind)
    except VisnavError:
        return None


@contextmanager
def flag_names(flags: Mapping[str, str]) -> Iterator[None]:
    """Re-raise a VisnavError with the config fields ``flags`` names (``control_period_s``)
    replaced by the command's flags (``--control-period``) that gave their values."""
    try:
        yield
    except VisnavError as e:
        pattern = r"\b(" + "|".join(map(re.escape, sorted(flags, key=len, reverse=True))) + r")\b"
        named = re.sub(pattern, lambda m: flags[m[1]], str(e))
        if named == str(e):
            raise
        raise type(e)(named) from None


def parse_floats(text: str, n: int, option: str, form: str, example: str) -> tuple[float, ...]:
    """``"a,b,..."`` -> ``n`` finite floats; ``form`` and ``example`` word the error."""
    try:
        values = tuple(float(p) for p in text.split(","))
    except ValueError:
        values = ()
    if len(values) != n or not all(math.isfinite(v) for v in values):
        raise ConfigError(f"{option} must be {form}, e.g. {example}; got {text!r}")
    return values


def warn(message: str) -> None:
    """One warning line on stderr."""
    typer.echo(f"visnav: warning: {one_line(message)}", err=True)


@contextmanager
def progress(total: int, label: str) -> Iterator[Callable[[int], None]]:
    """A progress bar on stderr (hidden when stderr is not a terminal); yields ``advance(n)``."""
    with typer.progressbar(length=total, label=label, file=sys.stderr, hidden=not sys.stderr.isatty()) as bar:
        yield bar.update


# Options several commands share (typer reads the help from the annotation).
WorldOption = Annotated[str, typer.Option(help="World file or preset name (configs/worlds/).")]
PathOption = Annotated[str, typer.Option(help="Path file or preset name (configs/paths/).")]
CameraOption = Annotated[str, typer.Option(help="Camera file (Kalibr or OpenCV YAML) or preset name.")]
SeedOption = Annotated[int, typer.Option(help="Seed of every random draw.")]
StartOption = Annotated[
    float | None,
    typer.Option(help="A video: read from this time (s from the video's first frame) [default: its start]."),
]
EndOption = Annotated[
    float | None,
    typer.Option(
        help="A video: read the frames before this time (s from the video's first frame) [default: to its end]."
    ),
]
MountOption = Annotated[
    str | None,
    typer.Option(
        "--mount",
        metavar="ROLL,PITCH,YAW",
        help="How the camera sits on the robot, degrees about the robot's axes (REP-103: x forward, y left, "
        "z up): positive pitch looks down, positive yaw looks left; e.g. 0,10,3. Or 'imu': the camera file's "
        "Kalibr T_cam_imu, which is relative to an IMU, not to the robot (right only for an IMU aligned with the "
        "robot's axes) [default: where the command reads a log, its /tf_static (base_link or base_footprint to the "
        "images' frame; a Foxglove log's FrameTransforms); else the camera file's T_base_cam; else level, looking ahead].",
    ),
]
