"""Write ``docs/results.md`` from the outputs of ``make paper`` (never edit that file by hand).

Reads RESULTS/NAME/run.json (``visnav scenario run``), RESULTS/sweeps/NAME/sweep.json and
RESULTS/heldout/NAME/sweep.json (``visnav sweep``), the scenario files' descriptions, and embeds the figures found in
FIGURES/GROUP/*.png. Every target of issue 4 is a row with the measured value and PASS or MISS,
computed from the numbers (a missing run is NOT RUN, which counts as a miss). Usage::

    .venv/bin/python tools/paper_results.py RESULTS [--figures docs/figures] [--scenarios configs/scenarios]
        [-o docs/results.md]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

sys.path.insert(0, str(Path(__file__).resolve().parent))

from performance_doc import machine

from visnav_cli.io.atomic import atomic_path

#: Figure groups: folder under FIGURES, title, the runs overlaid (``make paper`` draws them).
FIGURE_GROUPS = {
    "sim1": (
        "Simulation 1: RT (off the path), RT+, and the centroid and pose baselines",
        ("sim1-rt", "sim1-rtplus", "sim1-centroid", "sim1-pose"),
    ),
    "sim1-noise": ("Simulation 1, RT+ without and with 0.5 px noise", ("sim1-rtplus", "sim1-rtplus-noise")),
    "sim2": (
        "Simulation 2: RT, RT+ and the baselines (random spacing, 0.5 px noise)",
        ("sim2-rt", "sim2-rtplus", "sim2-centroid", "sim2-pose"),
    ),
    "images": (
        "Simulation 1 in images mode (rendered world, fisheye camera)",
        ("sim1-images-rtplus", "sim1-images-rt"),
    ),
    "real": ("The real experiment (Fig. 8) in the simulator: living room, 185 deg fisheye", ("real-living-room",)),
}
FIGURE_FILES = (
    ("top_view.png", "top view"),
    ("velocities.png", "omega and v"),
    ("epipole.png", "e_c against e_d"),
    ("image_error.png", "image error"),
    ("key_errors.png", "lateral error per key"),
)

REPO = Path(__file__).resolve().parents[1]
Runs = dict[str, dict]
Measure = Callable[[Runs], float | None]
#: The noisy run whose driven speed must follow the true path's curvature (formula (12) in the
#: loop, through a memory and views with 0.5 px of noise), on this path.
CURVATURE_RUN, CURVATURE_PATH = "sim1-rtplus-noise", "paper-loop"
#: The paper's real experiment (section IV-B, Fig. 8) in the simulator, on this path.
REAL_RUN, REAL_PATH = "real-living-room", "living-room"
#: The robot has joined the path from the first period its true lateral error is this small (m).
JOIN_M = 0.02


def _field(name: str, field: str) -> Measure:
    return lambda runs: runs[name].get(field) if name in runs else None


def _completed(name: str) -> Measure:
    return lambda runs: (1.0 if runs[name]["status"] == "completed" else 0.0) if name in runs else None


def _passage(name: str, key: int) -> Measure:
    def measure(runs: Runs) -> float | None:
        errors = runs[name]["key_passage_error_m"] if name in runs else []
        return abs(errors[key]) if len(errors) > key and errors[key] is not None else None

    return measure


def _ratio(numerator: str, denominator: str, field: str) -> Measure:
    def measure(runs: Runs) -> float | None:
        if numerator not in runs or denominator not in runs:
            return None
        a, b = runs[numerator][field], runs[denominator][field]
        if a is None or b is None:
            return math.nan  # a run without switches: nothing to compare
        return a / b if b > 0 else math.nan  # no ratio over an exact 0

    return measure


def _curvature(runs: Runs) -> float | None:
    """The least negative correlation of the noisy runs (:func:`load_results`), None (NOT RUN)
    unless every run asked for was measured: the scenario's and each seed's of its sweep."""
    r = runs.get(CURVATURE_RUN, {})
    if "v_curvature_rho" not in r or r["v_curvature_runs"] < r["v_curvature_asked"]:
        return None
    return float(r["v_curvature_rho"])


def _curvature_note(runs: Runs) -> str:
    r = runs.get(CURVATURE_RUN, {})
    if "v_curvature_rho" not in r:
        return ""
    found, asked = r["v_curvature_runs"], r["v_curvature_asked"]
    if found < asked:
        return (
            f" ({found} of the {asked} runs asked: the scenario's and one per seed of its sweep, "
            "which keeps them with visnav sweep --keep-runs)"
        )
    return f" (the least negative of {found} runs)"


def _sensitivity(runs: Runs) -> float | None:
    """RT+'s lateral RMS over RT's in Simulation 2 (long random spacing), over the same ratio in
    Simulation 1 (fixed 1 m spacing, RT on the path): above 1 when RT+ loses more to the spacing."""
    names = ("sim2-rtplus", "sim2-rt", "sim1-rtplus", "sim1-rt-none")
    if not all(n in runs for n in names):
        return None
    a, b, c, d = (runs[n]["lateral_rms_m"] for n in names)
    return (a / b) / (c / d) if min(b, c, d) > 0 else math.nan  # no ratio over an exact 0


@dataclass(frozen=True)
class Target:
    """One target of the issue: ``measure`` of the runs against ``limit`` (at most, or at
    least when ``at_least``); ``unit`` says how the number is shown."""

    claim: str
    runs: tuple[str, ...]
    quantity: str
    measure: Measure
    limit: float
    unit: str
    at_least: bool = False
    note: Callable[[Runs], str] | None = None  # appended to the measured value


TARGETS = (
    Target(
        "Simulation 1, RT+, no noise: lateral RMS",
        ("sim1-rtplus",),
        "lateral RMS",
        _field("sim1-rtplus", "lateral_rms_m"),
        0.015,
        "cm",
    ),
    Target(
        "Simulation 1, RT+, no noise: lateral max",
        ("sim1-rtplus",),
        "lateral max",
        _field("sim1-rtplus", "lateral_max_m"),
        0.06,
        "cm",
    ),
    Target(
        "Simulation 1, RT on the path, no noise: lateral RMS",
        ("sim1-rt-none",),
        "lateral RMS",
        _field("sim1-rt-none", "lateral_rms_m"),
        0.015,
        "cm",
    ),
    Target(
        "RT from the off-path start: within 5 cm of the path by the third key",
        ("sim1-rt",),
        "|lateral error| passing key 2 (the third; key 0 is the start)",
        _passage("sim1-rt", 2),
        0.05,
        "cm",
    ),
    Target(
        "Simulation 1, RT (off-path start), no noise: largest |delta omega| anywhere",
        ("sim1-rt",),
        "max |delta omega| per 0.1 s",
        _field("sim1-rt", "max_domega"),
        0.05,
        "rad/s",
    ),
    Target(
        "Simulation 1, RT on the path, no noise: largest |delta omega| anywhere",
        ("sim1-rt-none",),
        "max |delta omega| per 0.1 s",
        _field("sim1-rt-none", "max_domega"),
        0.05,
        "rad/s",
    ),
    Target(
        "Simulation 1, RT+, no noise: largest |delta omega| anywhere",
        ("sim1-rtplus",),
        "max |delta omega| per 0.1 s",
        _field("sim1-rtplus", "max_domega"),
        0.1,
        "rad/s",
    ),
    Target(
        "Centroid baseline's largest |delta omega| at least 10 times RT's (both anywhere, Simulation 1)",
        ("sim1-centroid", "sim1-rt"),
        "centroid / RT",
        _ratio("sim1-centroid", "sim1-rt", "max_domega"),
        10.0,
        "x",
        True,
    ),
    Target(
        "RT, distance none: |delta omega| at key switches",
        ("sim1-rt-none",),
        "max |delta omega| at switches",
        _field("sim1-rt-none", "max_domega_switch"),
        0.01,
        "rad/s",
    ),
    Target(
        "Simulation 1, 0.5 px noise, RT+: lateral RMS",
        ("sim1-rtplus-noise",),
        "lateral RMS",
        _field("sim1-rtplus-noise", "lateral_rms_m"),
        0.03,
        "cm",
    ),
    Target("Simulation 2, RT: completes", ("sim2-rt",), "completed", _completed("sim2-rt"), 1.0, "yes/no", True),
    Target(
        "Simulation 2, RT: lateral RMS", ("sim2-rt",), "lateral RMS", _field("sim2-rt", "lateral_rms_m"), 0.05, "cm"
    ),
    Target(
        "Simulation 2, RT+: completes", ("sim2-rtplus",), "completed", _completed("sim2-rtplus"), 1.0, "yes/no", True
    ),
    Target(
        "Simulation 2, RT+: lateral RMS",
        ("sim2-rtplus",),
        "lateral RMS",
        _field("sim2-rtplus", "lateral_rms_m"),
        0.05,
        "cm",
    ),
    Target(
        "Paper: RT+ tracks better than RT at fixed spacing (Simulation 1, both on the path)",
        ("sim1-rt-none", "sim1-rtplus"),
        "RT RMS / RT+ RMS",
        _ratio("sim1-rt-none", "sim1-rtplus", "lateral_rms_m"),
        1.0,
        "x",
        True,
    ),
    Target(
        "Paper: RT+ is more sensitive to long random spacing (Simulation 2 against 1)",
        ("sim2-rtplus", "sim2-rt", "sim1-rtplus", "sim1-rt-none"),
        "(RT+ / RT RMS, Sim 2) / (same, Sim 1)",
        _sensitivity,
        1.0,
        "x",
        True,
    ),
    Target(
        "Paper: v follows the curvature in the loop (Simulation 1 with 0.5 px noise, RT+: slower where the "
        "true path ahead bends)",
        (CURVATURE_RUN,),
        "rank correlation of the driven speed with the true path's |curvature| over the next metre",
        _curvature,
        -0.5,
        "rho",
        note=_curvature_note,
    ),
    Target(
        "Images mode, RT+: completes",
        ("sim1-images-rtplus",),
        "completed",
        _completed("sim1-images-rtplus"),
        1.0,
        "yes/no",
        True,
    ),
    Target(
        "Images mode, RT+: lateral RMS",
        ("sim1-images-rtplus",),
        "lateral RMS",
        _field("sim1-images-rtplus", "lateral_rms_m"),
        0.06,
        "cm",
    ),
)
#: Sweep completion target: every seed completes.
SWEEP_COMPLETION = 1.0
SWEEP_SEEDS = 20
#: Sweep targets beyond completion (issue 11): the median over the seeds of the lateral RMS (m)
#: and of the largest |delta omega| anywhere (rad/s), None where the issue sets none.
SWEEP_TARGETS = {
    "sim1-rtplus-noise": (0.03, 0.15),
    "sim1-rt-noise": (0.03, 0.15),
    "sim2-rt": (0.05, None),
    "sim2-rtplus": (0.05, None),
    "heldout-corridor-s": (0.04, None),
    "heldout-room-loop": (0.04, None),
    "heldout-mixed-tight": (0.04, None),
}


def verdict(value: float | None, limit: float, at_least: bool = False) -> str:
    """PASS when the measured ``value`` meets the limit exactly as measured (no rounding),
    MISS otherwise, NOT RUN without a value; NaN never passes."""
    if value is None:
        return "NOT RUN"
    if math.isnan(value):
        return "MISS"
    return "PASS" if (value >= limit if at_least else value <= limit) else "MISS"


def show(value: float | None, unit: str) -> str:
    """A measured number in its unit with the 6 significant digits run.json keeps, so that a
    miss never reads as the limit."""
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "-"
    if unit == "yes/no":
        return "yes" if value >= 1 else "no"
    return f"{100 * value:.6g} cm" if unit == "cm" else f"{value:.6g} {unit}"


def _limit(target: Target) -> str:
    sign = ">=" if target.at_least else "<="
    return "yes" if target.unit == "yes/no" else f"{sign} {show(target.limit, target.unit)}"


def _row(*cells: object) -> str:
    """A markdown table row; a ``|`` inside a cell (as in |d omega|) is escaped."""
    return "| " + " | ".join(str(c).replace("|", "\\|") for c in cells) + " |"


def _cm(value: float | None) -> str:
    return "-" if value is None else f"{100 * value:.2f}"


def _number(value: float | None, digits: int = 4) -> str:
    return "-" if value is None else f"{value:.{digits}g}"


def _ranks(a: np.ndarray) -> np.ndarray:
    """Ranks 0..n-1 of ``a`` (n,), tied values sharing their mean rank."""
    _, tie = np.unique(a, return_inverse=True)
    ranks = np.empty(a.size)
    ranks[np.argsort(a, kind="stable")] = np.arange(a.size)
    return (np.bincount(tie, weights=ranks) / np.bincount(tie))[tie]


def v_curvature_correlation(run_file: Path, path_file: Path, ahead_m: float = 1.0) -> float:
    """Spearman's rank correlation between the speed the robot drove and the true path's
    |curvature|, averaged over the ``ahead_m`` ahead of the robot's true position (what the
    profile (12) should slow down for), over the periods it drove. The speed is the true
    distance covered in each control period over its time, to 1 mm/s (the robot's, after its
    limits and any slip, not the command); the position the period's start, found on the path
    around the keys the step was heading for (:func:`visnav_cli.evaluation.metrics.lateral_errors`).
    The profile reads the memory's epipoles, not the path: a strongly negative value says the
    loop, noise and all, slowed for the curves. NaN without a varying speed to correlate."""
    from visnav_cli.evaluation.metrics import lateral_errors
    from visnav_cli.evaluation.run_file import read_run
    from visnav_cli.io.config import load
    from visnav_cli.sim.paths import PathSpec, build_path

    run = read_run(run_file)
    steps = run.steps
    path = build_path(load(PathSpec, path_file))
    s_m, _ = lateral_errors(steps, path, run.key_poses_true)
    speed = np.linalg.norm(np.diff(steps.pose_true[:, :2], axis=0), axis=1) / (np.diff(steps.stamp_ns) / 1e9)
    # to 1 mm/s, far below the profile's 0.2-0.4 m/s: a chord across a bend is shorter than its arc
    # by parts in 1e5, which the ranks would otherwise read as slowing for it at a constant speed
    speed = np.round(speed, 3)
    at = np.clip(s_m[:-1, None] + np.linspace(0.0, ahead_m, 11), 0.0, path.length_m)
    ahead = np.abs(path.curvature_at(at)).mean(axis=1)
    driving = speed > 0
    if np.count_nonzero(driving) < 3 or np.ptp(speed[driving]) == 0 or np.ptp(ahead[driving]) == 0:
        return math.nan  # no correlation without a drive, and a speed that varies, to measure it on
    return float(np.corrcoef(_ranks(speed[driving]), _ranks(ahead[driving]))[0, 1])


@dataclass(frozen=True)
class RealExperiment:
    """What the paper's Fig. 8 shows, measured on a run started off the path: its status and
    keys reached (of all); the start's
    lateral error; where the robot joins the path (the first period with a true lateral error
    within :data:`JOIN_M`: its time, arc length and target key), None if it never does; the
    RMS and largest |lateral error| from then on; omega's lowest and highest before joining
    (the turns that bring the robot to the path, + is left); after joining, omega's
    Pearson correlation with the path's nominal omega v * curvature at the robot's projection
    (the shape of the path) and with the profile's omega_bar (13) (the nominal computed from
    the memory, the paper's offline nominal), and the largest |omega - v * curvature|; and
    the image error (14) each target key was left with (its steps' last measured one: where
    the robot reached it), in key order, as the paper's Fig. 8(c) plots it per key."""

    status: str
    keys: str
    start_error_m: float
    join_t_s: float | None
    join_s_m: float | None
    join_key: int | None
    rms_after_m: float
    max_after_m: float
    omega_before: tuple[float, float]
    omega_path_corr: float
    omega_bar_corr: float
    omega_path_max_diff: float
    key_image_error_px: tuple[tuple[int, float], ...]


