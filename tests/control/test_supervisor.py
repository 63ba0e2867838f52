"""control/supervisor.py: one control period (method.md sections 5-7): RT (10), RT+ (11), the guard,
switching (14), lost tracking, saturation; checked on the local kinematic simulation (loop.py)."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from tests.control.loop import (
    advance,
    arc_pose,
    epipole,
    measure,
    memory_profile,
    relative,
    run,
    scene,
    signed_distance,
    straight_keys,
)
from visnav_cli.control.laws import reference, tracking_omega
from visnav_cli.control.profile import ProfileConfig
from visnav_cli.control.supervisor import ControllerConfig, ControllerState, initial_state, step
from visnav_cli.errors import ConfigError
from visnav_cli.vision.measurement import Measurement


@pytest.mark.parametrize(
    "kwargs",
    [
        {"kind": "ibvs"},
        {"distance": "unsigned"},
        {"switching": "time"},
        {"k_t": 0.0},
        {"guard_parallax_rad": -0.1},
        {"guard_relative": 1.0},
        {"guard_snr": -1.0},
        {"control_period_s": 0.0},
        {"min_inliers": 0},
        {"lost_after_steps": 0},
        {"decel_mps2": 0.0},
        {"switch_confirm_increments": 0},
        {"switch_parallax_share": 0.0},
        {"switch_parallax_share": 1.5},
        {"collapse_fraction": 1.0},
        {"ramp_min_distance_m": 0.0},
        {"max_epipole_deg": 0.0},
        {"max_epipole_deg": 91.0},
        {"k_centroid": -1.0},
        {"k_alpha": 0.0},
        {"k_beta": 1.0},
        {"coast_max_m": -0.5},
        {"coast_max_m": float("inf")},
        {"recover_ahead": -1},
    ],
)
def test_bad_configs_raise(kwargs):
    with pytest.raises(ConfigError, match=next(iter(kwargs))):
        ControllerConfig(**kwargs)


def test_oracle_needs_the_true_distance_and_only_it_takes_one():
    profile, m = memory_profile(straight_keys(3)), Measurement(50, True, e_c=0.1, parallax_rad=1, derotated_error=1)
    with pytest.raises(ConfigError, match="oracle"):
        step(initial_state(), m, profile, ControllerConfig(distance="oracle"))
    with pytest.raises(ConfigError, match="oracle"):
        step(initial_state(), m, profile, ControllerConfig(), true_d=-1.0)


def tracking_run(distance, zeta0=0.15, steps=1000, unsigned=False):
    """RT from (x, z, phi) in the key frame with a reference mismatched by zeta0; returns
    (t, zeta, k_c). Fine control period, so the loop is nearly continuous. The paper's loop
    (coast_max_m 0): coasting restarts a key's reference from its first measurement."""
    keys = straight_keys(2)
    profile = memory_profile(keys)
    config = ControllerConfig(kind="rt", coast_max_m=0.0, distance=distance, guard_relative=0.0, control_period_s=1e-3)
    pose = (0.3, -1.2, 0.1)
    state = ControllerState(key_index=1, ref_step=0, e_c0=epipole(*relative(pose, keys[1])) - zeta0)
    t, zeta = [], []
    for _ in range(steps):
        x, z, _phi = relative(pose, keys[1])
        d = signed_distance(x, z)
        true_d = abs(d) if unsigned else d if distance == "oracle" else None
        m = Measurement(100, True, e_c=epipole(*relative(pose, keys[1])), parallax_rad=1.0, derotated_error=1.0)
        state, command, tel = step(state, m, profile, config, true_d=true_d)
        t.append(tel.t_ref_s)
        zeta.append(tel.tracking_error)
        pose = advance(pose, command.v, command.omega, config.control_period_s)
    return np.array(t), np.array(zeta), float(profile.k_c[1])


def test_oracle_distance_makes_the_tracking_error_decay_exponentially():
    t, zeta, k_c = tracking_run("oracle")
    expected = zeta[0] * np.exp(-k_c * t)
    assert np.max(np.abs(zeta - expected)) < 0.01 * zeta[0]
    # without the feed-forward term, or with an UNSIGNED d, the decay is no longer exp(-k_c t)
    for distance, unsigned in (("none", False), ("oracle", True)):
        t, zeta_other, _ = tracking_run(distance, unsigned=unsigned)
        assert np.max(np.abs(zeta_other - expected)) > 0.02 * zeta[0]


def test_first_step_starts_the_reference_with_zero_omega_t():
    profile = memory_profile(straight_keys(3))
    m = Measurement(50, True, e_c=0.2, parallax_rad=0.5, derotated_error=3.0)
    config = ControllerConfig(kind="rt+")
    state, command, tel = step(initial_state(1), m, profile, config)
    assert (state.ref_step, state.e_c0, tel.t_ref_s, tel.e_d) == (0, 0.2, 0.0, 0.2)
    assert tel.omega_t == 0.0 and command.omega == profile.omega_bar[1] and command.v == profile.v[1]
    omega0 = command.omega
    state, command, tel = step(state, replace(m, e_c=0.25), profile, config)
    e_d, de_d = reference(0.2, 0.1, profile.tau[1])
    predicted = 0.2 + config.control_period_s * omega0 * (1 + 0.2**2)  # the filter's prediction, own command
    e_hat = predicted + config.epipole_gain * min(0.25 - predicted, config.epipole_gate)
    assert state.e_c_hat == pytest.approx(e_hat, rel=1e-3) and 0.2 < e_hat < 0.25
    assert tel.omega_t == pytest.approx(tracking_omega(e_hat, e_d, de_d, profile.k_c[1])) and tel.omega_t < 0
    assert command.omega == pytest.approx(0.5 * tel.omega_t + profile.omega_bar[1])


