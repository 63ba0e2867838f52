"""The a-priori profile of a memory: consecutive-key epipoles e_m,i (key i-1 as the current
view, key i as the target; about -kappa d / 2 on an arc of curvature kappa with keys d apart)
and the velocity profile (12), (13) the replay follows (method.md section 5)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace

import numpy as np

from visnav_cli.control.profile import ProfileConfig, velocity_profile
from visnav_cli.errors import MemoryBuildError
from visnav_cli.memory.visual_memory import VisualMemory
from visnav_cli.vision.perception import Frontend

#: consecutive_epipoles draws a pair's geometry again, up to this many times, while it has fewer
#: than _RETRY_BELOW times the inliers key selection measured between the two keys.
_PROFILE_RETRIES = 8
_RETRY_BELOW = 0.9


def consecutive_epipoles(
    memory: VisualMemory, frontend: Frontend, rng: np.random.Generator, progress: Callable[[int], None] | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """(e_m (n,), parallax_m (n,) rad): e_m[i] is e_cx with key i-1 as the current view and key
    i as the target, parallax_m[i] their de-rotated parallax (the guard's reference).

    e_m[0] = 0 and parallax_m[0] = parallax_m[1] by convention: key 0 is where the replay
    starts, never a target (the replay's first target is key 1). Raises MemoryBuildError when
    two consecutive keys have no usable epipolar geometry. ``progress(1)`` after each pair.
    """
    e_m, parallax_m = np.zeros(len(memory)), np.zeros(len(memory))
    for i in range(1, len(memory)):
        relation = frontend.relate(memory.keys[i - 1].view, memory.keys[i].view, rng)
        # RANSAC can settle on a wrong geometry where the parallax is small (a narrow camera
        # turning): when it finds markedly fewer inliers than key selection measured between
        # these keys, draw again (from a spawned stream: the main one is left as it was) and
        # keep the geometry with the most inliers.
        retry = rng.spawn(1)[0]
        for _ in range(_PROFILE_RETRIES):
            if relation.n_inliers >= _RETRY_BELOW * memory.keys[i].shared:
                break
            again = frontend.relate(memory.keys[i - 1].view, memory.keys[i].view, retry)
            relation = max(relation, again, key=lambda r: r.n_inliers)
        if relation.epipolar is None or not np.isfinite(relation.epipolar.e_cx):
            why = relation.reason or "the epipole is at infinity (sideways motion)"
            raise MemoryBuildError(f"keys {i - 1} and {i} have no usable epipolar geometry: {why}")
        e_m[i], parallax_m[i] = relation.epipolar.e_cx, relation.parallax_rad
        if progress is not None:
            progress(1)
    parallax_m[0] = parallax_m[min(1, len(memory) - 1)]
    return e_m, parallax_m


#: The default d_min is this share of the median key spacing: Simulation 1's keys are 1 m apart
#: with d_min 0.8 m; Simulation 2's (1.40-1.95 m) give 1.34 m for its 1.40 m.
D_MIN_PER_SPACING = 0.8


def default_profile_config(memory: VisualMemory) -> tuple[ProfileConfig, str]:
    """The default :class:`ProfileConfig` for a memory and how its d_min was chosen: d_min is
    :data:`D_MIN_PER_SPACING` times the median key spacing (:meth:`VisualMemory.known_spacing`),
    or the fixed default when the memory has no poses."""
    known = memory.known_spacing()
    median = 0.0 if known is None else float(np.nanmedian(known[0][1:]))
    if not median > 0:
        config = ProfileConfig()
        return config, f"d_min {config.d_min:g} m (the memory has no key spacing to take it from)"
    assert known is not None  # else the median is 0
    label = known[1]
    config = ProfileConfig(d_min=D_MIN_PER_SPACING * median)
    share = f"{D_MIN_PER_SPACING:g} x the median key spacing, {median:.2f} m, from {label}"
    return config, f"d_min {config.d_min:.2f} m ({share})"


def profile_memory(
    memory: VisualMemory,
    config: ProfileConfig,
    frontend: Frontend,
    rng: np.random.Generator,
    progress: Callable[[int], None] | None = None,
) -> VisualMemory:
    """The memory with its profile: e_m, v (12), omega_bar (13), tau, k_c and parallax_m per key
    (``progress(1)`` after each pair of consecutive keys)."""
    e_m, parallax_m = consecutive_epipoles(memory, frontend, rng, progress)
    profile = velocity_profile(e_m, config, parallax_m, memory.spacing_m("odom"))
    return replace(memory, profile=profile, profile_config=config)
