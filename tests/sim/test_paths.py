"""Tests of the path definitions and their sampled tables (visnav_cli/sim/paths.py)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from visnav_cli.errors import ConfigError
from visnav_cli.io.config import REPO_ROOT, load
from visnav_cli.sim.paths import PathSpec, Segment, build_path, polyline_path


def spec(name: str) -> PathSpec:
    return load(PathSpec, REPO_ROOT / "configs" / "paths" / f"{name}.yaml")


@pytest.fixture(scope="module")
def paper():
    return build_path(spec("paper-loop"))


@pytest.fixture(scope="module")
def room():
    return build_path(spec("room-loop"))


def total_turn_deg(path) -> float:
    return float(np.degrees(path.phi_rad[-1] - path.phi_rad[0]))


def test_paper_loop_length_start_and_turn(paper):
    segments = spec("paper-loop").segments
    assert abs(paper.length_m - 54.0) < 0.01
    assert paper.length_m == pytest.approx(sum(seg.length for seg in segments), abs=1e-6)
    np.testing.assert_allclose(paper.poses_at(np.zeros(1))[0], [5.0, -5.0, 0.0], atol=1e-12)
    assert total_turn_deg(paper) == pytest.approx(360.0, abs=0.1)
    # "Nearly closed": the end is within 10 cm of the start, heading the same way.
    assert np.hypot(paper.x_m[-1] - 5.0, paper.z_m[-1] + 5.0) < 0.1


@pytest.mark.parametrize(("name", "turn_deg"), [("corridor-s", 0.0), ("room-loop", 270.0)])
def test_other_paths_total_turn(name, turn_deg):
    assert total_turn_deg(build_path(spec(name))) == pytest.approx(turn_deg, abs=0.1)


def test_first_straight_and_arc_geometry(paper):
    # After the 3 m straight along +z (phi = 0), a left 90 deg arc of radius 2 m: the centre is
    # 2 m to the left (-x), so the arc ends at (5 - 2, -5 + 3 + 2) heading 90 deg (toward -x);
    # 0.2 m further on, past the smoothing ramp, the heading is exactly 90 deg.
    x, z, phi = paper.poses_at(np.array([3.0 + np.pi + 0.2]))[0]
    assert (x, z) == pytest.approx((2.8, 0.0), abs=0.005)
    assert np.degrees(phi) == pytest.approx(90.0, abs=np.degrees(0.5 * 0.001))  # kappa ds: 1 mm table
    assert paper.curvature_at(np.array([1.5, 3.0 + np.pi / 2]))[0] == pytest.approx(0.0, abs=1e-12)
    assert paper.curvature_at(np.array([3.0 + np.pi / 2]))[0] == pytest.approx(0.5, abs=1e-9)


def test_smoothing_keeps_total_turn_and_ramps_curvature():
    base = spec("paper-loop")
    sharp = build_path(dataclasses.replace(base, smoothing_m=0.0))
    smooth = build_path(dataclasses.replace(base, smoothing_m=0.25))
    smoother = build_path(dataclasses.replace(base, smoothing_m=1.0))
    ds = sharp.s_m[1] - sharp.s_m[0]
    for path in (sharp, smooth, smoother):  # the curvature cells carry the exact turn
        assert total_turn_deg(path) == pytest.approx(360.0, abs=1e-9)
    # The sharp profile jumps within one table cell (largest: 0 -> 1/1.2 m; the cell that
    # straddles the joint carries its share); the smoothed one ramps linearly over 0.25 m,
    # e.g. 0 -> 0.5 1/m from s = 2.875 to 3.125 m.
    assert np.abs(sharp.kappa[2:] - sharp.kappa[:-2]).max() == pytest.approx(5 / 6, abs=1e-9)
    assert np.abs(np.diff(smooth.kappa)).max() <= (5 / 6) / (0.25 / ds) * 1.01
    ramp = smooth.curvature_at(np.array([2.8, 2.9, 3.0, 3.1, 3.2]))
    np.testing.assert_allclose(ramp, [0.0, 0.05, 0.25, 0.45, 0.5], atol=0.003)


def test_waypoint_fillets_are_tangent_continuous(room):
    wp = np.array(spec("room-loop").waypoints)
    ds = room.s_m[1] - room.s_m[0]
    step = np.hypot(np.diff(room.x_m), np.diff(room.z_m))
    np.testing.assert_allclose(step, ds, rtol=1e-6)  # unit speed: no kinks or jumps in position
    assert np.abs(np.diff(room.phi_rad)).max() <= 1.25 * ds * 1.001  # heading continuous, |kappa| <= 1/0.8 m
    np.testing.assert_allclose(room.poses_at(np.zeros(1))[0], [1.5, -1.6, 0.0], atol=1e-12)
    np.testing.assert_allclose([room.x_m[-1], room.z_m[-1]], wp[-1], atol=0.005)
    # Each 90 deg corner is cut by a fillet of radius r: its closest point lies r (sqrt 2 - 1)
    # inside the corner, to the left (the loop turns left).
    _, lateral = room.project(wp[1:-1])
    np.testing.assert_allclose(lateral, -0.8 * (np.sqrt(2) - 1), atol=0.005)
    # Along each leg's straight part the heading is the leg's direction, up to the table's
    # resolution: each fillet's turn is quantised to the 1 mm grid (at most kappa ds).
    legs = np.diff(wp, axis=0)
    s_mid, _ = room.project(wp[:-1] + legs / 2)
    expected = np.unwrap(np.arctan2(-legs[:, 0], legs[:, 1]))
    fillets_before = np.arange(len(legs))
    error = np.abs(room.poses_at(s_mid)[:, 2] - expected)
    assert np.all(error <= fillets_before * 1.25 * ds + 1e-9)


def test_laps_repeat_the_loop_joined_smoothly(paper):
    laps = build_path(dataclasses.replace(spec("paper-loop"), laps=10))
    assert laps.length_m == pytest.approx(10 * paper.length_m, abs=1e-6)
    assert total_turn_deg(laps) == pytest.approx(3600.0, abs=1e-6)
    # The first lap is the loop (up to its end, which the next lap's ramp smooths); each lap
    # is the previous one moved by the same few cm (the loop is nearly closed) and turned 360 deg.
    s = np.linspace(0.5, paper.length_m - 0.5, 200)
    np.testing.assert_allclose(laps.poses_at(s), paper.poses_at(s), atol=1e-6)  # 1 mm tables
    shift = laps.poses_at(s + paper.length_m) - laps.poses_at(s)
    assert 0.0 < np.hypot(*shift[0, :2]) < 0.1
    np.testing.assert_allclose(shift[:, 2], 2 * np.pi, atol=1e-9)
    for k in (2, 9):
        np.testing.assert_allclose(laps.poses_at(s + k * paper.length_m) - laps.poses_at(s), k * shift, atol=1e-6)
    # The joints between laps ramp like any other: no jump in curvature, heading or position.
    ds = laps.s_m[1] - laps.s_m[0]
    assert np.abs(np.diff(laps.kappa)).max() <= np.abs(np.diff(paper.kappa)).max() * 1.001
    np.testing.assert_allclose(np.hypot(np.diff(laps.x_m), np.diff(laps.z_m)), ds, rtol=1e-6)
    join = laps.curvature_at(paper.length_m * np.array([1.0, 5.0]))
    np.testing.assert_allclose(join, (1 / 1.5) / 2, atol=0.003)  # half-way down the last arc's ramp


def test_project_recovers_known_offsets(paper):
    rng = np.random.default_rng(7)
    s_true = rng.uniform(1.0, paper.length_m - 1.0, 500)  # away from the nearly-closed ends
    offset = rng.uniform(-0.4, 0.4, 500)  # well below the smallest radius (1.2 m)
    x, z, phi = paper.poses_at(s_true).T
    left = np.stack([-np.cos(phi), -np.sin(phi)], axis=1)
    s_est, lateral = paper.project(np.stack([x, z], axis=1) + offset[:, None] * left)
    np.testing.assert_allclose(s_est, s_true, atol=2e-3)
    np.testing.assert_allclose(lateral, offset, atol=1e-4)


def test_positive_curvature_turns_left():
    path = build_path(PathSpec(segments=(Segment("arc", radius_m=1.0, angle_deg=90),), smoothing_m=0.0))
    # Heading 0 is +z; turning left (positive) moves toward -x, ending at (-1, 1) heading 90 deg.
    np.testing.assert_allclose(path.poses_at(np.array([np.pi / 2]))[0], [-1.0, 1.0, np.pi / 2], atol=2e-3)
    _, lateral = path.project(np.array([[-0.5, 0.0]]))  # left of the start
    assert lateral[0] == pytest.approx(0.5, abs=1e-3)


def test_sample_and_clamping(paper):
    poses = paper.sample(1.0)
    assert len(poses) == 55
    np.testing.assert_allclose(np.hypot(*np.diff(poses[:, :2], axis=0).T), 1.0, atol=0.05)  # chords of 1 m
    np.testing.assert_allclose(paper.poses_at(np.array([-3.0, 1e3])), paper.poses_at(np.array([0.0, paper.length_m])))
    with pytest.raises(ConfigError, match="spacing"):
        paper.sample(0.0)


@pytest.mark.parametrize(
    ("make", "message"),
    [
        (lambda: Segment("straight", length_m=0.0), "length_m > 0"),
        (lambda: Segment("arc", radius_m=0.0, angle_deg=90), "radius_m > 0"),
        (lambda: Segment("arc", radius_m=1.0, angle_deg=0), "non-zero angle_deg"),
        (lambda: PathSpec(), "exactly one"),
        (lambda: PathSpec(segments=(Segment("straight", 1.0),), waypoints=((0, 0), (0, 1))), "exactly one"),
        (lambda: PathSpec(waypoints=((0.0, 0.0),)), "at least 2"),
        (lambda: PathSpec(segments=(Segment("straight", 1.0),), smoothing_m=-0.1), "smoothing_m"),
        (lambda: PathSpec(waypoints=((0, 0), (0, 1)), turn_radius_m=0.0), "turn_radius_m"),
        (lambda: PathSpec(segments=(Segment("straight", 1.0),), laps=0), "laps must be >= 1"),
        (lambda: build_path(PathSpec(waypoints=((0, 0), (0, 0), (1, 1)))), "must differ"),
        (lambda: build_path(PathSpec(waypoints=((0, 0), (0, 1), (1, 1)), turn_radius_m=2.0)), "too close"),
    ],
)
def test_bad_specs_raise_config_error(make, message):
    with pytest.raises(ConfigError, match=message):
        make()


def test_bad_path_file_names_the_key(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("start: [0, 0, 0]\nsegments:\n  - {kind: spiral, length_m: 1.0}\n")
    with pytest.raises(ConfigError, match=r"segments\[0\]\.kind"):
        load(PathSpec, bad)
    bad.write_text("start: [0, 0, 0]\nsegments:\n  - {kind: arc, radius_m: -1.0, angle_deg: 30}\n")
    with pytest.raises(ConfigError, match="radius_m > 0"):
        load(PathSpec, bad)


def test_polyline_path_through_points_measures_offsets_and_turns():
    # a right-angle turn to the left, with a repeated point (a robot standing still)
    path = polyline_path(np.array([[0.0, 0.0], [0.0, 1.0], [0.0, 1.0], [-1.0, 1.0]]), "keys")
    assert path.name == "keys" and path.length_m == pytest.approx(2.0)
    np.testing.assert_allclose(
        path.poses_at(np.array([0.5, 1.5])), [[0.0, 0.5, 0.0], [-0.5, 1.0, np.pi / 2]], atol=1e-9
    )
    s, lateral = path.project(np.array([[-0.2, 0.5], [-0.5, 1.3]]))  # left of the first leg, right of the second
    np.testing.assert_allclose(s, [0.5, 1.5], atol=1e-3)
    np.testing.assert_allclose(lateral, [0.2, -0.3], atol=1e-9)
    # the 90 deg turn spread over both legs: half of it over each metre
    np.testing.assert_allclose(path.curvature_at(np.array([0.5, 1.5])), [np.pi / 4, np.pi / 4])
    assert np.sum(path.kappa[:-1] * np.diff(path.s_m)) == pytest.approx(np.pi / 2, rel=1e-3)


@pytest.mark.parametrize(
    "points, message",
    [([[0.0, 0.0], [0.0, 0.0]], "at least 2 distinct points, got 1"), ([[0.0, 0.0], [np.nan, 1.0]], "finite points")],
)
def test_polyline_path_needs_two_finite_distinct_points(points, message):
    with pytest.raises(ConfigError, match=message):
        polyline_path(np.array(points))