def test_the_filtered_epipole_bounds_the_pull_of_a_wild_measurement():
    """A wild epipole (as near a key under noise) moves the estimate by at most
    epipole_gain x epipole_gate; epipole_gain 1 with an unbounded gate is the raw measurement."""
    profile = memory_profile(straight_keys(3))
    m = Measurement(50, True, e_c=0.0, parallax_rad=0.5, derotated_error=3.0)
    for config in (ControllerConfig(kind="rt"), ControllerConfig(kind="rt", epipole_gain=1.0, epipole_gate=math.inf)):
        state, _, _ = step(initial_state(1), m, profile, config)
        state, _, _ = step(state, replace(m, e_c=0.8), profile, config)
        assert state.e_c_hat == pytest.approx(config.epipole_gain * min(0.8, config.epipole_gate))


def test_the_filtered_epipole_stays_bounded_while_the_robot_spins():
    """The prediction turns the bearing arctan(e_c) with omega, kept short of 90 deg: a robot
    turning fast for a long time (as the pose baseline does) cannot overflow e_c = tan."""
    profile = memory_profile(straight_keys(3))
    m = Measurement(50, True, e_c=0.5, parallax_rad=0.5, derotated_error=3.0)
    for kind in ("rt", "pose"):
        config = ControllerConfig(kind=kind, max_epipole_deg=90.0)
        state = replace(initial_state(1), ref_step=0, e_c0=0.5, e_c_hat=0.5, omega=1.5)
        for _ in range(200):
            state = replace(step(state, m, profile, config)[0], omega=1.5)
        assert state.e_c_hat == 0.5 if kind == "pose" else abs(state.e_c_hat) < 15.0  # pose: no filter


def test_ramp_distance_is_signed_and_floored():
    profile = memory_profile(straight_keys(3))
    config = ControllerConfig(kind="rt", distance="ramp", guard_relative=0.0)
    m = Measurement(50, True, e_c=0.2, parallax_rad=0.5, derotated_error=3.0)
    state, _, tel = step(initial_state(1), m, profile, config)
    assert tel.distance_m == pytest.approx(-ProfileConfig().d_min)
    assert tel.omega_t == pytest.approx(tracking_omega(0.2, 0.2, 0.0, profile.k_c[1], profile.v[1], -0.8))
    assert tel.omega_t != 0.0  # the feed-forward term is active, unlike with "none"
    late = replace(state, ref_step=1000)
    _, _, tel = step(late, m, profile, config)
    assert tel.distance_m == -0.1


@pytest.mark.parametrize(
    "guard, near, not_near",
    [
        ({}, 0.045, 0.055),  # relative (default): below 0.25 x the first parallax, 0.2 rad
        ({"guard_relative": 0.0, "guard_parallax_rad": 0.05}, 0.045, 0.055),  # method.md's absolute form
    ],
)
def test_guard_fades_the_epipole_out_then_latches_until_the_switch(guard, near, not_near):
    """Below the threshold the epipole's weight falls by at most control_period_s /
    guard_fade_s per step (omega_t moves in small steps from the law to the hold), reaches 0
    (latched: the hold alone, here 0 without a heading) and never rises again before the switch."""
    profile = memory_profile(straight_keys(4))
    config = ControllerConfig(kind="rt+", switching="derotated", **guard)
    state = ControllerState(key_index=1, ref_step=5, e_c0=0.3)
    far = Measurement(50, True, e_c=0.1, parallax_rad=0.2, derotated_error=5.0)
    state, _, tel = step(state, far, profile, config)  # the key's first usable parallax (no memory parallax)
    assert not tel.guard and tel.weight == 1.0 and tel.omega_t != 0.0
    state, _, tel = step(state, replace(far, parallax_rad=2 * not_near), profile, config)  # above the fade
    assert not tel.guard and tel.weight == 1.0
    steps = round(config.guard_fade_s / config.control_period_s)
    for k in range(steps):
        m = replace(far, parallax_rad=near)
        # the law alone: live on the fade's first step (far: weight 1), then held at that value
        law = state.law if state.law_held else step(replace(state, weight=1.0), far, profile, config)[2].omega_t
        state, command, tel = step(state, m, profile, config)
        assert tel.guard and tel.weight == pytest.approx(max(1.0 - (k + 1) / steps, 0.0))
        assert tel.omega_t == pytest.approx(tel.weight * law)  # faded, not cut (no heading: the hold is 0)
    assert state.guard and tel.omega_t == 0.0 and command.omega == profile.omega_bar[1]
    state, _, tel = step(state, far, profile, config)  # parallax back up: still latched
    assert state.guard and tel.omega_t == 0.0
    collapse = replace(far, n_inliers=10)  # 10 < 0.3 * 50: switch on collapse
    state, _, tel = step(state, collapse, profile, config)
    assert tel.switched and tel.switch_reason == "collapse" and state.key_index == 2 and not state.guard
    assert math.isnan(state.parallax0) and state.weight == 1.0  # the next key starts afresh


