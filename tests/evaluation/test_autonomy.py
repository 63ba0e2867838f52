"""The autonomy study's draws, its loss causes and its pooled figures."""

from __future__ import annotations

import math

import numpy as np
import pytest

from visnav_cli.errors import ConfigError
from visnav_cli.evaluation.autonomy import (
    AutonomyPart,
    Fault,
    PathChoice,
    RunDistance,
    aggregate,
    draw_run,
    generated_path,
    loss_cause,
)
from visnav_cli.sim.paths import build_path

SLIP = Fault("slip", 0.5, {"replay.robot.slip_fraction": (0.0, 0.1), "replay.robot.slip_episode_rate_hz": (0.1, 0.1)})
DARK = Fault("dark", 0.5, {"replay.faults.gain": (1.0, 0.5)})


def part(**kw) -> AutonomyPart:
    args = {
        "name": "p",
        "scenario": "sim1-rtplus",
        "km": 1.0,
        "paths": (PathChoice("paper-loop", "paper-loop"), PathChoice("room-loop")),
        "start_mid_probability": 0.3,
        "faults": (SLIP, DARK),
    }
    return AutonomyPart(**{**args, **kw})


def test_a_run_draws_the_same_from_the_same_seed_and_differs_from_another():
    p = part()
    assert draw_run(p, 3) == draw_run(p, 3)
    assert len({repr(draw_run(p, s)) for s in range(20)}) == 20


def test_the_draws_stay_within_their_ranges():
    p = part(generated_pool=3)
    draws = [draw_run(p, s) for s in range(300)]
    for d in draws:
        left, heading = d.start_offset
        assert abs(left) <= 1.0 and abs(heading) <= 20.0
        assert d.settings["replay.start_offset"] == [round(left, 3), round(heading, 2)]
        assert (d.path is None) != (d.generated is None)
        assert d.generated is None or 0 <= d.generated < 3
        assert (d.start_fraction is None) != d.settings.get("replay.relocalise", False)
        assert d.start_fraction is None or 0 <= d.start_fraction <= 0.5
        assert all(0 <= level <= 1 for level in d.faults.values())
        if "slip" in d.faults:  # every key of the fault, at the fault's level
            level = d.faults["slip"]
            assert d.settings["replay.robot.slip_fraction"] == round(0.1 * level, 4)
            assert d.settings["replay.robot.slip_episode_rate_hz"] == 0.1
        if "dark" in d.faults:
            assert d.settings["replay.faults.gain"] == round(1.0 - 0.5 * d.faults["dark"], 4)
        if not d.faults:
            assert not any(k.startswith(("replay.faults", "replay.robot")) for k in d.settings)
    # the probabilities hold (300 draws: within 4 standard deviations)
    for share, count in [
        (0.5, sum(d.generated is not None for d in draws)),
        (0.3, sum(d.start_fraction is not None for d in draws)),
        (0.5, sum("slip" in d.faults for d in draws)),
    ]:
        assert abs(count - 300 * share) <= 4 * math.sqrt(300 * share * (1 - share))
    assert {d.path.path for d in draws if d.path} == {"paper-loop", "room-loop"}


def test_a_fault_drawn_never_shifts_the_next_ones_draw():
    never = draw_run(part(faults=(Fault("slip", 0.0, SLIP.keys), DARK)), 5)
    always = draw_run(part(faults=(Fault("slip", 1.0, SLIP.keys), DARK)), 5)
    assert ("dark" in never.faults) == ("dark" in always.faults) and never.faults.get("dark") == always.faults.get(
        "dark"
    )


def test_without_bundled_paths_every_run_gets_its_own_generated_path():
    p = part(paths=(), generated_share=1.0, generated_length_m=(10.0, 15.0))
    draws = [draw_run(p, s) for s in range(5)]
    assert [d.generated for d in draws] == list(range(5))
    assert generated_path(p, 2) == generated_path(p, 2) != generated_path(p, 3)
    assert generated_path(p, 2).name == "generated-2" and build_path(generated_path(p, 2)).length_m >= 10.0


@pytest.mark.parametrize(
    ("kw", "message"),
    [
        ({"km": 0.0}, "km must be > 0"),
        ({"paths": (), "generated_share": 0.0}, "km must be > 0 and there must be a path"),
        ({"paths": (), "generated_share": 0.5}, "without bundled paths generated_share must be 1"),
        ({"generated_share": 1.5}, "generated_share must be in"),
        ({"start_mid_probability": -0.1}, "start_mid_probability must be in"),
        ({"generated_pool": 0}, "generated_pool must be >= 1"),
        ({"start_left_m": -1.0}, "the start offsets must be >= 0"),
    ],
)
def test_a_bad_part_is_refused(kw, message):
    with pytest.raises(ConfigError, match=message):
        part(**kw)


def test_a_bad_fault_is_refused():
    with pytest.raises(ConfigError, match="probability must be in"):
        Fault("x", 1.5, {"replay.faults.gain": (1.0, 0.5)})
    with pytest.raises(ConfigError, match="no keys"):
        Fault("x", 0.5, {})


def test_a_loss_cause_drops_the_numbers():
    lost = (
        "tracking lost at key 18 of 19 after 73.9 s: the last step had too few inliers (3 of 3 matches); "
        "the last usable measurement at 72.2 s had 8 inliers; guard fading"
    )
    assert loss_cause(lost) == "tracking lost: too few inliers"
    implausible = (
        "tracking lost at key 3 of 19 after 1.7 s: the last step had an implausible epipole (the key more than "
        "60 deg from where the memory expects it); the last usable measurement at 0.3 s had 268 inliers; guard off"
    )
    assert loss_cause(implausible) == "tracking lost: an implausible epipole"
    dropped = "time ran out at key 2 of 5 after 90.0 s: the last step had no measurement (a dropped frame); no usable measurement at all; guard off"
    assert loss_cause(dropped) == "time ran out: no measurement (a dropped frame)"
    assert (
        loss_cause("time ran out at key 4 of 5 after 9.0 s: the last step was usable; x; y") == "time ran out: usable"
    )


def test_the_pooled_figures_weigh_the_runs_by_distance():
    p = part()
    draws = [draw_run(p, s) for s in range(3)]
    distances = [
        RunDistance("completed", "", 100.0, 0.0, 100.0 * 0.02**2, 0.05),
        RunDistance(
            "lost", "tracking lost at key 3 of 9 after 1.0 s: the last step had x; y; z", 30.0, 70.0, 30.0 * 0.1**2, 0.4
        ),
        RunDistance("completed", "", 70.0, 0.0, 70.0 * 0.03**2, 0.09),
    ]
    a = aggregate(distances, draws, ["slip", "dark"])
    assert (a.runs, a.completed, a.losses) == (3, 2, 1)
    assert a.driven_km == pytest.approx(0.2) and a.remaining_km == pytest.approx(0.07)
    assert a.share == pytest.approx(200 / 270) and a.losses_per_km == pytest.approx(5.0)
    assert a.lateral_rms_m == pytest.approx(np.sqrt((100 * 4e-4 + 30 * 1e-2 + 70 * 9e-4) / 200))
    assert a.lateral_max_m == 0.4 and a.causes == {"tracking lost: x": 1}
    with_slip = [i for i, d in enumerate(draws) if "slip" in d.faults]
    assert a.by_fault["slip"] == (len(with_slip), int(1 in with_slip))
    with pytest.raises(ConfigError, match="one draw per run"):
        aggregate(distances, draws[:2], [])
