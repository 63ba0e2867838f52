"""Key recovery (visnav_cli/control/recovery.py): which keys are tried, which one wins."""

from __future__ import annotations

import numpy as np
import pytest

from visnav_cli.control import recovery
from visnav_cli.control.supervisor import ControllerConfig, Telemetry
from visnav_cli.vision.measurement import Measurement

CONFIG = ControllerConfig()
E_M = np.array([0.0, 0.0, 0.1, -0.1, 0.0])
PARALLAX_M = np.full(5, 0.2)  # the memory's reference parallaxes: the guard's threshold 0.05


def seen(n_inliers: int, e_c: float = 0.0, ahead: bool = True, parallax_rad: float = 0.3) -> Measurement:
    return Measurement(
        n_inliers, True, n_matches=n_inliers, e_c=e_c, parallax_rad=parallax_rad, derotated_error=1.0, key_ahead=ahead
    )


@pytest.mark.parametrize(
    ("key", "n_keys", "ahead", "tried"),
    [(1, 5, 2, (2, 3)), (2, 5, 2, (3, 4, 1)), (4, 5, 2, (3,)), (3, 5, 0, (2,)), (3, 5, 9, (4, 2))],
)
def test_the_next_keys_are_tried_then_the_previous_one_never_key_0(key, n_keys, ahead, tried):
    assert recovery.candidate_keys(key, n_keys, ahead) == tried


def test_the_key_the_view_supports_with_the_most_inliers_wins():
    measured = [(2, seen(40)), (3, seen(90)), (1, seen(200, ahead=False))]  # key 1 behind: not supported
    assert recovery.best_key(measured, E_M, PARALLAX_M, CONFIG) == 3
    assert recovery.best_key([(2, seen(40)), (3, seen(40))], E_M, PARALLAX_M, CONFIG) == 2  # a tie: the first tried


def test_the_key_the_robot_stands_at_does_not_win():
    """The previous key shares the most features with the view, but at the guard's threshold
    of parallax (0.05 here) its epipole says nothing of the way: the key ahead wins."""
    measured = [(3, seen(90)), (1, seen(300, parallax_rad=0.04))]
    assert recovery.best_key(measured, E_M, PARALLAX_M, CONFIG) == 3
    assert recovery.best_key([(1, seen(300, parallax_rad=0.08))], E_M, PARALLAX_M, CONFIG) == 1  # in the fade


@pytest.mark.parametrize(
    "m",
    [
        seen(200, ahead=False),  # behind
        seen(200, e_c=5.0),  # 79 deg from where the memory expects key 2 (6 deg): implausible
        seen(5),  # too few inliers
        Measurement(0, False),  # nothing measured
    ],
)
def test_no_key_wins_that_the_gate_would_refuse(m):
    assert recovery.best_key([(2, m)], E_M, PARALLAX_M, CONFIG) is None


def telemetry(gated: str, switched: bool = False, status: str = "running", lost: int = 5) -> Telemetry:
    nan = float("nan")
    return Telemetry(
        1, nan, nan, nan, nan, nan, nan, nan, nan, 0.3, 0.0, False, False, 1.0, switched, "", status, lost, gated=gated
    )


def test_only_a_target_gated_for_a_while_that_did_not_switch_looks_for_another_key():
    assert recovery.needs_recovery(telemetry("behind")) and recovery.needs_recovery(telemetry("implausible"))
    assert not recovery.needs_recovery(telemetry(""))
    assert not recovery.needs_recovery(telemetry("behind", switched=True))  # passed: it switched already
    assert not recovery.needs_recovery(telemetry("behind", status="stopping"))
    assert not recovery.needs_recovery(telemetry("implausible", lost=recovery.PERSISTENT_STEPS - 1))  # not yet
