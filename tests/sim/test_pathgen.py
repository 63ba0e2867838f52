"""Generated paths: seeded, of the length drawn, advancing, and never back near themselves."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from visnav_cli.errors import ConfigError
from visnav_cli.sim.pathgen import MIN_TURN_DEG, RADIUS_M, STRAIGHT_M, random_path
from visnav_cli.sim.paths import build_path


def closest_return_m(xz: np.ndarray, spacing_m: float, apart_m: float) -> float:
    """The smallest distance between two of the points (K, 2), sampled every ``spacing_m`` along
    the path, that lie more than ``apart_m`` apart along it."""
    s = spacing_m * np.arange(len(xz))
    far = np.abs(s[:, None] - s[None, :]) > apart_m
    return float(np.linalg.norm(xz[:, None] - xz[None, :], axis=2)[far].min())


def test_the_same_generator_gives_the_same_path():
    a = random_path(np.random.default_rng(7), name="g")
    assert a == random_path(np.random.default_rng(7), name="g") and a.name == "g"
    assert a != random_path(np.random.default_rng(8), name="g")


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), low=st.floats(5.0, 60.0), extra=st.floats(0.0, 30.0))
def test_a_path_has_the_length_drawn_and_advances(seed, low, extra):
    spec = random_path(np.random.default_rng(seed), (low, low + extra))
    path = build_path(spec)
    longest = max(STRAIGHT_M[1], RADIUS_M[1] * np.radians(2 * 75.0))  # a straight, or the widest arc
    assert low <= path.length_m <= low + extra + longest  # it ends with the segment that reaches it
    assert spec.segments[0].kind == "straight"
    arcs = [seg for seg in spec.segments if seg.kind == "arc"]
    assert all(RADIUS_M[0] <= a.radius_m <= RADIUS_M[1] and abs(a.angle_deg) >= MIN_TURN_DEG for a in arcs)
    assert np.all(np.abs(np.degrees(path.phi_rad)) <= 75.0 + 1e-6)  # the heading stays within the bound
    assert np.all(np.diff(path.z_m) > 0)  # so the path advances and cannot cross itself


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**32 - 1))
def test_a_path_stays_off_itself(seed):
    """Points further apart along the path than 12 m are at least 4 m apart: landmarks drawn 1.5 to
    3.5 m from it, or walls 1.5 to 2 m from it, belong to one stretch only."""
    xz = build_path(random_path(np.random.default_rng(seed))).sample(0.25)[:, :2]
    assert closest_return_m(xz, 0.25, 12.0) >= 4.0


@pytest.mark.parametrize(
    ("length_m", "heading"), [((0.0, 10.0), 75.0), ((20.0, 10.0), 75.0), ((10.0, 20.0), 90.0), ((10.0, 20.0), 10.0)]
)
def test_bad_ranges_are_refused(length_m, heading):
    with pytest.raises(ConfigError, match="a generated path needs"):
        random_path(np.random.default_rng(0), length_m, heading)
