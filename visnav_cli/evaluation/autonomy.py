"""The long-haul autonomy study (``make autonomy``): repeats by the hundred, each drawing its
path, its start and its faults from its seed, and figures over all the distance driven.

A study (``configs/studies/autonomy.yaml``, :class:`AutonomyStudy`) has a part per mode, each
on a base scenario (camera, memory recipe, profile, controller) and a distance to drive. Run S
of a part draws, from ``default_rng([S, 1])`` (a stream no other draw of the run uses; the
replay's is ``default_rng(S)``) with :func:`draw_run`:

- its path: one of the part's bundled paths, or with ``generated_share`` a generated one
  (:func:`visnav_cli.sim.pathgen.random_path`): a fresh path per run, or with
  ``generated_pool`` N one of N generated paths (so that images-mode runs share the teach log
  and memory of their path);
- its start: ``start_offset`` uniform within +-``start_left_m`` to the side and
  +-``start_heading_deg``, and with ``start_mid_probability`` a start part-way along the path
  (up to ``start_mid_fraction`` of it), where the robot must first find its key;
- its faults (:class:`Fault`): each with its probability, at a level uniform in [0, 1].

:func:`run_distance` measures a run from its file; :func:`aggregate` pools the runs: the
share of the distance driven autonomously (a lost run leaves the rest of its path to a
person), the losses per km with their causes, the pauses, and the lateral RMS and max over the
distance driven autonomously.

The safety envelope (:func:`envelope_exit`): past its first ``ENVELOPE_GRACE_M`` (5 m) of
travel, a run whose true lateral error first exceeds ``ENVELOPE_M`` (0.5 m) is stopped there by
a person, whatever its status says: that point is a loss, the distance up to it is driven
autonomously, the path after its place is left to the person, and the rest of the run does not
count. A start drawn farther off than 0.5 m has those 5 m to join the path. A run that stops
and drives on by itself (a pause, :func:`pauses`) stays autonomous; its pauses are counted.
"""

from __future__ import annotations

import math
import re
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from visnav_cli.errors import ConfigError
from visnav_cli.evaluation.metrics import lateral_errors
from visnav_cli.evaluation.run_file import read_run
from visnav_cli.sim.pathgen import random_path
from visnav_cli.sim.paths import PathSpec, polyline_path

#: The generator streams of a run's draws and of a generated path (after the seed).
DRAW_STREAM, PATH_STREAM = 1, 2


@dataclass(frozen=True)
class Fault:
    """A fault a run may draw: with ``probability``; at level u (uniform in [0, 1]) each
    dotted scenario key of ``keys`` is set to ``at_zero + u (at_full - at_zero)``."""

    name: str
    probability: float
    keys: dict[str, tuple[float, float]]

    def __post_init__(self) -> None:
        if not 0 <= self.probability <= 1:
            raise ConfigError(f"fault {self.name}: probability must be in [0, 1], got {self.probability}")
        if not self.keys:
            raise ConfigError(f"fault {self.name}: no keys")


@dataclass(frozen=True)
class PathChoice:
    """A bundled path a run may draw (preset or file) and its world; ``world`` "": walls
    generated around the path (:func:`visnav_cli.sim.worldgen.corridor_world`)."""

    path: str
    world: str = ""


