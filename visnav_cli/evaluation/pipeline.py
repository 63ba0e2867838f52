"""The pipeline's steps on files, as the commands and the scenarios run them.

- :func:`record_teach`: a teach log of the simulated robot (``visnav simulate teach``);
- :func:`memory_from_log`: the visual memory of a teach log (``visnav build-memory``);
- :func:`scenario_inputs`, :func:`replay_scenario`: a scenario's memory, made once and cached
  under a digest of its recipe, files, seed and visnav's own source (:func:`code_digest`), and
  its closed-loop run (``visnav scenario run`` and ``visnav sweep``);
- :func:`sweep_document`: the content of a sweep's sweep.json;
- :func:`evaluate_log`: a memory evaluated open loop on a recorded repeat run (``visnav evaluate``).

Progress is reported through a ``progress(total, label)`` context manager that yields
``advance(n)``, warnings through a ``warn(line)`` callback, both the caller's to show.
"""

from __future__ import annotations

import functools
import hashlib
import math
from collections.abc import Callable, Iterator
from contextlib import AbstractContextManager, contextmanager, nullcontext, suppress
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any, Literal, cast

import numpy as np

import visnav_cli
from visnav_cli import __version__
from visnav_cli.camera.model import CentralCamera
from visnav_cli.camera.mounting import Mounting, mounting_of, unmounted
from visnav_cli.camera.unified import ray_disagreement_px
from visnav_cli.control.profile import ProfileConfig
from visnav_cli.control.supervisor import ControllerConfig
from visnav_cli.errors import CameraError, ConfigError, VisnavError
from visnav_cli.evaluation.open_loop import OpenLoopResult, evaluate_frames
from visnav_cli.evaluation.replay import ReplayConfig, replay
from visnav_cli.evaluation.run import RunResult, RunSummary
from visnav_cli.evaluation.scenario import (
    SPREAD_FIELDS,
    Scenario,
    SweepStats,
    cache_key,
    make_points_memory,
    run_scenario,
    scenario_world,
)
from visnav_cli.frames import rotation_angle_rad
from visnav_cli.io.atomic import output_folder
from visnav_cli.io.camera_files import MountSpec, load_camera, parse_camera, with_mount
from visnav_cli.io.config import load
from visnav_cli.io.mcap_records import ReadStats
from visnav_cli.io.memory_file import (
    ODOM_TOPIC,
    TRUTH_TOPIC,
    open_teach_log,
    read_memory,
    teach_frames,
    teach_log_mounting,
    write_memory,
)
from visnav_cli.io.pose_files import read_tum_poses
from visnav_cli.io.scene import Scene, load_scene, memory_path_spec, memory_scene, spec_text
from visnav_cli.io.teach_log import ImageEncoding, write_teach_log
from visnav_cli.io.video import is_video, write_video
from visnav_cli.memory.build import KEY_MAX_TURN_RAD, KEY_SHARE_RATIO, MIN_KEY_SHARED, build_memory
from visnav_cli.memory.mount_check import undeclared_mount
from visnav_cli.memory.profiling import D_MIN_PER_SPACING, default_profile_config, profile_memory
from visnav_cli.memory.visual_memory import VisualMemory
from visnav_cli.sim.paths import TaughtPath, build_path
from visnav_cli.sim.points import points_memory
from visnav_cli.sim.robot import RobotConfig
from visnav_cli.sim.teach import TeachConfig, TeachStep, simulate_teach
from visnav_cli.sim.world import WorldSpec
from visnav_cli.sim.worldgen import with_landmarks_around_path
from visnav_cli.vision.features import FeatureConfig, FeatureKind
from visnav_cli.vision.perception import FrontendConfig

Progress = Callable[[int, str], AbstractContextManager[Callable[[int], None]]]

#: Default N_min of the shared-feature rule: keys about 1.0 m apart (0.65-1.4 m, 0.8-1.2 m for
#: 87% of them) on the paper-loop teach log through the fisheye at 10 fps, 0.3 m/s (53 keys, as at
#: the default 4 fps).
DEFAULT_MIN_SHARED = 80
#: The largest median distance (px) at which --camera and the log's own camera are taken to be
#: the same lens (a recalibration moves rays by about a pixel; another camera by tens).
MAX_CAMERA_DISAGREEMENT_PX = 3.0


