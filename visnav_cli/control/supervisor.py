"""The controller's step supervisor, pure functions: one control period from a measurement to a
command with RT (10), RT+ (11) or a baseline, the guard near the key, key switching (14) and
lost tracking. What each does and why is docs/method.md, sections 6 and 7; the profile (12)-(13)
is in :mod:`visnav_cli.control.profile`, the laws in :mod:`visnav_cli.control.laws`, the
baselines in :mod:`visnav_cli.control.baselines`, and what visnav adds around the paper's loop
beside this module: coasting on odometry (:mod:`visnav_cli.control.coast`, inside the step), key
recovery and relocalisation after a loss (:mod:`visnav_cli.control.recovery`,
:mod:`visnav_cli.control.relocalise`, which the replay loop runs with its perception).

Conventions: the unicycle (1), xdot = -v sin(phi), zdot = v cos(phi), phidot = omega, positive
omega turning left (on a left arc e_m < 0 and omega_bar > 0, k_m < 0); ``e_c`` the x coordinate
of the current epipole on the normalised plane (alpha_x = 1) against the current *target* key,
so phi - psi = arctan(e_c) (5); the distance d of (10) SIGNED, d = z / cos(psi), negative while
the robot approaches a key ahead of it (with an unsigned d the feed-forward term has the wrong
sign).

One control period, as the replay loop does it every ``config.control_period_s``::

    m = Measurement(...)                      # matched against key state.key_index
    state, command, telemetry = step(state, m, profile, config)
    # drive the robot with command; stop when state.status in ("completed", "lost")

A step's command always comes from its own measurement and the key it was made against
(``telemetry.key_index``). When that measurement triggers a switch (``telemetry.switched``),
``new_state.key_index`` is the next key and its reference is pending: the next step measures
against it, and its first usable measurement starts the reference (8). ``initial_state(key)``
starts a run the same way: start with the first key *ahead* of the robot (key 1 when the robot
stands at key 0).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Literal

from visnav_cli.control import coast
from visnav_cli.control.baselines import centroid_omega, pose_omega
from visnav_cli.control.laws import carried_reference, smoothstep, tracking_omega
from visnav_cli.control.profile import Profile
from visnav_cli.errors import ConfigError, require
from visnav_cli.vision.measurement import Measurement

Kind = Literal["rt", "rt+", "centroid", "pose"]
Distance = Literal["none", "ramp", "oracle"]
Switching = Literal["image-error", "derotated"]
GuardHold = Literal["heading", "zero"]
Status = Literal["running", "stopping", "completed", "lost"]

_KINDS = ("rt", "rt+", "centroid", "pose")
_DISTANCES = ("none", "ramp", "oracle")
_SWITCHINGS = ("image-error", "derotated")
_GUARD_HOLDS = ("heading", "zero")
#: A guard weight below this is 0 (the guard latches).
_WEIGHT_ZERO = 1e-9


@dataclass(frozen=True)
class ControllerConfig:
    """Controller kind, its options and gains (method.md sections 6, 7)."""

    kind: Kind = "rt+"
    distance: Distance = "none"  # "oracle" is an ABLATION (true d from the caller), never a default
    switching: Switching = "derotated"
    k_t: float = 0.5  # weight of omega_t in RT+ (11)
    # The guard near the key. Its threshold is the largest of: guard_relative times the key's
    # reference parallax (the memory's parallax between the key and the one before it,
    # Profile.parallax_m; the key's first usable live parallax where the memory has none);
    # guard_snr times the inliers' epipolar residual over sqrt(n_inliers), the epipole's own
    # precision (the weight then falls at the fade's rate whatever the ratio); guard_parallax_rad (method.md's absolute form, 0.05 rad
    # there; 0 disables it). Relative by default: the parallax per metre depends on the
    # scene's depth (about 0.07 rad/m for the paper's points 1.5-3.5 m off the path, 0.2 rad/m
    # indoors). The guard does not cut the epipole's law: its weight w falls from 1 to 0 while
    # the parallax falls from guard_fade times the threshold to the threshold, by at most
    # control_period_s / guard_fade_s per step, and never rises again before the switch; the
    # law's omega_t is blended into the guard's own, w omega_t + (1 - w) omega_hold.
    guard_relative: float = 0.25
    guard_snr: float = 5.0
    guard_parallax_rad: float = 0.0
    guard_fade: float = 2.0
    guard_fade_s: float = 1.5
    # Under the guard: omega_hold = k_heading times the heading error to the key (the yaw of the
    # views' best-fit rotation, which needs no baseline), for rt and rt+ ("heading"), or 0 ("zero").
    guard_hold: GuardHold = "heading"
    k_heading: float = 1.5  # 1/s
    epipole_gain: float = 0.5  # the measurement's share in the filtered epipole (1: unfiltered)
    epipole_gate: float = 0.025  # an innovation beyond this pulls the estimate as much as this (inf: no bound)
    hold_fade_s: float = 1.0  # once the guard has latched the hold fades out over this, so that omega_t ends at 0
    control_period_s: float = 0.1
    min_inliers: int = 8
    min_inlier_fraction: float = 0.2  # and at least this share of the matches
    # 1 s at 0.1 s: without coasting (or with nothing to coast on) the loop rides out gaps this long
    lost_after_steps: int = 10
    # Coasting (visnav_cli/control/coast.py): without a usable measurement rt and rt+ steer on the
    # last geometry carried by the odometry for up to this distance (m), then stop; 0: no coasting
    # (omega_t decays and lost_after_steps counts, the behaviour before coasting). 1.5 m: visnav
    # steers by images, so dead reckoning bridges a gap of a few keys at most.
    coast_max_m: float = 1.5
    # Key recovery (visnav_cli/control/recovery.py, run by the loop): a target whose epipole fails the
    # gate is checked against the view with this many next keys and the previous one; 0: no recovery.
    recover_ahead: int = 2
    hold_decay_s: float = 1.0  # on a step without a usable measurement omega_t decays with this time constant
    decel_mps2: float = 0.5
    switch_confirm_increments: int = 2
    # The error-increase switch also needs the parallax to the key at most this share of the key's
    # reference parallax (as the guard's): a switching signal that rises while the key is still
    # about as far as the previous key was is the view changing (occlusion, dropped or starved
    # features), not the key reached. 1: no such condition (a robot beside its key, at a larger
    # share, switches once the key is behind it, "passed").
    switch_parallax_share: float = 0.6
    collapse_fraction: float = 0.3
    ramp_min_distance_m: float = 0.1
    k_centroid: float = 1.0  # 1/s
    k_alpha: float = 5.0  # 1/s
    k_beta: float = -1.5  # 1/s
    max_epipole_deg: float = 60.0

    def __post_init__(self) -> None:
        require(self.kind in _KINDS, "kind", f"one of {', '.join(_KINDS)}", self.kind)
        require(self.distance in _DISTANCES, "distance", f"one of {', '.join(_DISTANCES)}", self.distance)
        require(self.switching in _SWITCHINGS, "switching", f"one of {', '.join(_SWITCHINGS)}", self.switching)
        require(self.guard_hold in _GUARD_HOLDS, "guard_hold", f"one of {', '.join(_GUARD_HOLDS)}", self.guard_hold)
        for name, ok, rule in (
            ("k_t", self.k_t > 0, "> 0"),
            ("guard_relative", 0 <= self.guard_relative < 1, "in [0, 1)"),
            ("guard_snr", self.guard_snr >= 0, ">= 0"),
            ("guard_parallax_rad", self.guard_parallax_rad >= 0, ">= 0"),
            ("guard_fade", 1 < self.guard_fade < math.inf, "> 1"),
            ("guard_fade_s", self.guard_fade_s > 0, "> 0"),
            ("k_heading", self.k_heading >= 0, ">= 0"),
            ("hold_fade_s", self.hold_fade_s > 0, "> 0"),
            ("epipole_gain", 0 < self.epipole_gain <= 1, "in (0, 1]"),
            ("epipole_gate", self.epipole_gate > 0, "> 0"),
            ("control_period_s", self.control_period_s > 0, "> 0"),
            ("min_inliers", self.min_inliers >= 1, ">= 1"),
            ("min_inlier_fraction", 0 <= self.min_inlier_fraction < 1, "in [0, 1)"),
            ("lost_after_steps", self.lost_after_steps >= 1, ">= 1"),
            ("coast_max_m", 0 <= self.coast_max_m < math.inf, ">= 0 and finite"),
            ("recover_ahead", self.recover_ahead >= 0, ">= 0"),
            ("hold_decay_s", self.hold_decay_s > 0, "> 0"),
            ("decel_mps2", self.decel_mps2 > 0, "> 0"),
            ("switch_confirm_increments", self.switch_confirm_increments >= 1, ">= 1"),
            ("switch_parallax_share", 0 < self.switch_parallax_share <= 1, "in (0, 1]"),
            ("collapse_fraction", 0 <= self.collapse_fraction < 1, "in [0, 1)"),
            ("ramp_min_distance_m", self.ramp_min_distance_m > 0, "> 0"),
            ("k_centroid", self.k_centroid > 0, "> 0"),
            ("k_alpha", self.k_alpha > 0, "> 0"),
            ("k_beta", self.k_beta <= 0, "<= 0"),
            ("max_epipole_deg", 0 < self.max_epipole_deg <= 90, "in (0, 90]"),
        ):
            require(ok, name, rule, getattr(self, name))


@dataclass(frozen=True)
class Command:
    v: float  # m/s
    omega: float  # rad/s


@dataclass(frozen=True)
class ControllerState:
    """Everything the controller remembers between steps (see ``initial_state``)."""

    key_index: int  # the target key of the next measurement
    ref_step: int | None = None  # steps since the reference started; None: pending restart
    e_c0: float = math.nan  # e_c(0) of the reference (8)
    reference_from_memory: bool = False  # the reference started at the memory's e_m, no plausible epipole yet
    errors: tuple[float, ...] = ()  # last switching-signal values for this key
    error_periods: tuple[int, ...] = ()  # periods from the usable step before each of errors (coasting only)
    peak_inliers: int = 0  # largest usable inlier count for this key
    weight: float = 1.0  # the epipole's weight w: 1 far from the key, 0 under the guard (latched till the switch)
    hold_weight: float = 1.0  # the heading hold's weight: falls from 1 to 0 once the guard has latched
    parallax0: float = math.nan  # parallax of the first usable measurement against this key
    lost_steps: int = 0  # consecutive non-usable steps
    v: float = 0.0  # last command
    omega: float = 0.0
    omega_t: float = 0.0  # last omega_t (decays over steps without a usable measurement)
    e_c_hat: float = math.nan  # the filtered epipole (see _filtered_epipole)
    law: float = 0.0  # the last omega_t of (10) alone, before the guard's blend
    carry: float = 0.0  # rad/s, omega_t at the switch to this key: the reference starts with it
    law_held: bool = False  # the guard's fade began after the law had steered: while w falls the law holds
    heading_hat: float = math.nan  # the heading error to the key, the last measured, carried by odometry
    key_odom_m: float = 0.0  # odometry distance (m) since the switch to this key (coasting only)
    range_hat: float = math.nan  # the key's estimated distance (m), carried by odometry (coasting only)
    coast_m: float = 0.0  # odometry distance (m) since the last usable measurement
    status: Status = "running"

    @property
    def guard(self) -> bool:
        """Whether the guard has latched: the epipole no longer steers before the switch."""
        return self.weight == 0.0


def initial_state(key_index: int = 1) -> ControllerState:
    """State before the first measurement, targeting ``key_index`` with a pending reference."""
    return ControllerState(key_index=key_index)


@dataclass(frozen=True)
class Telemetry:
    """One step's values for the run record; NaN where not applicable."""

    key_index: int  # the key this step's measurement was made against
    t_ref_s: float  # time on the reference (8)
    e_c: float
    e_d: float
    de_d_dt: float
    tracking_error: float  # zeta = e_c - e_d (6)
    omega_t: float
    omega_bar: float
    distance_m: float  # signed d used in (10); NaN with distance "none"
    v: float
    omega: float
    usable: bool
    guard: bool  # the guard acts: the epipole's weight is below 1
    weight: float  # the epipole's weight w in the blend of omega_t
    switched: bool
    switch_reason: str  # "", "error-increase", "collapse", "passed"
    status: Status
    lost_steps: int
    unusable: str = ""  # why the step's measurement did not steer, in words ("" when usable)
    coast_m: float = 0.0  # odometry distance (m) since the last usable measurement
    gated: str = ""  # "behind" or "implausible": the key's epipole failed the gate (recovery.py may look elsewhere)


