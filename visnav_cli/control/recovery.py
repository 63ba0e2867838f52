"""Key recovery: when the target key's epipole fails the gate (the key behind the robot, or
far from where the memory expects it), the loop relates the current view to the keys around
the target and goes on with the one the view supports best.

The gate (docs/method.md section 6) ends many a run where the robot is fine and only the
target is wrong: it passed the key without the switch seeing it, or a key the memory placed
close to the next one gives a degenerate epipole. The next ``ahead`` keys and the previous one
are measured against the view (the caller does that, with its perception); the key whose
measurement would pass the gate (:func:`~visnav_cli.control.supervisor.supports`), far enough
for its epipole to steer, with the most inliers wins, the nearest ahead on a tie. Pure: no I/O,
the measurements come in.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from visnav_cli.control.supervisor import ControllerConfig, Telemetry, fade_position, supports
from visnav_cli.vision.measurement import Measurement

#: The gate must have failed for this many consecutive periods: a start off the path, a few
#: outlier frames or a key passed a little early give gated steps that coasting rides out, and
#: a key taken on one frame's support was often the wrong one (in the autonomy study's points
#: runs, recovering on the first gated step drove many a run out of the 0.5 m envelope).
PERSISTENT_STEPS = 5


def needs_recovery(telemetry: Telemetry) -> bool:
    """Whether the target has failed the gate for PERSISTENT_STEPS periods in a row (the last
    one too) and the step did not switch (a passed key switches)."""
    return (
        bool(telemetry.gated)
        and telemetry.lost_steps >= PERSISTENT_STEPS
        and not telemetry.switched
        and telemetry.status == "running"
    )


def candidate_keys(key_index: int, n_keys: int, ahead: int) -> tuple[int, ...]:
    """The keys to try instead of ``key_index``, in order of preference: the next ``ahead``
    keys, then the previous one (never key 0, where the repeat starts)."""
    after = tuple(range(key_index + 1, min(key_index + 1 + ahead, n_keys)))
    return after + ((key_index - 1,) if key_index - 1 >= 1 else ())


def best_key(
    measured: Sequence[tuple[int, Measurement]], e_m: np.ndarray, parallax_m: np.ndarray, config: ControllerConfig
) -> int | None:
    """The candidate key whose measurement the view supports best (most inliers, the first of
    ``measured`` on a tie), or None when none passes the gate; ``e_m`` and ``parallax_m`` the
    memory's epipoles and reference parallaxes (:class:`~visnav_cli.control.profile.Profile`).
    A key whose parallax is at the guard's threshold or below (:func:`fade_position` 0) does
    not count: the robot stands at it (often the key it has just passed, which shares the most
    features with the view), and its epipole says nothing of the way ahead."""
    best: tuple[int, int] | None = None
    for key, m in measured:
        far = supports(m, float(e_m[key]), config) and fade_position(m, float(parallax_m[key]), config) > 0
        if far and (best is None or m.n_inliers > best[1]):
            best = (key, m.n_inliers)
    return None if best is None else best[0]