def _ignore(line: str) -> None:
    """A warning sink that drops every line."""


def no_progress(total: int, label: str) -> AbstractContextManager[Callable[[int], None]]:
    """A :data:`Progress` that shows nothing."""
    return nullcontext(lambda n: None)


# --- teach logs and memories -----------------------------------------------------------------
#: The landmarks of a points-mode memory: the world file's, or drawn around the path.
Landmarks = Literal["world", "around-path"]
#: The camera height of ``visnav simulate memory`` (m): the paper's simulation.
POINTS_CAMERA_HEIGHT_M = 1.0


def simulate_points_memory(
    scene: Scene,
    path_name: str,
    key_spacing: float | tuple[float, float],
    noise_px: float,
    landmarks: Landmarks | None,
    seed: int,
    warn: Callable[[str], None] = _ignore,
) -> VisualMemory:
    """``visnav simulate memory``: the scene's landmarks projected through its camera at key
    positions along its path (:func:`~visnav_cli.sim.points.points_memory`), keys every
    ``key_spacing`` m (or uniform in the (low, high) range), ``noise_px`` px of noise.

    ``landmarks`` None takes the world's own when it has any, else draws them around the path
    (and says so through ``warn``); the memory's world attachment holds the landmarks used.
    ``path_name`` names the path in the memory's build metadata when its file names none.
    Raises ConfigError for ``landmarks="world"`` on a world without landmarks.
    """
    world_spec, path_spec = scene.world, scene.path
    attachments = {name: text.encode("utf-8") for name, text in scene.texts.items()}
    if landmarks == "world" and not world_spec.landmarks:
        raise ConfigError(f"world {world_spec.name!r} has no landmarks: use --landmarks around-path")
    if landmarks is None and not world_spec.landmarks:
        warn(f"world {world_spec.name!r} has no landmarks: drawing them around the path (--landmarks around-path)")
    taught = build_path(path_spec)
    drawn = landmarks == "around-path" or not world_spec.landmarks
    if drawn:
        world_spec = with_landmarks_around_path(world_spec, taught)
        attachments["world.yaml"] = spec_text(world_spec).encode("utf-8")
    build = {
        "source": "simulation",
        "world": world_spec.name,
        "path": path_spec.name or path_name,
        "spacing_m": repr(key_spacing),
        "noise_px": repr(noise_px),
        "seed": str(seed),
        "landmarks": "around-path" if drawn else "world",
        "camera_height_m": repr(POINTS_CAMERA_HEIGHT_M),
    }
    return points_memory(
        world_spec,
        taught,
        scene.camera,
        key_spacing,
        noise_px,
        np.random.default_rng(seed),
        POINTS_CAMERA_HEIGHT_M,
        build=build,
        attachments=attachments,
    )


def profile_with_defaults(
    memory: VisualMemory,
    config: ProfileConfig,
    seed: int,
    d_min_given: bool = True,
    progress: Callable[[int], None] | None = None,
    warn: Callable[[str], None] = _ignore,
) -> tuple[VisualMemory, str]:
    """``visnav profile``: the memory with its velocity profile, RANSAC drawn from ``seed``.

    Without ``d_min_given`` the d_min of ``config`` gives way to the memory's default
    (:func:`~visnav_cli.memory.profiling.default_profile_config`). Returns the memory and a line
    saying how d_min was chosen ("" when given). ``warn`` gets a line where the profile asks for
    more than the simulated robot can do (the replay clips it), and where a given d_min exceeds
    the smallest key spacing.
    """
    how = ""
    spacing, label = memory.known_spacing() or (None, "")
    if not d_min_given:
        default, how = default_profile_config(memory)
        config = replace(config, d_min=default.d_min)
        if spacing is None:  # nothing to time the keys by (a camera-only log)
            warn(
                f"the memory has no odometry or key poses to take its key spacing from: d_min {config.d_min:g} m "
                f"is assumed, and a run is lost where keys are closer than about {config.d_min / D_MIN_PER_SPACING:.2g} m; "
                f"give --d-min ({D_MIN_PER_SPACING:g} x the key spacing)"
            )
    memory = profile_memory(memory, config, memory.make_frontend(), np.random.default_rng(seed), progress)
    profile = memory.profile
    assert profile is not None  # profile_memory's
    robot = RobotConfig()
    if np.max(profile.v) > robot.v_max:
        warn(
            f"v reaches {np.max(profile.v):.2f} m/s, above the simulated robot's v_max {robot.v_max:g} m/s: "
            "the replay clips it; lower --v-max"
        )
    peak = int(np.argmax(np.abs(profile.omega_bar)))
    if abs(profile.omega_bar[peak]) > robot.omega_max:
        warn(
            f"omega_bar reaches {abs(profile.omega_bar[peak]):.2f} rad/s at key {peak}, above the simulated robot's "
            f"omega_max {robot.omega_max:g} rad/s: the replay clips it; lower --v-max or |--k-m|, or raise --d-min"
        )
    if d_min_given and spacing is not None and config.d_min > np.min(spacing[1:]) + 1e-6:  # 1 um: simulated rounding
        warn(f"--d-min {config.d_min:g} m exceeds the smallest key spacing, {np.min(spacing[1:]):.2f} m ({label})")
    return memory, how