@dataclass(frozen=True)
class AutonomyPart:
    """One mode's repeats: ``scenario`` the base, ``settings`` dotted scenario keys every run
    sets (``memory_seed``: the runs on one path repeat one memory, as a robot repeats what it
    was taught), ``km`` the distance to drive (at least), the paths and faults drawn from (see
    the module)."""

    name: str
    scenario: str
    km: float
    paths: tuple[PathChoice, ...]
    settings: dict[str, Any] = field(default_factory=dict)
    generated_share: float = 0.5
    generated_pool: int | None = None
    generated_length_m: tuple[float, float] = (30.0, 80.0)
    start_left_m: float = 1.0
    start_heading_deg: float = 20.0
    start_mid_probability: float = 0.0
    start_mid_fraction: float = 0.5
    faults: tuple[Fault, ...] = ()

    def __post_init__(self) -> None:
        if not self.km > 0 or not (self.paths or self.generated_share > 0):
            raise ConfigError(f"part {self.name}: km must be > 0 and there must be a path to draw")
        for name in ("generated_share", "start_mid_probability", "start_mid_fraction"):
            if not 0 <= getattr(self, name) <= 1:
                raise ConfigError(f"part {self.name}: {name} must be in [0, 1], got {getattr(self, name)}")
        if not self.paths and self.generated_share < 1:
            raise ConfigError(f"part {self.name}: without bundled paths generated_share must be 1")
        if self.generated_pool is not None and self.generated_pool < 1:
            raise ConfigError(f"part {self.name}: generated_pool must be >= 1, got {self.generated_pool}")
        if self.start_left_m < 0 or self.start_heading_deg < 0:
            raise ConfigError(f"part {self.name}: the start offsets must be >= 0")


@dataclass(frozen=True)
class AutonomyStudy:
    """A study: its name and parts."""

    name: str
    parts: tuple[AutonomyPart, ...]
    description: str = ""


@dataclass(frozen=True)
class RunDraw:
    """What run ``seed`` drew: ``path`` a bundled choice, or ``generated`` the index of a
    generated path; the start; the faults drawn with their levels; ``settings`` the dotted
    scenario keys they set (start and faults; the path's are the caller's)."""

    seed: int
    path: PathChoice | None
    generated: int | None
    start_offset: tuple[float, float]
    start_fraction: float | None
    faults: dict[str, float]
    settings: dict[str, Any] = field(default_factory=dict)


def generated_path(part: AutonomyPart, index: int) -> PathSpec:
    """Generated path ``index`` of the part (the same for every run that draws it)."""
    rng = np.random.default_rng([index, PATH_STREAM])
    return random_path(rng, part.generated_length_m, name=f"generated-{index}")


def draw_run(part: AutonomyPart, seed: int) -> RunDraw:
    """The path, start and faults of run ``seed`` (see the module), every draw from its own stream."""
    rng = np.random.default_rng([seed, DRAW_STREAM])
    path: PathChoice | None = None
    generated: int | None = None
    if not part.paths or rng.uniform() < part.generated_share:
        generated = seed if part.generated_pool is None else int(rng.integers(part.generated_pool))
    else:
        path = part.paths[int(rng.integers(len(part.paths)))]
    left = float(rng.uniform(-part.start_left_m, part.start_left_m))
    heading = float(rng.uniform(-part.start_heading_deg, part.start_heading_deg))
    settings: dict[str, Any] = {"replay.start_offset": [round(left, 3), round(heading, 2)]}
    fraction = None
    if rng.uniform() < part.start_mid_probability:
        fraction = round(float(rng.uniform(0.0, part.start_mid_fraction)), 3)
        settings["replay.relocalise"] = True
    faults: dict[str, float] = {}
    for fault in part.faults:
        drawn, level = rng.uniform() < fault.probability, round(float(rng.uniform()), 3)
        if drawn:  # both drawn always: a fault's draw never shifts the next one's
            faults[fault.name] = level
            for key, (zero, full) in fault.keys.items():
                settings[key] = round(zero + level * (full - zero), 4)
    return RunDraw(seed, path, generated, (left, heading), fraction, faults, settings)


#: The safety envelope: past its first ENVELOPE_GRACE_M (m) of travel, a run is stopped by a
#: person where its |true lateral error| first exceeds ENVELOPE_M (m) (issue 28, item 7).
ENVELOPE_M, ENVELOPE_GRACE_M = 0.5, 5.0
#: The cause of a loss at the envelope (beside :func:`loss_cause`'s).
ENVELOPE_CAUSE = f"left the {ENVELOPE_M:g} m envelope"