def test_once_the_fade_has_begun_the_law_holds_its_last_value():
    """In the fade the epipole steers no more: omega_t is w times the law's value at the fade's
    start whatever the epipole does; a key whose first step is already in the fade keeps the
    live law."""
    profile = memory_profile(straight_keys(4))
    config = ControllerConfig(kind="rt")
    far = Measurement(50, True, e_c=0.1, parallax_rad=0.2, derotated_error=5.0)
    state = ControllerState(key_index=1, ref_step=5, e_c0=0.3, parallax0=0.2)
    state, _, tel = step(state, far, profile, config)
    near = replace(far, parallax_rad=0.045)  # below the threshold 0.05: the fade begins
    state, _, tel = step(state, near, profile, config)
    held = state.law
    assert 0.0 < tel.weight < 1.0 and state.law_held and tel.omega_t == pytest.approx(tel.weight * held)
    for e_c in (0.3, -0.2, 0.05):
        state, _, tel = step(state, replace(near, e_c=e_c), profile, config)
        assert state.law == held and tel.omega_t == pytest.approx(tel.weight * held)
    fresh, _, tel = step(initial_state(1), near, profile, replace(config, guard_relative=0.0, guard_parallax_rad=0.05))
    assert tel.weight < 1.0 and not fresh.law_held  # in the fade from the first step: the law stays live
    state, _, tel = step(
        fresh, replace(near, e_c=0.3), profile, replace(config, guard_relative=0.0, guard_parallax_rad=0.05)
    )
    assert state.law != fresh.law


def test_the_held_law_is_live_again_when_the_fade_stalls():
    """A parallax that dips under the fade's start and rises again (noise far from the key)
    stalls the weight just below 1: the law must not stay frozen for the rest of the key."""
    profile = memory_profile(straight_keys(4))
    config = ControllerConfig(kind="rt")
    far = Measurement(50, True, e_c=0.1, parallax_rad=0.2, derotated_error=5.0)
    state = step(ControllerState(key_index=1, ref_step=5, e_c0=0.3, parallax0=0.2), far, profile, config)[0]
    state, _, dip = step(state, replace(far, parallax_rad=0.0995), profile, config)  # just under 2 x 0.05
    assert 0.99 < dip.weight < 1.0 and state.law_held
    laws = []
    for e_c in (0.1, 0.2, 0.3):
        state, _, tel = step(state, replace(far, e_c=e_c), profile, config)
        assert tel.weight == dip.weight  # stalled
        laws.append(state.law)
    assert laws[0] != laws[1] != laws[2]  # the epipole steers again


def test_a_dropped_frame_after_an_early_switch_decays_the_carry_without_a_jump():
    # the paper's loop (coast_max_m 0); coasting would steer on the switch's prior instead
    profile = memory_profile(straight_keys(4))
    config = ControllerConfig(coast_max_m=0.0, kind="rt")
    turning = Measurement(200, True, e_c=-0.05, parallax_rad=0.5, derotated_error=5.0)
    state = step(
        ControllerState(key_index=1, ref_step=40, e_c0=0.0, peak_inliers=200, parallax0=0.5), turning, profile, config
    )[0]
    state, _, switch = step(state, replace(turning, n_inliers=30), profile, config)
    assert switch.switched and state.carry > 0.1  # a carry worth decaying
    state, _, dropped = step(state, Measurement(0, False), profile, config)
    decay = math.exp(-config.control_period_s / config.hold_decay_s)
    assert dropped.omega_t == pytest.approx(switch.omega_t * decay) and state.carry == pytest.approx(dropped.omega_t)
    state, _, first = step(state, replace(turning, e_c=0.1), profile, config)
    assert first.omega_t == pytest.approx(dropped.omega_t)  # the reference starts from the decayed rotation


def test_a_first_epipole_that_is_implausible_starts_the_reference_at_the_memorys():
    keys = [arc_pose(0.3, s) for s in np.arange(0.0, 4.0, 1.0)]
    profile = memory_profile(keys)
    config = ControllerConfig(kind="rt")
    wild = Measurement(50, True, e_c=5.0, parallax_rad=0.02, derotated_error=5.0)  # in the fade, 80 deg off
    state, _, tel = step(initial_state(1), wild, profile, replace(config, guard_relative=0.0, guard_parallax_rad=0.015))
    assert tel.usable and tel.weight < 1.0 and state.e_c0 == profile.e_m[1] != 5.0


@pytest.mark.parametrize("coast_max_m", [0.0, 1.5])
def test_the_first_plausible_epipole_after_an_implausible_start_restarts_the_reference(coast_max_m):
    """The reference started at the memory's e_m (the first epipole implausible, the guard's
    fade letting it steer the hold) and has run on for 2 s: the key's first plausible epipole
    restarts it on the switch's clock from what it sees (e_d = e_c), so that the law does not
    meet it at full gain against a reference near its end."""
    keys = [arc_pose(0.3, s) for s in np.arange(0.0, 4.0, 1.0)]
    profile = memory_profile(keys)
    config = ControllerConfig(kind="rt", guard_relative=0.0, guard_parallax_rad=0.015, coast_max_m=coast_max_m)
    wild = Measurement(50, True, e_c=5.0, parallax_rad=0.02, derotated_error=5.0)  # in the fade, 80 deg off
    state = step(initial_state(1), wild, profile, config)[0]
    for _ in range(20):
        state = step(state, wild, profile, config)[0]
    assert math.isnan(state.e_c_hat) and state.ref_step == 20
    seen = replace(wild, e_c=-0.5)  # 27 deg: plausible
    state, _, tel = step(state, seen, profile, config)
    tau = float(profile.tau[1])
    assert tel.e_d == pytest.approx(-0.5) and 0 < tel.t_ref_s <= tau / 2 and state.e_c_hat == -0.5
    held = step(state, wild, profile, config)[2]  # and the law goes on from there, not from a jump
    assert abs(held.omega_t - tel.omega_t) < 0.2


