"""Tests of the world files, their loading and the generator (visnav_cli/sim/world.py,
worldgen.py, configs/worlds/*.yaml)."""

from __future__ import annotations

import numpy as np
import pytest

from visnav_cli.errors import ConfigError
from visnav_cli.io.config import REPO_ROOT, load
from visnav_cli.sim.paths import PathSpec, build_path
from visnav_cli.sim.world import Wall, WorldSpec, wall_segments
from visnav_cli.sim.worldgen import corridor_world, living_room_world, paper_loop_world, room_world

WORLDS = REPO_ROOT / "configs" / "worlds"


def world(name: str) -> WorldSpec:
    return load(WorldSpec, WORLDS / f"{name}.yaml")


def path(name: str):
    return build_path(load(PathSpec, REPO_ROOT / "configs" / "paths" / f"{name}.yaml"))


def wall_points(w: Wall, step_m: float = 0.05) -> np.ndarray:
    """Points every ``step_m`` along a wall's polyline, (M, 2)."""
    line = w.polyline()
    return np.vstack(
        [
            a + np.linspace(0, 1, max(2, int(np.linalg.norm(b - a) / step_m)))[:, None] * (b - a)
            for a, b in zip(line[:-1], line[1:])
        ]
    )


def distance_to_path(p, xz: np.ndarray) -> np.ndarray:
    s, _ = p.project(xz)
    return np.linalg.norm(xz - p.poses_at(s)[:, :2], axis=1)


@pytest.fixture(scope="module")
def paper():
    return world("paper-loop"), path("paper-loop")


@pytest.mark.numeric  # the generator's distance transform and contours are OpenCV's
def test_bundled_worlds_are_the_generator_output():
    # Deterministic generator and committed files in sync: rebuilding gives equal specs.
    assert world("paper-loop") == paper_loop_world(path("paper-loop"))
    assert world("corridor") == corridor_world(path("corridor-s"))
    assert world("room") == room_world()
    assert world("living-room") == living_room_world()
    assert paper_loop_world(path("paper-loop"), seed=5) != paper_loop_world(path("paper-loop"))


def test_paper_loop_walls_and_boxes_keep_their_distance(paper):
    w, p = paper
    full = [x for x in w.walls if x.height_m == w.ceiling_height_m]
    boxes = [x for x in w.walls if x.height_m < w.ceiling_height_m]
    assert len(full) >= 8 and len(boxes) >= 10
    for x in w.walls:
        d = distance_to_path(p, wall_points(x))
        assert d.min() >= 1.5 - 0.01 and d.max() <= 3.5, x
    for b in boxes:
        assert b.closed and len(b.points) == 4 and 0.5 <= b.height_m <= 1.5
    left = [x for x in full if np.mean(p.project(wall_points(x))[1]) > 0]
    assert 0 < len(left) < len(full)  # walls on both sides
    styles = {x.style for x in w.walls}
    assert len(styles) == 3


def test_paper_loop_landmarks_as_in_the_paper(paper):
    w, p = paper
    xyz = w.landmarks_xyz()
    d = distance_to_path(p, xyz[:, [0, 2]])
    assert d.min() >= 1.5 - 1e-3 and d.max() <= 3.5 + 1e-3  # rounded to mm
    # From 1 m below a camera at 1 m (the floor, Y = 0) to 2 m above it (Y = -3).
    assert xyz[:, 1].min() >= -3.0 and xyz[:, 1].max() <= 0.0
    assert xyz[:, 1].max() - xyz[:, 1].min() > 2.9
    _, lateral = p.project(xyz[:, [0, 2]])
    for side in (lateral > 0, lateral < 0):
        assert np.sum(side) / p.length_m == pytest.approx(15.0, rel=0.05)
    # Spread along the whole loop: every 3 m stretch has points on both sides.
    s, _ = p.project(xyz[:, [0, 2]])
    for side in (lateral > 0, lateral < 0):
        assert np.all(np.histogram(s[side], bins=18, range=(0, p.length_m))[0] > 0)


def test_room_is_six_by_five_with_furniture_off_the_path():
    w, p = world("room"), path("room-loop")
    xz = np.vstack([x.polyline() for x in w.walls])
    assert xz[:, 0].min() == -3.0 and xz[:, 1].min() == -2.5 and xz[:, 1].max() == 2.5
    assert 3.0 <= xz[:, 0].max() <= 3.5  # a door recess in the x = 3 wall
    boxes = [x for x in w.walls if x.closed]
    assert len(boxes) >= 5
    for b in boxes:
        assert b.height_m < w.ceiling_height_m
        assert distance_to_path(p, wall_points(b)).min() >= 0.5


