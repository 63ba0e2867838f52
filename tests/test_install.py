"""The wheel: built from the source, installed in a fresh virtual environment, run from an
empty folder, where the bundled presets must come from the installed package."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import sysconfig
import venv
from pathlib import Path

import pytest

from visnav_cli.io.config import REPO_ROOT

#: What the wheel is built from (the source checkout's files, copied so the build leaves no trace).
SOURCES = ("pyproject.toml", "README.md", "visnav_cli", "configs")


def _run(args: list[str], cwd: Path) -> subprocess.CompletedProcess[str]:
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    return subprocess.run(args, cwd=cwd, env=env, capture_output=True, text=True, timeout=300)


@pytest.fixture(scope="module")
def installed(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The ``bin/`` of a new virtual environment with only the wheel installed; the dependencies
    are this environment's (a ``.pth`` line), so the test needs no network."""
    if not (REPO_ROOT / "pyproject.toml").exists():
        pytest.skip("not a source checkout: no pyproject.toml to build the wheel from")
    root = tmp_path_factory.mktemp("wheel")
    source = root / "source"
    source.mkdir()
    for name in SOURCES:
        if (REPO_ROOT / name).is_dir():
            shutil.copytree(REPO_ROOT / name, source / name, ignore=shutil.ignore_patterns("__pycache__"))
        else:
            shutil.copy(REPO_ROOT / name, source / name)
    built = _run(
        [
            sys.executable,
            "-m",
            "pip",
            "wheel",
            "--no-deps",
            "--no-build-isolation",
            "-w",
            str(root / "dist"),
            str(source),
        ],
        root,
    )
    assert built.returncode == 0, built.stderr
    (wheel,) = (root / "dist").glob("visnav-*.whl")
    venv.create(root / "venv", with_pip=False)
    site = Path(
        _run(
            [str(root / "venv" / "bin" / "python"), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
            root,
        ).stdout.strip()
    )
    (site / "dependencies.pth").write_text(sysconfig.get_paths()["purelib"] + "\n", encoding="utf-8")
    install = _run(
        [
            sys.executable,
            "-m",
            "pip",
            "--python",
            str(root / "venv" / "bin" / "python"),
            "install",
            "--no-deps",
            "--no-index",
            str(wheel),
        ],
        root,
    )
    assert install.returncode == 0, install.stderr
    return root / "venv" / "bin"


def test_the_installed_wheel_runs_the_presets_from_an_empty_folder(installed: Path, tmp_path: Path) -> None:
    where = _run([str(installed / "python"), "-c", "import visnav_cli; print(visnav_cli.__file__)"], tmp_path)
    assert Path(where.stdout.strip()).is_relative_to(installed.parent), where  # the wheel's, not the source's

    made = _run(
        [
            str(installed / "visnav"),
            "simulate",
            "memory",
            "--world",
            "paper-loop",
            "--path",
            "paper-loop",
            "--camera",
            "paper-sim",
            "-o",
            "memory.mcap",
        ],
        tmp_path,
    )
    assert made.returncode == 0, made.stderr
    assert (tmp_path / "memory.mcap").stat().st_size > 0

    listed = _run([str(installed / "visnav"), "presets"], tmp_path)
    assert listed.returncode == 0, listed.stderr
    assert "  paper-loop" in listed.stdout and "  faults/images-blur-5\n" in listed.stdout
    assert str(installed.parent) in listed.stdout  # read from the installed package data

    version = _run([str(installed / "visnav"), "--version"], tmp_path)
    assert version.returncode == 0 and version.stdout.startswith("visnav "), version