def _corr(a: np.ndarray, b: np.ndarray) -> float:
    ok = np.isfinite(a) & np.isfinite(b)
    if np.count_nonzero(ok) < 3 or np.ptp(a[ok]) == 0 or np.ptp(b[ok]) == 0:
        return math.nan  # nothing varies: no shape to compare
    return float(np.corrcoef(a[ok], b[ok])[0, 1])


def real_experiment(run_file: Path, path_file: Path) -> RealExperiment:
    """:class:`RealExperiment` of the run file against the true path (truth for metrics only)."""
    from visnav_cli.evaluation.metrics import lateral_errors
    from visnav_cli.evaluation.run_file import read_run
    from visnav_cli.io.config import load
    from visnav_cli.sim.paths import PathSpec, build_path

    run = read_run(run_file)
    steps = run.steps
    path = build_path(load(PathSpec, path_file))
    s_m, lateral_m = lateral_errors(steps, path, run.key_poses_true)
    t_s = (steps.stamp_ns - steps.stamp_ns[0]) / 1e9
    close = np.flatnonzero(np.abs(lateral_m) <= JOIN_M)
    j = int(close[0]) if close.size else len(steps)
    before, after = slice(0, j), slice(j, len(steps))
    nominal = steps.v * path.curvature_at(s_m)  # omega = v kappa on the path
    omega_before = steps.omega[before]
    after_e = np.abs(lateral_m[after])
    return RealExperiment(
        status=run.summary.status,
        keys=f"{run.summary.keys_reached}/{run.summary.n_keys}",
        start_error_m=float(lateral_m[0]),
        join_t_s=float(t_s[j]) if close.size else None,
        join_s_m=float(s_m[j]) if close.size else None,
        join_key=int(steps.key_index[j]) if close.size else None,
        rms_after_m=float(np.sqrt(np.mean(after_e**2))) if after_e.size else math.nan,
        max_after_m=float(after_e.max()) if after_e.size else math.nan,
        omega_before=(float(omega_before.min()), float(omega_before.max())) if j else (math.nan, math.nan),
        omega_path_corr=_corr(steps.omega[after], nominal[after]),
        omega_bar_corr=_corr(steps.omega[after], steps.omega_bar[after]),
        omega_path_max_diff=float(np.max(np.abs(steps.omega[after] - nominal[after]))) if after_e.size else math.nan,
        key_image_error_px=tuple(
            (int(k), float(e[np.isfinite(e)][-1]))
            for k in np.unique(steps.key_index)
            if np.isfinite(e := steps.image_error_px[steps.key_index == k]).any()
        ),
    )