_NEEDS = {
    "rt": ("e_c", "parallax_rad"),
    "rt+": ("e_c", "parallax_rad"),
    "centroid": ("centroid_error_rad",),
    "pose": ("rel_yaw_rad", "key_azimuth_rad", "parallax_rad"),
}


def _signal(m: Measurement, config: ControllerConfig) -> float:
    return m.image_error if config.switching == "image-error" else m.derotated_error


def _unusable(m: Measurement, config: ControllerConfig) -> str:
    """Why ``m`` cannot steer, in words ("" when it can; the key's plausibility aside)."""
    if not m.valid:
        return "no measurement (a dropped frame, too few matches or a failed geometry)"
    if m.n_inliers < max(config.min_inliers, config.min_inlier_fraction * m.n_matches):
        return f"too few inliers ({m.n_inliers} of {m.n_matches} matches)"
    missing = [name for name in _NEEDS[config.kind] if not math.isfinite(getattr(m, name))]
    if not math.isfinite(_signal(m, config)):
        missing.append(f"switching signal ({config.switching})")
    return f"no {', '.join(missing)}" if missing else ""


def supports(m: Measurement, e_m: float, config: ControllerConfig) -> bool:
    """Whether ``m``, made against a key whose memory epipole is ``e_m``, could steer towards it:
    usable, the key ahead and where the memory expects it (the gate of a step before the guard)."""
    return not _unusable(m, config) and _plausible(m, e_m, config)