def record_teach(
    output: Path,
    scene: Scene,
    path_label: str,
    *,
    fps: float,
    speed_mps: float,
    seed: int,
    image_encoding: ImageEncoding | None,
    image_noise: float,
    offset: tuple[float, float] = (0.0, 0.0),
    progress: Progress = no_progress,
    warn: Callable[[str], None] = _ignore,
) -> tuple[int, TaughtPath]:
    """Drive the simulated robot along the scene's path while its camera records; write the teach
    log (ROS 2 MCAP: images, odometry, truth) to ``output``, or its images alone as a video when
    ``output`` names one (:func:`~visnav_cli.io.video.write_video`). ``path_label`` names the path in the
    log's metadata where its file has no name; ``offset`` (left m, deg) moves the robot off the
    path (a repeat run's log, :class:`~visnav_cli.sim.teach.TeachConfig`); ``image_encoding``
    None: jpeg. A video holds neither the mounting nor the encoding: ``warn`` gets a line for a
    mounted camera and for a given ``image_encoding``. Returns the number of images and the path."""
    if is_video(output):
        if (mounting := unmounted(scene.camera)[1]) is not None:
            warn(
                f"{output} is a video, with no /tf_static or camera.yaml: the camera's mounting is not in it; "
                f"build its memory with --mount {mounting.describe()}"
            )
        if image_encoding is not None:
            warn(f"--image-encoding {image_encoding} does not apply to a video: {output.name} has its own codec")
    image_encoding = image_encoding or "jpeg"
    config = TeachConfig(fps=fps, speed_mps=speed_mps, image_noise_std=image_noise, offset=offset)
    route = build_path(scene.path)
    steps = simulate_teach(scene.world, route, scene.camera, config, np.random.default_rng(seed))
    metadata = {
        "kind": "teach",
        "visnav_version": __version__,
        "world": scene.world.name,
        "path": scene.path.name or path_label,
        "fps": repr(fps),
        "speed_mps": repr(speed_mps),
        "seed": str(seed),
        "image_encoding": image_encoding,
        "camera_height_m": repr(config.camera_height_m),
        "image_noise_std": repr(image_noise),
        **({"offset": ",".join(map(repr, offset))} if offset != (0.0, 0.0) else {}),
    }
    with progress(int(route.length_m * 100), "teach") as advance:

        def tracked() -> Iterator[TeachStep]:
            done = 0
            for step in steps:
                advance(int(step.s_m * 100) - done)
                done = int(step.s_m * 100)
                yield step

        if is_video(output):  # the images alone, at their constant rate
            frames = write_video(output, (step.gray for step in tracked() if step.gray is not None), fps)
        else:
            frames = write_teach_log(
                output, tracked(), scene.camera, config.camera_height_m, image_encoding, scene.texts, metadata
            )
    return frames, route


@dataclass(frozen=True)
class BuiltMemory:
    """A memory built from a teach log, with what the reading found."""

    memory: VisualMemory
    topic: str  # the image topic read
    decoded: int  # frames decoded


