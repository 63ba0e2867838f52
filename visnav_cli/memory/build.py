"""Key selection: the learning stage of the paper (section III-A; method.md section 4).

:func:`select_keys` picks key images from a teach run by the shared-feature rule: the first
frame is a key; a later frame becomes the next key when the frame after it would share fewer
than ``min_shared`` RANSAC-inlier matches with the current key (fewer in a scene poor in
features). :func:`build_memory` makes the :class:`~visnav_cli.memory.visual_memory.VisualMemory`
of a teach run; :mod:`visnav_cli.memory.profiling` gives it its profile. The paper's own
simulated memory (landmark points, no images) is made by
:func:`visnav_cli.sim.points.points_memory`.

Odometry poses are what a robot knows; ``true_pose`` is simulator truth, kept for metrics and
reports only: nothing here or in the controller steers with it.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping
from dataclasses import replace

import numpy as np

from visnav_cli.camera.model import CentralCamera
from visnav_cli.errors import ConfigError, MemoryBuildError
from visnav_cli.memory.visual_memory import Frame, KeyImage, Pose, VisualMemory
from visnav_cli.prefetch import prefetched
from visnav_cli.vision.epipolar import MIN_MATCHES
from visnav_cli.vision.measurement import pose_angles
from visnav_cli.vision.perception import Frontend, FrontendConfig, Relation, View

#: A pose table of a log: stamps_ns (K,) ascending and poses (K, 3) (x, z, phi), phi continuous.
PoseTable = tuple[np.ndarray, np.ndarray]


#: The adaptive key rule (build-memory's default): in a scene poor in features a key's threshold
#: is this share of what the first frame after it shares with it (when that is below min_shared), ...
KEY_SHARE_RATIO = 0.5
#: ... but never below this many matches (a consecutive-key epipole needs them).
MIN_KEY_SHARED = 20
#: The adaptive rule's bound on the turn between consecutive keys (rad): a camera that sees all
#: round (a 360 deg camera) keeps sharing its features while the robot turns, so keys on a bend
#: would be as far apart as on a straight and the path between them cuts the bend's chord.
KEY_MAX_TURN_RAD = math.radians(30.0)


def select_keys(
    frames: Iterable[Frame],
    frontend: Frontend,
    min_shared: int,
    rng: np.random.Generator,
    progress: Callable[[int], None] | None = None,
    share_ratio: float | None = None,
    max_turn_rad: float | None = None,
) -> tuple[KeyImage, ...]:
    """Key images of a teach run by the shared-feature rule (method.md section 4).

    The first frame is a key. Each later frame is related to the current key; when it shares
    fewer than the key's threshold (:attr:`Relation.n_shared`), the frame before it becomes
    the next key, and the frame is related again to that new key. The threshold is
    ``min_shared``; with a ``share_ratio`` (the adaptive rule, e.g. :data:`KEY_SHARE_RATIO`)
    it is lowered in a scene poor in features to ``share_ratio`` times what the first frame
    after the key shares with it, not below :data:`MIN_KEY_SHARED`: a key is then placed where
    half of that is lost, not at every frame. When even the frame right after a key shares
    too few (a sudden change of view), that frame becomes a key itself, with its low count
    recorded in :attr:`KeyImage.shared`. A robot standing still adds no key: its frames keep
    sharing everything with the current key. With ``max_turn_rad`` (e.g. :data:`KEY_MAX_TURN_RAD`)
    a frame whose estimated rotation from the key turns further also counts as sharing too few.

    ``progress(1)`` is called once per frame. Only the key images stay in memory, with the few
    frames whose features are made ahead on a worker thread. ``frames`` is iterated on that
    thread too, ahead of the relations: a lazy source must not draw from ``rng`` (nor share other
    state with the caller), or its draws interleave with RANSAC's at random. The keys have no
    poses (see :func:`build_memory`).
    """
    if min_shared < MIN_MATCHES[frontend.config.estimator]:
        raise ConfigError(
            f"min_shared must be at least {MIN_MATCHES[frontend.config.estimator]} "
            f"(the {frontend.config.estimator} estimator's minimal sample), got {min_shared}"
        )
    keys: list[KeyImage] = []
    key_view: View | None = None
    previous: tuple[Frame, View, int] | None = None  # the last frame that still shared enough
    threshold = min_shared  # of the current key, set by the first frame after it

    def add(frame: Frame, view: View, shared: int) -> View:
        keys.append(KeyImage(len(keys), frame.stamp_ns, view, frame.gray, shared=shared))
        return view

    def shares(view: View, key: View) -> int:
        """The frame's shared count with the key; 0 when it turned more than ``max_turn_rad``."""
        relation = frontend.relate(view, key, rng)
        return 0 if turned_beyond(relation, max_turn_rad) else relation.n_shared

    def first_after_key(shared: int) -> int:
        if share_ratio is None:
            return min_shared
        return min(min_shared, max(MIN_KEY_SHARED, int(share_ratio * shared)))

    # The frames' features do not depend on the keys: they are made on a worker thread, a few
    # frames ahead, while this one relates them (cv2 and numpy release the GIL in their loops).
    for frame, view in prefetched((frame, frontend.view_from_image(frame.gray)) for frame in frames):
        if key_view is None:
            key_view = add(frame, view, 0)
        else:
            shared = shares(view, key_view)
            if previous is None:
                threshold = first_after_key(shared)
            if shared < threshold and previous is not None:
                key_view = add(*previous)
                shared = shares(view, key_view)
                threshold = first_after_key(shared)
            if shared < threshold:
                key_view, previous = add(frame, view, shared), None
            else:
                previous = (frame, view, shared)
        if progress is not None:
            progress(1)
    if key_view is None:
        raise MemoryBuildError("the teach log has no image to build a memory from")
    return tuple(keys)