def real_section(results: Path) -> list[str]:
    """The section of results.md beside the paper's Fig. 8: :func:`real_experiment` of
    RESULTS/REAL_RUN/run.mcap on :data:`REAL_PATH`, or NOT RUN without it."""
    run_file = results / REAL_RUN / "run.mcap"
    lines = [
        "## The real experiment (Fig. 8), in the simulator",
        "",
        "The paper's section IV-B drives a Pioneer with a 185 deg fisheye (640x480) along a path taught in a "
        "living room, at a constant v = 0.1 m/s with d_min = 0.6 m, RT starting off the path. Here: the "
        f"`{REAL_RUN}` scenario (configs/scenarios/{REAL_RUN}.yaml), rendered images through the "
        "`fisheye185-640x480` preset. Lateral errors are the simulator's truth against the taught path "
        f"(metrics only); the robot has joined the path from the first period within {100 * JOIN_M:.0f} cm of it.",
        "",
    ]
    if not run_file.exists():
        return [*lines, f"NOT RUN (no {run_file.as_posix()}).", ""]
    r = real_experiment(run_file, REPO / "configs" / "paths" / f"{REAL_PATH}.yaml")
    joined = (
        f"after {r.join_t_s:.1f} s, {r.join_s_m:.2f} m along the path (heading for key {r.join_key})"
        if r.join_t_s is not None
        else "never"
    )
    approach = (
        f"before joining, omega goes from {r.omega_before[0]:+.3f} to {r.omega_before[1]:+.3f} rad/s (+: left; "
        f"the start is to the {'left' if r.start_error_m > 0 else 'right'} of the path)"
        if math.isfinite(r.omega_before[0])
        else "it starts on the path"
    )
    return [
        *lines,
        _row("Fig. 8 shows", "this run measures"),
        "|---|---|",
        _row(
            "(a) the robot starts out of the learned path; after some time it reaches the path and follows it closely",
            f"{r.status}, keys {r.keys}; starts {_cm(abs(r.start_error_m))} cm off the path; joins it {joined}; from then on lateral RMS "
            f"{_cm(r.rms_after_m)} cm, max {_cm(r.max_after_m)} cm",
        ),
        _row(
            "(b) the computed omega, and the nominal omega computed offline, agree with the shape of the path",
            f"{approach}; after, its correlation with the path's v * curvature is {_number(r.omega_path_corr, 2)} (largest "
            f"difference {_number(r.omega_path_max_diff, 3)} rad/s) and with the profile's omega_bar (13) "
            f"{_number(r.omega_bar_corr, 2)}",
        ),
        _row(
            "(c) the image error is not reduced while the robot is off the path, and is once it reaches it",
            "image error (14) where each key was reached, px: "
            + ", ".join(
                f"key {k} {_number(e, 2)}" + (" (before joining)" if r.join_key is None or k < r.join_key else "")
                for k, e in r.key_image_error_px
            ),
        ),
        "",
    ]


