"""The run summary: windowed lateral errors on closed loops, key passages, |delta omega| at switches."""

from __future__ import annotations

import math

import numpy as np

from visnav_cli.evaluation.metrics import key_arc_lengths_on, lateral_errors, project_in_windows, summarize
from visnav_cli.evaluation.run import StepTable
from visnav_cli.sim.paths import PathSpec, Segment, build_path

STRAIGHT = build_path(PathSpec(start=(0.0, 0.0, 0.0), segments=(Segment("straight", length_m=5.0),), smoothing_m=0.0))
#: A circle of radius 1 m closed to within 2 cm: its end is next to its start.
LOOP = build_path(
    PathSpec(
        start=(0.0, 0.0, 0.0),
        smoothing_m=0.0,
        segments=(Segment("arc", radius_m=1.0, angle_deg=360 * (1 - 0.02 / (2 * math.pi))),),
    )
)


def steps_table(pose_true: np.ndarray, omega: np.ndarray, key_index: np.ndarray, switched: np.ndarray) -> StepTable:
    n = len(pose_true)
    nan = np.full(n, np.nan)
    return StepTable(
        stamp_ns=np.arange(n, dtype=np.int64) * 100_000_000,
        pose_true=pose_true,
        v=np.full(n, 0.3),
        omega=omega,
        key_index=key_index,
        e_c=nan,
        e_d=nan,
        tracking_error=nan,
        omega_t=nan,
        omega_bar=nan,
        image_error_px=nan,
        derotated_error_rad=nan,
        parallax_rad=nan,
        n_inliers=np.full(n, 50),
        guard=np.zeros(n, bool),
        switched=switched,
        usable=np.ones(n, bool),
        recovered=np.zeros(n, bool),
        relocalised=np.zeros(n, bool),
    )


def test_lateral_error_is_signed_positive_left():
    # heading 0 faces +z and the left is -x (method.md section 1)
    s, lateral = project_in_windows(STRAIGHT, np.array([[-0.2, 1.0], [0.3, 2.5]]), np.zeros(2), np.full(2, 5.0))
    assert np.allclose(s, [1.0, 2.5]) and np.allclose(lateral, [0.2, -0.3])


def test_windows_keep_a_nearly_closed_loop_from_snapping_to_its_end():
    point = np.array([[0.0, -0.015]])  # just behind the start, 5 mm from the end of the loop
    s_global, _ = LOOP.project(point)
    assert s_global[0] > LOOP.length_m - 0.1  # the global projection snaps to the end
    s, lateral = project_in_windows(LOOP, point, np.array([0.0]), np.array([1.0]))
    assert s[0] < 0.01 and abs(lateral[0]) < 0.01


def test_key_arc_lengths_follow_the_loop_in_order():
    s_keys = np.linspace(0.0, LOOP.length_m, 13)
    keys = LOOP.poses_at(s_keys)
    found = key_arc_lengths_on(LOOP, keys[:, :2])
    assert np.allclose(found, s_keys, atol=2e-3)  # the last key is not taken for the first
    assert key_arc_lengths_on(LOOP, np.full((3, 2), np.nan)) is None


def test_lateral_errors_along_a_loop_use_the_keys():
    s_keys = np.linspace(0.0, LOOP.length_m, 7)
    keys = LOOP.poses_at(s_keys)
    s_steps = np.linspace(0.0, LOOP.length_m, 60)
    poses = LOOP.poses_at(s_steps)
    offset = 0.01 * np.sin(np.arange(60))
    poses[:, 0] -= offset * np.cos(poses[:, 2])  # offset to the left: (-cos phi, -sin phi)
    poses[:, 1] -= offset * np.sin(poses[:, 2])
    key_index = np.clip(np.searchsorted(s_keys, s_steps, side="right"), 1, 6)
    table = steps_table(poses, np.zeros(60), key_index, np.zeros(60, bool))
    s, lateral = lateral_errors(table, LOOP, keys)
    assert np.allclose(lateral, offset, atol=1e-4) and np.all(np.diff(s) > 0)


def test_summary_figures():
    # 12 steps along a straight with keys at z = 0, 1, 2, 3; the robot switches at steps 4 and 8,
    # then loses tracking before key 3.
    z = np.arange(12) * 0.25
    lateral = np.array([0, 0.01, 0.02, -0.04, 0.03, 0.0, 0.0, 0.0, 0.05, 0.0, 0.0, 0.0])
    pose = np.stack([-lateral, z, np.zeros(12)], axis=1)
    omega = np.array([0, 0.1, 0.1, 0.1, 0.3, 0.3, 0.25, 0.25, 0.25, 0.75, 0.75, 0.75])
    switched = np.zeros(12, bool)
    switched[[4, 8]] = True
    key_index = np.array([1] * 5 + [2] * 4 + [3] * 3)
    keys = np.stack([np.zeros(4), np.arange(4.0), np.zeros(4)], axis=1)
    s = summarize(steps_table(pose, omega, key_index, switched), STRAIGHT, keys, "lost", "rt", "points", 7)
    assert (s.status, s.keys_reached, s.n_keys, s.controller, s.mode, s.seed) == ("lost", 3, 4, "rt", "points", 7)
    assert np.isclose(s.lateral_mean_m, np.mean(np.abs(lateral)))
    assert np.isclose(s.lateral_rms_m, np.sqrt(np.mean(lateral**2))) and np.isclose(s.lateral_max_m, 0.05)
    # key 1 passes at z = 1.0 (step 4), key 2 at z = 2.0 (step 8); key 3 was not reached
    assert np.allclose(s.key_passage_error_m[:3], [0.0, 0.03, 0.05]) and math.isnan(s.key_passage_error_m[3])
    # deltas into steps 4, 5 (switch 4) and 8, 9 (switch 8) are at switches: 0.2, 0, 0, 0.5
    assert np.isclose(s.max_domega_switch, 0.5) and np.isclose(s.max_domega_elsewhere, 0.1)
    assert np.isclose(s.max_abs_omega, 0.75) and np.isclose(s.duration_s, 1.1)


def test_the_stop_at_the_end_of_a_completed_run_is_not_a_switch():
    pose = np.stack([np.zeros(6), np.linspace(0, 1, 6), np.zeros(6)], axis=1)
    omega = np.array([0.0, 0.05, 0.1, 0.1, 0.1, 0.0])
    switched = np.array([False, False, True, False, False, True])
    keys = np.array([[0.0, 0.0, 0.0], [0.0, 0.4, 0.0], [0.0, 1.0, 0.0]])
    key_index = np.array([1, 1, 1, 2, 2, 2])
    s = summarize(steps_table(pose, omega, key_index, switched), STRAIGHT, keys, "completed", "rt", "points", 0)
    assert s.keys_reached == 3 and np.isclose(s.max_domega_switch, 0.05) and np.isclose(s.max_domega_elsewhere, 0.05)
    lost = summarize(steps_table(pose, omega, key_index, switched), STRAIGHT, keys, "lost", "rt", "points", 0)
    assert np.isclose(lost.max_domega_switch, 0.1)  # a stop that is not the end of the run counts
