"""The a-priori velocity profile of a memory, the paper's (12) and (13)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from visnav_cli.arrays import read_only
from visnav_cli.errors import MemoryBuildError, require


@dataclass(frozen=True)
class ProfileConfig:
    """Parameters of the velocity profile (12), (13) and the timing of section III-D."""

    v_min: float = 0.2  # m/s
    v_max: float = 0.4  # m/s
    sigma: float = 0.15
    d_min: float = 0.8  # m, minimum distance between consecutive keys
    k_m: float = -1.0

    def __post_init__(self) -> None:
        require(self.v_min > 0, "v_min", "> 0", self.v_min)
        require(self.v_max >= self.v_min, "v_max", f">= v_min ({self.v_min})", self.v_max)
        require(self.sigma > 0, "sigma", "> 0", self.sigma)
        require(self.d_min > 0, "d_min", "> 0", self.d_min)
        require(self.k_m < 0, "k_m", "< 0", self.k_m)


@dataclass(frozen=True)
class Profile:
    """Per-key values, indexed by the target key; every array has shape (n_keys,)."""

    e_m: np.ndarray  # consecutive-key epipoles e_m,i (normalised)
    v: np.ndarray  # m/s, (12)
    omega_bar: np.ndarray  # rad/s, (13)
    tau: np.ndarray  # s, tau_i = min(d_min, 0.9 spacing_i) / v_i, floored (velocity_profile)
    k_c: np.ndarray  # 1/s, k_c,i = 12.5 / tau_i
    # rad, the de-rotated parallax between keys i-1 and i: the guard's reference (NaN: unknown,
    # the key's first usable live measurement stands in)
    parallax_m: np.ndarray | None = None

    def __post_init__(self) -> None:
        if self.parallax_m is None:
            object.__setattr__(self, "parallax_m", np.full(np.shape(self.v), np.nan))
        for name in ("e_m", "v", "omega_bar", "tau", "k_c", "parallax_m"):
            object.__setattr__(self, name, read_only(np.array(getattr(self, name), dtype=float)))


#: A key's timing tau is at least the time of this share of d_min (keys a frame apart, a sudden
#: change of view, would make k_c dt = 12.5 dt / tau unstable) ...
MIN_KEY_DISTANCE_SHARE = 0.5
#: ... but that floor is at most this (s): with the 0.1 s period k_c dt stays at most 1.25, and a
#: d_min above the spacing does not time close keys beyond their spacing again.
MIN_TAU_S = 1.0
#: The longest distance a key's timing tau assumes, as a share of the key's spacing: a switch
#: comes a little after the key is passed, and a timing as long as the spacing adds that lag
#: at every key (d_min 1.0 m on keys 1 m apart: about 5 cm a key, lost at key 27 of 55). 0.8
#: made Simulation 1 with noise and the held-out room loop worse (their keys were then timed
#: shorter than d_min on bends), 0.95 left 4.8 to 7.2 cm with d_min 1.0 to 1.5 (docs/method.md
#: section 5).
MAX_SPACING_SHARE = 0.9


def velocity_profile(
    e_m: np.ndarray, config: ProfileConfig, parallax_m: np.ndarray | None = None, spacing_m: np.ndarray | None = None
) -> Profile:
    """Profile of a memory from its consecutive-key epipoles e_m (n,) (normalised x),
    de-rotated parallaxes ``parallax_m`` (n,) rad (the guard's reference; None: unknown) and,
    when the teach run's odometry gives it, the key spacing ``spacing_m`` (n,) m (NaN: unknown).

    (12) with the erratum of method.md section 5:
    v = (vmax + vmin)/2 + (vmax - vmin)/2 tanh(1 - |e_m / d_min| / sigma), in [vmin, vmax];
    (13) omega_bar = k_m v e_m / d_min; tau = d / v with d = min(d_min, 0.9 spacing)
    (:data:`MAX_SPACING_SHARE`; d_min where the spacing is unknown: a key closer than d_min is
    reached sooner), tau at least the time of half of d_min but that floor at most
    :data:`MIN_TAU_S`; k_c = 12.5 / tau (0.4 tau = 5 / k_c).
    """
    e_m = np.asarray(e_m, dtype=float)
    if e_m.ndim != 1 or not np.all(np.isfinite(e_m)):
        raise MemoryBuildError("consecutive-key epipoles e_m must be a finite 1-D array")
    c = config
    v = (c.v_max + c.v_min) / 2 + (c.v_max - c.v_min) / 2 * np.tanh(1 - np.abs(e_m / c.d_min) / c.sigma)  # (12)
    if spacing_m is None:
        d_m = np.full(e_m.shape, c.d_min)
    else:
        spacing_m = np.asarray(spacing_m, dtype=float)
        if spacing_m.shape != e_m.shape:
            raise MemoryBuildError(f"{spacing_m.size} key spacings for {e_m.size} keys")
        d_m = np.fmin(c.d_min, MAX_SPACING_SHARE * spacing_m)  # NaN (unknown): d_min
    tau = np.maximum(d_m / v, np.minimum(MIN_KEY_DISTANCE_SHARE * c.d_min / v, MIN_TAU_S))
    return Profile(e_m=e_m, v=v, omega_bar=c.k_m * v * e_m / c.d_min, tau=tau, k_c=12.5 / tau, parallax_m=parallax_m)
