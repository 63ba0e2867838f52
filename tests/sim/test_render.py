"""Tests of the textures and the renderer (visnav_cli/sim/texture.py, render.py)."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from visnav_cli.camera.unified import UnifiedCamera
from visnav_cli.errors import SimError
from visnav_cli.io.camera_files import read_camera
from visnav_cli.io.config import REPO_ROOT, load
from visnav_cli.sim.paths import PathSpec, build_path
from visnav_cli.sim.render import Renderer, project_landmarks
from visnav_cli.sim.texture import build_atlas, surface_texture
from visnav_cli.sim.world import Wall, WorldSpec

pytestmark = pytest.mark.numeric  # the renderer's numba kernels and cv2.remap

ROOM = Wall(
    points=((-4.0, -4.0), (4.0, -4.0), (4.0, 5.0), (-4.0, 5.0)),
    height_m=2.5,
    texture_seed=1,
    closed=True,
    style="posters",
)
PINHOLE = UnifiedCamera(width=160, height=120, xi=0.0, fx=100.0, fy=100.0, cx=79.5, cy=59.5)


def room_with(*walls: Wall, seed: int = 7) -> WorldSpec:
    return WorldSpec(name="test", seed=seed, ceiling_height_m=2.5, walls=(ROOM, *walls))


def rotation(phi: float) -> np.ndarray:
    """Camera-to-world rotation of method.md section 1."""
    c, s = np.cos(phi), np.sin(phi)
    return np.array([[c, 0.0, -s], [0.0, 1.0, 0.0], [s, 0.0, c]])


def world_rays(camera: UnifiedCamera, phi: float) -> tuple[np.ndarray, np.ndarray]:
    """World directions (H*W, 3) of every pixel and its validity."""
    bearings, valid = camera.lift(camera.pixel_grid())
    return bearings @ rotation(phi).T, valid


@pytest.fixture(scope="module")
def fisheye():
    return read_camera("fisheye-748x480")


@pytest.fixture(scope="module")
def paper_renderer(fisheye):
    world = load(WorldSpec, REPO_ROOT / "configs" / "worlds" / "paper-loop.yaml")
    path = build_path(load(PathSpec, REPO_ROOT / "configs" / "paths" / "paper-loop.yaml"))
    return Renderer(world, fisheye), path


def test_panel_appears_where_the_camera_projects_it(fisheye):
    # A 0.8 x 1.6 m panel 2.5 m ahead and right, in front of the room's far wall: the two
    # renders differ exactly on its silhouette (a nearer wall hides the farther one, and
    # the far wall shows above the panel's top edge).
    pose = (0.3, -0.5, 0.2)
    x0, x1, z_panel, top = 0.4, 1.2, 2.0, 1.6
    panel = Wall(points=((x0, z_panel), (x1, z_panel)), height_m=top, texture_seed=2, style="bricks")
    plain = Renderer(room_with(), fisheye).render(pose)
    with_panel = Renderer(room_with(panel), fisheye).render(pose)
    differs = with_panel != plain
    # Independent ground truth: where each pixel's ray meets the panel's plane.
    rays, valid = world_rays(fisheye, pose[2])
    with np.errstate(divide="ignore", invalid="ignore"):
        lam = (z_panel - pose[1]) / rays[:, 2]
        x = pose[0] + lam * rays[:, 0]
        h = 1.0 - lam * rays[:, 1]
    inside = valid & (lam > 0) & (x >= x0) & (x <= x1) & (h >= 0) & (h <= top)
    inside = inside.reshape(fisheye.height, fisheye.width)
    kernel = np.ones((5, 5), np.uint8)  # 2 px either side of the boundary is not judged
    core = cv2.erode(inside.astype(np.uint8), kernel).astype(bool)
    outside = ~cv2.dilate(inside.astype(np.uint8), kernel).astype(bool)
    assert core.sum() > 2000
    assert differs[core].mean() > 0.8
    assert differs[outside].mean() < 1e-3
    # Edges at camera.project of their 3-D points: along a row, the panel starts at the first
    # pixel centre past the projected edge (the azimuth bins add up to 1/6 px); a pixel may
    # also look the same in both textures, hence "nine in ten".
    c = rotation(pose[2]).T
    heights = np.linspace(0.1, 1.5, 15)

    def project(p_world):
        uv, ok = fisheye.project((p_world - (pose[0], -1.0, pose[1])) @ c.T)
        assert ok.all()
        return uv

    for x_edge, first in ((x0, np.min), (x1, np.max)):
        uv = project(np.stack([np.full_like(heights, x_edge), -heights, np.full_like(heights, z_panel)], axis=1))
        errors = []
        for u, v in uv:
            window = np.arange(int(u) - 4, int(u) + 5)
            errors.append(abs(first(window[differs[int(round(v)), window]]) - u))
        assert np.mean(np.array(errors) < 1.2) >= 0.9, errors
    # The top edge: along a column, the panel starts at the first pixel centre below it.
    uv = project(np.stack([np.linspace(0.5, 1.1, 15), np.full(15, -top), np.full(15, z_panel)], axis=1))
    errors = []
    for u, v in uv:
        window = np.arange(int(v) - 4, int(v) + 5)
        errors.append(abs(np.min(window[differs[window, int(round(u))]]) - v))
    assert np.mean(np.array(errors) < 1.2) >= 0.9, errors


def test_lid_of_a_box_shows_its_top_surface():
    # A box 0.5 m high, 1.6-2.2 m ahead, seen from 1 m: its lid is the floor texture lifted
    # to 0.5 m, i.e. what a camera 0.5 m above an empty floor sees through the same pixels.
    # (A narrow camera, so that both use the finest texture level: lids take the level of
    # the floor behind them.)
    box = Wall(points=((-0.4, 1.6), (0.4, 1.6), (0.4, 2.2), (-0.4, 2.2)), height_m=0.5, texture_seed=3, closed=True)
    camera = UnifiedCamera(width=240, height=400, xi=0.0, fx=600.0, fy=600.0, cx=119.5, cy=199.5)
    lidded = Renderer(room_with(box), camera).render((0.0, 0.0, 0.0))
    floor = Renderer(room_with(), camera, camera_height_m=0.5).render((0.0, 0.0, 0.0))
    rays, valid = world_rays(camera, 0.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        lam = 0.5 / rays[:, 1]
    x, z = lam * rays[:, 0], lam * rays[:, 2]
    on_lid = (valid & (lam > 0) & (np.abs(x) < 0.37) & (z > 1.63) & (z < 2.17)).reshape(camera.height, camera.width)
    assert on_lid.sum() > 300
    diff = np.abs(lidded.astype(int) - floor.astype(int))[on_lid]
    assert diff.max() <= 2 and diff.mean() < 0.5
    # ... and it hides the far wall it would otherwise let through.
    open_box = Wall(points=box.points + (box.points[0],), height_m=0.5, texture_seed=3)
    crate = Renderer(room_with(open_box), camera).render((0.0, 0.0, 0.0))
    assert np.mean(np.abs(crate.astype(int) - lidded.astype(int))[on_lid] > 8) > 0.5


def test_same_world_same_bytes_other_seed_other_image(fisheye):
    world = room_with(Wall(points=((1.0, 2.0), (2.0, 3.0)), height_m=1.0, texture_seed=9))
    pose = (0.2, -1.0, 0.4)
    a = Renderer(world, fisheye).render(pose)
    b = Renderer(world, fisheye).render(pose)
    assert a.dtype == np.uint8 and a.shape == (480, 748)
    assert a.tobytes() == b.tobytes()
    other = Renderer(
        room_with(Wall(points=((1.0, 2.0), (2.0, 3.0)), height_m=1.0, texture_seed=9), seed=8), fisheye
    ).render(pose)
    assert np.mean(np.abs(other.astype(int) - a.astype(int))) > 20


def test_textures_differ_by_seed_and_have_no_blank_areas():
    shape = (300, 1000)
    for style in ("collage", "bricks", "posters", "tiles", "panels"):
        img = surface_texture(np.random.default_rng(1), style, shape, 100.0)
        again = surface_texture(np.random.default_rng(1), style, shape, 100.0)
        other = surface_texture(np.random.default_rng(2), style, shape, 100.0)
        assert img.tobytes() == again.tobytes()
        assert np.mean(np.abs(img.astype(int) - other.astype(int))) > 15
        # No blank 40 x 40 cm square; corners everywhere.
        blocks = img[:280, :1000].reshape(7, 40, 25, 40).swapaxes(1, 2).reshape(-1, 1600)
        assert blocks.std(axis=1).min() > 5, style
        corners = cv2.goodFeaturesToTrack(img, 5000, 0.01, 5)
        assert len(corners) > 3 * 10 * 15, style  # > 15 per m^2
    # Two walls of one world never share a texture.
    a = Wall(points=((0, 0), (3, 0)), height_m=2.0, texture_seed=1)
    b = Wall(points=((0, 1), (3, 1)), height_m=2.0, texture_seed=2)
    atlas = build_atlas(WorldSpec(name="t", seed=1, ceiling_height_m=2.0, walls=(a, b)))
    corners = atlas.wall_uv0[atlas.wall_first_tile].astype(int)  # level 0 of each wall
    tiles = [atlas.image[v : v + 150, u : u + 250] for u, v in corners]
    assert np.mean(np.abs(tiles[0].astype(int) - tiles[1].astype(int))) > 15


def test_the_atlas_of_the_last_world_is_kept_read_only():
    wall = Wall(points=((0, 0), (3, 0)), height_m=2.0, texture_seed=1)
    atlas = build_atlas(WorldSpec(name="t", seed=1, ceiling_height_m=2.0, walls=(wall,)))
    assert build_atlas(WorldSpec(name="t", seed=1, ceiling_height_m=2.0, walls=(wall,))) is atlas
    assert all(not a.flags.writeable for a in vars(atlas).values() if isinstance(a, np.ndarray))
    other = build_atlas(WorldSpec(name="t", seed=2, ceiling_height_m=2.0, walls=(wall,)))
    assert other is not atlas and not np.array_equal(other.image, atlas.image)


def test_gain_noise_and_mask():
    camera = read_camera("paper-sim")  # a small valid disk inside the sensor
    renderer = Renderer(room_with(), camera)
    pose = (0.0, 0.0, 1.0)
    base = renderer.render(pose)
    mask = camera.valid_mask()
    assert np.all(base[~mask] == 0) and np.mean(base[mask] > 0) > 0.99
    half = renderer.render(pose, gain=0.5)
    np.testing.assert_allclose(half, base * 0.5, atol=0.51)
    double = renderer.render(pose, gain=2.0)
    np.testing.assert_array_equal(double, np.minimum(base.astype(int) * 2, 255))
    noisy = renderer.render(pose, noise_std=4.0, rng=np.random.default_rng(3))
    again = renderer.render(pose, noise_std=4.0, rng=np.random.default_rng(3))
    other = renderer.render(pose, noise_std=4.0, rng=np.random.default_rng(4))
    assert noisy.tobytes() == again.tobytes() and noisy.tobytes() != other.tobytes()
    assert np.all(noisy[~mask] == 0)
    mid = mask & (base > 20) & (base < 235)
    residual = noisy[mid].astype(float) - base[mid]
    assert abs(residual.mean()) < 0.3 and residual.std() == pytest.approx(4.0, rel=0.1)
    with pytest.raises(SimError, match="needs a seeded numpy Generator"):
        renderer.render(pose, noise_std=1.0)
    with pytest.raises(SimError, match="must be >= 0"):
        renderer.render(pose, gain=-1.0)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"camera_height_m": 2.5}, "between the floor and the ceiling"),
        ({"camera_height_m": 0.0}, "between the floor and the ceiling"),
        ({"max_layers": 0}, "max_layers >= 1"),
    ],
)
def test_bad_renderer_arguments(kwargs, message):
    with pytest.raises(SimError, match=message):
        Renderer(room_with(), PINHOLE, **kwargs)


def test_blind_camera_is_refused():
    blind = UnifiedCamera(width=40, height=30, xi=3.0, fx=10.0, fy=10.0, cx=-200.0, cy=-200.0)
    with pytest.raises(SimError, match="no valid pixel"):
        Renderer(room_with(), blind)


def test_too_large_world_is_refused():
    # Refused before any texture is drawn: a floor plan over 81 m, or 8 km of wall.
    huge = Wall(points=((0.0, 0.0), (120.0, 0.0)), height_m=2.0, texture_seed=5)
    with pytest.raises(SimError, match="too large to texture"):
        build_atlas(WorldSpec(name="huge", seed=1, ceiling_height_m=2.5, walls=(huge,)))
    zigzag = Wall(points=tuple((50.0 * (i % 2), 0.01 * i) for i in range(160)), height_m=2.5, texture_seed=5)
    with pytest.raises(SimError, match="too much wall to texture"):
        build_atlas(WorldSpec(name="long", seed=1, ceiling_height_m=2.5, walls=(zigzag,)))


def test_project_landmarks_matches_camera_project(fisheye):
    rng = np.random.default_rng(0)
    points = np.column_stack([rng.uniform(-5, 5, 200), rng.uniform(-3, 0, 200), rng.uniform(-5, 5, 200)])
    world = WorldSpec(name="pts", seed=1, ceiling_height_m=3.0, landmarks=tuple(map(tuple, points)))
    pose = (0.5, -0.3, 0.7)
    uv, ids, valid = project_landmarks(world, pose, fisheye)
    p_cam = (points - (pose[0], -1.0, pose[1])) @ rotation(pose[2])  # R^T (p - c), row-wise
    expected, ok = fisheye.project(p_cam)
    ok &= fisheye.contains(expected)
    np.testing.assert_array_equal(valid, ok)
    np.testing.assert_array_equal(ids, np.arange(200))
    np.testing.assert_allclose(uv[valid], expected[ok], atol=1e-9)
    assert np.all(np.isnan(uv[~valid])) and 20 < valid.sum() < 200


def test_project_landmarks_occlusion_by_walls():
    points = ((0.0, -0.5, 3.0), (0.0, -2.2, 3.0), (0.0, -0.5, 1.0))  # behind, above, before the wall
    wall = Wall(points=((-1.0, 2.0), (1.0, 2.0)), height_m=1.5, texture_seed=1)
    world = WorldSpec(name="occ", seed=1, ceiling_height_m=3.0, walls=(wall,), landmarks=points)
    _, _, seen = project_landmarks(world, (0.0, 0.0, 0.0), PINHOLE)
    _, _, visible = project_landmarks(world, (0.0, 0.0, 0.0), PINHOLE, occlusion=True)
    np.testing.assert_array_equal(seen, [True, True, True])
    # The sight line to the point at 2.2 m crosses the wall's plane at 1.6 m, above its 1.5 m.
    np.testing.assert_array_equal(visible, [False, True, True])


def test_frames_are_rich_in_corners_that_match(paper_renderer, fisheye):
    # ORB matches between frames 0.1 m and 1 m apart on the first straight of the loop
    # satisfy the true epipolar geometry: the texture supports feature matching.
    renderer, path = paper_renderer
    poses = path.poses_at(np.array([0.5, 0.6, 1.5]))
    images = [renderer.render(p) for p in poses]
    assert len(cv2.goodFeaturesToTrack(images[0], 3000, 0.01, 5)) > 800
    orb = cv2.ORB_create(2000)
    features = [orb.detectAndCompute(img, None) for img in images]
    matcher = cv2.BFMatcher(cv2.NORM_HAMMING, crossCheck=True)
    for j, wanted in ((1, 400), (2, 150)):
        matches = matcher.match(features[0][1], features[j][1])
        uv0 = np.array([features[0][0][m.queryIdx].pt for m in matches])
        uv1 = np.array([features[j][0][m.trainIdx].pt for m in matches])
        d0 = fisheye.lift(uv0)[0] @ rotation(poses[0, 2]).T
        d1 = fisheye.lift(uv1)[0] @ rotation(poses[j, 2]).T
        baseline = np.array([poses[j, 0] - poses[0, 0], 0.0, poses[j, 1] - poses[0, 1]])
        normal = np.cross(baseline, d0)
        normal /= np.linalg.norm(normal, axis=1, keepdims=True)
        residual = np.abs(np.sum(normal * d1, axis=1))  # sine of the angle to the epipolar plane
        assert np.sum(residual < 0.01) > wanted