def _camera_mismatch(cam: CentralCamera, logged: CentralCamera) -> tuple[bool, float] | None:
    """None when ``logged`` is ``cam``'s lens (the same size, rays within
    :data:`MAX_CAMERA_DISAGREEMENT_PX`; the mountings are not compared); else (whether the sizes
    agree, how far apart the rays are in px, inf for another size)."""
    cam, logged = unmounted(cam)[0], unmounted(logged)[0]
    if (cam.width, cam.height) != (logged.width, logged.height):
        return False, math.inf
    apart = ray_disagreement_px(logged, cam)
    return (True, apart) if apart > MAX_CAMERA_DISAGREEMENT_PX else None


def _check_camera_agrees(cam: CentralCamera, logged: CentralCamera | None, camera: str, teach: Path) -> None:
    """--camera must be the camera the log was recorded with, where the log says which."""
    if logged is None or (mismatch := _camera_mismatch(cam, logged)) is None:
        return
    same_size, apart = mismatch
    if not same_size:
        raise CameraError(
            f"--camera {camera} is {cam.width}x{cam.height}, but {teach} was recorded by a "
            f"{logged.width}x{logged.height} camera (its camera.yaml attachment)"
        )
    raise CameraError(
        f"--camera {camera} is not the camera {teach} was recorded with: it puts the same rays "
        f"{apart:.1f} px from where the log's camera.yaml does (median over the image); omit "
        "--camera to use the log's camera"
    )


def _key_warnings(memory: VisualMemory, min_shared: int, adaptive: bool) -> list[str]:
    """Keys that share fewer features with the previous one than the rule asked for."""
    floor = min(min_shared, MIN_KEY_SHARED) if adaptive else min_shared
    sudden = [k for k in memory.keys[1:] if k.shared < floor]
    lowered = [k for k in memory.keys[1:] if floor <= k.shared < min_shared]
    lines = []
    if sudden:
        worst = min(sudden, key=lambda k: k.shared)
        lower = "" if adaptive else "lower --min-shared or "
        lines.append(
            f"{len(sudden)} key(s) share fewer than {floor} features with the previous one, the fewest "
            f"{worst.shared} (keys {worst.index - 1}-{worst.index}): the view changes faster than the frame rate "
            f"there; {lower}record more frames per metre"
        )
    if lowered:
        worst = min(lowered, key=lambda k: k.shared)
        lines.append(
            f"{len(lowered)} key(s) share fewer than --min-shared {min_shared} features with the previous one, "
            f"the fewest {worst.shared} (keys {worst.index - 1}-{worst.index}): the frames share fewer, so those "
            "keys were placed where half of what the key shared with the next frame was lost"
        )
    return lines


#: A repeat log's mounting this far (deg, any axis) from the memory's is worth a warning.
MOUNT_CHANGE_DEG = 0.5


def warn_mount_change(
    logged: Mounting | None, memory: VisualMemory, repeat: Path, memory_path: Path, warn: Callable[[str], None]
) -> None:
    """A line when the repeat log's transforms (``/tf_static``, Foxglove's) mount the camera otherwise than the memory
    (whose mounting the evaluation uses)."""
    if logged is None:
        return
    kept = mounting_of(memory.camera)
    turn = math.degrees(rotation_angle_rad(kept.rotation.T @ logged.rotation))
    if turn > MOUNT_CHANGE_DEG:
        warn(
            f"{repeat}'s transforms mount the camera at {logged.describe()} (roll, pitch, yaw deg) but "
            f"{memory_path} was built at {kept.describe()}: evaluated with the memory's mounting"
        )


def mount_warnings(memory: VisualMemory, seed: int) -> list[str]:
    """A line when a memory of a level camera (none declared, or ``--mount 0,0,0``) shows a
    mounting in its consecutive keys (:func:`~visnav_cli.memory.mount_check.undeclared_mount`),
    with the option that declares it."""
    if memory.mode != "images" or unmounted(memory.camera)[1] is not None:
        return []
    found = undeclared_mount(memory, np.random.default_rng(seed))
    if found is None:
        return []
    roll = (
        f"is rolled {found.roll_deg:.1f} deg (median of {found.n_turning} key pairs that turn) and "
        if math.isfinite(found.roll_deg)
        else "(its roll unseen: no bend) "
    )
    return [
        f"the camera {roll}looks {found.pitch_deg:.1f} deg down and {found.yaw_deg:.1f} deg left of the robot's "
        f"motion between consecutive keys (median of {found.n_pairs} straight key pairs), but the memory's "
        f"mounting is level: rebuild with --mount {found.mount_text} (and the same inputs)"
    ]