def turned_beyond(relation: Relation, max_turn_rad: float | None) -> bool:
    """Whether the relation's estimated rotation turns the heading by more than ``max_turn_rad``
    (False without a bound or without geometry)."""
    e = relation.epipolar
    return max_turn_rad is not None and e is not None and abs(pose_angles(e.R_cur_from_target, e.e_c)[0]) > max_turn_rad


def build_memory(
    frames: Iterable[Frame],
    camera: CentralCamera,
    frontend_config: FrontendConfig,
    min_shared: int,
    rng: np.random.Generator,
    progress: Callable[[int], None] | None = None,
    odom: PoseTable | None = None,
    truth: PoseTable | None = None,
    build: Mapping[str, str] | None = None,
    attachments: Mapping[str, bytes] | None = None,
    share_ratio: float | None = None,
    max_turn_rad: float | None = None,
) -> VisualMemory:
    """An images-mode memory of a teach run: :func:`select_keys` under ``frontend_config``,
    the keys' odometry and (simulator) true poses interpolated from the log's tables (a table
    that does not span every key gives no poses).

    Raises MemoryBuildError when the whole run shares enough with its first frame to give a
    single key (``min_shared`` too low for the run, or the robot never moved).
    """
    keys = select_keys(frames, Frontend(camera, frontend_config), min_shared, rng, progress, share_ratio, max_turn_rad)
    if len(keys) < 2:
        raise MemoryBuildError(
            f"the whole teach log shares at least {min_shared} features with its first frame: a single key image "
            "(did the robot move? for a short run, raise the minimum of shared features, --min-shared)"
        )
    stamps = np.array([k.stamp_ns for k in keys], dtype=np.int64)
    odom_poses, true_poses = _poses_at_keys(stamps, odom), _poses_at_keys(stamps, truth)
    keys = tuple(replace(k, odom_pose=o, true_pose=t) for k, o, t in zip(keys, odom_poses, true_poses))
    return VisualMemory(camera, "images", keys, frontend_config, dict(build or {}), attachments=dict(attachments or {}))


def _poses_at_keys(stamps_ns: np.ndarray, table: PoseTable | None) -> list[Pose | None]:
    """Poses of a table at the key stamps; all None without a table or when it misses a key."""
    poses = np.full((len(stamps_ns), 3), np.nan) if table is None else poses_at(stamps_ns, *table)
    if np.isnan(poses).any():
        return [None] * len(stamps_ns)
    return [(float(x), float(z), float(phi)) for x, z, phi in poses]


def poses_at(stamps_ns: np.ndarray, table_stamps_ns: np.ndarray, table_poses: np.ndarray) -> np.ndarray:
    """Poses (M, 3) at ``stamps_ns`` (M,) by linear interpolation of a pose table.

    ``table_stamps_ns`` (K,) ascending, ``table_poses`` (K, 3) (x, z, phi) with phi continuous
    (``np.unwrap`` it first). Rows outside the table's time span are NaN.
    """
    t = np.asarray(stamps_ns, dtype=np.int64)
    ts = np.asarray(table_stamps_ns, dtype=np.int64)
    poses = np.asarray(table_poses, dtype=float).reshape(-1, 3)
    out = np.full((len(t), 3), np.nan)
    if len(ts) == 0:
        return out
    inside = (t >= ts[0]) & (t <= ts[-1])
    # relative to the first stamp: float64 keeps nanoseconds exact over days
    rel, rel_table = (t[inside] - ts[0]).astype(float), (ts - ts[0]).astype(float)
    out[inside] = np.stack([np.interp(rel, rel_table, poses[:, j]) for j in range(3)], axis=1)
    return out