def test_living_room_is_six_by_eight_with_furniture_a_metre_off_its_path():
    """The room of the paper's real experiment: the living-room path inside it, furniture
    (lower than the ceiling) at least 1 m from the path, walls at least 0.8 m."""
    w, p = world("living-room"), path("living-room")
    xz = np.vstack([x.polyline() for x in w.walls])
    assert xz[:, 0].max() == 3.0 and xz[:, 1].min() == -4.0 and xz[:, 1].max() == 4.0
    assert -3.5 <= xz[:, 0].min() < -3.0  # a door recess in the x = -3 wall
    path_xz = np.stack([p.x_m, p.z_m], axis=1)
    assert np.all(np.abs(path_xz) < (3.0, 4.0)) and 6.5 < p.length_m < 8.0
    boxes = [x for x in w.walls if x.closed]
    assert len(boxes) >= 6 and all(b.height_m < w.ceiling_height_m for b in boxes)
    for b in boxes:
        assert distance_to_path(p, wall_points(b)).min() >= 1.0, b
    for x in w.walls:
        assert distance_to_path(p, wall_points(x)).min() >= 0.8, x


def test_corridor_walls_follow_the_path():
    w, p = world("corridor"), path("corridor-s")
    pts = np.vstack([wall_points(x) for x in w.walls])
    d = distance_to_path(p, pts)
    assert d.min() >= 1.5 - 0.05 and d.max() <= 2.0 + 0.01
    # Closed around the ends: the walls reach past both ends of the path.
    assert pts[:, 1].min() < p.z_m[0] - 1.4 and pts[:, 1].max() > p.z_m[-1] + 1.4
    assert all(x.height_m == w.ceiling_height_m for x in w.walls)


def test_walls_join_into_closed_rings():
    # Pieces of a generated ring share end points, so no ray slips between them.
    w = world("corridor")
    ends = np.array([[x.points[0], x.points[-1]] for x in w.walls])  # (n, 2, 2)
    for i in range(len(ends)):
        assert np.sum(np.all(ends[:, 0] == ends[i, 1], axis=1)) == 1


def test_wall_segments_and_arc_length():
    box = Wall(points=((0, 0), (2, 0), (2, 1)), height_m=1.0, texture_seed=1, closed=True)
    line = Wall(points=((5, 5), (5, 8)), height_m=2.0, texture_seed=2)
    seg = wall_segments(WorldSpec(name="t", seed=0, ceiling_height_m=2.0, walls=(box, line)))
    np.testing.assert_array_equal(seg.wall, [0, 0, 0, 1])
    np.testing.assert_allclose(seg.s0_m, [0.0, 2.0, 3.0, 0.0])
    np.testing.assert_allclose(seg.p2[2], (0, 0))  # the closing segment
    assert box.length_m == pytest.approx(3 + np.sqrt(5))


GOOD = """
name: t
seed: 1
ceiling_height_m: 2.5
walls:
  - {points: [[0, 0], [1, 0]], height_m: 2.0, texture_seed: 1}
landmarks: [[0.0, -1.0, 2.0]]
"""


@pytest.mark.parametrize(
    ("old", "new", "message"),
    [
        ("texture_seed: 1}", "texture_seed: 1, colour: red}", "unknown key 'colour'"),
        ("height_m: 2.0", "height_m: -1.0", "walls[0]: height_m: must be > 0"),
        ("height_m: 2.0", "height_m: tall", "walls[0].height_m: expected a number"),
        ("height_m: 2.0", "height_m: 3.0", "walls[0].height_m: 3.0 is above the ceiling"),
        ("ceiling_height_m: 2.5", "ceiling_height_m: 0", "ceiling_height_m: must be > 0"),
        ("seed: 1", "seed: one", ".seed: expected an integer"),
        ("[[0, 0], [1, 0]]", "[[0, 0]]", "points: an open wall needs at least 2 points"),
        ("[[0, 0], [1, 0]]", "[[0, 0], [0, 0]]", "consecutive points must be at least 1 mm apart"),
        ("[[0, 0], [1, 0]]", "[[0, 0, 1], [1, 0, 1]]", "points[0]: expected a list of 2 values"),
        ("texture_seed: 1}", "texture_seed: 1, style: marble}", "style: must be one of collage, bricks, posters"),
        (
            "texture_seed: 1}",
            "texture_seed: 1}\n  - {points: [[2, 0], [3, 0]], height_m: 1.0, texture_seed: 1}",
            "texture_seed must differ between walls",
        ),
        ("[[0.0, -1.0, 2.0]]", "[[0.0, -1.0]]", "landmarks[0]: expected a list of 3 values"),
        ("name: t\n", "", "missing required key 'name'"),
    ],
)
def test_bad_world_files_name_the_key(tmp_path, old, new, message):
    assert old in GOOD
    bad = tmp_path / "bad.yaml"
    bad.write_text(GOOD.replace(old, new))
    with pytest.raises(ConfigError, match=message.replace("[", r"\[").replace("]", r"\]")):
        load(WorldSpec, bad)


def test_good_world_file_loads(tmp_path):
    good = tmp_path / "good.yaml"
    good.write_text(GOOD)
    w = load(WorldSpec, good)
    assert w.walls[0].style == "collage" and not w.walls[0].closed
    np.testing.assert_array_equal(w.landmarks_xyz(), [[0.0, -1.0, 2.0]])