def test_the_pose_baselines_guard_latches_where_the_parallax_reaches_the_threshold():
    profile = memory_profile(straight_keys(4))
    config = ControllerConfig(kind="pose")
    m = Measurement(50, True, e_c=0.1, parallax_rad=0.2, derotated_error=5.0, rel_yaw_rad=0.1, key_azimuth_rad=0.05)
    state = step(ControllerState(key_index=1, ref_step=5, parallax0=0.2), m, profile, config)[0]
    state, _, tel = step(state, replace(m, parallax_rad=0.075), profile, config)  # in the fade: no latch yet
    assert 0.0 < tel.weight < 1.0
    state, command, tel = step(state, replace(m, parallax_rad=0.05), profile, config)  # the threshold: latched
    assert tel.weight == 0.0 and command.omega == pytest.approx(config.k_alpha * 0.1)  # the heading alone


def test_a_switch_before_omega_t_reached_zero_carries_it_into_the_next_key():
    """RT's omega is continuous across a switch that comes early: the next key's law starts
    from the rotation the robot had (the carried reference), instead of stepping to 0."""
    profile = memory_profile(straight_keys(4))
    config = ControllerConfig(kind="rt")
    state = ControllerState(key_index=1, ref_step=40, e_c0=0.0, peak_inliers=200, parallax0=0.5)
    turning = Measurement(200, True, e_c=-0.05, parallax_rad=0.5, derotated_error=5.0)
    state, _, tel = step(state, turning, profile, config)
    assert tel.omega_t > 0.2
    state, _, switch = step(state, replace(turning, n_inliers=30), profile, config)  # collapse: switch
    assert switch.switched and state.key_index == 2 and state.carry == switch.omega_t
    state, _, first = step(state, replace(turning, e_c=0.1), profile, config)  # the next key, t = 0
    assert first.omega_t == pytest.approx(switch.omega_t) and first.e_d == 0.1


def test_the_guard_reference_is_the_memorys_parallax_where_it_has_one():
    """With the memory's consecutive-key parallax the guard does not rest on one live
    measurement: a first live parallax far below it does not lower the threshold."""
    keys = straight_keys(4)
    profile = replace(memory_profile(keys), parallax_m=np.full(4, 0.4))
    config = ControllerConfig(kind="rt")
    first = Measurement(50, True, e_c=0.1, parallax_rad=0.1, derotated_error=5.0)  # 0.1 < 0.25 x 0.4
    _, _, tel = step(ControllerState(key_index=1, ref_step=5, e_c0=0.3), first, profile, config)
    assert tel.guard and tel.weight < 1.0
    _, _, tel = step(ControllerState(key_index=1, ref_step=5, e_c0=0.3), first, memory_profile(keys), config)
    assert not tel.guard  # without it the first live parallax is the reference


def test_guard_engages_where_the_parallax_is_small_against_the_bearing_noise():
    """The noise floor: the parallax below guard_snr x residual / sqrt(n_inliers), the
    precision of the epipole, starts the fade at once, whatever the relative threshold."""
    profile = memory_profile(straight_keys(4))
    config = ControllerConfig(kind="rt", guard_relative=0.0)  # the noise floor alone
    state = ControllerState(key_index=1, ref_step=5, e_c0=0.3)
    m = Measurement(50, True, e_c=0.1, parallax_rad=0.004, residual_rad=0.005, derotated_error=5.0)
    _, _, tel = step(state, m, profile, config)  # 0.004 > 5 x 0.005 / sqrt(50): the epipole is still signal
    assert not tel.guard and tel.omega_t != 0.0
    _, _, tel = step(state, replace(m, residual_rad=0.007), profile, config)  # 0.004 < 5 x 0.007 / sqrt(50)
    assert tel.guard and tel.weight == pytest.approx(1.0 - config.control_period_s / config.guard_fade_s)
    _, _, tel = step(state, replace(m, residual_rad=0.007), profile, replace(config, guard_snr=0.0))
    assert not tel.guard


def test_switching_waits_for_the_reference_and_two_increments():
    profile = memory_profile(straight_keys(4))
    # the signal alone: the parallax stays at its first value (the parallax's own condition below)
    config = ControllerConfig(kind="rt", switching="image-error", switch_parallax_share=1.0)
    n_before = math.ceil(profile.tau[1] / config.control_period_s)
    errors = [9, 8, 9, 10, 11] + [10 - 0.1 * k for k in range(n_before)] + [1.0, 1.1, 1.05, 1.2, 1.3]
    state, switched_at = initial_state(1), []
    for k, err in enumerate(errors):
        m = Measurement(50, True, e_c=0.0, parallax_rad=0.5, image_error=err, derotated_error=math.nan)
        state, _, tel = step(state, m, profile, config)
        if tel.switched:
            switched_at.append(k)
            break
    # early increases (t < tau) and a single increment (1.0 -> 1.1 -> 1.05) do not switch
    assert switched_at == [len(errors) - 1] and state.key_index == 2 and state.ref_step is None


