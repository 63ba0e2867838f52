"""``visnav presets``: the bundled cameras, worlds, paths and scenarios, by name."""

from __future__ import annotations

import typer

from visnav_cli.cli.app import app
from visnav_cli.cli.common import reports_errors

#: Where each kind of preset is named on the command line.
_USED_BY = {
    "cameras": "--camera NAME",
    "worlds": "--world NAME",
    "paths": "--path NAME",
    "scenarios": "visnav scenario run NAME, visnav sweep NAME",
}


@app.command("presets")
@reports_errors
def presets_cmd() -> None:
    """List the bundled presets.

    Any option or argument that takes a camera, world, path or scenario file also takes the
    name of a bundled one; a file of that name in the working folder wins (with a warning).
    Copy a preset from the folder printed to make your own.

    \b
    Example:
      visnav presets
    """
    from visnav_cli.io.config import PRESET_KINDS, preset_names, presets_dir

    for kind in PRESET_KINDS:
        typer.echo(f"{kind} ({_USED_BY[kind]}), in {presets_dir(kind)}:")
        for name in preset_names(kind):
            typer.echo(f"  {name}")
