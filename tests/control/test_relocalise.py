"""Relocalisation (visnav_cli/control/relocalise.py): which key a view heads for, where a lost
robot searches first."""

from __future__ import annotations

import numpy as np

from visnav_cli.control import relocalise

INF = np.inf


def test_the_view_heads_for_the_key_after_the_nearest_among_those_sharing_enough():
    parallax = np.array([0.30, 0.02, 0.10, 0.01, 0.20])
    shared = np.array([100, 90, 80, 30, 60])  # key 3 is nearest but shares under half the best
    assert relocalise.next_after_nearest(parallax, shared) == 2
    assert (
        relocalise.next_after_nearest(np.array([0.3, 0.2, 0.1]), np.array([50, 50, 50])) == 2
    )  # the last heads for itself
    assert relocalise.next_after_nearest(np.array([0.1, 0.1, 0.2]), np.array([50, 50, 50])) == 1  # a tie: the earlier


def test_no_key_when_none_shares_the_minimum():
    assert relocalise.next_after_nearest(np.array([0.1, INF]), np.array([7, 0]), min_shared=8) is None
    assert relocalise.next_after_nearest(np.array([INF, INF]), np.array([0, 0])) is None


def test_a_lost_robot_searches_around_its_last_key_first():
    near, rest = relocalise.search_order(5, 20)
    assert near == (2, 3, 4, 5, 6, 7, 8) and rest == (0, 1, *range(9, 20))
    assert relocalise.search_order(1, 4) == ((0, 1, 2, 3), ())
