"""The closed loop of the repeat stage (the paper's sections III-B, III-D, IV-A; method.md 6, 7).

Every control period :func:`replay`

1. renders the robot's current view at its TRUE pose: an image through the memory's camera
   (images mode, :class:`~visnav_cli.sim.render.Renderer`) or the world's landmarks projected
   with Gaussian pixel noise (points mode);
2. turns it into a view with the memory's front end and relates it to the current target key
   (:meth:`Frontend.relate`), which gives the controller's :class:`~visnav_cli.vision.measurement.Measurement`;
3. steps the controller (:func:`visnav_cli.control.supervisor.step`) and drives the simulated robot with
   its command (:func:`visnav_cli.sim.robot.step`);

until the controller completes the last key, loses tracking, or the time runs out. The
controller sees the measurement only; the true pose reaches it solely as the signed distance of
the labelled ``distance="oracle"`` ablation. Placing the robot at its start (by default the first
key's pose; or part-way along the taught path, or off it) is experiment set-up, not feedback;
a robot placed part-way must find where it is from its first view (``relocalise``: the
nearest key image by de-rotated parallax among those sharing many features with it,
:func:`localise`). The true pose is recorded for
the metrics (:mod:`visnav_cli.evaluation.metrics`). Faults (:mod:`visnav_cli.sim.faults`) act on the frames,
the images or points, and the views.
"""

from __future__ import annotations

import math
import time
from array import array
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, fields, is_dataclass, replace
from typing import TYPE_CHECKING, cast

import numpy as np

from visnav_cli.control import recovery, relocalise, supervisor
from visnav_cli.control.coast import OdometryStep
from visnav_cli.control.supervisor import Command, ControllerConfig, Kind, Telemetry
from visnav_cli.errors import ConfigError
from visnav_cli.evaluation.metrics import summarize
from visnav_cli.evaluation.run import RunResult, StepRecorder
from visnav_cli.frames import offset_pose, world2key_pose
from visnav_cli.memory.profiling import default_profile_config, profile_memory
from visnav_cli.memory.visual_memory import KeyImage, Mode, VisualMemory
from visnav_cli.sim import robot as sim_robot
from visnav_cli.sim.faults import FaultConfig, FaultInjector
from visnav_cli.sim.paths import TaughtPath
from visnav_cli.sim.render import Renderer, project_landmarks
from visnav_cli.sim.robot import RobotConfig, RobotState
from visnav_cli.sim.world import WorldSpec
from visnav_cli.vision.measurement import Measurement
from visnav_cli.vision.perception import Frontend, View

if TYPE_CHECKING:
    from _typeshed import DataclassInstance

#: Spacing (m) of the taught path's samples kept in the run record.
TAUGHT_PATH_SPACING_M = 0.05