def curvature_runs(results: Path, sweep: dict | None) -> list[Path]:
    """The run files asked of the noisy scenario, whether they exist or not: its run (``visnav
    scenario run``) and one per seed of its sweep (``sweep``: its sweep.json, None without one:
    seeds 0 to :data:`SWEEP_SEEDS` - 1), RESULTS/sweeps/NAME/runs/seed-N.mcap, which ``visnav
    sweep --keep-runs`` keeps."""
    seeds = sweep["seeds"] if sweep is not None else range(SWEEP_SEEDS)
    kept = results / "sweeps" / CURVATURE_RUN / "runs"
    return [results / CURVATURE_RUN / "run.mcap", *(kept / f"seed-{seed}.mcap" for seed in seeds)]


def load_results(results: Path) -> tuple[Runs, dict[str, dict]]:
    """The run.json of every RESULTS/NAME/ and the sweep.json of every RESULTS/sweeps/NAME/;
    the noisy RT+ run of Simulation 1 also gets ``v_curvature_rho``, the largest (least
    negative) :func:`v_curvature_correlation` of the run files of :func:`curvature_runs` that
    exist (NaN if one has none), ``v_curvature_runs`` their number and ``v_curvature_asked``
    the number asked (at least a sweep of :data:`SWEEP_SEEDS` seeds and the run)."""
    runs = {p.parent.name: json.loads(p.read_text(encoding="utf-8")) for p in sorted(results.glob("*/run.json"))}
    sweeps = {
        p.parent.name: json.loads(p.read_text(encoding="utf-8"))
        for folder in ("sweeps", "heldout")
        for p in sorted((results / folder).glob("*/sweep.json"))
    }
    asked = curvature_runs(results, sweeps.get(CURVATURE_RUN))
    files = [f for f in asked if f.exists()]
    path_file = REPO / "configs" / "paths" / f"{CURVATURE_PATH}.yaml"
    if CURVATURE_RUN in runs and files:
        rhos = [v_curvature_correlation(f, path_file) for f in files]
        runs[CURVATURE_RUN]["v_curvature_rho"] = math.nan if any(map(math.isnan, rhos)) else max(rhos)
        runs[CURVATURE_RUN]["v_curvature_runs"] = len(files)
        runs[CURVATURE_RUN]["v_curvature_asked"] = max(len(asked), 1 + SWEEP_SEEDS)
    return runs, sweeps