def test_a_signal_that_rises_while_the_key_is_still_far_does_not_switch():
    """Past tau the switching signal rises over two increments while the parallax to the key is
    still 0.8 of its first value (the view changing, not the key reached): no switch; the same
    rise once the parallax has fallen to 0.5 of it switches."""
    profile = memory_profile(straight_keys(4))
    config = ControllerConfig(kind="rt", switching="image-error")
    n_before = math.ceil(profile.tau[1] / config.control_period_s)

    def switches(parallax_at_rise: float) -> bool:
        state = initial_state(1)
        for k, err in enumerate([10 - 0.1 * k for k in range(n_before)] + [1.0, 1.1, 1.2]):
            parallax = 0.5 if k < n_before else parallax_at_rise
            m = Measurement(50, True, e_c=0.0, parallax_rad=parallax, image_error=err, derotated_error=math.nan)
            state, _, tel = step(state, m, profile, config)
            if tel.switched:
                return True
        return False

    assert not switches(0.4) and switches(0.25)


@pytest.mark.parametrize("switching", ["image-error", "derotated"])
def test_derotated_error_switches_at_the_key_when_the_heading_is_off(switching):
    """Crossing the key with the heading 0.3 rad off, a wall on the right: the raw image
    error keeps decreasing past the key, the de-rotated one has its minimum at the key. With
    the guard latched (as near a key) the switching signal decides; without it, the key behind
    the robot ends the key at the first step past it ("passed"), whatever the signal."""
    points = scene(np.random.default_rng(5), sides=(1,))
    key, heading = (0.0, 0.0, 0.0), -0.3
    profile = memory_profile(straight_keys(3))
    config = ControllerConfig(kind="rt", switching=switching, switch_parallax_share=1.0)  # the signals alone
    for guard in (True, False):
        state = ControllerState(key_index=1, ref_step=1000, e_c0=0.0, weight=0.0 if guard else 1.0)  # reference at 0
        s_switch, reason = None, ""
        for s in np.arange(-0.6, 0.6001, 0.05):
            pose = (-s * math.sin(heading), s * math.cos(heading), heading)
            m = replace(measure(pose, key, points), parallax_rad=1.0)
            state, _, tel = step(state, m, profile, config)
            if tel.switched:
                s_switch, reason = s, tel.switch_reason
                break
        if not guard:
            assert 0.0 < s_switch <= 0.05 + 1e-9 and reason == "passed"  # the first step past the key
        elif switching == "derotated":
            assert (s_switch, reason) == (pytest.approx(0.10), "error-increase")  # two increments after the key
        else:
            assert s_switch is None  # still "approaching" 0.6 m past the key


def test_last_key_completes_the_run():
    profile = memory_profile(straight_keys(3))
    state = ControllerState(key_index=2, ref_step=0, e_c0=0.0, peak_inliers=60, v=0.3, omega=0.1)
    collapsed = Measurement(10, True, e_c=0.0, parallax_rad=0.5, derotated_error=0.1)  # usable, 10 < 0.3 * 60
    state, command, tel = step(state, collapsed, profile, ControllerConfig())
    assert tel.switch_reason == "collapse" and state.status == tel.status == "completed"
    assert command.v == command.omega == 0.0
    state, command, _ = step(state, Measurement(50, True), profile, ControllerConfig())
    assert state.status == "completed" and command.v == 0.0


@pytest.mark.parametrize(
    "frame",
    [Measurement(0, False), Measurement(5, True, e_c=0.0, parallax_rad=0.5, derotated_error=0.1)],
    ids=["dropped", "almost-no-matches"],
)
def test_a_frame_without_usable_matches_decays_omega_t_and_never_switches(frame):
    """Only a usable measurement can report a collapse: a dropped frame or one with fewer than
    min_inliers matches is no evidence that the key was passed. Meanwhile, in the paper's loop
    (coast_max_m 0), omega_t decays with hold_decay_s (RT+ towards omega_bar), continuously: no
    step is cut to a held value."""
    profile = replace(memory_profile(straight_keys(3)), omega_bar=np.full(3, 0.05))
    config = ControllerConfig(coast_max_m=0.0)
    state = ControllerState(key_index=1, ref_step=5, e_c0=0.0, peak_inliers=200, v=0.3, omega=0.15, omega_t=0.2)
    omega_t = 0.2
    for _ in range(config.lost_after_steps - 1):
        state, command, tel = step(state, frame, profile, config)
        omega_t *= math.exp(-config.control_period_s / config.hold_decay_s)
        assert not tel.switched and state.key_index == 1
        assert command.v == profile.v[1] and command.omega == pytest.approx(config.k_t * omega_t + 0.05)
    state, _, tel = step(state, frame, profile, config)
    assert tel.status == "stopping" and not tel.switched