def memory_from_log(
    teach: Path,
    *,
    camera: str | None = None,
    topic: str | None = None,
    fps: float | None = None,
    start_s: float | None = None,
    end_s: float | None = None,
    min_shared: int | None = None,
    features: FeatureKind = "harris-zncc",
    seed: int = 0,
    mount: MountSpec = None,
    progress: Progress = no_progress,
    warn: Callable[[str], None] = _ignore,
) -> BuiltMemory:
    """The visual memory of a teach log: its key images by the shared-feature rule (with
    ``min_shared`` None the adaptive rule from :data:`DEFAULT_MIN_SHARED`), through the log's own
    camera (its camera.yaml attachment) or ``camera`` (a file or preset, checked against the
    log's). The log is in any layout :func:`~visnav_cli.io.memory_file.open_teach_log` reads (``fps``
    for a plain folder of images, ``start_s`` / ``end_s`` to cut a video). The camera's mounting:
    ``mount`` (``--mount``), else the log's ``/tf_static`` (an MCAP log's or a bag's), else the
    camera file's ``T_base_cam`` (also when the log's ``/tf_static`` names the robot but no chain
    to the images' frame; without a ``T_base_cam`` that is a CameraError), else level; without one, a memory whose consecutive keys show a tilt gets a
    warning with the ``--mount`` that fits
    (:func:`~visnav_cli.memory.mount_check.undeclared_mount`). ``warn`` gets the warnings as they
    arise: the camera attachment, the log's damage, the key spacing, the mounting. Raises
    CameraError, ConfigError and the reading's errors."""
    log = open_teach_log(teach, topic, fps, start_s, end_s)
    logged, logged_text = None, log.attachments.get("camera.yaml", b"").decode("utf-8", errors="replace")
    if camera is None:
        if not logged_text:
            note = f"; {log.camera_note}" if log.camera_note else ""
            raise CameraError(f"{teach} has no camera.yaml attachment{note}: pass --camera")
        cam, camera_text = parse_camera(logged_text, f"{teach} (camera.yaml attachment)"), logged_text
    else:
        cam, camera_text = load_camera(camera)
        if logged_text:
            try:
                logged = parse_camera(logged_text, f"{teach} (camera.yaml attachment)")
            except CameraError as error:  # --camera is the way round a broken attachment
                warn(f"{error}; using --camera {camera} unchecked")
        _check_camera_agrees(cam, logged, camera, teach)
    if mount is None:  # the log's /tf_static, when it says
        try:
            mount = teach_log_mounting(log)
        except CameraError as error:  # a broken chain: the camera file's T_base_cam, when it has one
            if unmounted(cam)[1] is None:
                raise CameraError(
                    f"{error}: pass --mount ROLL,PITCH,YAW, or --camera with a file whose T_base_cam mounts it"
                ) from None
    cam, camera_text = with_mount(cam, camera_text, mount, camera or f"{teach} (camera.yaml attachment)")
    stats = ReadStats()
    adaptive = min_shared is None
    n_min = DEFAULT_MIN_SHARED if min_shared is None else min_shared
    build = {
        "source": teach.name,
        "topic": log.topic,
        "min_shared": str(n_min),
        "key_rule": "adaptive" if adaptive else "fixed",
        **({"key_max_turn_deg": f"{math.degrees(KEY_MAX_TURN_RAD):g}"} if adaptive else {}),
        "seed": str(seed),
        **{name: repr(value) for name, value in (("start_s", start_s), ("end_s", end_s)) if value is not None},
        **{f"teach_{k}": v for k, v in log.metadata.get("visnav", {}).items()},
    }
    attachments = {**log.attachments, "camera.yaml": camera_text.encode("utf-8")}
    with progress(log.n_images, "build-memory") as advance:
        memory = build_memory(
            teach_frames(log, stats),
            cam,
            FrontendConfig(features=FeatureConfig(kind=features)),
            n_min,
            np.random.default_rng(seed),
            advance,
            log.odom,
            log.truth,
            build,
            attachments,
            KEY_SHARE_RATIO if adaptive else None,
            KEY_MAX_TURN_RAD if adaptive else None,
        )
    for line in [*stats.warnings(), *_key_warnings(memory, n_min, adaptive), *mount_warnings(memory, seed)]:
        warn(line)
    return BuiltMemory(memory, log.topic, stats.decoded)