def _plausible(m: Measurement, e_m: float, config: ControllerConfig) -> bool:
    """Whether the epipole puts the key where the memory expects it: ahead of the robot, its
    bearing arctan(e_c) (phi - psi (5)) within max_epipole_deg of arctan(e_m,i)."""
    return m.key_ahead and abs(math.atan(m.e_c) - math.atan(e_m)) <= math.radians(config.max_epipole_deg)


def _filtered_epipole(
    state: ControllerState, m: Measurement, usable: bool, starting: bool, config: ControllerConfig
) -> float:
    """The epipole the law (10) uses: predicted from the last estimate with the robot's own
    last command (the rotational part of (7), de_c/dt = omega (1 + e_c^2), integrated over the
    period: the bearing arctan(e_c) turns by omega dt), corrected by the
    measurement with gain ``epipole_gain`` (1: the measurement alone) on the innovation clipped
    to +-``epipole_gate`` (a wild estimate near the key pulls no harder than that). A key's first
    usable measurement starts it; NaN before that or when the measurement does not steer."""
    if not usable:
        return math.nan
    if starting or math.isnan(state.e_c_hat):
        return m.e_c
    predicted = coast.turned_epipole(state.e_c_hat, config.control_period_s * state.omega)
    innovation = min(max(m.e_c - predicted, -config.epipole_gate), config.epipole_gate)  # Huber: bounded pull
    return predicted + config.epipole_gain * innovation