def identical_runs(sweep: dict) -> bool:
    """Whether a sweep's runs (two or more) are one run repeated: every figure sweep.json keeps
    of them (status, keys, the lateral and |delta omega| figures, to its 6 significant digits)
    equal, the seed aside."""
    runs = [{k: v for k, v in r.items() if k != "seed"} for r in sweep.get("runs", [])]
    return len(runs) > 1 and all(r == runs[0] for r in runs[1:])


def one_run_label(sweep: dict) -> str:
    return f"1 run: no random draw; {len(sweep['seeds'])} seeds give the same run"


def _sweep_rows(name: str, sweep: dict) -> list[tuple[str, str, str, str, str]]:
    """(claim, scenario, measured, target, verdict) rows of one sweep: completion, then the
    medians of SWEEP_TARGETS; a target measured on fewer seeds than asked is NOT RUN."""
    rate, n = sweep["completion_rate"], len(sweep["seeds"])
    if identical_runs(sweep):
        return _one_run_rows(name, sweep)
    enough = n >= SWEEP_SEEDS
    fewer = f" ({n} seeds, fewer than {SWEEP_SEEDS})" if not enough else ""
    rows = [
        (
            f"{SWEEP_SEEDS} seeds: 100% completion{fewer}",
            name,
            f"{sweep['n_completed']}/{n} completed ({100 * rate:.0f}%)",
            "100%",
            verdict(rate, SWEEP_COMPLETION, at_least=True) if enough else "NOT RUN",
        )
    ]
    rms, domega = SWEEP_TARGETS.get(name, (None, None))
    for field, limit, label, unit in (
        ("lateral_rms_m", rms, "median lateral RMS", "cm"),
        ("max_domega", domega, "median of the largest |delta omega|", "rad/s"),
    ):
        if limit is None:
            continue
        value = sweep["spread"].get(field, {}).get("median")
        rows.append(
            (
                f"{SWEEP_SEEDS} seeds: {label}{fewer}",
                name,
                f"{label}: {show(value, unit)}",
                f"<= {show(limit, unit)}",
                verdict(value, limit) if enough else "NOT RUN",
            )
        )
    return rows