# --- scenarios ---------------------------------------------------------------------------------
@functools.cache
def code_digest(package: Path = Path(visnav_cli.__file__).parent) -> str:
    """A digest (16 hex digits) of the package's source files: the cache keys include it, so
    that a changed visnav never reuses a teach log or memory an older one built."""
    digest = hashlib.sha256()
    for source in sorted(package.rglob("*.py")):
        digest.update(source.relative_to(package).as_posix().encode("utf-8") + b"\0" + source.read_bytes())
    return digest.hexdigest()[:16]


def _images_memory(
    scenario: Scenario, scene: Scene, cache: Path, seed: int, progress: Progress, warn: Callable[[str], None]
) -> VisualMemory:
    """The profiled images-mode memory: the teach log and the memory, each cached."""
    recipe, mseed = scenario.images, scenario.memory_seed_for(seed)
    assert recipe is not None  # an images-mode scenario
    teach_key = cache_key(
        "teach",
        scene.texts,
        recipe.fps,
        recipe.speed_mps,
        recipe.image_noise,
        recipe.image_encoding,
        mseed,
        code_digest(),
    )
    teach = cache / f"teach-{teach_key}.mcap"
    if not teach.exists():
        record_teach(
            teach,
            scene,
            scenario.path,
            fps=recipe.fps,
            speed_mps=recipe.speed_mps,
            seed=mseed,
            image_encoding=recipe.image_encoding,
            image_noise=recipe.image_noise,
            progress=progress,
        )
    keys_key = cache_key("keys", teach.name, recipe.min_shared, recipe.features, mseed, code_digest())
    built = cache / f"keys-{keys_key}.mcap"
    if not built.exists():
        made = memory_from_log(
            teach, min_shared=recipe.min_shared, features=recipe.features, seed=mseed, progress=progress, warn=warn
        )
        write_memory(made.memory, built)
    memory = read_memory(built)
    return profile_memory(memory, scenario.profile, memory.make_frontend(), np.random.default_rng(mseed))


def memory_file(scenario: Scenario, scene: Scene, cache: Path, seed: int) -> Path:
    """Where ``cache`` keeps the profiled memory of a run with ``seed``: named by a digest of the
    recipe, the profile, the files, the memory seed and the code (runs that share it share the file)."""
    recipe = scenario.points or scenario.images
    key = cache_key(scenario.mode, recipe, scenario.profile, scene.texts, scenario.memory_seed_for(seed), code_digest())
    return cache / f"memory-{key}.mcap"


def scenario_inputs(
    scenario: Scenario,
    scene: Scene,
    cache: Path,
    seed: int,
    progress: Progress = no_progress,
    warn: Callable[[str], None] = _ignore,
) -> tuple[VisualMemory, WorldSpec, TaughtPath]:
    """The profiled memory of a run with ``seed`` (from the cache, made and cached first when
    it is not there), the world and the taught path; ``warn`` gets the memory building's warnings."""
    path = build_path(scene.path)
    world = scenario_world(scenario, scene.world, path)
    cached = memory_file(scenario, scene, cache, seed)
    if cached.exists():
        return read_memory(cached), world, path
    if scenario.mode == "points":
        attachments = {name: text.encode("utf-8") for name, text in scene.texts.items()}
        memory = make_points_memory(scenario, world, path, scene.camera, seed, attachments)
    else:
        memory = _images_memory(scenario, scene, cache, seed, progress, warn)
    write_memory(memory, cached)
    return read_memory(cached), world, path  # as read back: a cached run replays the same memory


