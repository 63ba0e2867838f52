"""The visual memory: key images, their selection, and the a-priori profile of the path.

The learning stage of the paper (sections III-A and III-C; method.md sections 4 and 5):

- :func:`select_keys` picks key images from a teach run by the shared-feature rule: the
  first frame is a key; a later frame becomes the next key when the frame after it would
  share fewer than ``min_shared`` RANSAC-inlier matches with the current key (fewer in a
  scene poor in features).
- :func:`consecutive_epipoles` relates consecutive keys: e_m,i is the current-view epipole
  with key i-1 as the current view and key i as the target (about -kappa d / 2 on an arc of
  curvature kappa with keys d apart; exactly -tan(kappa d / 2)).
- :func:`profile_memory` turns e_m into the velocity profile (12), (13) the replay follows.

The paper's own simulated memory (landmark points, no images) is made by
:func:`visnav_cli.sim.points.points_memory`.

Poses are (x m, z m, phi rad) in the paper's world frame (method.md section 1). Odometry
poses are what a robot knows; ``true_pose`` is simulator truth, kept for metrics and reports
only: nothing here or in the controller steers with it.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field, replace
from typing import Literal

import numpy as np

from visnav_cli.camera import UnifiedCamera
from visnav_cli.control import Profile, ProfileConfig, velocity_profile
from visnav_cli.errors import ConfigError, MemoryBuildError
from visnav_cli.geometry import MIN_MATCHES
from visnav_cli.perception import Frontend, FrontendConfig, View

Mode = Literal["images", "points"]
Pose = tuple[float, float, float]


@dataclass(frozen=True)
class Frame:
    """One teach-run image."""

    stamp_ns: int
    gray: np.ndarray  # (H, W) uint8


#: A pose table of a log: stamps_ns (K,) ascending and poses (K, 3) (x, z, phi), phi continuous.
PoseTable = tuple[np.ndarray, np.ndarray]


@dataclass(frozen=True, eq=False)
class KeyImage:
    """One key image of the memory.

    ``index`` is its position in the memory; ``view`` its features (images mode) or
    projected points (points mode); ``gray`` the image itself (images mode, else None);
    ``odom_pose`` the wheel-odometry pose at ``stamp_ns`` when the log had ``/odom``;
    ``true_pose`` SIMULATOR TRUTH (metrics and reports only; the controller never uses it);
    ``shared`` the matches it shares with the previous key (:attr:`Relation.n_shared`; 0 for
    key 0).
    """

    index: int
    stamp_ns: int
    view: View
    gray: np.ndarray | None = None
    odom_pose: Pose | None = None
    true_pose: Pose | None = None
    shared: int = 0


@dataclass(frozen=True, eq=False)
class VisualMemory:
    """Key images of one camera, how their views were made, and the profile once computed.

    ``frontend`` is the configuration the key views were made with (the replay must use the
    same); ``build`` says how the memory was made (source, rule, seed: descriptive strings);
    ``profile`` / ``profile_config`` come from :func:`profile_memory`; ``attachments`` are the
    source's files (``world.yaml``, ``path.yaml``, ``camera.yaml``) so that a replay can find
    the world.
    """

    camera: UnifiedCamera
    mode: Mode
    keys: tuple[KeyImage, ...]
    frontend: FrontendConfig = field(default_factory=FrontendConfig)
    build: Mapping[str, str] = field(default_factory=dict)
    profile: Profile | None = None
    profile_config: ProfileConfig | None = None
    attachments: Mapping[str, bytes] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.mode not in ("images", "points"):
            raise MemoryBuildError(f"memory mode must be images or points, got {self.mode!r}")
        if len(self.keys) < 2:
            raise MemoryBuildError(f"a visual memory needs at least 2 key images, got {len(self.keys)}")
        if [k.index for k in self.keys] != list(range(len(self.keys))):
            raise MemoryBuildError("key indices must be 0, 1, 2, ... in order")
        if any(k.view.mode != self.mode or (k.gray is None) != (self.mode == "points") for k in self.keys):
            image = "and its image" if self.mode == "images" else "and no image"
            raise MemoryBuildError(f"every key of a {self.mode}-mode memory needs {self.mode}-mode views {image}")
        for name in ("odom_pose", "true_pose"):
            if len({getattr(k, name) is None for k in self.keys}) > 1:
                raise MemoryBuildError(f"every key has an {name} or none has")
        if (self.profile is None) != (self.profile_config is None):
            raise MemoryBuildError("a profile needs its configuration and vice versa")
        if self.profile is not None and self.profile.v.shape != (len(self.keys),):
            raise MemoryBuildError(f"the profile has {self.profile.v.size} entries for {len(self.keys)} keys")

    def __len__(self) -> int:
        return len(self.keys)

    @property
    def stamps_ns(self) -> np.ndarray:
        return np.array([k.stamp_ns for k in self.keys], dtype=np.int64)

    def poses(self, source: Literal["odom", "true"]) -> np.ndarray | None:
        """(n, 3) key poses from odometry or simulator truth; None unless every key has one."""
        poses = [k.odom_pose if source == "odom" else k.true_pose for k in self.keys]
        return None if any(p is None for p in poses) else np.array(poses, dtype=float)

    def spacing_m(self, source: Literal["odom", "true"]) -> np.ndarray | None:
        """(n,) straight-line distance from the previous key (NaN for key 0); None without poses."""
        poses = self.poses(source)
        if poses is None:
            return None
        return np.concatenate([[np.nan], np.linalg.norm(np.diff(poses[:, :2], axis=0), axis=1)])

    def known_spacing(self) -> tuple[np.ndarray, str] | None:
        """The key spacing (n,) m (NaN for key 0) and where it comes from: the wheel odometry, else
        the keys' recorded poses (a teach log's pose topic; a simulation's are the simulator's);
        None without either."""
        sources: tuple[tuple[Literal["odom", "true"], str], ...] = (
            ("odom", "odometry"),
            ("true", "the keys' recorded poses"),
        )
        for source, label in sources:
            spacing = self.spacing_m(source)
            if spacing is not None:
                return spacing, label
        return None

    def make_frontend(self) -> Frontend:
        """The front end the key views were made with."""
        return Frontend(self.camera, self.frontend)


# --------------------------------------------------------------------------- key selection


#: The adaptive key rule (build-memory's default): in a scene poor in features a key's threshold
#: is this share of what the first frame after it shares with it (when that is below min_shared), ...
KEY_SHARE_RATIO = 0.5
#: ... but never below this many matches (a consecutive-key epipole needs them).
MIN_KEY_SHARED = 20


def select_keys(
    frames: Iterable[Frame],
    frontend: Frontend,
    min_shared: int,
    rng: np.random.Generator,
    progress: Callable[[int], None] | None = None,
    share_ratio: float | None = None,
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
    sharing everything with the current key.

    ``progress(1)`` is called once per frame. Only the key images stay in memory. The keys
    have no poses (see :func:`build_memory`).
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

    def first_after_key(shared: int) -> int:
        if share_ratio is None:
            return min_shared
        return min(min_shared, max(MIN_KEY_SHARED, int(share_ratio * shared)))

    for frame in frames:
        view = frontend.view_from_image(frame.gray)
        if key_view is None:
            key_view = add(frame, view, 0)
        else:
            shared = frontend.relate(view, key_view, rng).n_shared
            if previous is None:
                threshold = first_after_key(shared)
            if shared < threshold and previous is not None:
                key_view = add(*previous)
                shared = frontend.relate(view, key_view, rng).n_shared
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


def build_memory(
    frames: Iterable[Frame],
    camera: UnifiedCamera,
    frontend_config: FrontendConfig,
    min_shared: int,
    rng: np.random.Generator,
    progress: Callable[[int], None] | None = None,
    odom: PoseTable | None = None,
    truth: PoseTable | None = None,
    build: Mapping[str, str] | None = None,
    attachments: Mapping[str, bytes] | None = None,
    share_ratio: float | None = None,
) -> VisualMemory:
    """An images-mode memory of a teach run: :func:`select_keys` under ``frontend_config``,
    the keys' odometry and (simulator) true poses interpolated from the log's tables (a table
    that does not span every key gives no poses).

    Raises MemoryBuildError when the whole run shares enough with its first frame to give a
    single key (``min_shared`` too low for the run, or the robot never moved).
    """
    keys = select_keys(frames, Frontend(camera, frontend_config), min_shared, rng, progress, share_ratio)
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


# --------------------------------------------------------------------------- profile (12), (13)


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


# --------------------------------------------------------------------------- points mode