@dataclass(frozen=True)
class ReplayConfig:
    """How a memory is replayed (the ``replay`` section of a scenario file).

    ``mode`` None: the memory's own (the only one it can be replayed in: an images memory's
    keys are image features, a points memory's keys are landmark ids). ``start`` (x m, z m,
    phi deg) in the paper's frame; None: the first key's pose (true, else odometry).
    ``noise_px``: Gaussian noise (px) on the projected points (points mode);
    ``image_noise_std``: pixel noise (grey levels) of the rendered images (images mode).
    ``max_time_s`` None: 3 times the profile's nominal time (sum of tau) plus 30 s.
    ``camera_height_m`` None: the memory's build information. ``record_images``: hand every
    rendered view to the caller (images mode). ``warn_rms_m``: a run whose lateral RMS
    exceeds this carries a warning in its summary (its status stays what it was).

    Start-up: ``start_at_m`` (instead of ``start``) places the robot on the taught path at that
    arc length (m); ``start_offset`` (left m, deg) then moves it to the left of its heading and
    turns it. ``relocalise``: the first target is the key after the one that best matches the
    first view (:func:`localise`) instead of key 1. ``resume_tries``: once tracking is lost and
    the robot has stopped, it tries (one control period each, this many in the run) to
    relocalise from its view (:func:`relocalise_after_loss`) and resumes from the key found;
    0: a lost run ends. ``faults``: what goes wrong in the loop.
    """

    controller: ControllerConfig = field(default_factory=ControllerConfig)
    mode: Mode | None = None
    start: tuple[float, float, float] | None = None
    noise_px: float = 0.0
    image_noise_std: float = 1.0
    max_time_s: float | None = None
    robot: RobotConfig = field(default_factory=RobotConfig)
    camera_height_m: float | None = None
    record_images: bool = False
    start_at_m: float | None = None
    start_offset: tuple[float, float] = (0.0, 0.0)
    relocalise: bool = False
    resume_tries: int = 5
    faults: FaultConfig = field(default_factory=FaultConfig)
    warn_rms_m: float = 0.10  # a run whose lateral RMS exceeds this says so (RunSummary.warning)

    def __post_init__(self) -> None:
        if self.mode not in (None, "images", "points"):
            raise ConfigError(f"mode must be images or points, got {self.mode!r}")
        for name in ("start", "start_offset"):
            if getattr(self, name) is not None and not np.all(np.isfinite(getattr(self, name))):
                raise ConfigError(f"{name} must be finite, got {getattr(self, name)}")
        if self.start_at_m is not None and self.start is not None:
            raise ConfigError("give start (a pose) or start_at_m (a distance along the path), not both")
        if self.resume_tries < 0:
            raise ConfigError(f"resume_tries must be >= 0, got {self.resume_tries}")
        if self.start_at_m is not None and not 0 <= self.start_at_m < math.inf:
            raise ConfigError(f"start_at_m must be >= 0, got {self.start_at_m}")
        for name in ("noise_px", "image_noise_std"):
            if not 0 <= getattr(self, name) < math.inf:
                raise ConfigError(f"{name} must be >= 0, got {getattr(self, name)}")
        for name in ("max_time_s", "camera_height_m", "warn_rms_m"):
            value = getattr(self, name)
            if value is not None and not 0 < value < math.inf:
                raise ConfigError(f"{name} must be > 0, got {value}")


@dataclass(frozen=True, eq=False)
class Timing:
    """Wall-clock seconds per step (T,): ``render`` (the view), ``perception`` (view + relate),
    ``control`` (controller step + robot). Measured, so never part of the run record. Step 0's
    perception includes the relocalisation, when asked for."""

    render_s: np.ndarray
    perception_s: np.ndarray
    control_s: np.ndarray


def flat_settings(config: DataclassInstance, prefix: str = "") -> dict[str, str]:
    """A config dataclass flattened into dotted keys, values as strings (floats by repr)."""
    out: dict[str, str] = {}
    for f in fields(config):
        value = getattr(config, f.name)
        if is_dataclass(value):
            # a field's value: an instance (is_dataclass also accepts a class)
            out.update(flat_settings(cast("DataclassInstance", value), f"{prefix}{f.name}."))
        else:
            out[f"{prefix}{f.name}"] = "none" if value is None else str(value)
    return out


def _camera_height(memory: VisualMemory, config: ReplayConfig) -> float:
    if config.camera_height_m is not None:
        return config.camera_height_m
    for key in ("camera_height_m", "teach_camera_height_m"):
        if key in memory.build:
            try:
                return float(memory.build[key])
            except ValueError:
                raise ConfigError(f"the memory's {key} is not a number: {memory.build[key]!r}") from None
    raise ConfigError("the memory does not record its camera height: give camera_height_m")


def metric_key_poses(memory: VisualMemory) -> np.ndarray:
    """(n, 3) the keys' true poses, else their odometry poses, else NaN."""
    for source in ("true", "odom"):
        poses = memory.poses(source)
        if poses is not None:
            return poses
    return np.full((len(memory), 3), np.nan)


def _start_pose(memory: VisualMemory, path: TaughtPath, config: ReplayConfig) -> tuple[float, float, float]:
    """The robot's true start: ``start``, the taught path at ``start_at_m`` or the first key's
    pose, moved by ``start_offset`` (left of the heading, turned left)."""
    if config.start is not None:
        x, z, phi_deg = config.start
        pose = np.array([x, z, math.radians(phi_deg)], dtype=float)
    elif config.start_at_m is not None:
        if config.start_at_m > path.length_m:
            raise ConfigError(
                f"start_at_m is {config.start_at_m:g} m but path {path.name!r} is {path.length_m:.2f} m long"
            )
        pose = path.poses_at(np.array([config.start_at_m]))[0]
    else:
        pose = metric_key_poses(memory)[0]
        if not np.all(np.isfinite(pose)):
            raise ConfigError("the memory has no key poses to start from: give a start (x, z, deg)")
    return offset_pose(pose, *config.start_offset)