def fade_position(m: Measurement, reference_rad: float, config: ControllerConfig) -> float:
    """Where the parallax of usable ``m`` stands in the guard's fade, 0 to 1: 0 at or below the
    guard's threshold (``reference_rad`` the key's reference parallax, see ControllerConfig) or
    the epipole's own noise floor, 1 from guard_fade times the threshold. At 0 the epipole no
    longer says where the key is."""
    threshold = max(config.guard_parallax_rad, config.guard_relative * reference_rad)
    x = min(max((m.parallax_rad / threshold - 1.0) / (config.guard_fade - 1.0), 0.0), 1.0) if threshold > 0 else 1.0
    if math.isfinite(m.residual_rad) and m.parallax_rad < config.guard_snr * m.residual_rad / math.sqrt(m.n_inliers):
        x = 0.0  # the epipole's own uncertainty: the bearing noise over the inliers, against the parallax
    return x


def _guard_weight(state: ControllerState, m: Measurement, reference_rad: float, config: ControllerConfig) -> float:
    """The epipole's weight after usable ``m``: the guard's fade (:func:`fade_position`),
    never above the previous weight, and for rt and rt+ at most control_period_s /
    guard_fade_s below it (the pose baseline blends nothing: its guard latches where the
    parallax reaches the threshold)."""
    x = fade_position(m, reference_rad, config)
    # coasting, the periods without a measurement count too: the fade takes guard_fade_s of time
    periods = state.lost_steps + 1 if config.coast_max_m > 0 else 1
    fall = periods * config.control_period_s / config.guard_fade_s if config.kind in ("rt", "rt+") else 1.0
    weight = max(min(state.weight, smoothstep(x)), state.weight - fall)
    return weight if weight > _WEIGHT_ZERO else 0.0  # the fade's steps reach 0, not 1e-16