def _one_run_rows(name: str, sweep: dict) -> list[tuple[str, str, str, str, str]]:
    """The rows of a sweep whose seeds change nothing: the one run it is, measured once
    (completes; and the medians of SWEEP_TARGETS, which are that run's figures)."""
    run, label = sweep["runs"][0], one_run_label(sweep)
    done = run["status"] == "completed"
    rows = [(f"{label}: completes", name, run["status"], "completed", "PASS" if done else "MISS")]
    rms, domega = SWEEP_TARGETS.get(name, (None, None))
    for field, limit, quantity, unit in (
        ("lateral_rms_m", rms, "lateral RMS", "cm"),
        ("max_domega", domega, "largest |delta omega|", "rad/s"),
    ):
        if limit is not None:
            value = run.get(field)
            rows.append(
                (
                    f"{label}: {quantity}",
                    name,
                    f"{quantity}: {show(value, unit)}",
                    f"<= {show(limit, unit)}",
                    verdict(value, limit),
                )
            )
    return rows


def _descriptions(scenarios: Path) -> dict[str, str]:
    out = {}
    for path in sorted(scenarios.glob("*.yaml")) + sorted(scenarios.glob("heldout/*.yaml")):
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
        if isinstance(data, dict):
            out[path.stem] = str(data.get("description", ""))
    return out


