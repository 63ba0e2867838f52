"""Open-loop evaluation of a recorded repeat run: which key visnav would be on at every frame of
a log, and which way it would steer (method.md section 9; the controller of sections 6, 7).

:func:`evaluate_frames` takes the frames of a repeat run that something else drove (a real
robot, or ``visnav simulate teach --offset``) and, for every frame,

1. turns the image into a view with the memory's front end; on the first frame it finds the
   first key from that view alone (:func:`~visnav_cli.evaluation.replay.localise`, the replay's
   relocalisation);
2. relates the view to the current target key (:func:`~visnav_cli.evaluation.replay.measure`);
3. steps the controller (:func:`visnav_cli.control.supervisor.step`: the same guard, key
   switching (14) and lost tracking as the closed loop) as if its command moved the robot.

Nothing moves: the robot went where the log went. The controller runs one step per frame, its
period the median interval of the first :data:`PERIOD_FRAMES` frames' stamps (its time
constants are in seconds; its step counts, ``lost_after_steps`` and
``switch_confirm_increments``, count frames). A frame without a usable measurement coasts, for
``coast_max_m``, on the log's own wheel odometry (``/odom``) where it has one: what the robot
measured of its motion between the frames, as the closed loop's odometry is. Otherwise the
controller knows only its own commands (the filtered epipole is predicted with them, the
``ramp`` distance runs on its own v, and without odometry the coast runs on them), so an
open-loop command differs from the one a closed loop gives where the log's motion is not the
command's.
Key recovery and relocalising after a loss are the closed loop's (:mod:`~visnav_cli.evaluation.replay`).
The log's poses, when it has some, are used for the metrics only (:func:`pose_metrics`), never
fed back; the ``oracle`` distance, which would feed them back, is refused.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass, replace
from itertools import chain, islice

import numpy as np

from visnav_cli.control import supervisor
from visnav_cli.control.coast import OdometryStep
from visnav_cli.control.supervisor import ControllerConfig
from visnav_cli.errors import CameraError, ConfigError, McapError
from visnav_cli.evaluation.metrics import key_arc_lengths_on, project_in_windows, summarize
from visnav_cli.evaluation.replay import (
    TAUGHT_PATH_SPACING_M,
    LastUsable,
    end_reason,
    flat_settings,
    localise,
    measure,
    metric_key_poses,
    step_row,
    with_profile,
)
from visnav_cli.evaluation.run import RunResult, StepRecorder, StepTable
from visnav_cli.memory.build import PoseTable, poses_at
from visnav_cli.memory.visual_memory import Frame, VisualMemory
from visnav_cli.sim.paths import TaughtPath, polyline_path
from visnav_cli.sim.robot import RobotConfig

#: The controller's period is the median interval of this many first frames' stamps.
PERIOD_FRAMES = 11
#: The share of frames whose omega turns toward the path counts the frames more than this far
#: along the path from the first frame's place (m) ...
TOWARD_AFTER_M = 1.0
#: ... and at least this far off the path (m): on the path, "toward it" has no side.
TOWARD_MIN_OFFSET_M = 0.05
#: Frame to frame, a pose is looked for on the path this far behind the last frame's place and
#: this far ahead of it plus the distance moved (m).
TRACK_BEHIND_M, TRACK_AHEAD_M = 0.25, 0.25
#: The first frame's place on the path: the earliest stretch within this of the closest (m),
#: so that a run starting where a loop ends starts at the loop's beginning.
FIRST_PLACE_TOLERANCE_M = 0.1


@dataclass(frozen=True, eq=False)
class PoseMetrics:
    """The evaluated frames against the taught path, from the log's poses (metrics only), arrays
    of length T: ``s_m`` the arc length of each frame's place on the path, ``lateral_m`` its
    signed offset from the path (m, + left), ``nearest_key`` the key nearest along the path
    (-1 where the pose is unknown); ``toward`` whether the commanded omega turns toward the path:
    its sign opposite to the offset's; ``toward_bend`` the same against the bend: whether the
    command's arc (curvature omega / v) bends toward the path more than the path's parallel at the
    frame's offset does (curvature kappa / (1 - offset kappa), kappa the path's), which on a
    straight is the sign test and on a bend counts a robot on the inside that turns with the path,
    less than the path does, as turning toward it, and one on the outside that turns less than
    the path as turning away; ``counted`` whether the frame counts in their shares (see
    :data:`TOWARD_AFTER_M`, :data:`TOWARD_MIN_OFFSET_M`; and v > 0). NaN where the log has no
    pose at the frame's stamp."""

    s_m: np.ndarray
    lateral_m: np.ndarray
    nearest_key: np.ndarray
    toward: np.ndarray
    toward_bend: np.ndarray
    counted: np.ndarray