def test_the_epipole_gate_is_centred_on_the_bearing_the_memory_expects():
    """On an arc of radius 1.2 m with keys 1 m apart the next key is seen about 24 deg off the
    heading (e_m): the gate's 60 deg are counted from there, not from straight ahead."""
    keys = np.array([arc_pose(1 / 1.2, s) for s in np.arange(4.0)])
    profile = memory_profile(keys)
    expected = math.atan(profile.e_m[1])
    assert abs(math.degrees(expected)) == pytest.approx(24.6, abs=1.0)
    state = ControllerState(key_index=1, ref_step=5, e_c0=0.0, peak_inliers=200, parallax0=0.5)
    for offset_deg, usable in ((59.0, True), (-59.0, True), (61.0, False), (-61.0, False)):
        e_c = math.tan(expected + math.radians(offset_deg))
        m = Measurement(150, True, e_c=e_c, parallax_rad=0.4, derotated_error=0.1)
        assert step(state, m, profile, ControllerConfig(kind="rt+"))[2].usable is usable, offset_deg


def test_an_epipole_far_off_the_heading_is_not_used_before_the_guard():
    profile = memory_profile(straight_keys(3))
    config = ControllerConfig(kind="rt+", max_epipole_deg=60.0)
    state = ControllerState(key_index=1, ref_step=5, e_c0=0.0, peak_inliers=200, parallax0=0.5, v=0.3, omega=0.1)
    wild = Measurement(150, True, e_c=math.tan(math.radians(61.0)), parallax_rad=0.4, derotated_error=0.1)
    _, command, tel = step(state, wild, profile, config)
    assert not tel.usable and tel.lost_steps == 1 and command.omega == pytest.approx(profile.omega_bar[1])
    _, _, tel = step(state, replace(wild, e_c=math.tan(math.radians(59.0))), profile, config)
    assert tel.usable
    # while the guard fades the law out the wild epipole is not used, but the step is: the hold
    # steers and the law's last value decays
    state_law = replace(state, law=0.2)
    _, _, tel = step(state_law, replace(wild, parallax_rad=0.1), profile, config)
    decayed = 0.2 * math.exp(-config.control_period_s / config.hold_decay_s)
    assert tel.usable and tel.guard and tel.omega_t == pytest.approx(tel.weight * decayed)
    # once it has latched the epipole no longer steers: usable
    _, _, tel = step(replace(state, weight=0.0), replace(wild, parallax_rad=0.1), profile, config)
    assert tel.usable and tel.guard


def test_a_key_behind_the_robot_does_not_steer_and_after_tau_counts_as_passed():
    """Driving away from the key gives as small an e_c as driving towards it: before the guard
    such a step is not used (omega_t decays, then the robot stops: the paper's loop,
    coast_max_m 0); once the reference is over (t >= tau) the robot passed the key without the
    guard engaging: switch."""
    profile = memory_profile(straight_keys(3))
    config = ControllerConfig(coast_max_m=0.0, kind="rt+")
    away = Measurement(150, True, e_c=0.05, key_ahead=False, parallax_rad=0.4, derotated_error=0.1)
    early = ControllerState(key_index=1, ref_step=1, e_c0=0.0, peak_inliers=200, parallax0=0.5, v=0.3, omega=0.1)
    state, command, tel = step(early, away, profile, config)
    assert not tel.usable and not tel.switched and command.omega == pytest.approx(profile.omega_bar[1])
    for _ in range(config.lost_after_steps + 10):
        state, command, tel = step(state, away, profile, config)
    assert tel.status == "lost" and command.v == 0.0
    assert step(early, replace(away, key_ahead=True), profile, config)[2].usable  # the same epipole, ahead
    late = replace(early, ref_step=round(profile.tau[1] / config.control_period_s) + 1)
    state, _, tel = step(late, away, profile, config)
    assert tel.switched and tel.switch_reason == "passed" and state.key_index == 2
    last = replace(late, key_index=2, ref_step=round(profile.tau[2] / config.control_period_s) + 1)
    assert step(last, away, profile, config)[0].status == "completed"
    # under the guard a key behind is the key being passed: usable, the switch is the usual one
    _, _, tel = step(replace(late, weight=0.0), away, profile, config)
    assert tel.usable and tel.guard and not tel.switched


@pytest.mark.parametrize(
    ("measurement", "why"),
    [
        (Measurement(0, False), "no measurement"),
        (
            Measurement(5, True, n_matches=50, e_c=0.1, parallax_rad=0.4, derotated_error=1.0),
            "too few inliers (5 of 50",
        ),
        (
            Measurement(30, True, n_matches=200, e_c=0.1, parallax_rad=0.4, derotated_error=1.0),
            "too few inliers (30 of 200",
        ),
        (Measurement(50, True, e_c=0.1, derotated_error=1.0), "no parallax_rad"),
        (Measurement(50, True, e_c=0.1, parallax_rad=0.4), "no switching signal (derotated)"),
        (
            Measurement(50, True, e_c=0.1, key_ahead=False, parallax_rad=0.4, derotated_error=1.0),
            "the key behind the robot",
        ),
        (
            Measurement(50, True, e_c=3.0, parallax_rad=0.4, derotated_error=1.0),
            "an implausible epipole (the key more than 60 deg",
        ),
    ],
)
def test_a_step_that_does_not_steer_says_why(measurement, why):
    profile = memory_profile(straight_keys(3))
    state = ControllerState(key_index=1, ref_step=1, e_c0=0.0, parallax0=0.5)
    _, _, tel = step(state, measurement, profile, ControllerConfig(kind="rt"))
    assert not tel.usable and tel.unusable.startswith(why)
    _, _, tel = step(
        state,
        Measurement(50, True, e_c=0.1, parallax_rad=0.4, derotated_error=1.0),
        profile,
        ControllerConfig(kind="rt"),
    )
    assert tel.usable and tel.unusable == ""


