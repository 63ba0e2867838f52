"""The autonomy study's draws, its loss causes and its pooled figures."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tests.evaluation.run_rows import blind_row
from visnav_cli.errors import ConfigError
from visnav_cli.evaluation.autonomy import (
    AutonomyPart,
    Fault,
    PathChoice,
    RunDistance,
    aggregate,
    draw_run,
    envelope_exit,
    generated_path,
    loss_cause,
    pauses,
    run_distance,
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


# --- the safety envelope, on run files whose poses are placed by hand -----------------------------
PATH_M = 20.0  # the taught path: straight from (0, 0) along +z, 20 m; its left is -x


def run_file(tmp_path, x_m, z_m, status="completed", v=None, name="run.mcap"):
    """A run file whose true positions are (x_m, z_m), one step per 0.1 s, heading +z."""
    from visnav_cli.evaluation.run import RunResult, RunSummary, StepTable
    from visnav_cli.evaluation.run_file import write_run

    nan = float("nan")
    v = np.full(len(x_m), 0.3) if v is None else np.asarray(v, dtype=float)
    rows = [blind_row(k, (float(x), float(z), 0.0), float(v[k]), 1) for k, (x, z) in enumerate(zip(x_m, z_m))]
    summary = RunSummary(status, 2, 2, nan, nan, nan, (nan, nan), nan, nan, nan, 0.1 * len(rows), "rt+", "points", 0)
    taught = np.stack([np.zeros(201), np.linspace(0.0, PATH_M, 201)], axis=1)
    keys = np.array([[0.0, 0.0, 0.0], [0.0, PATH_M, 0.0]])  # the two ends: every step searches the whole path
    write_run(tmp_path / name, RunResult(StepTable.from_rows(rows), summary, taught, keys, {}))
    return tmp_path / name


def test_a_completed_run_that_leaves_the_envelope_is_a_loss_where_it_leaves(tmp_path):
    # on the path to z = 7.0 m, then 0.6 m to the right (x = +0.6) from z = 7.1 m on, to the end
    z = np.round(np.arange(0.0, 20.0 + 1e-9, 0.1), 10)
    x = np.where(z > 7.05, 0.6, 0.0)
    d = run_distance(run_file(tmp_path, x, z, "completed"))
    # by hand: 7.0 m straight, then the step to (0.6, 7.1): sqrt(0.1^2 + 0.6^2); the rest does not count
    step_m = math.sqrt(0.1**2 + 0.6**2)
    assert d.status == "completed" and d.lost and d.cause == "left the 0.5 m envelope"
    assert d.envelope_exit_m == pytest.approx(7.0 + step_m, abs=1e-9)
    assert d.autonomous_m == d.envelope_exit_m
    assert d.driven_m == pytest.approx(7.0 + step_m + 12.9, abs=1e-9)  # all of it was driven
    # the person drives from the exit's place on the path (z = 7.1 m) to the end (on a straight
    # path the projection's tangent step lands on it exactly, up to rounding)
    assert d.remaining_m == pytest.approx(PATH_M - 7.1, abs=1e-9)
    assert d.lateral_max_m == pytest.approx(0.6, abs=1e-9)
    assert d.lateral_sq_m3 == pytest.approx((0.0 + 0.6**2) / 2 * step_m, abs=1e-9)  # the last stretch's trapezoid


def test_a_start_off_the_path_has_5_m_to_join_it(tmp_path):
    z = np.round(np.arange(0.0, 19.8 + 1e-9, 0.3), 10)  # steps of 0.3 m: none lands on 5 m
    joins = np.clip(0.8 * (1 - z / 4.0), 0.0, None)  # 0.8 m off, on the path from z = 4 m
    d = run_distance(run_file(tmp_path, joins, z, name="joins.mcap"))
    assert not d.lost and d.envelope_exit_m is None and d.remaining_m == 0.0
    assert d.lateral_max_m == pytest.approx(0.8, abs=1e-9) and d.autonomous_m == d.driven_m
    stays = np.where(z < 6.0, 0.8, 0.0)  # still 0.8 m off past 5 m: out at the first step beyond 5 m (z = 5.1)
    late = run_distance(run_file(tmp_path, stays, z, name="stays.mcap"))
    assert late.lost and late.envelope_exit_m == pytest.approx(5.1, abs=1e-9)
    assert late.remaining_m == pytest.approx(PATH_M - 5.1, abs=1e-9)


def test_a_lost_run_inside_the_envelope_leaves_the_rest_of_its_path(tmp_path):
    z = np.round(np.arange(0.0, 12.0 + 1e-9, 0.1), 10)
    d = run_distance(run_file(tmp_path, np.full(z.size, -0.4), z, "lost"))  # 0.4 m to the left: inside
    assert d.lost and d.envelope_exit_m is None and d.autonomous_m == pytest.approx(12.0, abs=1e-9)
    assert d.remaining_m == pytest.approx(PATH_M - 12.0, abs=1e-9)


def test_a_stop_the_run_drives_on_from_is_a_pause(tmp_path):
    # driving, 5 steps stopped (0.5 s), driving, 3 stopped, driving, and the final stop (not a pause)
    v = np.array([0.3] * 10 + [0.0] * 5 + [0.3] * 10 + [0.0] * 3 + [0.3] * 10 + [0.0] * 4)
    assert pauses(np.arange(v.size) * 100_000_000, v) == (2, pytest.approx(0.8))
    assert pauses(np.arange(3) * 100_000_000, np.zeros(3)) == (0, 0.0)
    z = np.concatenate([[0.0], np.cumsum(v[:-1] * 0.1)])
    d = run_distance(run_file(tmp_path, np.zeros(v.size), z, v=v))
    assert (d.pauses, d.paused_s) == (2, pytest.approx(0.8)) and not d.lost


def test_the_envelope_exit_is_the_first_point_past_the_grace(tmp_path):
    travelled = np.array([0.0, 2.0, 4.9, 5.0, 5.1, 6.0, 7.0])
    lateral = np.array([0.9, 0.9, 0.9, 0.9, 0.4, -0.51, 0.7])
    assert envelope_exit(travelled, lateral) == 5  # 0.9 m within the first 5 m is a start joining
    assert envelope_exit(travelled, np.clip(lateral, -0.5, 0.5)) is None  # exactly 0.5 m is inside


def test_a_run_out_of_the_envelope_counts_up_to_its_exit_and_as_a_loss():
    p = part()
    draws = [draw_run(p, s) for s in range(2)]
    distances = [
        RunDistance("completed", "", 100.0, 0.0, 100.0 * 0.02**2, 0.05, pauses=2, paused_s=3.0),
        # completed, but 0.5 m off at 40 m of the 60 m it drove: 40 m count, 25 m of its path left to a person
        RunDistance("completed", "", 60.0, 25.0, 40.0 * 0.1**2, 0.52, envelope_exit_m=40.0, pauses=1, paused_s=1.5),
    ]
    a = aggregate(distances, draws, [])
    assert (a.runs, a.completed, a.left_envelope, a.losses) == (2, 1, 1, 1)
    assert a.driven_km == pytest.approx(0.16) and a.autonomous_km == pytest.approx(0.14)
    assert a.remaining_km == pytest.approx(0.025) and a.share == pytest.approx(140 / 165)
    assert a.losses_per_km == pytest.approx(1 / 0.14) and a.causes == {"left the 0.5 m envelope": 1}
    assert (a.pauses, a.paused_s) == (3, 4.5) and a.pauses_per_km == pytest.approx(3 / 0.14)
    assert a.lateral_rms_m == pytest.approx(np.sqrt((100 * 4e-4 + 40 * 1e-2) / 140)) and a.lateral_max_m == 0.52