def replay_scenario(
    scenario: Scenario,
    scene: Scene,
    cache: Path,
    seed: int,
    progress: Progress = no_progress,
    warn: Callable[[str], None] = _ignore,
) -> tuple[RunResult, VisualMemory]:
    """One closed-loop run of the scenario with ``seed``, and its memory, from :func:`scenario_inputs`."""
    memory, world, path = scenario_inputs(scenario, scene, cache, seed, progress, warn)
    with progress(len(memory) - 1, f"{scenario.name} seed {seed}") as advance:
        return run_scenario(scenario, memory, world, path, seed, advance), memory


def replay_memory(
    memory: VisualMemory,
    memory_path: Path,
    config: ReplayConfig,
    seed: int,
    world: str | None = None,
    path: str | None = None,
    progress: Progress = no_progress,
    on_image: Callable[[int, np.ndarray], None] | None = None,
    warn: Callable[[str], None] = _ignore,
) -> RunResult:
    """``visnav replay``: one closed-loop run of the memory read from ``memory_path``, in the
    world and against the taught path of :func:`~visnav_cli.io.scene.memory_scene` (``world``
    and ``path`` where given). ``warn`` gets a line before the run when the memory has no
    profile (the replay profiles it with the defaults) and after it for each given world or path
    the memory was not made in. The result's settings name the memory file."""
    world_spec, path_spec, mismatches = memory_scene(memory, memory_path, world, path)
    taught = build_path(path_spec)
    if memory.profile is None:
        p, how = default_profile_config(memory)
        warn(
            f"{memory_path} has no profile: profiling it with the defaults ({how}; v {p.v_min:g} to "
            f"{p.v_max:g} m/s); run 'visnav profile' to choose them"
        )
    with progress(len(memory) - 1, "replay") as advance:
        result, _ = replay(memory, world_spec, taught, config, seed, advance, on_image)
    for line in mismatches:
        warn(line)
    return replace(result, settings={**result.settings, "memory": memory_path.name})


@dataclass(frozen=True)
class EvaluatedLog:
    """An open-loop evaluation of a repeat log, with what the reading found."""

    result: OpenLoopResult
    topic: str  # the image topic read
    n_images: int  # the log's images (the evaluation stops early at the last key or lost tracking)


