"""Coasting on odometry (visnav_cli/control/coast.py): the carried geometry against the exact
planar geometry of tests/control/loop.py, the reference's late start, the next key's prior."""

from __future__ import annotations

import math

import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from tests.control.loop import advance, epipole, memory_profile, relative
from visnav_cli.control import coast
from visnav_cli.control.laws import reference

DT = 0.1


@settings(max_examples=200, deadline=None)
@given(
    x=st.floats(-1.0, 1.0),
    z=st.floats(-3.0, -0.4),
    phi=st.floats(-0.6, 0.6),
    v=st.floats(0.0, 0.5),
    omega=st.floats(-0.6, 0.6),
)
def test_the_carried_epipole_is_the_epipole_after_the_motion(x, z, phi, v, omega):
    """A key seen at (x, z, phi) (the robot in the key's frame), the robot drives one period of
    (v, omega): the carried epipole's bearing is the exact one's, to the chord's error along
    the arc (relative (omega dt)^2 / 24 of the step, far below 1e-4 rad here), wherever both
    bearings are within MAX_BEARING_RAD of the axis."""
    before = relative((x, z, phi), (0.0, 0.0, 0.0))
    after = relative(advance((x, z, phi), v, omega, DT), (0.0, 0.0, 0.0))
    e_c, range_m = epipole(*before), math.hypot(x, z)
    carried, carried_range = coast.carried_epipole(e_c, range_m, v * DT, omega * DT)
    exact = epipole(*after)
    # within the bound a carried bearing keeps (beyond it, the key's side: the next test), for a
    # key ahead before and after (one behind has the epipole of the line's other end: a switch's)
    assume(max(abs(math.atan(e_c)), abs(math.atan(exact))) < coast.MAX_BEARING_RAD)
    assume(all(z_k * math.cos(phi_k) - x_k * math.sin(phi_k) < 0 for x_k, z_k, phi_k in (before, after)))
    assert math.atan(carried) == pytest.approx(math.atan(exact), abs=1e-4)
    assert carried_range == pytest.approx(math.hypot(after[0], after[1]), abs=1e-4)


def test_the_translation_moves_the_bearing_of_a_key_off_the_axis():
    """Driving straight towards a key 1 m ahead and 0.2 m right, its bearing grows: the
    rotation alone (turned_epipole) would keep it."""
    e_c = 0.2
    carried, range_m = coast.carried_epipole(e_c, math.hypot(1.0, 0.2), 0.5, 0.0)
    assert carried == pytest.approx(0.4) and range_m == pytest.approx(math.hypot(0.5, 0.2))
    assert coast.turned_epipole(e_c, 0.0) == e_c


def test_a_key_the_motion_passes_stays_at_the_bearings_bound_on_its_side():
    carried, _ = coast.carried_epipole(0.1, 0.5, 0.8, 0.0)
    assert carried == pytest.approx(math.tan(coast.MAX_BEARING_RAD))


@pytest.mark.parametrize("pending", [0, 3, 7, 40])
def test_a_late_reference_meets_the_first_measurement_on_the_switchs_clock(pending):
    """The key's first measurement comes ``pending`` periods after the switch: the reference
    goes on from there (at most tau / 2 on), through the measured epipole; on time, it is (8)."""
    tau, e_c = 2.0, -0.3
    step0, e_c0 = coast.late_reference(e_c, pending, DT, tau)
    assert step0 == min(pending, 10)
    e_d, _ = reference(e_c0, step0 * DT, tau)
    assert float(e_d) == pytest.approx(e_c)
    if pending == 0:
        assert e_c0 == e_c


@pytest.mark.parametrize("heading_off", [-0.2, 0.0, 0.15])
def test_the_switch_prior_is_the_next_keys_epipole_from_the_key_reached(heading_off):
    """At a key of a left arc, turned ``heading_off`` from its heading (heading error
    phi_key - phi = -heading_off), the prior from the memory's epipole is the epipole of the
    next key seen from there."""
    kappa = 0.3
    keys = [(-(1 - math.cos(kappa * s)) / kappa, math.sin(kappa * s) / kappa, kappa * s) for s in (0.0, 1.0, 2.0)]
    e_m = memory_profile(keys).e_m
    at = (keys[1][0], keys[1][1], keys[1][2] + heading_off)
    seen = epipole(*relative(at, keys[2]))
    assert coast.switch_prior(float(e_m[2]), -heading_off) == pytest.approx(seen, abs=1e-12)
    assert coast.switch_prior(float(e_m[2]), math.nan) == pytest.approx(float(e_m[2]), abs=1e-12)


def test_odometry_must_be_finite():
    with pytest.raises(ValueError, match="odometry must be finite"):
        coast.OdometryStep(math.nan, 0.0)
    assert coast.commanded_step(0.3, -0.2, DT) == coast.OdometryStep(0.3 * DT, -0.2 * DT)