def _confirmed(errors: tuple[float, ...], periods: tuple[int, ...], config: ControllerConfig) -> bool:
    """Whether the switching signal has increased over the last switch_confirm_increments
    increments of usable steps or, coasting (the loop counts time), over the last increments
    that span that many control periods (``periods``: each value's periods since the one before)."""
    n = config.switch_confirm_increments
    if config.coast_max_m > 0:
        span = 0
        for j, gap in enumerate(reversed(periods[1:]), start=1):  # the increments, latest first
            span += gap
            if span >= n:
                n = j
                break
    tail = errors[-(n + 1) :]
    return len(tail) == n + 1 and all(later > earlier for earlier, later in zip(tail, tail[1:]))  # b - a > 0 iff b > a


def _distance(config: ControllerConfig, v: float, t: float, tau: float, true_d: float | None) -> float | None:
    """The signed d of (10) for the configured distance model (None: drop the term)."""
    if config.distance == "ramp":  # d = -max(v (tau - t), floor): the key's distance, v tau, less the way done
        return -max(v * (tau - t), config.ramp_min_distance_m)
    if config.distance == "oracle":
        return true_d
    return None


def _stopped(state: ControllerState, status: Status, unusable: str = "") -> tuple[ControllerState, Command, Telemetry]:
    """A step whose command comes from no law: a terminal state, or braking after lost tracking
    (``unusable``: why the step that started the braking did not steer)."""
    nan = math.nan
    new_state = replace(state, status=status)
    telemetry = Telemetry(
        key_index=state.key_index,
        t_ref_s=nan,
        e_c=nan,
        e_d=nan,
        de_d_dt=nan,
        tracking_error=nan,
        omega_t=nan,
        omega_bar=nan,
        distance_m=nan,
        v=state.v,
        omega=state.omega,
        usable=False,
        guard=state.weight < 1.0,
        weight=state.weight,
        switched=False,
        switch_reason="",
        status=status,
        lost_steps=state.lost_steps,
        unusable=unusable,
        coast_m=state.coast_m,
    )
    return new_state, Command(state.v, state.omega), telemetry


def recovered(state: ControllerState, key_index: int) -> ControllerState:
    """The state after key recovery (:mod:`visnav_cli.control.recovery`) picked ``key_index``:
    as after a switch to it, its reference pending, the rotation carried into it."""
    return ControllerState(
        key_index=key_index, v=state.v, omega=state.omega, omega_t=state.omega_t, carry=state.omega_t, law=state.omega_t
    )