def test_the_step_that_starts_the_braking_says_why():
    # the paper's loop (coast_max_m 0): lost_after_steps periods without a usable step
    profile = memory_profile(straight_keys(3))
    state = ControllerState(key_index=1, ref_step=1, e_c0=0.0, parallax0=0.5, v=0.3)
    _, _, tel = step(
        state, Measurement(0, False), profile, ControllerConfig(coast_max_m=0.0, kind="rt", lost_after_steps=1)
    )
    assert tel.status == "stopping" and tel.unusable.startswith("no measurement")


def test_the_command_is_saturated_at_the_robots_omega_max():
    profile = memory_profile(straight_keys(3))
    config = ControllerConfig(kind="rt", max_epipole_deg=90.0)
    state = ControllerState(key_index=1, ref_step=5, e_c0=0.0, parallax0=0.5)
    m = Measurement(150, True, e_c=1.5, parallax_rad=0.5, derotated_error=0.1)  # 56 deg off: a large command
    assert abs(step(state, m, profile, config)[1].omega) > 0.2  # no limit given: none applied
    assert step(state, m, profile, config, omega_max=0.2)[1].omega == pytest.approx(-0.2)


def test_lost_tracking_decelerates_to_a_stop():
    # the paper's loop (coast_max_m 0); test_coasting_* below for the default
    profile = memory_profile(straight_keys(3))
    config = ControllerConfig(coast_max_m=0.0, kind="rt", lost_after_steps=3, decel_mps2=0.5, min_inliers=20)
    good = Measurement(50, True, e_c=0.1, parallax_rad=0.5, derotated_error=3.0)
    state, command, _ = step(initial_state(1), good, profile, config)
    state, command, _ = step(state, good, profile, config)
    v0, omega0 = command.v, command.omega
    assert v0 > 0 and omega0 != 0
    # too few inliers (but no collapse: 18 > 0.3 * 50), then failed geometry
    bad = [Measurement(18, True, e_c=0.1, parallax_rad=0.5, derotated_error=3.0), Measurement(40, False)]
    state, command, tel = step(state, bad[0], profile, config)  # omega_t decays
    decay = math.exp(-config.control_period_s / config.hold_decay_s)
    assert (command.v, tel.status, tel.lost_steps) == (v0, "running", 1) and command.omega == pytest.approx(
        omega0 * decay
    )
    state, _, _ = step(state, good, profile, config)  # a good step resets the count
    assert state.lost_steps == 0
    v_log, statuses = [], []
    for k in range(20):
        state, command, tel = step(state, bad[k % 2], profile, config)
        v_log.append(command.v)
        statuses.append(state.status)
        if state.status == "lost":
            break
    assert statuses[:2] == ["running", "running"] and statuses[2] == "stopping" and statuses[-1] == "lost"
    braking = np.array(v_log[2:])
    np.testing.assert_allclose(np.diff(np.concatenate([[v0], braking]))[:-1], -0.05)
    assert braking[-1] == 0.0 and command.omega == 0.0
    state, command, _ = step(state, good, profile, config)  # lost is terminal
    assert state.status == "lost" and command.v == command.omega == 0.0


def test_rt_and_rt_plus_follow_an_arc():
    """On a left arc both controllers follow the path; RT+ flies omega_bar near the keys
    (guard) and its omega varies less than RT's, which restarts from 0 at every key."""
    kappa, points = 0.3, scene(np.random.default_rng(2), n=400, z_max=6.0)
    arc = [arc_pose(kappa, s) for s in np.arange(0.0, 5.0, 1.0)]
    spread, off_path = {}, {}
    for kind in ("rt", "rt+"):
        state, log = run(ControllerConfig(kind=kind), arc, points, arc[0])
        assert state.status == "completed"
        running = [tel for _, tel in log if tel.status == "running"]
        if kind == "rt+":
            latched = [tel for tel in running if tel.weight == 0.0]  # omega_t is the heading hold
            assert latched and all(tel.omega == pytest.approx(0.5 * tel.omega_t + tel.omega_bar) for tel in latched)
            assert all(tel.omega_bar > 0 for tel in latched)
        spread[kind] = np.std([tel.omega for tel in running])
        off_path[kind] = max(abs(math.hypot(x + 1 / kappa, z) - 1 / kappa) for (x, z, _), _ in log)
    assert off_path["rt+"] < 0.02 and off_path["rt"] < 0.05
    assert spread["rt+"] < 0.6 * spread["rt"]


def coasting_arc_run(coast_max_m, drop_rate=0.7, seed=2):
    """RT+ along a left arc of 6 keys with ``drop_rate`` of the frames dropped (seeded), the
    odometry 2 % long in v and 3 % short in omega; (state, log, largest distance off the arc)."""
    kappa, points = 0.15, scene(np.random.default_rng(2), n=400, z_max=10.0)
    arc = [arc_pose(kappa, s) for s in np.arange(0.0, 6.0, 1.0)]
    drops = np.random.default_rng(seed).random(4000) < drop_rate
    config = ControllerConfig(kind="rt+", coast_max_m=coast_max_m)
    state, log = run(config, arc, points, arc[0], dropped=lambda k: bool(drops[k]), odometry_scale=(1.02, 0.97))
    off = max(abs(math.hypot(x + 1 / kappa, z) - 1 / kappa) for (x, z, _), _ in log)
    return state, log, off