@dataclass(frozen=True)
class OpenLoopSummary:
    """The figures of an open-loop evaluation.

    ``status``: completed (the controller switched past the last key), lost (it would have
    stopped, tracking lost; the frames after are not evaluated) or ended (the log ended first).
    ``n_evaluated`` frames, the controller's ``period_s``, the ``first_key`` relocalisation found,
    ``keys_reached`` as a replay counts them. From the poses (NaN without): ``n_posed`` frames
    with one, the lateral offset's mean |.|, RMS and max |.| (m), the share of the
    ``toward_counted`` frames whose command turns toward the path (:class:`PoseMetrics`:
    ``toward_share`` by the sign of omega, ``toward_share_bend`` against the bend), and the shares of the frames with
    a pose whose key index is the key nearest by pose or the one after it (the target is the key
    ahead: ``key_ahead_share``) and within one of it (``key_within_one_share``).
    """

    status: str
    n_evaluated: int
    n_keys: int
    first_key: int
    keys_reached: int
    period_s: float
    controller: str
    pose_source: str  # where the poses came from ("" without)
    n_posed: int
    lateral_mean_m: float
    lateral_rms_m: float
    lateral_max_m: float
    toward_share: float
    toward_share_bend: float
    toward_counted: int
    key_ahead_share: float
    key_within_one_share: float
    end_reason: str = ""


@dataclass(frozen=True, eq=False)
class OpenLoopResult:
    """An evaluation: ``run`` the frames as a replay's record (one step per frame, ``pose_true``
    the log's pose, NaN without; its summary's lateral errors are the offsets of ``metrics``),
    its ``summary``, and the per-frame ``metrics`` (None without poses or a path)."""

    run: RunResult
    summary: OpenLoopSummary
    metrics: PoseMetrics | None


def track_along(path: TaughtPath, xz: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(s_m (T,), signed lateral offset (T,), + left) of positions (T, 2) visited in order: each
    found near the previous one's place (:data:`TRACK_BEHIND_M`, :data:`TRACK_AHEAD_M`), the
    first on the earliest stretch of path near it (:data:`FIRST_PLACE_TOLERANCE_M`); NaN rows stay
    NaN. Independent of any controller."""
    xz = np.asarray(xz, dtype=float).reshape(-1, 2)
    s, lateral = np.full(len(xz), np.nan), np.full(len(xz), np.nan)
    last: tuple[float, np.ndarray] | None = None
    for i in np.flatnonzero(np.all(np.isfinite(xz), axis=1)):
        if last is None:
            d = np.hypot(path.x_m[::10] - xz[i, 0], path.z_m[::10] - xz[i, 1])
            near = d.min() + FIRST_PLACE_TOLERANCE_M  # the stretch of one pass is at most 2 near long
            low = float(path.s_m[::10][np.argmax(d <= near)])
            high = low + 2 * near
        else:
            moved = float(np.linalg.norm(xz[i] - last[1]))
            low, high = last[0] - TRACK_BEHIND_M, last[0] + TRACK_AHEAD_M + moved
        found, off = project_in_windows(path, xz[i], np.array([low]), np.array([high]))
        s[i], lateral[i] = found[0], off[0]
        last = (s[i], xz[i])
    return s, lateral


def pose_metrics(steps: StepTable, path: TaughtPath, key_poses: np.ndarray) -> PoseMetrics:
    """The metrics of evaluated ``steps`` whose ``pose_true`` holds the log's poses (NaN where
    unknown) against the taught ``path`` and the keys' poses (n, 3)."""
    s, lateral = track_along(path, steps.pose_true[:, :2])
    known = np.isfinite(lateral)
    s_key = key_arc_lengths_on(path, np.asarray(key_poses)[:, :2])
    nearest = np.full(len(steps), -1, dtype=np.int64)
    if s_key is not None:
        nearest[known] = np.argmin(np.abs(s[known, None] - s_key[None, :]), axis=1)
    start = s[known][0] if np.any(known) else math.nan
    kappa = path.curvature_at(np.where(known, s, 0.0))
    inside = 1.0 - lateral * kappa  # > 0 short of the bend's centre
    with np.errstate(invalid="ignore", divide="ignore"):  # NaN where the pose is unknown: compares False
        counted = known & (s - start > TOWARD_AFTER_M) & (np.abs(lateral) >= TOWARD_MIN_OFFSET_M)
        counted &= (steps.v > 0) & (inside > 0)
        toward = steps.omega * lateral < 0
        toward_bend = (steps.omega / steps.v - kappa / inside) * lateral < 0
    return PoseMetrics(s, lateral, nearest, toward & counted, toward_bend & counted, counted)


