"""The visual memory: its frames, key images and the memory itself (method.md section 4).

Poses are (x m, z m, phi rad) in the paper's world frame (method.md section 1). Odometry
poses are what a robot knows; ``true_pose`` is simulator truth, kept for metrics and reports
only: nothing here or in the controller steers with it.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from visnav_cli.camera.model import CentralCamera
from visnav_cli.control.profile import Profile, ProfileConfig
from visnav_cli.errors import MemoryBuildError
from visnav_cli.vision.perception import Frontend, FrontendConfig, View

Mode = Literal["images", "points"]
Pose = tuple[float, float, float]


@dataclass(frozen=True)
class Frame:
    """One teach-run image."""

    stamp_ns: int
    gray: np.ndarray  # (H, W) uint8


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
    ``profile`` / ``profile_config`` come from :func:`~visnav_cli.memory.profiling.profile_memory`; ``attachments`` are the
    source's files (``world.yaml``, ``path.yaml``, ``camera.yaml``) so that a replay can find
    the world.
    """

    camera: CentralCamera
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
