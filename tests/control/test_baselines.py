"""control/baselines.py: the centroid and pose baselines in closed loop, against RT."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tests.control.loop import (
    epipole,
    relative,
    rot,
    run,
    scene,
    straight_keys,
)
from visnav_cli.control.supervisor import ControllerConfig
from visnav_cli.vision.measurement import pose_angles


def switch_jumps(log):
    omegas = np.array([tel.omega for _, tel in log])
    switches = [k for k, (_, tel) in enumerate(log) if tel.switched and k + 1 < len(log)]
    return np.abs(omegas[np.array(switches) + 1] - omegas[switches]), np.abs(np.diff(omegas))


def test_rt_is_continuous_at_switches_and_the_centroid_baseline_jumps():
    points, keys = scene(np.random.default_rng(11)), straight_keys(6)
    start = (0.15, 0.0, 0.1)
    ends = {}
    for kind, guard in (("rt", 0.0), ("rt", 0.25), ("centroid", 0.25)):
        raw = {"epipole_gain": 1.0, "epipole_gate": math.inf} if guard == 0.0 else {}  # no guard: the paper's law
        state, log = run(ControllerConfig(kind=kind, guard_relative=guard, **raw), keys, points, start)
        assert state.status == "completed"
        jumps, _ = switch_jumps(log)
        assert jumps.size == len(keys) - 2
        ends[kind, guard] = jumps
        final = log[-1][0]
        assert abs(final[0]) < 0.15 and final[1] == pytest.approx(keys[-1][1], abs=0.15)
    # Without the guard the key ends at the first step past it (the key behind: "passed"), where
    # omega_t has not quite settled: within the paper's 0.01 rad/s; with the guard, 0 before the switch.
    assert np.max(ends["rt", 0.0]) < 1e-2 and np.max(ends["rt", 0.25]) < 2e-3
    assert np.min(ends["centroid", 0.25]) > 10 * np.max(ends["rt", 0.25])


def test_pose_angles_match_the_closed_forms():
    rng = np.random.default_rng(8)
    for _ in range(20):
        cur, key = tuple(rng.uniform(-2, 2, 3)), tuple(rng.uniform(-2, 2, 3))
        x, z, phi = relative(cur, key)
        key_in_cur = rot(cur[2]).T @ np.array([key[0] - cur[0], 0.0, key[1] - cur[1]])
        rel_yaw, azimuth = pose_angles(rot(cur[2]).T @ rot(key[2]), key_in_cur)
        assert rel_yaw == pytest.approx(math.remainder(key[2] - cur[2], 2 * math.pi))
        assert math.tan(-azimuth) == pytest.approx(epipole(x, z, phi))  # e_c: the key's image


def test_pose_baseline_joins_the_path():
    points, keys = scene(np.random.default_rng(4)), straight_keys(7)
    state, log = run(ControllerConfig(kind="pose"), keys, points, (0.4, -0.2, 0.0))
    assert state.status == "completed"
    lateral = np.array([abs(pose[0]) for pose, _ in log])
    assert lateral[-1] < 0.05 < 0.4 and np.max(lateral) < 0.5
