"""Help that teaches and usage errors of one line: ``-h``, the choices of every enumerated
option, whole one-line descriptions, an example per command, ``--version``, exit codes."""

from __future__ import annotations

import re
import subprocess
import sys
from importlib.metadata import version
from typing import get_args

import pytest
import typer
from typer.testing import CliRunner

import visnav_cli.cli.main as cli_main
import visnav_cli.io.mcap_summary
from visnav_cli.camera.calibrate import MODELS
from visnav_cli.cli.main import app
from visnav_cli.control.supervisor import Distance, Kind, Switching
from visnav_cli.io.camera_files import CameraFormat
from visnav_cli.io.teach_log import ImageEncoding
from visnav_cli.memory.visual_memory import Mode


def invoke(*args: object):
    return CliRunner().invoke(app, [str(a) for a in args])


def _commands(group=None, path=()) -> list[tuple[str, ...]]:
    """Every command path: groups and their commands (``("simulate", "teach")``)."""
    group = group or typer.main.get_command(app)
    found = []
    for name, command in group.commands.items():
        found.append((*path, name))
        if hasattr(command, "commands"):
            found += _commands(command, (*path, name))
    return found


COMMANDS = _commands()
GROUPS = [(), ("simulate",), ("scenario",)]
LEAVES = [c for c in COMMANDS if c not in GROUPS]


def test_every_command_is_found():
    assert {"replay", "evaluate", "build-memory", "inspect", "sweep"} < {c[-1] for c in LEAVES}
    assert ("simulate", "teach") in LEAVES and ("scenario", "run") in LEAVES


@pytest.mark.parametrize("command", [*GROUPS, *LEAVES], ids=" ".join)
def test_dash_h_is_help(command):
    short, long = invoke(*command, "-h"), invoke(*command, "--help")
    assert short.exit_code == 0 and long.exit_code == 0, short.output
    assert short.stdout == long.stdout and short.stdout.startswith(f"Usage: {' '.join(('visnav', *command))} ")
    assert "-h, --help" in short.stdout


@pytest.mark.parametrize("command", LEAVES, ids=" ".join)
def test_every_command_shows_an_example(command):
    help_text = invoke(*command, "-h").stdout
    example = help_text.split("Example:\n", 1)[1].splitlines()
    assert re.match(rf"    visnav {' '.join(command)}( |$)", example[0]), help_text


@pytest.mark.parametrize("group", GROUPS, ids=lambda g: " ".join(("visnav", *g)))
def test_the_command_lists_show_whole_sentences(group):
    """Each command's line in its group's help is its docstring's whole first sentence."""
    help_text = invoke(*group, "-h").stdout
    listed = help_text.split("Commands:\n", 1)[1].splitlines()
    click_group = typer.main.get_command(app)
    for name in group:
        click_group = click_group.commands[name]
    assert len(listed) == len(click_group.commands)
    for line in listed:
        name, description = line.split(maxsplit=1)
        first = click_group.commands[name].help.split("\n\n")[0]
        assert description == " ".join(first.split()) and description.endswith("."), line


CHOICES = [
    (("replay",), "--controller", get_args(Kind)),
    (("replay",), "--mode", get_args(Mode)),
    (("replay",), "--distance", get_args(Distance)),
    (("replay",), "--switching", get_args(Switching)),
    (("evaluate",), "--controller", tuple(k for k in get_args(Kind) if k in ("rt", "rt+"))),
    (("build-memory",), "--features", ("harris-zncc", "orb")),
    (("simulate", "teach"), "--image-encoding", get_args(ImageEncoding)),
    (("calibrate",), "--model", MODELS),
    (("calibrate",), "--format", get_args(CameraFormat)),
]


@pytest.mark.parametrize(("command", "option", "choices"), CHOICES, ids=lambda v: v if isinstance(v, str) else None)
def test_help_shows_the_choices(command, option, choices):
    assert f"  {option} <{'|'.join(choices)}>" in invoke(*command, "-h").stdout


USAGE_ERRORS = [
    (
        (
            "simulate",
            "teach",
            "--world",
            "room",
            "--path",
            "p",
            "--camera",
            "c",
            "-o",
            "t.mcap",
            "--image-encoding",
            "jpg",
        ),
        "--image-encoding must be one of jpeg, png, mono8, got 'jpg'",
    ),
    (
        ("replay", "m.mcap", "-o", "r.mcap", "--controller", "pid"),
        "--controller must be one of rt, rt+, centroid, pose, got 'pid'",
    ),
    (
        ("build-memory", "t.mcap", "-o", "m.mcap", "--features", "sift"),
        "--features must be one of harris-zncc, orb, got 'sift'",
    ),
    (("replay",), "missing argument MEMORY"),
    (("replay", "m.mcap"), "missing option --output"),
    (("calibrate",), "missing option --output"),
    (("replay", "m.mcap", "-o", "r.mcap", "--seed", "x"), "--seed: "),
    (("simulate", "teach", "--fps", "fast"), "--fps: "),
    (
        ("replay", "m.mcap", "--contrller", "rt"),
        "no such option: --contrller (did you mean --control-period, --controller?)",
    ),
    (("replay", "m.mcap", "--output"), "option '--output' requires an argument"),
    (("nosuch",), "no such command 'nosuch'"),
    (("scenario", "walk"), "no such command 'walk'"),
    (("inspect", "a.mcap", "b.mcap"), "got unexpected extra argument(s) (b.mcap)"),
]


