"""Scenarios: the bundled files load, bad files name the key, memories and sweep statistics."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from visnav_cli.errors import ConfigError
from visnav_cli.evaluation.run import RunSummary
from visnav_cli.evaluation.scenario import (
    PointsRecipe,
    Scenario,
    cache_key,
    make_points_memory,
    scenario_world,
    sweep_stats,
)
from visnav_cli.io.config import REPO_ROOT, load, parse_yaml
from visnav_cli.io.config import build as build_config
from visnav_cli.io.scene import load_scene
from visnav_cli.sim.paths import build_path

SCENARIOS = sorted((REPO_ROOT / "configs" / "scenarios").rglob("*.yaml"))  # faults/ too


def scenario(name: str) -> Scenario:
    return load(Scenario, REPO_ROOT / "configs" / "scenarios" / f"{name}.yaml")


@pytest.mark.parametrize("path", SCENARIOS, ids=lambda p: p.stem)
def test_every_bundled_scenario_loads_with_its_scene(path):
    s = load(Scenario, path)
    assert s.name == path.stem and s.description
    scene = load_scene(s.world, s.path, s.camera)  # the presets it names exist
    size = (scene.camera.width, scene.camera.height)
    assert size == (640, 480) if s.mode == "points" else s.camera.endswith(f"-{size[0]}x{size[1]}")


def test_the_paper_scenarios_say_what_the_issue_asks():
    assert {p.stem for p in SCENARIOS} >= {
        "sim1-rt",
        "sim1-rtplus",
        "sim1-rtplus-noise",
        "sim1-rt-none",
        "sim1-centroid",
        "sim1-pose",
        "sim2-rt",
        "sim2-rtplus",
        "sim2-centroid",
        "sim2-pose",
        "sim1-images-rtplus",
        "room",
        "real-living-room",
    }
    rt = scenario("sim1-rt")
    assert rt.points.spacing == 1.0 and rt.profile.d_min == 0.8 and (rt.profile.v_min, rt.profile.v_max) == (0.2, 0.4)
    assert rt.replay.controller.kind == "rt" and rt.replay.start == (4.7, -5.0, -10.0)
    noisy = scenario("sim1-rtplus-noise")
    assert noisy.points.noise_px == noisy.replay.noise_px == 0.5
    assert scenario("sim1-rt-none").replay.controller.distance == "none"
    for kind, name in (("rt", "sim2-rt"), ("rt+", "sim2-rtplus"), ("centroid", "sim2-centroid"), ("pose", "sim2-pose")):
        s = scenario(name)
        assert s.replay.controller.kind == kind and s.profile.d_min == 1.40
        assert s.points.spacing == (1.40, 1.75) and s.points.noise_px == s.replay.noise_px == 0.5
    images = scenario("sim1-images-rtplus")
    assert (
        images.mode == "images" and images.camera == "fisheye-748x480" and images.sweep_seeds == 20
    )  # the 20-seed completion target
    real = scenario("real-living-room")  # the paper's real experiment, section IV-B
    assert real.mode == "images" and real.camera == "fisheye185-640x480" and real.world == "living-room"
    assert (real.profile.v_min, real.profile.v_max, real.profile.d_min) == (0.1, 0.1, 0.6)
    assert real.images.speed_mps == 0.1 and real.replay.controller.kind == "rt"
    _, start_lateral = build_path(load_scene(real.world, real.path, real.camera).path).project(
        np.array([real.replay.start[:2]])
    )
    assert abs(start_lateral[0]) >= 0.3  # off the path


GOOD = """
name: t
world: room
path: room-loop
camera: paper-sim
points: {spacing_m: 1.0, landmarks: around-path}
replay: {controller: {kind: rt}}
"""


@pytest.mark.parametrize(
    "change, message",
    [
        (
            ("replay: {controller: {kind: rt}}", "replay: {controler: {kind: rt}}"),
            "t.yaml.replay: unknown key 'controler'",
        ),
        (("spacing_m: 1.0", "spacing_m: one"), "t.yaml.points.spacing_m: expected a number"),
        (("spacing_m: 1.0", "spacing_m: -1.0"), "t.yaml.points: key spacing must be > 0"),
        (("kind: rt}", "kind: rtx}"), "t.yaml.replay.controller.kind: must be one of"),
        (("landmarks: around-path", "landmarks: random"), "t.yaml.points.landmarks: must be one of world, around-path"),
        (("name: t\n", ""), "t.yaml: missing required key 'name'"),
        (("points: {spacing_m: 1.0, landmarks: around-path}", "points: {}\nimages: {}"), "exactly one memory recipe"),
        (("points: {spacing_m: 1.0, landmarks: around-path}", ""), "exactly one memory recipe"),
        (("{controller: {kind: rt}}", "{mode: images}"), "replay.mode is 'images' but the memory recipe is 'points'"),
        (("name: t\n", "name: t\nsweep_seeds: 0\n"), "sweep_seeds must be >= 1"),
    ],
)
def test_a_bad_scenario_is_a_one_line_error_naming_the_key(change, message):
    text = GOOD.replace(*change)
    assert text != GOOD
    with pytest.raises(ConfigError) as e:
        build_config(Scenario, parse_yaml(text, "t.yaml"), "t.yaml")
    assert message in str(e.value) and "\n" not in str(e.value)


def room() -> Scenario:
    return build_config(Scenario, parse_yaml(GOOD, "t.yaml"), "t.yaml")


def test_memory_seeds_are_derived_and_fixed_when_asked():
    s = room()
    seeds = [s.memory_seed_for(k) for k in range(5)]
    assert len(set(seeds)) == 5 and all(m not in range(5) and 0 <= m < 2**32 for m in seeds)
    assert seeds == [room().memory_seed_for(k) for k in range(5)]
    fixed = replace(s, memory_seed=3)
    assert {fixed.memory_seed_for(k) for k in range(5)} == {s.memory_seed_for(3)}


def test_landmarks_around_the_path_for_a_world_without_any():
    s = room()
    scene = load_scene(s.world, s.path, s.camera)
    path = build_path(scene.path)
    assert not scene.world.landmarks
    world = scenario_world(s, scene.world, path)
    points = np.array(world.landmarks)
    assert len(points) > 100 and world.walls == scene.world.walls
    s_near, _ = path.project(points[:, [0, 2]])
    distance = np.linalg.norm(points[:, [0, 2]] - path.poses_at(s_near)[:, :2], axis=1)
    assert distance.min() > 1.49 and distance.max() < 3.51
    assert scenario_world(s, scene.world, path).landmarks == world.landmarks  # seeded by the world
    as_is = replace(s, points=PointsRecipe(landmarks="world"))
    assert scenario_world(as_is, scene.world, path) is scene.world


def test_points_memory_of_a_scenario_is_profiled_and_depends_on_the_seed():
    s = replace(room(), points=PointsRecipe(random_spacing_m=(0.9, 1.3), noise_px=0.5, landmarks="around-path"))
    scene = load_scene(s.world, s.path, s.camera)
    path = build_path(scene.path)
    world = scenario_world(s, scene.world, path)
    a, b = (make_points_memory(s, world, path, scene.camera, seed) for seed in (0, 1))
    again = make_points_memory(s, world, path, scene.camera, 0)
    assert a.profile_config == s.profile and a.profile is not None
    spacing = a.spacing_m("true")[1:]
    assert np.all((spacing > 0.85) & (spacing <= 1.3 + 1e-9))  # chords of arcs 0.9-1.3 m long
    assert a.build["seed"] == str(s.memory_seed_for(0)) and a.build["scenario"] == "t"
    np.testing.assert_array_equal(a.profile.e_m, again.profile.e_m)
    assert a.stamps_ns.size != b.stamps_ns.size or not np.array_equal(a.poses("true"), b.poses("true"))


def test_cache_key_follows_every_part():
    s = room()
    key = cache_key("points", s.points, s.profile, {"world.yaml": "x"}, 7)
    assert key == cache_key("points", room().points, room().profile, {"world.yaml": "x"}, 7) and len(key) == 16
    assert key != cache_key("points", s.points, s.profile, {"world.yaml": "x"}, 8)
    assert key != cache_key("points", replace(s.points, noise_px=0.1), s.profile, {"world.yaml": "x"}, 7)
    assert key != cache_key("points", s.points, s.profile, {"world.yaml": "y"}, 7)


def summary(seed: int, status: str, rms: float, max_m: float, domega: float) -> RunSummary:
    return RunSummary(
        status=status,
        keys_reached=3,
        n_keys=5,
        lateral_mean_m=rms / 2,
        lateral_rms_m=rms,
        lateral_max_m=max_m,
        key_passage_error_m=(0.0,) * 5,
        max_domega_switch=domega,
        max_domega_elsewhere=0.0,
        max_abs_omega=0.1,
        duration_s=10.0,
        controller="rt",
        mode="points",
        seed=seed,
    )


def test_sweep_stats_completion_and_spread():
    rms = [0.01, 0.03, 0.02, 0.05, 0.04]
    summaries = [
        summary(i, "lost" if i == 3 else "completed", r, 3 * r, float("nan") if i == 0 else r / 10)
        for i, r in enumerate(rms)
    ]
    stats = sweep_stats("t", range(5), summaries)
    assert stats.seeds == (0, 1, 2, 3, 4) and stats.n_completed == 4 and stats.completion_rate == 0.8
    assert stats.spread["lateral_rms_m"].median == 0.03 and stats.spread["lateral_rms_m"].max == 0.05
    assert stats.spread["lateral_rms_m"].p90 == pytest.approx(np.percentile(rms, 90))
    assert stats.spread["lateral_max_m"].max == pytest.approx(0.15)
    domega = stats.spread["max_domega_switch"]  # the NaN of a run without switches is left out
    assert domega.median == pytest.approx(np.median(np.array(rms[1:]) / 10)) and domega.max == pytest.approx(0.005)
    with pytest.raises(ConfigError, match="one summary per seed"):
        sweep_stats("t", [0, 1], summaries)
    with pytest.raises(ConfigError, match="at least one"):
        sweep_stats("t", [], [])