def localise(frontend: Frontend, view: View, memory: VisualMemory, rng: np.random.Generator) -> tuple[int, np.ndarray]:
    """The first key to head for from ``view``, found from the images alone: the key after the
    one nearest to the view, among the keys that share at least half as many features with it
    as the best one (:attr:`Relation.n_shared`): nearest by de-rotated parallax, which grows
    with the distance between the views (0 for a view taken at the key itself, whose geometry
    is degenerate). Ties go to the earlier key; the last key heads for itself.

    Returns (key index, parallax (n,) rad, inf for keys sharing too few features).
    """
    relations = [frontend.relate(view, key.view, rng) for key in memory.keys]
    shared = np.array([r.n_shared for r in relations])
    parallax = np.array([0.0 if r.epipolar is None else r.parallax_rad for r in relations])
    found = relocalise.next_after_nearest(parallax, shared)
    return min(1, len(memory) - 1) if found is None else found, relocalise.candidate_parallax(parallax, shared)


def relocalise_after_loss(
    frontend: Frontend,
    view: View,
    memory: VisualMemory,
    last_key: int,
    config: ControllerConfig,
    rng: np.random.Generator,
) -> int | None:
    """The key a stopped robot resumes with from ``view`` (:mod:`visnav_cli.control.relocalise`):
    searched around ``last_key``, then in the whole memory; None when no key shares
    ``config.min_inliers`` features with the view or the key found fails the gate."""
    assert memory.profile is not None  # the replay profiles it first
    parallax, shared = np.full(len(memory), np.inf), np.zeros(len(memory), dtype=int)
    for keys in relocalise.search_order(last_key, len(memory)):
        for j in keys:
            r = frontend.relate(view, memory.keys[j].view, rng)
            shared[j], parallax[j] = r.n_shared, (0.0 if r.epipolar is None else r.parallax_rad)
        found = relocalise.next_after_nearest(parallax, shared, config.min_inliers)
        if found is not None and found >= 1:
            m = measure(frontend, view, memory.keys[found], config.kind, rng)
            if supervisor.supports(m, float(memory.profile.e_m[found]), config):
                return found
    return None


def with_profile(memory: VisualMemory, frontend: Frontend, rng: np.random.Generator) -> tuple[VisualMemory, str]:
    """The memory with a profile, and where it came from: its own ("memory"), or, for a memory
    without one, :func:`~visnav_cli.memory.profiling.default_profile_config`'s ("default")."""
    if memory.profile is not None:
        return memory, "memory"
    return profile_memory(memory, default_profile_config(memory)[0], frontend, rng), "default"


def measure(frontend: Frontend, view: View | None, key: KeyImage, kind: Kind, rng: np.random.Generator) -> Measurement:
    """The measurement of one control period: ``view`` related to the target ``key``
    (:meth:`Frontend.relate`); a dropped frame (None) measures nothing. ``kind``: the controller's
    (only the centroid baseline reads the centroid feature)."""
    if view is None:
        return Measurement(n_inliers=0, valid=False)
    return frontend.relate(view, key.view, rng).to_measurement(centroid=kind == "centroid")


def step_row(
    stamp_ns: int,
    pose: tuple[float, float, float],
    command: Command,
    tel: Telemetry,
    m: Measurement,
    recovered: bool = False,
    relocalised: bool = False,
) -> dict[str, object]:
    """One :class:`~visnav_cli.evaluation.run.StepTable` row: a control period's stamp, the pose
    recorded with it, the command, the controller's telemetry and the measurement."""
    return {
        "stamp_ns": stamp_ns,
        "pose_true": pose,
        "v": command.v,
        "omega": command.omega,
        "key_index": tel.key_index,
        "e_c": tel.e_c,
        "e_d": tel.e_d,
        "tracking_error": tel.tracking_error,
        "omega_t": tel.omega_t,
        "omega_bar": tel.omega_bar,
        "image_error_px": m.image_error,
        "derotated_error_rad": m.derotated_error,
        "parallax_rad": m.parallax_rad,
        "n_inliers": m.n_inliers,
        "guard": tel.guard,
        "switched": tel.switched,
        "usable": tel.usable,
        "recovered": recovered,
        "relocalised": relocalised,
    }


