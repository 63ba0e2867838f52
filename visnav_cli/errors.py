"""The project's errors: one base class, one subclass per stage.

The CLI prints ``str(error)`` as a single line and exits with ``error.exit_code``:

====  ==========================================================
code  meaning
====  ==========================================================
0     success
1     unexpected internal error (a bug: please report it)
2     bad input: a file, option or configuration that cannot be used
3     the run ended with tracking lost (replay, evaluate)
4     the run timed out before the last key (replay)
====  ==========================================================
"""

from __future__ import annotations


class VisnavError(Exception):
    """Base of every error visnav reports to its user."""

    exit_code = 2


class VisnavWarning(UserWarning):
    """Something the user should know that does not stop the command (printed as one line)."""


class ConfigError(VisnavError):
    """A configuration file or option is missing, malformed or out of range."""


class CameraError(VisnavError):
    """A camera model or camera file cannot be used."""


class McapError(VisnavError):
    """An MCAP log cannot be read or lacks what is needed."""


class OutputError(VisnavError):
    """An output file cannot be written."""


class SimError(VisnavError):
    """The simulator was asked for something it cannot do."""


class CalibrationError(VisnavError):
    """Camera calibration failed or had too little usable input."""


class FeatureError(VisnavError):
    """Feature detection or matching failed."""


class GeometryError(VisnavError):
    """Degenerate input for the epipolar geometry (too few or collinear matches, no baseline)."""


class MemoryBuildError(VisnavError):
    """A visual memory cannot be built or read."""


def require(ok: bool, name: str, rule: str, value: object) -> None:
    """Raise ConfigError ``"{name} must be {rule}, got {value!r}"`` unless ``ok``; callers write
    ``ok`` so that NaN fails every range check."""
    if not ok:
        raise ConfigError(f"{name} must be {rule}, got {value!r}")