def _decelerate(
    state: ControllerState, config: ControllerConfig, unusable: str = ""
) -> tuple[ControllerState, Command, Telemetry]:
    """One step of the stop after lost tracking: v ramps down with decel_mps2, omega in proportion."""
    v = max(state.v - config.decel_mps2 * config.control_period_s, 0.0)
    omega = state.omega * v / state.v if state.v > 0 else 0.0
    return _stopped(replace(state, v=v, omega=omega), "stopping" if v > 0 else "lost", unusable)


def step(
    state: ControllerState,
    measurement: Measurement,
    profile: Profile,
    config: ControllerConfig,
    true_d: float | None = None,
    omega_max: float = math.inf,
    odometry: coast.OdometryStep | None = None,
) -> tuple[ControllerState, Command, Telemetry]:
    """One control period: (state, measurement against key state.key_index) -> (state, command,
    telemetry). Pure: no I/O, no ground truth unless ``config.distance == "oracle"``, in which
    case the caller passes the true SIGNED distance ``true_d`` to the key (ablation only).
    omega is saturated at ``omega_max`` (rad/s), the robot's limit (its config owns it).
    ``odometry``: the robot's wheel odometry over the last period (None: its last command),
    which carries the geometry while coasting (``config.coast_max_m``).
    See the module docstring for the switch protocol.
    """
    if (config.distance == "oracle") != (true_d is not None):
        raise ConfigError("distance 'oracle' (and only it) needs the true signed distance true_d")
    i = state.key_index
    if state.status in ("completed", "lost"):
        return _stopped(replace(state, v=0.0, omega=0.0), state.status)
    if state.status == "stopping":
        return _decelerate(state, config)

    m = measurement
    assert profile.parallax_m is not None  # Profile.__post_init__ fills it
    v_i, tau_i, k_c_i, omega_bar_i, e_m_i, parallax_m_i = (
        float(a[i]) for a in (profile.v, profile.tau, profile.k_c, profile.omega_bar, profile.e_m, profile.parallax_m)
    )
    unusable = _unusable(m, config)
    usable = not unusable
    epipolar = config.kind in ("rt", "rt+")
    parallax0 = m.parallax_rad if usable and math.isnan(state.parallax0) else state.parallax0
    reference_rad = parallax_m_i if math.isfinite(parallax_m_i) else parallax0  # the guard's and the switch's
    weight = state.weight  # the guard reads the parallax, which does not depend on the epipole
    if usable and config.kind != "centroid":
        weight = _guard_weight(state, m, reference_rad, config)
    guard = weight == 0.0
    behind, plausible, gated = False, True, ""  # the key is behind the robot, before the guard has latched
    if usable and epipolar and not guard:  # the gate: the epipole steers only where it is plausible
        behind, plausible = not m.key_ahead, _plausible(m, e_m_i, config)
        usable = plausible or weight < 1.0  # while the guard fades the law out, the hold still steers
        gated = "" if usable else "behind" if behind else "implausible"
        if not usable:
            unusable = (
                "the key behind the robot"
                if behind
                else (
                    f"an implausible epipole (the key more than {config.max_epipole_deg:g} deg from where the memory expects it)"
                )
            )
    starting = state.ref_step is None
    # coasting, a key switched to carries a prior (coast.switch_prior): its reference starts at the switch
    prior = starting and not usable and config.coast_max_m > 0 and math.isfinite(state.e_c_hat)
    ref_step = (0 if usable or prior else None) if state.ref_step is None else state.ref_step + 1  # None: starting
    if ref_step == 0:  # a wild first epipole: the memory's
        e_c0 = (m.e_c if plausible else e_m_i) if usable else state.e_c_hat
        from_memory = usable and not plausible
    else:
        e_c0, from_memory = state.e_c0, state.reference_from_memory
    # coasting, the key's first measurement restarts its reference on the switch's clock, from what it saw;
    # so does its first plausible epipole when the reference started without one (from the memory's e_m,
    # while the guard's fade let an implausible one steer the hold): else the law would meet it at full
    # gain against a reference that has run on
    first_epipole = from_memory and usable and plausible
    if usable and ((config.coast_max_m > 0 and state.peak_inliers == 0) or first_epipole) and ref_step is not None:
        starting, from_memory = True, not plausible
        first = m.e_c if plausible else e_m_i
        ref_step, e_c0 = coast.late_reference(first, ref_step, config.control_period_s, tau_i)
    nan = math.nan
    e_c = _filtered_epipole(state, m, usable and plausible, starting, config) if epipolar else nan
    t, e_d, de_d_dt = nan, nan, nan
    if ref_step is not None:
        t = ref_step * config.control_period_s
        e_d, de_d_dt = carried_reference(e_c0, state.carry, t, tau_i, config.hold_fade_s)
    omega_t, d, hold_weight, law = nan, None, state.hold_weight, 0.0
    decay = math.exp(-config.control_period_s / config.hold_decay_s)  # of omega_t and the law without a measurement
    motion = odometry or coast.commanded_step(state.v, state.omega, config.control_period_s)
    coast_m = 0.0 if usable else state.coast_m + abs(motion.ds_m)
    heading_hat = m.heading_error_rad if usable else math.nan
    e_c_hat = e_c
    # coasting: no usable measurement, and a geometry of this key to carry (its reference has started)
    coasting = (
        epipolar and config.coast_max_m > 0 and not usable and ref_step is not None and math.isfinite(state.e_c_hat)
    )
    key_odom_m = state.key_odom_m + abs(motion.ds_m)
    # the key's distance at a usable step: the timing's distance v tau less the way done since the switch
    range_floor = coast.MIN_RANGE_SHARE * v_i * tau_i
    range_hat = max(v_i * tau_i - key_odom_m, range_floor) if usable else state.range_hat

    if epipolar:  # (10), faded into the guard's hold; coasting or decaying without a usable measurement
        if usable or coasting:
            d = _distance(config, v_i, t, tau_i, true_d)
            if coasting:  # the last geometry, carried by the odometry (coast.py), steers the same law
                near = max(state.range_hat, range_floor)  # closer, a carried bearing would swing on its error
                e_c_hat, range_hat = coast.carried_epipole(state.e_c_hat, near, motion.ds_m, motion.dphi_rad)
                heading_hat = coast.turned_heading_error(state.heading_hat, motion.dphi_rad)
            if guard:
                law = 0.0
            elif state.law_held and weight < state.weight:  # fading: the epipole steers no more, w fades its last law
                law = state.law
            elif plausible or coasting:
                law = float(tracking_omega(e_c_hat, e_d, de_d_dt, k_c_i, v_i, d))
            else:  # no epipole: the law decays
                law = state.law * decay
            if state.guard:  # latched: the heading hold fades out too, so that omega_t ends at zero
                hold_weight = max(state.hold_weight - config.control_period_s / config.hold_fade_s, 0.0)
            hold = 0.0
            if config.guard_hold == "heading" and weight < 1 and math.isfinite(heading_hat):
                hold = smoothstep(hold_weight) * config.k_heading * heading_hat
            omega_t = weight * law + (1.0 - weight) * hold
        else:
            omega_t = state.omega_t * decay
        omega = omega_t if config.kind == "rt" else config.k_t * omega_t + omega_bar_i  # (11)
        v = v_i
    elif usable:
        if config.kind == "centroid":
            omega = centroid_omega(m.centroid_error_rad, config.k_centroid)
        else:
            omega = pose_omega(m.rel_yaw_rad, m.key_azimuth_rad, config.k_alpha, config.k_beta, guard)
        v = v_i
    else:
        v, omega = state.v, state.omega
    omega = min(max(omega, -omega_max), omega_max)
    error_periods = state.error_periods
    if usable:
        errors = (state.errors + (_signal(m, config),))[-(config.switch_confirm_increments + 1) :]
        if config.coast_max_m > 0:
            error_periods = (error_periods + (state.lost_steps + 1,))[-len(errors) :]
        lost_steps, peak = 0, max(state.peak_inliers, m.n_inliers)
    else:
        errors, lost_steps, peak = state.errors, state.lost_steps + 1, state.peak_inliers
    omega_t_state = omega_t if math.isfinite(omega_t) else 0.0
    law_state = law if (epipolar and usable) or coasting else state.law * decay
    carry = state.carry * decay if ref_step is None else state.carry  # no reference yet: it decays with omega_t

    near = config.switch_parallax_share >= 1 or not m.parallax_rad > config.switch_parallax_share * reference_rad
    increasing = usable and near and t >= tau_i and _confirmed(errors, error_periods, config)
    collapsed = usable and m.n_inliers < config.collapse_fraction * state.peak_inliers
    passed = behind and t >= tau_i  # nan (no reference yet) compares False
    reason = "error-increase" if increasing else "collapse" if collapsed else "passed" if passed else ""

    status: Status = "running"
    if reason and i == profile.v.size - 1:
        status, v, omega = "completed", 0.0, 0.0
        new_state = replace(state, v=v, omega=omega, status=status, lost_steps=lost_steps)
    elif reason:
        # what omega_t has not brought to 0 before the switch fades out after it: RT stays continuous
        carried = omega_t_state if epipolar else 0.0
        new_state = ControllerState(
            key_index=i + 1,
            lost_steps=lost_steps,
            v=v,
            omega=omega,
            omega_t=omega_t_state,
            carry=carried,
            law=carried,
            coast_m=coast_m,  # a key passed on a step that does not steer (behind): still coasting
        )
        if config.coast_max_m > 0 and epipolar:  # the next key's geometry from the memory, till it is measured
            e_c_prior = coast.switch_prior(float(profile.e_m[i + 1]), m.heading_error_rad)
            range_prior = float(profile.v[i + 1] * profile.tau[i + 1])
            new_state = replace(new_state, e_c_hat=e_c_prior, range_hat=range_prior)
    else:
        new_state = replace(
            state,
            ref_step=ref_step,
            e_c0=e_c0,
            reference_from_memory=from_memory,
            errors=errors,
            error_periods=error_periods,
            peak_inliers=peak,
            weight=weight,
            parallax0=parallax0,
            lost_steps=lost_steps,
            v=v,
            omega=omega,
            omega_t=omega_t_state,
            hold_weight=hold_weight,
            e_c_hat=e_c_hat if math.isfinite(e_c_hat) else state.e_c_hat,
            law=law_state,
            carry=carry,
            law_held=state.law_held or (epipolar and usable and not starting and state.weight == 1.0 and weight < 1.0),
            heading_hat=heading_hat,
            coast_m=coast_m,
            key_odom_m=key_odom_m,
            range_hat=range_hat,
        )
        # coasting ends after coast_max_m of odometry; a step with no geometry to carry (no usable
        # measurement of this key yet, nor a prior) waits lost_after_steps periods, as without it
        if coast_m > config.coast_max_m if coasting else lost_steps >= config.lost_after_steps:
            return _decelerate(new_state, config, unusable)

    telemetry = Telemetry(
        key_index=i,
        t_ref_s=t,
        e_c=m.e_c,
        e_d=e_d,
        de_d_dt=de_d_dt,
        tracking_error=m.e_c - e_d,
        omega_t=omega_t,
        omega_bar=omega_bar_i,
        distance_m=nan if d is None else d,
        v=v,
        omega=omega,
        usable=usable,
        guard=weight < 1.0,
        weight=weight,
        switched=bool(reason),
        switch_reason=reason,
        status=status,
        lost_steps=lost_steps,
        unusable="" if usable else unusable,
        coast_m=coast_m,
        gated=gated,
    )
    return new_state, Command(v, omega), telemetry