def signed_distance(pose: tuple[float, float, float], key_pose: np.ndarray) -> float:
    """The signed d of (5) from simulator truth (the ``oracle`` ablation only): the robot's
    position (x, z) in the key's frame, d = z / cos(psi) = sign(z) sqrt(x^2 + z^2), negative
    while the key is ahead."""
    x, z, _ = (float(v) for v in world2key_pose(pose, key_pose))
    return math.copysign(math.hypot(x, z), z)


def _sensor(
    memory: VisualMemory,
    world: WorldSpec,
    mode: str,
    height: float,
    config: ReplayConfig,
    frontend: Frontend,
    faults: FaultInjector,
    rng: np.random.Generator,
    on_image: Callable[[int, np.ndarray], None] | None,
) -> tuple[Callable[[tuple[float, float, float], int], object], Callable[[object], View]]:
    """(look, to_view): what the camera sees from a true pose at a stamp, and its view, faults
    included.

    Images mode renders, applies the image faults (and hands the image to ``on_image`` when
    recording); points mode projects the landmarks without occlusion (as
    :func:`~visnav_cli.sim.points.points_memory`), hides the occluded ones and adds the pixel noise.
    """
    camera = memory.camera
    if mode == "images":
        renderer = Renderer(world, camera, height)

        def render(pose: tuple[float, float, float], stamp_ns: int) -> np.ndarray:
            if faults.config.on_images:  # the faults act on the light, then the camera adds its noise
                gray = faults.image(renderer.render(pose), stamp_ns, config.image_noise_std, rng)
            else:
                gray = renderer.render(pose, 1.0, config.image_noise_std, rng)
            if config.record_images and on_image is not None:
                on_image(stamp_ns, gray)
            return gray

        return render, lambda gray: faults.view(frontend.view_from_image(gray))

    def project(pose: tuple[float, float, float], stamp_ns: int) -> tuple[np.ndarray, np.ndarray]:
        uv_px, ids, valid = project_landmarks(world, pose, camera, height)
        uv_px, ids = faults.points(uv_px[valid], ids[valid], stamp_ns)
        if config.noise_px > 0:
            uv_px = uv_px + rng.normal(0.0, config.noise_px, uv_px.shape)
        return uv_px, ids

    return project, lambda points: faults.view(frontend.view_from_points(*points))


@dataclass
class LastUsable:
    """What a loop over control periods remembers for :func:`end_reason`."""

    stamp_ns: int | None = None  # the last step whose measurement steered
    n_inliers: int = 0
    unusable: str = ""  # why the latest step did not steer
    weight: float = 1.0  # the guard's weight on the latest step

    def update(self, tel: Telemetry, stamp_ns: int, n_inliers: int) -> None:
        """After the step at ``stamp_ns`` (ns since the start) whose measurement had ``n_inliers``."""
        if tel.status in ("running", "completed") or tel.unusable:  # braking steps measure nothing
            self.unusable, self.weight = tel.unusable, tel.weight
            if tel.usable:
                self.stamp_ns, self.n_inliers = stamp_ns, n_inliers


def end_reason(status: str, key: int, n_keys: int, duration_s: float, last: LastUsable) -> str:
    """Why a run ended lost or on timeout, in one line ("" for a completed run)."""
    if status == "completed":
        return ""
    guard = "latched" if last.weight == 0.0 else "fading" if last.weight < 1.0 else "off"
    seen = (
        "no usable measurement at all"
        if last.stamp_ns is None
        else f"the last usable measurement at {last.stamp_ns / 1e9:.1f} s had {last.n_inliers} inliers"
    )
    why = f"the last step had {last.unusable}" if last.unusable else "the last step was usable"
    head = (
        "tracking lost" if status == "lost" else "time ran out"
    ) + f" at key {key} of {n_keys} after {duration_s:.1f} s"
    return f"{head}: {why}; {seen}; guard {guard}"