def envelope_exit(
    travelled_m: np.ndarray, lateral_m: np.ndarray, limit_m: float = ENVELOPE_M, grace_m: float = ENVELOPE_GRACE_M
) -> int | None:
    """The first step (index) past the first ``grace_m`` of travel (``travelled_m`` (T,) the true
    distance driven up to each step) whose |``lateral_m``| exceeds ``limit_m``; None if there is none."""
    out = np.flatnonzero((np.asarray(travelled_m) > grace_m) & (np.abs(np.asarray(lateral_m)) > limit_m))
    return int(out[0]) if out.size else None


def pauses(stamp_ns: np.ndarray, v: np.ndarray) -> tuple[int, float]:
    """The stops a run drove on from by itself: each stretch of steps commanding v = 0 that a
    step driving again (v != 0) follows (the stop that ends a run is none). Returns their count
    and their time (s), each from its first stopped step to the step that drives again."""
    stopped = np.asarray(v) == 0
    starts = np.flatnonzero(stopped & ~np.concatenate([[False], stopped[:-1]]))  # the first step of a stop
    ends = np.flatnonzero(~stopped & np.concatenate([[False], stopped[:-1]]))  # the step that drives again
    resumed = starts[: ends.size]  # each stop but a last one the run ends in has its resuming step
    return int(ends.size), float(np.sum(np.asarray(stamp_ns)[ends] - np.asarray(stamp_ns)[resumed])) / 1e9


@dataclass(frozen=True)
class RunDistance:
    """A run measured over its distance: ``driven_m`` the true distance driven, all of it;
    ``envelope_exit_m`` the distance driven where it left the safety envelope (None if it never
    did); ``remaining_m`` the taught path left to a person after a loss (from the envelope
    exit's place on it, else from the last step's; 0 for a completed run inside the envelope);
    ``lateral_sq_m3`` the integral of the squared lateral error over the distance driven
    autonomously (m^2 m), ``lateral_max_m`` its largest magnitude there; ``pauses`` and
    ``paused_s`` the stops it drove on from by itself (:func:`pauses`) in that distance."""

    status: str
    end_reason: str
    driven_m: float
    remaining_m: float
    lateral_sq_m3: float
    lateral_max_m: float
    envelope_exit_m: float | None = None
    pauses: int = 0
    paused_s: float = 0.0

    @property
    def autonomous_m(self) -> float:
        """The distance that counts as driven autonomously: up to the envelope exit, if any."""
        return self.driven_m if self.envelope_exit_m is None else self.envelope_exit_m

    @property
    def lost(self) -> bool:
        """A loss: the run left the envelope, or lost tracking or ran out of time."""
        return self.envelope_exit_m is not None or self.status != "completed"

    @property
    def cause(self) -> str:
        """A loss's cause (:data:`ENVELOPE_CAUSE` or :func:`loss_cause`), "" for none."""
        if self.envelope_exit_m is not None:
            return ENVELOPE_CAUSE
        return loss_cause(self.end_reason) if self.lost else ""


def run_distance(run_file: Path) -> RunDistance:
    """:class:`RunDistance` of the run in ``run_file`` (the lateral errors as the run's summary
    measures them, against its taught path as the file samples it)."""
    run = read_run(run_file)
    xz = run.steps.pose_true[:, :2]
    path = polyline_path(run.taught_xz)
    s_m, lateral = lateral_errors(run.steps, path, run.key_poses_true)
    ds = np.linalg.norm(np.diff(xz, axis=0), axis=1)
    travelled = np.concatenate([[0.0], np.cumsum(ds)])
    exit_at = envelope_exit(travelled, lateral)
    last = len(s_m) - 1 if exit_at is None else exit_at  # the last step that counts
    mid = (lateral[1:] ** 2 + lateral[:-1] ** 2) / 2  # the trapezoid over each step's stretch
    done = (run.summary.completed and exit_at is None) or len(s_m) == 0
    n_pauses, paused_s = pauses(run.steps.stamp_ns[: last + 1], run.steps.v[: last + 1])
    return RunDistance(
        status=run.summary.status,
        end_reason=run.summary.end_reason,
        driven_m=float(travelled[-1]),
        remaining_m=0.0 if done else max(path.length_m - float(s_m[last]), 0.0),
        lateral_sq_m3=float(np.sum((mid * ds)[:last])),
        lateral_max_m=float(np.max(np.abs(lateral[: last + 1]))) if len(lateral) else math.nan,
        envelope_exit_m=None if exit_at is None else float(travelled[exit_at]),
        pauses=n_pauses,
        paused_s=paused_s,
    )