def render(results: Path, figures: Path, scenarios: Path, output: Path) -> str:
    """The text of results.md; figure links are relative to ``output``'s folder."""
    runs, sweeps = load_results(results)
    descriptions = _descriptions(scenarios)
    lines = [
        "# Results: the paper's experiments",
        "",
        "Generated by `make paper` (`tools/paper_results.py`) from the runs in "
        f"`{results.as_posix()}`; do not edit by hand. Every number is measured by the replay (lateral errors from "
        "the simulator's true pose against the taught path, metrics only); PASS and MISS are computed from the "
        "numbers as measured, not rounded. NOT RUN counts as a miss.",
        "",
        f"Machine: {machine()}.",
        "",
        "## Targets (issues 4 and 11)",
        "",
        _row("target", "scenario", "measured", "target", "result"),
        "|---|---|---|---|---|",
    ]
    verdicts = []
    for t in TARGETS:
        value = t.measure(runs)
        verdicts.append(verdict(value, t.limit, t.at_least))
        measured = f"{t.quantity}: {show(value, t.unit)}" + (t.note(runs) if t.note else "")
        lines.append(_row(t.claim, ", ".join(t.runs), measured, _limit(t), verdicts[-1]))
    for heldout in (False, True):
        if heldout:
            lines += [
                "",
                "## Held-out scenarios (issue 11)",
                "",
                "Paths and worlds no default was chosen on (configs/scenarios/heldout/): RT+ with 0.5 px noise, "
                "landmarks drawn around each path.",
                "",
                _row("target", "scenario", "measured", "target", "result"),
                "|---|---|---|---|---|",
            ]
        for name, sweep in sweeps.items():
            if name.startswith("heldout-") == heldout:
                for row in _sweep_rows(name, sweep):
                    verdicts.append(row[-1])
                    lines.append(_row(*row))
    counts = {v: verdicts.count(v) for v in ("PASS", "MISS", "NOT RUN")}
    lines += [
        "",
        f"**{counts['PASS']} of {len(verdicts)} targets met**; {counts['MISS']} missed, {counts['NOT RUN']} not run.",
        "",
    ]

    lines += [
        "## Runs (seed of the scenario file)",
        "",
        "Lateral errors in cm (mean of |error|, RMS, max); |d omega| the largest change of omega between "
        "consecutive control periods (0.1 s) anywhere, where the guard engages and at key switches (rad/s); "
        "alpha that change over the period (rad/s^2), against the simulated robot's alpha_max of 2 rad/s^2.",
        "",
        _row(
            "scenario",
            "controller",
            "mode",
            "status",
            "keys",
            "mean",
            "RMS",
            "max",
            "at key 2",
            "|d omega| anywhere",
            "at the guard",
            "at switches",
            "max alpha",
            "max |omega|",
            "duration (s)",
        ),
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for name, r in runs.items():
        passage = r["key_passage_error_m"]
        at2 = abs(passage[2]) if len(passage) > 2 and passage[2] is not None else None
        lines.append(
            _row(
                name,
                r["controller"],
                r["mode"],
                r["status"],
                f"{r['keys_reached']}/{r['n_keys']}",
                _cm(r["lateral_mean_m"]),
                _cm(r["lateral_rms_m"]),
                _cm(r["lateral_max_m"]),
                _cm(at2),
                _number(r.get("max_domega")),
                _number(r.get("max_domega_guard")),
                _number(r["max_domega_switch"]),
                _number(r.get("max_alpha_radps2")),
                _number(r["max_abs_omega"]),
                f"{r['duration_s']:.1f}",
            )
        )

    lines += [
        "",
        "## Sweeps over seeds",
        "",
        "Each seed draws its own memory (random spacing, key-point noise) and replay (noise, RANSAC), except "
        "in images mode, where every seed replays one memory (one teach log). Without noise and at fixed "
        "spacing (Simulation 1) the memory is the same for every seed and the points are exact, so the seeds "
        "differ only in RANSAC's draws and may give identical runs: a sweep whose runs all have the same "
        "figures is shown as the one run it is. Spread: median / 90th percentile / max over the seeds.",
        "",
        _row(
            "scenario",
            "seeds",
            "completed",
            "lateral RMS (cm)",
            "lateral max (cm)",
            "|d omega| anywhere (rad/s)",
            "|d omega| at switches (rad/s)",
        ),
        "|---|---|---|---|---|---|---|",
    ]
    for name, s in sweeps.items():
        one = identical_runs(s)

        def spread(field: str, scale: float) -> str:
            v = s["spread"].get(field, {"median": None, "p90": None, "max": None})
            keys = ("median",) if one else ("median", "p90", "max")  # one run: its value
            return " / ".join("-" if v[k] is None else f"{scale * v[k]:.3g}" for k in keys)

        lines.append(
            _row(
                name,
                one_run_label(s) if one else len(s["seeds"]),
                s["runs"][0]["status"] if one else f"{s['n_completed']} ({100 * s['completion_rate']:.0f}%)",
                spread("lateral_rms_m", 100),
                spread("lateral_max_m", 100),
                spread("max_domega", 1),
                spread("max_domega_switch", 1),
            )
        )

    lines += ["", *real_section(results)]
    lines += ["## Figures", ""]
    for group, (title, members) in FIGURE_GROUPS.items():
        folder = figures / group
        present = [(f, label) for f, label in FIGURE_FILES if (folder / f).exists()]
        if not present:
            continue
        lines += [f"### {title}", "", f"Runs: {', '.join(members)}.", ""]
        for name, label in present:
            link = Path(os.path.relpath(folder / name, output.parent)).as_posix()
            lines.append(f"![{group}: {label}]({link})")
        lines.append("")

    lines += ["## Scenarios", "", _row("scenario", "what it runs"), "|---|---|"]
    lines += [_row(name, text) for name, text in descriptions.items()]
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("results", type=Path, help="folder of the scenario runs (out/paper)")
    parser.add_argument("--figures", type=Path, default=Path("docs/figures"))
    parser.add_argument("--scenarios", type=Path, default=Path("configs/scenarios"))
    parser.add_argument("-o", "--output", type=Path, default=Path("docs/results.md"))
    args = parser.parse_args(argv)
    if not args.results.is_dir():
        print(f"paper_results: no results folder {args.results}", file=sys.stderr)
        return 2
    text = render(args.results, args.figures, args.scenarios, args.output)
    with atomic_path(args.output) as tmp:
        tmp.write_text(text, encoding="utf-8")
    print(f"wrote {args.output}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
