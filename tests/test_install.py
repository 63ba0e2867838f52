"""The wheel: built from the source, installed in a fresh virtual environment, run from an
empty folder, where the bundled presets must come from the installed package; and the lock
(requirements-lock.txt) that ``make setup`` installs."""

from __future__ import annotations

import importlib.metadata
import os
import shutil
import subprocess
import sys
import sysconfig
import tomllib
import venv
from pathlib import Path

import pytest
from packaging.requirements import Requirement
from packaging.utils import canonicalize_name

from visnav_cli.io.config import REPO_ROOT

#: What the wheel is built from (the source checkout's files, copied so the build leaves no trace).
SOURCES = ("pyproject.toml", "README.md", "visnav_cli", "configs")
LOCK = REPO_ROOT / "requirements-lock.txt"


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
            # symlinks: visnav_cli/presets stays the link to configs/ that a clone has
            shutil.copytree(
                REPO_ROOT / name, source / name, symlinks=True, ignore=shutil.ignore_patterns("__pycache__")
            )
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


def _presets(visnav: list[str], cwd: Path) -> dict[str, list[str]]:
    """The names ``visnav presets`` lists, by kind."""
    listed = _run([*visnav, "presets"], cwd)
    assert listed.returncode == 0, listed.stderr
    names: dict[str, list[str]] = {}
    kind = ""
    for line in listed.stdout.splitlines():
        if line.startswith("  "):
            names[kind].append(line.strip())
        else:
            kind = line.split(" ", 1)[0]
            names[kind] = []
    return names


def test_the_installed_wheel_lists_every_preset_the_checkout_lists(installed: Path, tmp_path: Path) -> None:
    checkout = _presets([sys.executable, "-m", "visnav_cli.cli.main"], REPO_ROOT)  # the source tree's own
    assert checkout and all(checkout.values()), checkout
    assert _presets([str(installed / "visnav")], tmp_path) == checkout


def _files(folder: Path) -> list[str]:
    return sorted(
        p.relative_to(folder).as_posix() for p in folder.rglob("*") if p.is_file() and "__pycache__" not in p.parts
    )


def test_every_file_of_every_folder_of_configs_is_in_the_installed_wheel(installed: Path, tmp_path: Path) -> None:
    where = _run(
        [
            str(installed / "python"),
            "-c",
            "import pathlib, visnav_cli; print(pathlib.Path(visnav_cli.__file__).parent)",
        ],
        tmp_path,
    )
    presets = Path(where.stdout.strip()) / "presets"
    assert presets.is_dir() and not presets.is_symlink(), where
    expected = _files(REPO_ROOT / "configs")
    assert {f.split("/")[0] for f in expected} >= {"cameras", "foxglove", "paths", "scenarios", "studies", "worlds"}
    assert _files(presets) == expected


def _pins() -> dict[str, str]:
    """The lock's ``name==version`` lines, by canonical name."""
    pins = {}
    for line in LOCK.read_text(encoding="utf-8").splitlines():
        if line and not line.startswith("#"):
            name, version = line.split("==")
            pins[canonicalize_name(name)] = version
    return pins


def test_the_lock_pins_every_requirement_of_pyproject_within_its_range() -> None:
    project = tomllib.loads((REPO_ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]
    extras = project["optional-dependencies"]
    pins = _pins()
    for line in [*project["dependencies"], *extras["test"], *extras["lint"], *extras["ray"]]:
        requirement = Requirement(line)
        name = canonicalize_name(requirement.name)
        assert name in pins, f"{name} is not in {LOCK.name}: run make lock"
        assert requirement.specifier.contains(pins[name], prereleases=True), (line, pins[name])


def test_make_setup_installed_the_locked_versions() -> None:
    if Path(sys.prefix).resolve() != (REPO_ROOT / ".venv").resolve():
        pytest.skip("not the checkout's .venv that make setup installs the lock into")
    installed = {name: importlib.metadata.version(name) for name in _pins()}
    assert installed == _pins()