def loss_cause(end_reason: str) -> str:
    """A lost or timed-out run's cause without its numbers: how it ended and why the last step
    did not steer (``tracking lost: too few inliers``)."""
    head, _, rest = end_reason.partition(": ")
    how = re.sub(r" at key .*", "", head)
    why = rest.split("; ")[0].removeprefix("the last step had ").removeprefix("the last step was ")
    return f"{how}: {re.sub(r' [(][^)]*[0-9][^)]*[)]', '', why)}" if why else how


@dataclass(frozen=True)
class Autonomy:
    """A part's runs pooled: runs, completed (and inside the envelope), the true distance
    driven (km, all of it) and the distance driven autonomously (km, up to any envelope exit),
    the path left to a person (km), the autonomous share, the runs that left the envelope,
    losses (lost, timed out or out of the envelope) per km driven autonomously and by cause,
    the pauses (count, per km, time stopped), the lateral RMS and max over the distance driven
    autonomously, and the losses per fault (runs with the fault, losses among them)."""

    runs: int
    completed: int
    driven_km: float
    autonomous_km: float
    remaining_km: float
    share: float
    left_envelope: int
    losses: int
    losses_per_km: float
    causes: dict[str, int]
    pauses: int
    pauses_per_km: float
    paused_s: float
    lateral_rms_m: float
    lateral_max_m: float
    by_fault: dict[str, tuple[int, int]]


def aggregate(distances: list[RunDistance], draws: list[RunDraw], fault_names: list[str]) -> Autonomy:
    """Pool the runs (``distances`` and ``draws`` in the same order)."""
    if not distances or len(distances) != len(draws):
        raise ConfigError("the autonomy figures need one draw per run, and at least one run")
    autonomous = sum(d.autonomous_m for d in distances)
    remaining = sum(d.remaining_m for d in distances)
    lost = [d for d in distances if d.lost]
    n_pauses = sum(d.pauses for d in distances)
    by_fault = {
        name: (
            sum(name in r.faults for r in draws),
            sum(name in r.faults and d.lost for r, d in zip(draws, distances)),
        )
        for name in fault_names
    }
    return Autonomy(
        runs=len(distances),
        completed=len(distances) - len(lost),
        driven_km=sum(d.driven_m for d in distances) / 1000,
        autonomous_km=autonomous / 1000,
        remaining_km=remaining / 1000,
        share=autonomous / (autonomous + remaining) if autonomous + remaining > 0 else math.nan,
        left_envelope=sum(d.envelope_exit_m is not None for d in distances),
        losses=len(lost),
        losses_per_km=len(lost) / (autonomous / 1000) if autonomous > 0 else math.nan,
        causes=dict(Counter(d.cause for d in lost).most_common()),
        pauses=n_pauses,
        pauses_per_km=n_pauses / (autonomous / 1000) if autonomous > 0 else math.nan,
        paused_s=sum(d.paused_s for d in distances),
        lateral_rms_m=math.sqrt(sum(d.lateral_sq_m3 for d in distances) / autonomous) if autonomous > 0 else math.nan,
        lateral_max_m=max((d.lateral_max_m for d in distances), default=math.nan),
        by_fault=by_fault,
    )