def _share(flags: np.ndarray) -> float:
    return float(np.mean(flags)) if flags.size else math.nan


def odometry_step(odometry: PoseTable, from_ns: int, to_ns: int) -> OdometryStep | None:
    """The odometry's motion from ``from_ns`` to ``to_ns``: the way along the heading at the
    start (the unicycle (1) heads (-sin phi, cos phi)) and the turn; None outside its stamps."""
    (x0, z0, phi0), (x1, z1, phi1) = poses_at(np.array([from_ns, to_ns]), *odometry)
    if not np.all(np.isfinite([x0, z0, phi0, x1, z1, phi1])):
        return None
    return OdometryStep(float(-math.sin(phi0) * (x1 - x0) + math.cos(phi0) * (z1 - z0)), float(phi1 - phi0))


def evaluate_frames(
    memory: VisualMemory,
    frames: Iterable[Frame],
    config: ControllerConfig,
    rng: np.random.Generator,
    poses: PoseTable | None = None,
    *,
    path: TaughtPath | None = None,
    pose_source: str = "",
    omega_max: float = RobotConfig().omega_max,
    progress: Callable[[int], None] | None = None,
    odometry: PoseTable | None = None,
) -> OpenLoopResult:
    """Evaluate ``memory`` open loop on ``frames`` (a repeat run's images, in time order).

    ``config``: the controller (its period is replaced by the frames', see the module
    docstring); ``rng``: every random draw (the profile of a memory without one, RANSAC);
    ``poses``: the log's pose table (stamps_ns (K,), poses (K, 3) paper frame, phi continuous),
    named by ``pose_source``, for the metrics; ``path``: the taught path the offsets are measured
    from (None: the polyline through the memory's key poses, true else odometry); commands
    saturate at ``omega_max``. ``progress(1)`` after every frame. ``odometry``: the log's wheel
    odometry (stamps_ns (K,), poses (K, 3), phi continuous) that a frame without a usable
    measurement coasts on (:func:`odometry_step`; None, or frames outside it: the commands);
    never the true poses.

    Raises ConfigError for a points-mode memory or the ``oracle`` distance, McapError for fewer
    than 2 frames or stamps that do not increase, CameraError for images of another size than the
    memory's camera.
    """
    if memory.mode != "images":
        raise ConfigError("a points-mode memory has no key images to compare a log's images with")
    if config.distance == "oracle":
        raise ConfigError(
            "distance 'oracle' needs the true distance to the key, which an open-loop evaluation never uses"
        )
    profile_rng, ransac_rng = rng.spawn(2)
    frontend = memory.make_frontend()
    memory, profiled = with_profile(memory, frontend, profile_rng)
    profile = memory.profile
    assert profile is not None  # with_profile's
    frames = iter(frames)
    head = list(islice(frames, PERIOD_FRAMES))
    if len(head) < 2:
        raise McapError(f"an open-loop evaluation needs at least 2 images, the log has {len(head)}")
    intervals = np.diff([f.stamp_ns for f in head])
    if np.any(intervals <= 0):
        k = int(np.argmax(intervals <= 0)) + 1
        raise McapError(f"the log's image stamps do not increase (image {k}): its images are not in time order")
    c = replace(config, control_period_s=float(np.median(intervals)) / 1e9)
    camera = memory.camera
    recorder, last = StepRecorder(), LastUsable()
    state = supervisor.initial_state()
    first_ns = previous_ns = head[0].stamp_ns
    status = "ended"
    for k, frame in enumerate(chain(head, frames)):
        if frame.gray.shape != (camera.height, camera.width):
            raise CameraError(
                f"the log's image {k} is {frame.gray.shape[1]}x{frame.gray.shape[0]}, the memory's camera "
                f"{camera.width}x{camera.height}: evaluate a log of the memory's camera"
            )
        if k >= len(head) and frame.stamp_ns <= previous_ns:  # the head's are checked above
            raise McapError(f"the log's image stamps do not increase (image {k}): its images are not in time order")
        moved = None if odometry is None or k == 0 else odometry_step(odometry, previous_ns, frame.stamp_ns)
        previous_ns = frame.stamp_ns
        view = frontend.view_from_image(frame.gray)
        if k == 0:  # where along the path? from the first view alone
            state = supervisor.initial_state(localise(frontend, view, memory, ransac_rng)[0])
        m = measure(frontend, view, memory.keys[state.key_index], c.kind, ransac_rng)
        state, command, tel = supervisor.step(state, m, profile, c, omega_max=omega_max, odometry=moved)
        recorder.append(step_row(frame.stamp_ns, (math.nan, math.nan, math.nan), command, tel, m))  # poses below
        last.update(tel, frame.stamp_ns - first_ns, m.n_inliers)
        if progress is not None:
            progress(1)
        if state.status in ("completed", "lost"):
            status = state.status
            break
    steps = recorder.table()
    if poses is not None:  # the log's pose at each frame, for the metrics only (never extrapolated)
        steps = replace(steps, pose_true=poses_at(steps.stamp_ns, *poses))
    key_poses = metric_key_poses(memory)
    if path is None and np.all(np.isfinite(key_poses[:, :2])):
        path = polyline_path(key_poses[:, :2], "key poses")
    metrics = None if poses is None or path is None else pose_metrics(steps, path, key_poses)
    lateral = np.full(len(steps), np.nan) if metrics is None else metrics.lateral_m
    run_summary = summarize(steps, path, key_poses, status, c.kind, "images", 0, lateral=lateral)
    at_key, duration_s = int(steps.key_index[-1]), run_summary.duration_s
    if status == "ended":
        reason = f"the log ended at key {at_key} of {len(memory)} after {duration_s:.1f} s"
    else:
        reason = end_reason(status, at_key, len(memory), duration_s, last)
    run_summary = replace(run_summary, end_reason=reason)
    known = np.isfinite(lateral)
    with np.errstate(invalid="ignore"):
        offset = np.abs(lateral[known])
    gap = np.abs(steps.key_index - metrics.nearest_key)[known] if metrics is not None else np.zeros(0)
    ahead = (steps.key_index - metrics.nearest_key)[known] if metrics is not None else np.zeros(0)
    summary = OpenLoopSummary(
        status=status,
        n_evaluated=len(steps),
        n_keys=len(memory),
        first_key=int(steps.key_index[0]),
        keys_reached=run_summary.keys_reached,
        period_s=c.control_period_s,
        controller=c.kind,
        pose_source=pose_source if metrics is not None else "",
        n_posed=int(np.count_nonzero(known)),
        lateral_mean_m=float(np.mean(offset)) if offset.size else math.nan,
        lateral_rms_m=float(np.sqrt(np.mean(offset**2))) if offset.size else math.nan,
        lateral_max_m=float(np.max(offset)) if offset.size else math.nan,
        toward_share=math.nan if metrics is None else _share(metrics.toward[metrics.counted]),
        toward_share_bend=math.nan if metrics is None else _share(metrics.toward_bend[metrics.counted]),
        toward_counted=0 if metrics is None else int(np.count_nonzero(metrics.counted)),
        key_ahead_share=_share((ahead == 0) | (ahead == 1)),
        key_within_one_share=_share(gap <= 1),
        end_reason=reason,
    )
    settings = {
        **flat_settings(c, "controller."),
        "evaluation": "open-loop",
        "first_key": str(summary.first_key),
        "profile": profiled,
        "n_keys": str(len(memory)),
        "poses": summary.pose_source or "none",
        "path": "none" if path is None else path.name,
    }
    taught_xz = np.zeros((0, 2)) if path is None else path.sample(TAUGHT_PATH_SPACING_M)[:, :2]
    return OpenLoopResult(RunResult(steps, run_summary, taught_xz, key_poses, settings), summary, metrics)
