"""Outputs: write to a temporary file beside the target and rename on success; check that a
folder takes new files, and make output folders."""

from __future__ import annotations

import errno
import os
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from visnav_cli.errors import OutputError


def check_output_folder(folder: Path) -> Path:
    """Fail early, with one line, unless new files can be created in ``folder``.

    The folder is tried by creating and removing an empty file in it: permission bits do not
    stop root, and some folders (``/proc``) refuse new files whatever their bits say.
    """
    folder = Path(folder)
    if not folder.exists():
        raise OutputError(f"output folder does not exist: {folder}")
    if not folder.is_dir():
        raise OutputError(f"output folder is a file, not a folder: {folder}")
    try:
        fd, probe = tempfile.mkstemp(prefix=".visnav-probe-", dir=folder)
    except OSError as e:
        reason = "" if e.errno == errno.ENOENT else f" ({e.strerror or e})"  # ENOENT: a folder taking no files
        raise OutputError(f"output folder is not writable: {folder}{reason}") from None
    os.close(fd)
    os.unlink(probe)
    return folder


def check_output_path(path: Path) -> Path:
    """Fail early, with one line, when ``path`` cannot be written as a file."""
    path = Path(path)
    if path.is_dir():
        raise OutputError(f"output is a directory, expected a file path: {path}")
    check_output_folder(path.parent if str(path.parent) else Path("."))
    return path


def output_folder(path: Path) -> Path:
    """Create the folder ``path`` if needed (in an existing folder) and check that it takes
    files; OutputError otherwise."""
    if path.exists() and not path.is_dir():
        raise OutputError(f"output exists and is not a folder: {path}")
    if not path.exists():
        if not path.parent.exists():
            raise OutputError(f"output folder's parent does not exist: {path.parent}")
        check_output_folder(path.parent)  # a file, or a folder taking nothing new (/proc)
        try:
            path.mkdir()
        except OSError as e:
            raise OutputError(f"cannot create {path}: {e.strerror or e}") from None
    return check_output_folder(path)


@contextmanager
def atomic_path(path: Path) -> Iterator[Path]:
    """Yield a temporary path beside ``path`` (same suffix); rename it over ``path`` on success.

    On any exception the temporary file is removed and an existing ``path`` is untouched; an
    OSError while writing (disk full, a folder refusing files) becomes a one-line OutputError.
    """
    path = check_output_path(path)
    tmp = path.with_name(f".{path.stem}.partial-{os.getpid()}{path.suffix}")
    try:
        yield tmp
    except OSError as e:
        tmp.unlink(missing_ok=True)
        raise OutputError(f"cannot write {path}: {e.strerror or e}") from None
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    try:
        os.replace(tmp, path)
    except OSError as e:
        tmp.unlink(missing_ok=True)
        raise OutputError(f"cannot write {path}: {e.strerror or e}") from None
