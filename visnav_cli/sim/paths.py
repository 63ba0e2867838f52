"""Planar paths of straight and arc segments (or waypoints), sampled by arc length.

Poses are in the paper's frame (method.md section 1): position (x, z) on the ground plane,
heading phi with xdot = -sin(phi), zdot = cos(phi) per metre; positive curvature turns left
(phi increases).

A path is defined by its start pose and a list of segments, or by waypoints joined by
straights and circular fillets of a given turn radius, driven ``laps`` times in a row (each
lap starts where the previous one ended, with its heading). Its curvature is piecewise
constant and then smoothed by a moving average over ``smoothing_m`` (a linear curvature ramp
at every joint, as a real driver steers, the joints between laps included); the pose is
integrated from the smoothed curvature.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, cast

import numpy as np

from visnav_cli.errors import ConfigError

#: Arc-length step of the integrated path table (m).
_DS_M = 0.001
#: The longest path (m): its table, a sample every _DS_M, takes about 50 MB a kilometre.
MAX_PATH_LENGTH_M = 20_000.0


@dataclass(frozen=True)
class Segment:
    """One piece of a path: ``straight`` of ``length_m``, or ``arc`` of ``radius_m`` turning
    ``angle_deg`` (positive to the left)."""

    kind: Literal["straight", "arc"]
    length_m: float = 0.0
    radius_m: float = 0.0
    angle_deg: float = 0.0

    def __post_init__(self) -> None:
        if self.kind == "straight" and not self.length_m > 0:
            raise ConfigError(f"a straight segment needs length_m > 0, got {self.length_m}")
        if self.kind == "arc" and (not self.radius_m > 0 or self.angle_deg == 0):
            raise ConfigError(
                f"an arc needs radius_m > 0 and a non-zero angle_deg, got {self.radius_m}, {self.angle_deg}"
            )

    @property
    def length(self) -> float:
        """Arc length of the segment (m)."""
        return self.length_m if self.kind == "straight" else self.radius_m * np.radians(abs(self.angle_deg))

    @property
    def curvature(self) -> float:
        """Signed curvature (1/m), positive to the left."""
        return 0.0 if self.kind == "straight" else float(np.sign(self.angle_deg)) / self.radius_m


@dataclass(frozen=True)
class PathSpec:
    """A path file: ``start`` (x m, z m, phi deg) and either ``segments`` or ``waypoints``
    (x, z pairs in m, joined with fillets of ``turn_radius_m``), driven ``laps`` (>= 1) times."""

    start: tuple[float, float, float] = (0.0, 0.0, 0.0)
    segments: tuple[Segment, ...] = ()
    waypoints: tuple[tuple[float, float], ...] = ()
    turn_radius_m: float = 1.0
    smoothing_m: float = 0.25
    name: str = ""
    laps: int = 1

    def __post_init__(self) -> None:
        if bool(self.segments) == bool(self.waypoints):
            raise ConfigError("a path needs exactly one of 'segments' or 'waypoints'")
        if self.waypoints and len(self.waypoints) < 2:
            raise ConfigError("a waypoint path needs at least 2 waypoints")
        if self.smoothing_m < 0 or self.turn_radius_m <= 0:
            raise ConfigError("smoothing_m must be >= 0 and turn_radius_m > 0")
        if self.laps < 1:
            raise ConfigError(f"laps must be >= 1, got {self.laps}")


def waypoints_to_segments(start_phi_deg: float, waypoints: np.ndarray, turn_radius_m: float) -> tuple[Segment, ...]:
    """Straights between waypoints, joined by circular fillets of ``turn_radius_m``.

    The first leg leaves the first waypoint with the heading toward the second (``start_phi``
    is ignored in favour of it); shapes: waypoints (K, 2).
    """
    legs = np.diff(waypoints, axis=0)
    lengths = np.linalg.norm(legs, axis=1)
    if np.any(lengths <= 0):
        raise ConfigError("consecutive waypoints must differ")
    headings = np.arctan2(-legs[:, 0], legs[:, 1])  # phi of each leg: direction (-sin, cos)
    turns = np.angle(np.exp(1j * np.diff(headings)))
    cut = turn_radius_m * np.tan(np.abs(turns) / 2)  # tangent length eaten from each side
    available = lengths.copy()
    available[:-1] -= cut
    available[1:] -= cut
    if np.any(available < -1e-9):
        raise ConfigError(f"waypoints too close for turn_radius_m={turn_radius_m}: lower it or space them out")
    segments: list[Segment] = []
    for i, length in enumerate(available):
        if length > 1e-9:
            segments.append(Segment("straight", length_m=float(length)))
        if i < len(turns) and abs(turns[i]) > 1e-9:
            segments.append(Segment("arc", radius_m=turn_radius_m, angle_deg=float(np.degrees(turns[i]))))
    return tuple(segments)


@dataclass(frozen=True)
class TaughtPath:
    """A sampled path: arrays of arc length ``s_m`` (N,), ``x_m``, ``z_m``, ``phi_rad`` and
    ``kappa`` (1/m), at a fine, uniform arc-length step."""

    s_m: np.ndarray
    x_m: np.ndarray
    z_m: np.ndarray
    phi_rad: np.ndarray
    kappa: np.ndarray
    name: str = ""

    @property
    def length_m(self) -> float:
        return float(self.s_m[-1])

    def poses_at(self, s_m: np.ndarray) -> np.ndarray:
        """Poses (x, z, phi) at arc lengths ``s_m`` (M,) -> (M, 3), clamped to the path."""
        s = np.clip(np.asarray(s_m, dtype=float), 0.0, self.length_m)
        phi = np.interp(s, self.s_m, self.phi_rad)  # continuous: integrated, never wrapped
        return np.stack([np.interp(s, self.s_m, self.x_m), np.interp(s, self.s_m, self.z_m), phi], axis=-1)

    def curvature_at(self, s_m: np.ndarray) -> np.ndarray:
        """Smoothed curvature (1/m) at arc lengths ``s_m``."""
        return cast(np.ndarray, np.interp(np.clip(s_m, 0.0, self.length_m), self.s_m, self.kappa))

    def sample(self, spacing_m: float) -> np.ndarray:
        """Poses every ``spacing_m`` metres from the start, (M, 3)."""
        if spacing_m <= 0:
            raise ConfigError(f"spacing must be > 0, got {spacing_m}")
        return self.poses_at(np.arange(0.0, self.length_m + 1e-9, spacing_m))

    def project(self, xz_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Closest path point of each position: (M, 2) -> (s_m (M,), signed lateral error (M,)).

        The lateral error is positive to the left of the path's direction. Brute force over
        the path table in chunks; meant for metrics, not for the control loop.
        """
        xz = np.asarray(xz_m, dtype=float).reshape(-1, 2)
        table = np.stack([self.x_m, self.z_m], axis=1)[::10]  # 1 cm resolution, refined below
        s_table = self.s_m[::10]
        s_best = np.empty(len(xz))
        for start in range(0, len(xz), 256):
            block = xz[start : start + 256]
            d2 = np.sum((block[:, None, :] - table[None, :, :]) ** 2, axis=2)
            s_best[start : start + 256] = s_table[np.argmin(d2, axis=1)]
        # Refine on the fine table around the coarse optimum by projecting onto the tangent.
        pose = self.poses_at(s_best)
        tangent = np.stack([-np.sin(pose[:, 2]), np.cos(pose[:, 2])], axis=1)
        delta = xz - pose[:, :2]
        s_best = np.clip(s_best + np.sum(delta * tangent, axis=1), 0.0, self.length_m)
        pose = self.poses_at(s_best)
        left = np.stack([-np.cos(pose[:, 2]), -np.sin(pose[:, 2])], axis=1)  # tangent turned +90 deg
        return s_best, np.sum((xz - pose[:, :2]) * left, axis=1)


