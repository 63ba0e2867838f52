"""Seeded random paths for studies over many paths (``configs/studies/autonomy.yaml``).

A generated path is an open path of alternating straights and arcs, as a person drives a robot
through a building: each straight 1 to 6 m, each arc of radius 1.5 to 6 m turning the robot to
a new heading drawn within ``max_heading_deg`` of the start's (at least 20 degrees away from
the current one), until the length drawn is reached. Keeping the heading within 90 degrees of
the start's makes the path advance, so that it cannot cross itself; a path that still comes
back within ``clearance_m`` of itself (two points further apart along it than three times
that) is drawn again, so that the landmarks or walls placed around it stay off it.
"""

from __future__ import annotations

import numpy as np

from visnav_cli.errors import ConfigError
from visnav_cli.sim.paths import PathSpec, Segment, build_path

#: Ranges drawn from: straight lengths (m), arc radii (m), the least turn of an arc (deg).
STRAIGHT_M, RADIUS_M, MIN_TURN_DEG = (1.0, 6.0), (1.5, 6.0), 20.0
#: Draws of a path before giving up.
_TRIES = 50


def _segments(rng: np.random.Generator, length_m: float, max_heading_deg: float) -> tuple[Segment, ...]:
    segments: list[Segment] = []
    heading, total = 0.0, 0.0
    while total < length_m:
        segments.append(Segment("straight", length_m=float(rng.uniform(*STRAIGHT_M))))
        total += segments[-1].length
        if total >= length_m:
            break
        new = float(rng.uniform(-max_heading_deg, max_heading_deg))
        while abs(new - heading) < MIN_TURN_DEG:
            new = float(rng.uniform(-max_heading_deg, max_heading_deg))
        segments.append(Segment("arc", radius_m=float(rng.uniform(*RADIUS_M)), angle_deg=new - heading))
        heading, total = new, total + segments[-1].length
    return tuple(segments)


def closest_return_m(spec: PathSpec, clearance_m: float) -> float:
    """The smallest distance (m) between two points of the path further apart along it than
    three times ``clearance_m`` (inf when there are none), sampled every 0.25 m."""
    xz = build_path(spec).sample(0.25)[:, :2]
    s = 0.25 * np.arange(len(xz))
    far = np.abs(s[:, None] - s[None, :]) > 3 * clearance_m
    if not far.any():
        return float("inf")
    d = np.linalg.norm(xz[:, None, :] - xz[None, :, :], axis=2)
    return float(d[far].min())


def random_path(
    rng: np.random.Generator,
    length_m: tuple[float, float] = (30.0, 80.0),
    max_heading_deg: float = 75.0,
    clearance_m: float = 4.0,
    name: str = "generated",
) -> PathSpec:
    """A path of length drawn uniformly in ``length_m`` (it ends with the straight that
    reaches it), from the origin heading along +z, every draw from ``rng``. Raises ConfigError
    for bad ranges, or when no path keeps its clearance in 50 draws."""
    low, high = length_m
    if not (0 < low <= high and MIN_TURN_DEG <= max_heading_deg < 90 and clearance_m > 0):
        raise ConfigError(
            f"a generated path needs 0 < length low <= high, {MIN_TURN_DEG:g} <= max_heading_deg < 90 and "
            f"clearance_m > 0, got {length_m}, {max_heading_deg}, {clearance_m}"
        )
    for _ in range(_TRIES):
        spec = PathSpec(segments=_segments(rng, float(rng.uniform(low, high)), max_heading_deg), name=name)
        if closest_return_m(spec, clearance_m) >= clearance_m:
            return spec
    raise ConfigError(f"no generated path kept {clearance_m:g} m of clearance from itself in {_TRIES} draws")