def test_coasting_drives_through_dropped_frames_that_end_the_run_without_it():
    """70 % of the frames dropped: the decaying hold counts the gaps and stops; coasting on the
    (imperfect) odometry completes the arc close to it, never coasting farther than allowed."""
    state, _, _ = coasting_arc_run(0.0)
    assert state.status == "stopping"
    state, log, off = coasting_arc_run(1.5)
    assert state.status == "completed" and off < 0.05
    coasted = [tel.coast_m for _, tel in log]
    assert 0 < max(coasted) <= 1.5 and sum(1 for _, tel in log if tel.unusable) > 0.6 * len(log)


def test_coasting_stops_past_its_distance():
    """A blackout from period 30 on: coasting steers on for coast_max_m of odometry (far past
    lost_after_steps periods), then brakes as lost tracking does."""
    profile, points = memory_profile(straight_keys(8)), scene(np.random.default_rng(2), n=400, z_max=10.0)
    config = ControllerConfig(kind="rt", coast_max_m=0.8)
    state, log = run(config, straight_keys(8), points, (0.0, 0.0, 0.0), dropped=lambda k: k >= 30)
    stop = log[-1][1]
    assert state.status == "stopping" and stop.unusable and stop.lost_steps > config.lost_after_steps
    assert 0.8 < stop.coast_m <= 0.8 + profile.v.max() * config.control_period_s
    assert log[-2][1].coast_m <= 0.8 and log[-2][1].status == "running"


def test_coasting_confirms_a_switch_over_the_periods_not_the_measurements():
    """With frames dropped the switching signal's increments come far apart: coasting, one
    increment that spans switch_confirm_increments periods confirms the switch; without
    coasting it takes that many increments."""
    profile = memory_profile(straight_keys(4))
    n_before = math.ceil(profile.tau[1] / 0.1)
    frames = [10 - 0.1 * k for k in range(n_before)] + [1.0, None, None, 1.1]  # None: a dropped frame
    for coast_max_m, switches in ((0.0, False), (1.0, True)):
        config = ControllerConfig(
            kind="rt", switching="image-error", coast_max_m=coast_max_m, switch_parallax_share=1.0
        )
        state, switched = initial_state(1), False
        for err in frames:
            m = (
                Measurement(0, False)
                if err is None
                else Measurement(50, True, e_c=0.0, parallax_rad=0.5, image_error=err, derotated_error=math.nan)
            )
            state, _, tel = step(state, m, profile, config)
            switched |= tel.switched
        assert switched == switches


def test_with_nothing_to_carry_coasting_waits_as_the_bare_loop_and_baselines_never_coast():
    """Coasting needs a geometry: a target never measured (no reference yet, no switch's prior)
    is not steered blind for coast_max_m; it waits lost_after_steps periods, as without
    coasting. The baselines have no epipole to carry: they stop after as many periods."""
    profile = memory_profile(straight_keys(3))
    nothing = Measurement(0, False)
    for kind in ("rt", "rt+", "centroid", "pose"):
        config = ControllerConfig(kind=kind)  # coasting on, the default
        assert config.coast_max_m > 0
        state = replace(initial_state(1), v=0.3) if kind in ("rt", "rt+") else ControllerState(key_index=1, v=0.3)
        if kind in ("centroid", "pose"):  # measured once: a baseline has its reference from the start
            state = replace(state, ref_step=3, peak_inliers=100)
        for _ in range(config.lost_after_steps):
            state, _, tel = step(state, nothing, profile, config)
        assert tel.status != "running" and tel.lost_steps == config.lost_after_steps, kind
        assert tel.coast_m < config.coast_max_m, kind  # it stopped well before the coast distance


def test_a_key_passed_while_coasting_keeps_counting_the_blind_distance():
    """A 'passed' switch comes from a gated measurement (the key behind): it does not steer, so
    the next key starts with the distance coasted so far, not from 0."""
    profile = memory_profile(straight_keys(4))
    config = ControllerConfig(kind="rt+")
    away = Measurement(150, True, e_c=0.05, key_ahead=False, parallax_rad=0.4, derotated_error=0.1)
    late = ControllerState(
        key_index=1,
        ref_step=round(profile.tau[1] / config.control_period_s) + 1,
        e_c0=0.0,
        peak_inliers=200,
        parallax0=0.5,
        v=0.3,
        e_c_hat=0.01,
        range_hat=0.5,
        coast_m=0.9,
        lost_steps=3,
    )
    state, _, tel = step(late, away, profile, config)
    assert tel.switched and tel.switch_reason == "passed" and state.key_index == 2
    assert state.coast_m == pytest.approx(0.9 + 0.3 * config.control_period_s)
    usable = Measurement(150, True, e_c=0.0, parallax_rad=0.4, derotated_error=0.1)
    assert step(state, usable, profile, config)[0].coast_m == 0.0  # the next key seen: no longer blind