def replay(
    memory: VisualMemory,
    world: WorldSpec,
    path: TaughtPath,
    config: ReplayConfig,
    seed: int,
    progress: Callable[[int], None] | None = None,
    on_image: Callable[[int, np.ndarray], None] | None = None,
) -> tuple[RunResult, Timing]:
    """Replay ``memory`` in ``world`` in closed loop; ``path`` is the taught path (metrics only).

    Every random draw (profile, pixel noise, RANSAC, robot, faults) comes from independent
    streams of ``np.random.default_rng(seed)``; the seed is recorded in the summary. A memory without a
    profile is profiled with :func:`~visnav_cli.memory.profiling.default_profile_config`, d_min from its
    key spacing (settings key ``profile`` says which). ``progress(1)`` is called at every key
    reached; ``on_image(stamp_ns, gray)`` receives every rendered view when
    ``config.record_images``. Stamps start at the memory's first key stamp (the teach log's
    epoch).

    Returns the run record and the per-step timing. Raises ConfigError when the mode is not
    the memory's, the camera height or start pose is unknown, ``start_at_m`` is beyond the
    path, the ``oracle`` distance lacks the keys' true poses, or points mode has a world
    without landmarks or is asked for images or image faults.
    """
    mode = config.mode or memory.mode
    if mode != memory.mode:
        kind = "image features" if memory.mode == "images" else "landmark ids"
        raise ConfigError(f"a {memory.mode}-mode memory (its keys are {kind}) cannot be replayed in {mode} mode")
    if mode == "points" and config.record_images:
        raise ConfigError("recording images needs images mode: points mode renders no image")
    if mode == "points" and not world.landmarks:
        raise ConfigError(f"world {world.name!r} has no landmarks: points mode needs some")
    if mode == "points" and config.faults.image_only:
        raise ConfigError(
            f"image faults ({', '.join(config.faults.image_only)}) need images mode: points mode renders no image"
        )
    c = config.controller
    true_keys = memory.poses("true")
    if c.distance == "oracle" and true_keys is None:
        raise ConfigError("distance 'oracle' needs the keys' true poses, and the memory has none")
    profile_rng, sense_rng, ransac_rng, robot_rng, fault_rng, odom_rng = np.random.default_rng(seed).spawn(6)
    frontend = memory.make_frontend()
    memory, profiled = with_profile(memory, frontend, profile_rng)
    profile = memory.profile
    assert profile is not None  # the memory's, or profile_memory's
    height = _camera_height(memory, config)
    faults = FaultInjector(config.faults, memory.camera, fault_rng)
    # The run's clock starts at the memory's first key stamp (the teach log's epoch); the sensing
    # and the faults see the time since the start.
    epoch_ns = int(memory.keys[0].stamp_ns)
    recorded = None if on_image is None else (lambda t_ns, gray: on_image(epoch_ns + t_ns, gray))
    look, to_view = _sensor(memory, world, mode, height, config, frontend, faults, sense_rng, recorded)
    start = _start_pose(memory, path, config)
    max_time_s = config.max_time_s or 3.0 * float(np.sum(profile.tau)) + 30.0
    dt = c.control_period_s
    dt_ns = round(dt * 1e9)
    robot = RobotState(*start)
    state = supervisor.initial_state(1)
    odometry = OdometryStep(0.0, 0.0)  # the wheels' motion over the last period, as the encoders measure it
    recorder, times = StepRecorder(), array("d")  # columns, not per-step objects: a long run keeps its output only
    status, last = "timeout", LastUsable()
    tries_left, lost_at_ns, paused_ns = config.resume_tries, 0, []  # relocalising after a loss
    max_coast_m = 0.0  # the longest stretch of odometry without a usable measurement
    for k in range(math.ceil(max_time_s / dt)):
        stamp_ns = k * dt_ns
        pose = robot.pose
        t0 = time.perf_counter()
        seen = None if k > 0 and faults.dropped() else look(pose, stamp_ns)  # the robot waits for its first frame
        t1 = time.perf_counter()
        view = None if seen is None else to_view(seen)
        if k == 0 and config.relocalise:  # where along the path? from the first view alone
            assert view is not None  # the first frame is never dropped
            state = supervisor.initial_state(localise(frontend, view, memory, ransac_rng)[0])
        resumed = False
        if state.status == "lost":  # stopped, tries left: where is it? (its last key first)
            tries_left -= 1
            found = (
                None if view is None else relocalise_after_loss(frontend, view, memory, state.key_index, c, ransac_rng)
            )
            if found is not None:
                state, resumed = supervisor.initial_state(found), True
                paused_ns.append(stamp_ns - lost_at_ns)
        m = measure(frontend, view, memory.keys[state.key_index], c.kind, ransac_rng)
        t2 = time.perf_counter()
        # ABLATION; the oracle has true_keys (checked above)
        true_d = signed_distance(pose, cast(np.ndarray, true_keys)[state.key_index]) if c.distance == "oracle" else None
        before = state.status
        state, command, tel = supervisor.step(
            state, m, profile, c, true_d=true_d, omega_max=config.robot.omega_max, odometry=odometry
        )
        recovered = False
        if c.recover_ahead and view is not None and recovery.needs_recovery(tel):  # another key, from this view
            assert profile.parallax_m is not None  # Profile.__post_init__ fills it
            tried = recovery.candidate_keys(state.key_index, len(memory), c.recover_ahead)
            found = recovery.best_key(
                [(j, measure(frontend, view, memory.keys[j], c.kind, ransac_rng)) for j in tried],
                profile.e_m,
                profile.parallax_m,
                c,
            )
            if found is not None:
                state, recovered = supervisor.recovered(state, found), True
        if state.status == "lost" and before != "lost":
            lost_at_ns = stamp_ns  # the robot has just stopped
        done = state.status == "completed" or (state.status == "lost" and tries_left <= 0)
        if not done:
            robot = sim_robot.step(robot, (command.v, command.omega), dt, config.robot, robot_rng)
            v_enc, omega_enc = sim_robot.read_encoders(robot, config.robot, odom_rng)
            odometry = OdometryStep(v_enc * dt, omega_enc * dt)
        t3 = time.perf_counter()
        recorder.append(step_row(epoch_ns + stamp_ns, pose, command, tel, m, recovered, resumed))
        times.extend((t1 - t0, t2 - t1, t3 - t2))
        last.update(tel, stamp_ns, m.n_inliers)
        max_coast_m = max(max_coast_m, tel.coast_m)
        if tel.switched and progress is not None:
            progress(1)
        if done:
            status = state.status
            break
    if status == "timeout" and state.status == "lost":  # time ran out while it tried to relocalise
        status = "lost"
    steps = recorder.table()
    key_poses = metric_key_poses(memory)
    summary = summarize(steps, path, key_poses, status, c.kind, mode, seed)
    rms_high = summary.lateral_rms_m > config.warn_rms_m
    summary = replace(
        summary,
        end_reason=end_reason(status, int(steps.key_index[-1]), len(memory), summary.duration_s, last)
        + (
            f"; relocalising failed {failed} time(s)"
            if (failed := config.resume_tries - tries_left - len(paused_ns))
            else ""
        ),
        pauses=len(paused_ns),
        paused_s=sum(paused_ns) / 1e9,
        max_coast_m=max_coast_m,
        warning=f"lateral RMS {100 * summary.lateral_rms_m:.1f} cm, above {100 * config.warn_rms_m:g} cm"
        if rms_high
        else "",
    )
    settings: Mapping[str, str] = {
        **flat_settings(replace(config, mode=mode, max_time_s=max_time_s, camera_height_m=height)),
        "start_pose": ",".join(repr(v) for v in start),
        "first_key": str(int(steps.key_index[0])),
        "seed": str(seed),
        "profile": profiled,
        "n_keys": str(len(memory)),
        "world": world.name,
        "path": path.name,
    }
    result = RunResult(steps, summary, path.sample(TAUGHT_PATH_SPACING_M)[:, :2], key_poses, dict(settings))
    render_s, perception_s, control_s = np.frombuffer(times, dtype=float).reshape(-1, 3).T.copy()
    return result, Timing(render_s, perception_s, control_s)
