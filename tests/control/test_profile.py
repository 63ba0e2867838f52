"""control/profile.py: the velocity profile (12), (13) from consecutive-key epipoles."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tests.control.loop import (
    arc_pose,
    epipole,
    relative,
)
from visnav_cli.control.profile import ProfileConfig, velocity_profile
from visnav_cli.errors import ConfigError, MemoryBuildError


@pytest.mark.parametrize(
    "kwargs",
    [
        {"v_min": 0.0},
        {"v_max": 0.1},
        {"sigma": 0.0},
        {"sigma": math.nan},
        {"d_min": -1.0},
        {"k_m": 1.0},
    ],
)
def test_bad_configs_raise(kwargs):
    with pytest.raises(ConfigError, match=next(iter(kwargs))):
        ProfileConfig(**kwargs)


def test_profile_maps_into_the_velocity_range():
    rng = np.random.default_rng(3)
    e_m = np.concatenate([[0.0], rng.normal(0.0, 0.3, 200)])
    cfg = ProfileConfig()
    p = velocity_profile(e_m, cfg)
    assert np.all((p.v >= cfg.v_min) & (p.v <= cfg.v_max))
    assert p.v[0] == pytest.approx(0.3 + 0.1 * math.tanh(1.0))
    order = np.argsort(np.abs(e_m))
    assert np.all(np.diff(p.v[order]) <= 1e-15)  # slower where the path bends more
    assert velocity_profile(np.array([10.0]), cfg).v[0] == pytest.approx(cfg.v_min, abs=1e-6)
    np.testing.assert_allclose(p.omega_bar, cfg.k_m * p.v * e_m / cfg.d_min)
    assert np.all(np.sign(p.omega_bar[1:]) == -np.sign(e_m[1:]))  # k_m < 0
    np.testing.assert_allclose(p.tau * p.v, cfg.d_min)
    np.testing.assert_allclose(p.k_c * p.tau, 12.5)
    with pytest.raises(ValueError):
        p.v[0] = 1.0  # frozen arrays


def test_a_key_closer_than_d_min_is_given_the_time_of_most_of_its_spacing():
    e_m, cfg = np.array([0.0, -0.1, -0.2, 0.05]), ProfileConfig(d_min=0.8)
    spacing = np.array([np.nan, 0.6, 1.2, 0.8])  # key 0: unknown (it has no predecessor)
    p, plain = velocity_profile(e_m, cfg, spacing_m=spacing), velocity_profile(e_m, cfg)
    np.testing.assert_allclose(p.tau * p.v, [0.8, 0.54, 0.8, 0.72])  # min(d_min, 0.9 spacing)
    np.testing.assert_allclose(p.k_c * p.tau, 12.5)
    for name in ("v", "omega_bar"):  # (12), (13) keep d_min
        np.testing.assert_array_equal(getattr(p, name), getattr(plain, name))
    # keys a frame apart (or on the spot) are timed over half of d_min, at most 1 s: k_c dt <= 1.25
    close = velocity_profile(e_m, cfg, spacing_m=np.array([np.nan, 0.0, 0.02, 0.5]))
    floor = np.minimum(0.4 / close.v, 1.0)
    np.testing.assert_allclose(close.tau, np.maximum([0.8, 0.0, 0.018, 0.45] / close.v, floor))
    assert np.all(np.isfinite(close.k_c)) and np.all(close.k_c * 0.1 <= 1.25)
    # ... and at most 1 s: a d_min beyond the spacing does not time close keys past it again
    far = velocity_profile(e_m, ProfileConfig(d_min=1.5), spacing_m=np.array([np.nan, 0.6, 0.6, 0.6]))
    np.testing.assert_allclose(far.tau[1:], np.maximum(0.54 / far.v[1:], 1.0))
    with pytest.raises(MemoryBuildError, match="3 key spacings for 4 keys"):
        velocity_profile(e_m, cfg, spacing_m=spacing[:3])


def test_omega_bar_on_a_left_arc_is_half_the_arc_rate():
    """On an arc e_m = -tan(kappa d / 2) ~ -kappa d / 2 (method.md section 4), so
    omega_bar ~ v kappa / 2 > 0 (left turn, k_m < 0)."""
    kappa, d = 0.5, 0.8
    e_m = epipole(*relative(arc_pose(kappa, 0.0), arc_pose(kappa, d)))
    assert e_m == pytest.approx(-math.tan(kappa * d / 2))
    p = velocity_profile(np.array([e_m]), ProfileConfig(d_min=d))
    assert p.omega_bar[0] == pytest.approx(p.v[0] * kappa / 2, rel=0.02)


@pytest.mark.parametrize("e_m", [np.array([0.1, np.nan]), np.zeros((2, 2))])
def test_profile_rejects_bad_epipoles(e_m):
    with pytest.raises(MemoryBuildError):
        velocity_profile(e_m, ProfileConfig())
