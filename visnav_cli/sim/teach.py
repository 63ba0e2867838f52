"""The teach run: a driver takes the robot along a path while the camera records.

The driver (pure pursuit on the true pose) stands in for the human operator of the paper's
learning stage, so ground truth is allowed here. The control loop runs at a fixed period and
the camera fires every ``1 / fps`` seconds of simulated time; nothing reads the wall clock.

A run with an ``offset`` (left m, deg) is a repeat run off the taught path: every pose the
driver takes on the path is moved to the left of its heading and turned, rigidly, so the
offset holds along the whole path; the images, the truth and the odometry are the moved
poses', the velocities the driver's.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass, field

import numpy as np

from visnav_cli.camera.model import CentralCamera
from visnav_cli.errors import ConfigError
from visnav_cli.frames import offset_pose
from visnav_cli.sim.driver import DriverConfig, drive
from visnav_cli.sim.paths import TaughtPath
from visnav_cli.sim.render import CAMERA_HEIGHT_M, Renderer
from visnav_cli.sim.robot import RobotConfig
from visnav_cli.sim.world import WorldSpec

#: Period of the simulated control loop and of /odom, /cmd_vel and /ground_truth/pose (20 ms).
CONTROL_PERIOD_NS = 20_000_000


@dataclass(frozen=True)
class TeachConfig:
    """Settings of a teach run: camera rate, driving speed, image formation, and the ``offset``
    from the path (metres to the left, degrees turned left; see the module docstring)."""

    fps: float = 4.0
    speed_mps: float = 0.3
    camera_height_m: float = CAMERA_HEIGHT_M
    image_noise_std: float = 1.0  # grey levels
    gain: float = 1.0
    robot: RobotConfig = field(default_factory=RobotConfig)
    offset: tuple[float, float] = (0.0, 0.0)

    def __post_init__(self) -> None:
        if not 0.0 < self.fps <= 1e9 / CONTROL_PERIOD_NS:
            raise ConfigError(f"fps must be in (0, {1e9 / CONTROL_PERIOD_NS:g}], got {self.fps}")
        if not self.speed_mps > 0:
            raise ConfigError(f"speed must be > 0, got {self.speed_mps}")
        if self.image_noise_std < 0 or self.gain <= 0:
            raise ConfigError("image noise must be >= 0 and gain > 0")
        if len(self.offset) != 2 or not all(math.isfinite(v) for v in self.offset):
            raise ConfigError(f"offset must be two finite numbers (left m, deg), got {self.offset}")


#: Simulated logs start at 2026-01-01T00:00:00Z, so that viewers show a real date (fixed: outputs
#: stay deterministic). A replay's clock starts at its memory's first key stamp.
SIM_EPOCH_NS = 1_767_225_600_000_000_000


@dataclass(frozen=True)
class TeachStep:
    """One control step at ``stamp_ns``: true and odometry poses (x m, z m, phi rad) in the
    paper's frame, the command and the applied velocities (v m/s, omega rad/s), progress
    ``s_m`` along the path, and the camera image (uint8 (H, W)) when a frame was taken."""

    stamp_ns: int
    s_m: float
    pose_true: tuple[float, float, float]
    odom_pose: tuple[float, float, float]
    cmd: tuple[float, float]
    applied: tuple[float, float]
    gray: np.ndarray | None


def simulate_teach(
    world: WorldSpec, path: TaughtPath, camera: CentralCamera, config: TeachConfig, rng: np.random.Generator
) -> Iterator[TeachStep]:
    """Drive ``path`` in ``world`` and record through ``camera``; yields every control step.

    ``rng`` is split into independent streams for the drive and the image noise, so the
    trajectory does not depend on the image settings.
    """
    renderer = Renderer(world, camera, camera_height_m=config.camera_height_m)
    drive_rng, image_rng = rng.spawn(2)
    driver = DriverConfig(speed_mps=config.speed_mps)
    frame_period_ns = int(round(1e9 / config.fps))
    next_frame_ns = 0
    moved = config.offset != (0.0, 0.0)
    for sample in drive(path, config.robot, driver, CONTROL_PERIOD_NS, drive_rng):
        pose_true, odom_pose = sample.pose_true, sample.odom_pose
        if moved:
            pose_true, odom_pose = offset_pose(pose_true, *config.offset), offset_pose(odom_pose, *config.offset)
        gray = None
        if sample.t_ns >= next_frame_ns:
            gray = renderer.render(pose_true, config.gain, config.image_noise_std, image_rng)
            next_frame_ns += frame_period_ns
        yield TeachStep(SIM_EPOCH_NS + sample.t_ns, sample.s_m, pose_true, odom_pose, sample.cmd, sample.applied, gray)