def evaluate_log(
    memory: VisualMemory,
    memory_path: Path,
    repeat: Path,
    config: ControllerConfig,
    seed: int,
    *,
    poses_file: Path | None = None,
    topic: str | None = None,
    fps: float | None = None,
    start_s: float | None = None,
    end_s: float | None = None,
    progress: Progress = no_progress,
    warn: Callable[[str], None] = _ignore,
) -> EvaluatedLog:
    """``visnav evaluate``: the memory read from ``memory_path`` evaluated open loop on the repeat
    log ``repeat``, in any layout :func:`~visnav_cli.io.memory_file.open_teach_log` reads (``fps`` for a
    plain folder of images, ``start_s`` / ``end_s`` to cut a video) (:func:`~visnav_cli.evaluation.open_loop.evaluate_frames`, every random
    draw from ``seed``). The poses for the metrics: ``poses_file`` (TUM), else the log's
    ``/ground_truth/pose``, else its ``/odom``; the offsets are measured from the memory's
    ``path.yaml``, else the polyline through its key poses. ``warn`` gets a line when the memory
    has no profile, for the log's damage, and when the poses cover none of the images. Raises
    CameraError when the log's camera.yaml is not the memory's camera, and the reading's errors."""
    log = open_teach_log(repeat, topic, fps, start_s, end_s)
    logged_text = log.attachments.get("camera.yaml", b"").decode("utf-8", errors="replace")
    if logged_text and memory.mode == "images":  # (a points memory is refused by the evaluation)
        try:
            logged = parse_camera(logged_text, f"{repeat} (camera.yaml attachment)")
        except CameraError as error:
            warn(f"{error}; its images are taken to be the memory's camera's")
        else:
            cam = memory.camera
            mismatch = _camera_mismatch(cam, logged)
            if mismatch is not None:
                same_size, apart = mismatch
                why = (
                    f"a camera that puts rays {apart:.1f} px from where the memory's does"
                    if same_size
                    else f"a {logged.width}x{logged.height} camera, the memory's keys by a {cam.width}x{cam.height} one"
                )
                raise CameraError(
                    f"{repeat} was recorded by another camera than {memory_path}'s keys ({why}, its camera.yaml "
                    "attachment): evaluate a log of the memory's camera"
                )
    if memory.mode == "images":
        try:
            warn_mount_change(teach_log_mounting(log), memory, repeat, memory_path, warn)
        except CameraError as error:  # the evaluation uses the memory's mounting whatever the log says
            warn(f"{error}: evaluated with the memory's mounting")
    spec = memory_path_spec(memory, memory_path)
    taught = None if spec is None else build_path(spec)
    poses, source = None, ""
    if poses_file is not None:
        poses, source = read_tum_poses(poses_file), poses_file.name
    elif log.truth is not None:
        poses, source = log.truth, TRUTH_TOPIC
    elif log.odom is not None:
        poses, source = log.odom, ODOM_TOPIC
    stats = ReadStats()
    with progress(log.n_images, "evaluate") as advance:
        result = evaluate_frames(
            memory,
            teach_frames(log, stats),
            config,
            np.random.default_rng(seed),
            poses,
            path=taught,
            pose_source=source,
            progress=advance,
            odometry=log.odom,  # the robot's own wheel odometry, never the truth
        )
    if memory.profile is None:
        p, how = default_profile_config(memory)
        warn(
            f"{memory_path} has no profile: evaluated with the default one ({how}; v {p.v_min:g} to "
            f"{p.v_max:g} m/s); run 'visnav profile' to choose them"
        )
    for line in stats.warnings():
        warn(line)
    if poses is not None and result.summary.n_posed == 0:
        warn(f"the poses of {source} cover none of the evaluated images' stamps: no pose metrics")
    run = result.run
    settings = {**run.settings, "memory": memory_path.name, "repeat_log": repeat.name, "seed": str(seed)}
    run = replace(run, summary=replace(run.summary, seed=seed), settings=settings)
    return EvaluatedLog(replace(result, run=run), log.topic, log.n_images)


@contextmanager
def prepared(scenario_file: Path, output: Path, cache: Path | None) -> Iterator[tuple[Scenario, Scene, Path]]:
    """The scenario, its scene and the cache folder (DIR/cache by default), the output and cache
    folders created; a run that fails removes the folders it created that are still empty, so
    that it leaves no output (a memory it cached stays)."""
    scenario = load(Scenario, scenario_file, "scenario file")
    try:
        scene = load_scene(*scenario.scene_files)
    except VisnavError as e:  # a missing or bad world, path or camera: say which scenario names it
        raise type(e)(f"{scenario_file}: {e}") from None
    cache = cache or output / "cache"
    made = [folder for folder in (output, cache) if not folder.exists()]
    try:
        output_folder(output)
        yield scenario, scene, output_folder(cache)
    except BaseException:
        for folder in reversed(made):
            with suppress(OSError):  # not there, or not empty
                folder.rmdir()
        raise


def _plain(value: object) -> object:
    """JSON-ready: floats to 6 significant digits, NaN as null."""
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, float):
        return None if math.isnan(value) else float(f"{value:.6g}")
    return value


def sweep_document(scenario: Scenario, stats: SweepStats, summaries: list[RunSummary]) -> dict[str, Any]:
    """The content of sweep.json (read by tools/paper_results.py)."""
    runs = [
        {
            "seed": s.seed,
            "status": s.status,
            "keys_reached": s.keys_reached,
            "n_keys": s.n_keys,
            **{name: getattr(s, name) for name in SPREAD_FIELDS},
        }
        for s in summaries
    ]
    return cast(  # _plain keeps a dict a dict
        dict[str, Any],
        _plain(
            {
                "scenario": scenario.name,
                "mode": scenario.mode,
                "controller": scenario.replay.controller.kind,
                "seeds": list(stats.seeds),
                "n_completed": stats.n_completed,
                "completion_rate": stats.completion_rate,
                "spread": {name: asdict(spread) for name, spread in stats.spread.items()},
                "runs": runs,
            }
        ),
    )
