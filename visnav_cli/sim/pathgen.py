"""Seeded random paths for studies over many paths (``configs/studies/autonomy.yaml``).

A generated path is an open path of alternating straights and arcs, as a person drives a robot
through a building: each straight 1 to 6 m, each arc of radius 1.5 to 6 m turning the robot to
a new heading drawn within ``max_heading_deg`` of the start's (at least 20 degrees away from
the current one), until the length drawn is reached. Keeping the heading within 90 degrees of
the start's makes the path advance (z grows all along it), so that it cannot cross itself, and
the landmarks or walls placed around it stay off it (tests/sim/test_pathgen.py measures how
close it comes back to itself).
"""

from __future__ import annotations

import numpy as np

from visnav_cli.errors import ConfigError
from visnav_cli.sim.paths import PathSpec, Segment

#: Ranges drawn from: straight lengths (m), arc radii (m), the least turn of an arc (deg).
STRAIGHT_M, RADIUS_M, MIN_TURN_DEG = (1.0, 6.0), (1.5, 6.0), 20.0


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


def random_path(
    rng: np.random.Generator,
    length_m: tuple[float, float] = (30.0, 80.0),
    max_heading_deg: float = 75.0,
    name: str = "generated",
) -> PathSpec:
    """A path of length drawn uniformly in ``length_m`` (it ends with the segment that
    reaches it), from the origin heading along +z, every draw from ``rng``. Raises ConfigError
    for bad ranges."""
    low, high = length_m
    if not (0 < low <= high and MIN_TURN_DEG <= max_heading_deg < 90):
        raise ConfigError(
            f"a generated path needs 0 < length low <= high and {MIN_TURN_DEG:g} <= max_heading_deg < 90, "
            f"got {length_m}, {max_heading_deg}"
        )
    return PathSpec(segments=_segments(rng, float(rng.uniform(low, high)), max_heading_deg), name=name)
