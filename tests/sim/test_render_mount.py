"""The renderer and the points projection through a mounted camera (issue 30 item 1)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from visnav_cli.camera.mounting import Mounting, mount
from visnav_cli.camera.unified import UnifiedCamera
from visnav_cli.sim.render import Renderer, project_landmarks
from visnav_cli.sim.world import Wall, WorldSpec

pytestmark = pytest.mark.numeric  # the renderer's numba kernels and cv2.remap

LENS = UnifiedCamera(width=160, height=120, xi=1.2, fx=90.0, fy=90.0, cx=79.5, cy=59.5)
ROOM = Wall(points=((-4.0, -4.0), (4.0, -4.0), (4.0, 5.0), (-4.0, 5.0)), height_m=2.5, texture_seed=1, closed=True)
WORLD = WorldSpec(name="test", seed=7, ceiling_height_m=2.5, walls=(ROOM,))


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_a_yawed_mount_renders_the_heading_turned_left(sign: float) -> None:
    # a camera yawed 20 deg left on a robot at heading phi sees what a level camera sees at phi
    # + 20 deg (phi grows turning left): to within the renderer's texture interpolation, and far
    # from the view turned the other way
    pose = (0.3, -0.5, 0.2)
    yawed = Renderer(WORLD, mount(LENS, Mounting.from_rpy_deg(0.0, 0.0, sign * 20.0))).render(pose)
    level = Renderer(WORLD, LENS)
    turned = level.render((pose[0], pose[1], pose[2] + math.radians(20.0))).astype(float)
    mask = LENS.valid_mask()
    apart = np.abs(yawed.astype(float) - turned)[mask]
    assert (np.median(apart) < 2.0) == (sign > 0), np.median(apart)


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_a_pitched_mount_sees_the_floor_lower_in_the_image_less(sign: float) -> None:
    # pitched down, more of the image is floor: the rows below the horizon grow
    level = Renderer(WORLD, LENS).render((0.0, 0.0, 0.0))
    pitched = Renderer(WORLD, mount(LENS, Mounting.from_rpy_deg(0.0, sign * 15.0, 0.0))).render((0.0, 0.0, 0.0))
    # the floor pixels: where the level-frame bearing points down more than 45 deg
    bearings, valid = mount(LENS, Mounting.from_rpy_deg(0.0, sign * 15.0, 0.0)).lift(LENS.pixel_grid())
    steep = np.zeros(len(bearings), bool)
    steep[valid] = bearings[valid, 1] > math.sin(math.radians(45.0))
    assert (steep.sum() > (LENS.lift(LENS.pixel_grid())[0][:, 1] > math.sin(math.radians(45.0))).sum()) == (sign > 0)
    assert not np.array_equal(level, pitched)


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_a_pitched_down_mount_renders_the_view_moved_up(sign: float) -> None:
    # looking down, what lies ahead rises in the image: the centre of the pitched view is the
    # level view's, moved up by 15 deg (about 11 px on this lens, f sin / (cos + xi) = 10.8),
    # found as the vertical shift that best matches a central band (no lift involved)
    level = Renderer(WORLD, LENS).render((0.0, 0.0, 0.0)).astype(float)
    pitched = Renderer(WORLD, mount(LENS, Mounting.from_rpy_deg(0.0, sign * 15.0, 0.0))).render((0.0, 0.0, 0.0))
    band = pitched[40:80, 65:95].astype(float)
    apart = {d: float(np.mean(np.abs(band - level[40 + d : 80 + d, 65:95]))) for d in range(-25, 26)}
    best = min(apart, key=apart.__getitem__)  # pitched row r shows level row r + best
    assert best == pytest.approx(sign * 11.0, abs=2.0), best
    assert apart[best] < apart[-best] / 3, (apart[best], apart[-best])


def test_landmarks_project_through_the_mount() -> None:
    # a landmark straight ahead at the camera's height: the image centre level, above it pitched
    # down, right of it yawed left
    world = WorldSpec(name="pts", seed=1, ceiling_height_m=2.5, walls=(), landmarks=((0.0, -1.0, 4.0),))
    (level,), _, _ = project_landmarks(world, (0.0, 0.0, 0.0), LENS)
    (down,), _, _ = project_landmarks(world, (0.0, 0.0, 0.0), mount(LENS, Mounting.from_rpy_deg(0.0, 10.0, 0.0)))
    (left,), _, _ = project_landmarks(world, (0.0, 0.0, 0.0), mount(LENS, Mounting.from_rpy_deg(0.0, 0.0, 10.0)))
    assert np.allclose(level, (LENS.cx, LENS.cy))
    assert down[1] < LENS.cy - 5 and down[0] == pytest.approx(LENS.cx)
    assert left[0] > LENS.cx + 5 and left[1] == pytest.approx(LENS.cy)


def test_a_vertical_camera_matches_across_a_turn_with_radial_patches() -> None:
    # looking down, a 25 deg turn on the spot turns the image: the radial patches still match
    from visnav_cli.vision.perception import Frontend

    lens = UnifiedCamera(width=200, height=200, xi=2.0, fx=170.0, fy=170.0, cx=99.5, cy=99.5)
    down = mount(lens, Mounting.from_rpy_deg(0.0, 90.0, 0.0))
    renderer = Renderer(WORLD, down)
    a, b = renderer.render((0.0, 0.0, 0.0)), renderer.render((0.0, 0.0, math.radians(25.0)))
    rng = np.random.default_rng(0)
    radial = Frontend(down)
    square = Frontend(lens)  # the bare lens: square patches
    n_radial = radial.relate(radial.view_from_image(b), radial.view_from_image(a), rng).n_shared
    n_square = square.relate(square.view_from_image(b), square.view_from_image(a), rng).n_shared
    assert n_radial > 2 * n_square and n_radial >= 30, (n_radial, n_square)
