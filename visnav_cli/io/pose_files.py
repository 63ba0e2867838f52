"""Trajectory files: a TUM-format pose file (``stamp_s tx ty tz qx qy qz qw`` a line) read as a
pose table in the paper's frame."""

from __future__ import annotations

from decimal import Decimal, InvalidOperation
from pathlib import Path

import numpy as np

from visnav_cli.errors import ConfigError
from visnav_cli.frames import quaternion_to_yaw, ros2paper_xy
from visnav_cli.memory.build import PoseTable


def _stamp_ns(text: str) -> int | None:
    """Seconds as written (``1767225600.25``) -> exact integer nanoseconds; None unless a finite number."""
    try:
        seconds = Decimal(text)
    except InvalidOperation:
        return None
    return int(seconds.scaleb(9).to_integral_value()) if seconds.is_finite() else None


def read_tum_poses(path: Path) -> PoseTable:
    """The poses of a TUM trajectory file: one pose a line, ``stamp_s tx ty tz qx qy qz qw``
    (seconds, metres, a quaternion x y z w of any norm) in the REP-103 ``map`` frame, as visnav's
    logs have them; blank lines and lines starting with ``#`` are skipped.

    Returns (stamps_ns (K,) int64, poses (K, 3) (x m, z m, phi rad) in the paper's frame, phi
    continuous). Raises ConfigError when the file cannot be read, a line is not 8 finite numbers
    or has a zero quaternion, the stamps do not increase, or it holds fewer than 2 poses.
    """
    path = Path(path)
    try:
        lines = path.read_text(encoding="utf-8").splitlines()
    except (OSError, UnicodeDecodeError) as e:
        raise ConfigError(f"cannot read the pose file {path}: {e}") from None
    stamps: list[int] = []
    rows: list[list[float]] = []
    for number, line in enumerate(lines, start=1):
        words = line.split()
        if not words or words[0].startswith("#"):
            continue
        stamp = _stamp_ns(words[0]) if len(words) == 8 else None
        try:
            values = [float(w) for w in words[1:]] if stamp is not None else []
        except ValueError:
            values = []
        if stamp is None or not values or not np.all(np.isfinite(values)):
            raise ConfigError(
                f"{path} line {number}: a TUM pose is 8 finite numbers, stamp_s tx ty tz qx qy qz qw; got {line.strip()!r}"
            )
        if not np.any(values[3:]):
            raise ConfigError(f"{path} line {number}: the quaternion is zero")
        if stamps and stamp <= stamps[-1]:
            raise ConfigError(f"{path} line {number}: stamp {words[0]} is not after the previous pose's")
        stamps.append(stamp)
        rows.append(values)
    if len(rows) < 2:
        raise ConfigError(f"{path} holds {len(rows)} pose(s): a trajectory needs at least 2")
    table = np.array(rows)
    x, z = ros2paper_xy(table[:, 0], table[:, 1])
    phi = np.unwrap(quaternion_to_yaw(table[:, 3:7]))
    return np.array(stamps, dtype=np.int64), np.stack([x, z, phi], axis=1)