@pytest.mark.parametrize(("args", "message"), USAGE_ERRORS, ids=lambda v: " ".join(v) if isinstance(v, tuple) else None)
def test_a_usage_error_is_one_line(args, message):
    result = invoke(*args)
    assert result.exit_code == 2, result.output
    assert result.stdout == "" and "Usage" not in result.stderr
    assert result.stderr.startswith("visnav: error: ") and result.stderr.count("\n") == 1, result.stderr
    assert message in result.stderr


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (("replay", "M", "-o", "R", "--camera-height", "0"), "--camera-height must be > 0, got 0.0"),
        (("profile", "M", "--d-min", "0"), "--d-min must be > 0, got 0.0"),
        (("profile", "M", "--v-max", "0.1"), "--v-max must be"),
    ],
    ids=lambda v: " ".join(v) if isinstance(v, tuple) else None,
)
def test_config_errors_name_the_flag(args, message, tmp_path):
    args = [str(tmp_path / "m.mcap") if a == "M" else str(tmp_path / "r.mcap") if a == "R" else a for a in args]
    result = invoke(*args)
    assert result.exit_code == 2 and result.stderr.startswith("visnav: error: ") and message in result.stderr, (
        result.stderr
    )
    assert "_m " not in result.stderr and "_max" not in result.stderr and "_min" not in result.stderr


def test_version():
    result = invoke("--version")
    assert result.exit_code == 0 and result.stdout == f"visnav {version('visnav')}\n" == "visnav 0.1.0\n"


def _main(monkeypatch, *args: str) -> int:
    """The console script's ``main()`` with ``args``: its exit code."""
    monkeypatch.setattr(sys, "argv", ["visnav", *args])
    with pytest.raises(SystemExit) as exit_info:
        cli_main.main()
    return exit_info.value.code


def test_the_console_script_exits_with_the_codes(monkeypatch, capsys, tmp_path):
    assert _main(monkeypatch, "--version") == 0 and capsys.readouterr().out == "visnav 0.1.0\n"
    assert _main(monkeypatch, "-h") == 0 and capsys.readouterr().out.startswith("Usage: visnav ")
    assert _main(monkeypatch, "replay", "--controller", "pid") == 2
    assert capsys.readouterr().err == "visnav: error: --controller must be one of rt, rt+, centroid, pose, got 'pid'\n"
    assert _main(monkeypatch, "inspect", str(tmp_path / "none.mcap")) == 2
    assert re.fullmatch(r"visnav: error: no such file: .*none\.mcap\n", capsys.readouterr().err)


def test_interrupted_is_130_and_a_bug_is_1(monkeypatch, tmp_path):
    def interrupt(path):
        raise KeyboardInterrupt

    monkeypatch.setattr(visnav_cli.io.mcap_summary, "summarize", interrupt)
    result = invoke("inspect", tmp_path / "log.mcap")
    assert result.exit_code == 130 and result.stderr == "visnav: interrupted\n"

    def bug(path):
        raise RuntimeError("a bug")

    monkeypatch.setattr(visnav_cli.io.mcap_summary, "summarize", bug)
    result = invoke("inspect", tmp_path / "log.mcap")
    assert result.exit_code == 1 and isinstance(result.exception, RuntimeError)


def test_the_commands_spelled_out_choices_are_the_librarys():
    from visnav_cli.cli import memory_cmd, replay_cmd, simulate_cmd
    from visnav_cli.control import supervisor
    from visnav_cli.evaluation.pipeline import Landmarks
    from visnav_cli.vision.features import FeatureKind

    assert get_args(replay_cmd.Mode) == get_args(Mode)
    for name in ("Kind", "Distance", "Switching"):
        assert get_args(getattr(replay_cmd, name)) == get_args(getattr(supervisor, name)), name
    assert get_args(simulate_cmd.ImageEncoding) == get_args(ImageEncoding)
    assert get_args(memory_cmd.FeatureKind) == get_args(FeatureKind)
    assert get_args(memory_cmd.Landmarks) == get_args(Landmarks)


def test_help_imports_no_heavy_library():
    """``visnav --help`` loads the commands, not numpy, OpenCV, MCAP, rosbags, YAML or matplotlib (start-up)."""
    code = (
        "import sys, visnav_cli.cli.main; "
        "print(' '.join(m for m in ('numpy', 'cv2', 'mcap', 'rosbags', 'yaml', 'matplotlib') if m in sys.modules))"
    )
    loaded = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    assert loaded == []


def test_calibrate_help_says_an_equirectangular_camera_needs_none():
    text = " ".join(invoke("calibrate", "--help").stdout.split())
    assert "An equirectangular (360 deg) camera needs no calibration" in text
    assert "equirectangular-1920x960 preset" in text