def build_path(spec: PathSpec) -> TaughtPath:
    """Integrate a path specification into a sampled :class:`TaughtPath`."""
    x0, z0, phi0_deg = spec.start
    segments = spec.segments
    phi0 = np.radians(phi0_deg)
    if spec.waypoints:
        wp = np.asarray(spec.waypoints, dtype=float)
        segments = waypoints_to_segments(phi0_deg, wp, spec.turn_radius_m)
        x0, z0 = wp[0]
        leg = wp[1] - wp[0]
        phi0 = float(np.arctan2(-leg[0], leg[1]))
    segments = tuple(segments) * spec.laps
    bounds = np.concatenate([[0.0], np.cumsum([seg.length for seg in segments])])
    total = bounds[-1]
    if total > MAX_PATH_LENGTH_M:
        raise ConfigError(
            f"the path is {total / 1000:.4g} km long, more than the {MAX_PATH_LENGTH_M / 1000:g} km a path may be "
            f"(it is sampled every {_DS_M * 1000:g} mm)"
        )
    n = int(np.ceil(total / _DS_M)) + 1
    s = np.linspace(0.0, total, n)
    ds = s[1] - s[0]
    # Curvature per table cell from the exact cumulative turn, so joints between samples cost
    # no heading; the heading is the cumulative sum of the cells, the position its trapezoid.
    turn = np.concatenate([[0.0], np.cumsum([seg.curvature * seg.length for seg in segments])])
    kappa = np.diff(np.interp(s, bounds, turn)) / ds
    width = int(round(spec.smoothing_m / ds)) // 2 * 2 + 1  # odd: centred, no half-sample shift
    if width > 1:
        # Moving average with edge padding keeps the total turn and gives linear ramps.
        kappa = np.convolve(np.pad(kappa, width // 2, mode="edge"), np.ones(width) / width, mode="valid")
    phi = phi0 + np.concatenate([[0.0], np.cumsum(kappa * ds)])
    kappa = np.concatenate([kappa, kappa[-1:]])
    dx, dz = -np.sin(phi), np.cos(phi)
    x = x0 + np.concatenate([[0.0], np.cumsum((dx[1:] + dx[:-1]) / 2 * ds)])
    z = z0 + np.concatenate([[0.0], np.cumsum((dz[1:] + dz[:-1]) / 2 * ds)])
    return TaughtPath(s_m=s, x_m=x, z_m=z, phi_rad=phi, kappa=kappa, name=spec.name)


def polyline_path(xz_m: np.ndarray, name: str = "") -> TaughtPath:
    """The polyline through points (K, 2) (x, z) in m as a :class:`TaughtPath`, e.g. through a
    memory's key poses where no path file says more: sampled every millimetre, each leg's heading,
    and a curvature that spreads the turns at the points over the legs (between two points, the
    change of the points' headings, each the mean of the legs it joins, over the leg's length).
    Repeated points add nothing; raises ConfigError for fewer than 2 distinct ones."""
    xz = np.asarray(xz_m, dtype=float).reshape(-1, 2)
    if not np.all(np.isfinite(xz)):
        raise ConfigError("a polyline path needs finite points")
    xz = xz[np.concatenate([[True], np.linalg.norm(np.diff(xz, axis=0), axis=1) > 1e-9])]
    if len(xz) < 2:
        raise ConfigError(f"a polyline path needs at least 2 distinct points, got {len(xz)}")
    legs = np.diff(xz, axis=0)
    knots = np.concatenate([[0.0], np.cumsum(np.linalg.norm(legs, axis=1))])
    s = np.linspace(0.0, knots[-1], int(np.ceil(knots[-1] / _DS_M)) + 1)
    leg = np.clip(np.searchsorted(knots, s, side="right") - 1, 0, len(legs) - 1)
    heading = np.unwrap(np.arctan2(-legs[:, 0], legs[:, 1]))  # of each leg: direction (-sin, cos)
    at_points = np.concatenate([heading[:1], (heading[:-1] + heading[1:]) / 2, heading[-1:]])
    kappa = (np.diff(at_points) / np.diff(knots))[leg]
    x, z = np.interp(s, knots, xz[:, 0]), np.interp(s, knots, xz[:, 1])
    return TaughtPath(s_m=s, x_m=x, z_m=z, phi_rad=heading[leg], kappa=kappa, name=name)
