"""The control laws: the reference (8) and the tracking law of RT (10), with the carried
reference of a switch that comes before omega_t has reached 0."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt


def reference(e_c0: npt.ArrayLike, t: npt.ArrayLike, tau: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """Reference (8) and its analytic time derivative, broadcast over e_c0, t (s), tau (s).

    e_d = e_c0 / 2 (1 + cos(pi t / tau)) for t <= tau, 0 after;
    de_d/dt = -e_c0 pi / (2 tau) sin(pi t / tau) for t <= tau, 0 after.
    """
    e_c0, t, tau = (np.asarray(a, dtype=float) for a in (e_c0, t, tau))
    before = t <= tau
    phase = np.pi * np.minimum(t, tau) / tau
    e_d = np.where(before, e_c0 / 2 * (1 + np.cos(phase)), 0.0)
    de_d_dt = np.where(before, -e_c0 * np.pi / (2 * tau) * np.sin(phase), 0.0)
    return e_d, de_d_dt


def smoothstep(x: float) -> float:
    """3 x^2 - 2 x^3 on [0, 1]: from 0 to 1 with zero slope at both ends."""
    return x * x * (3.0 - 2.0 * x)


def carried_reference(e_c0: float, carry: float, t: float, tau: float, fade_s: float) -> tuple[float, float]:
    """The reference (8) that starts with the robot's rotation ``carry`` (rad/s) at the switch.

    The carried rotation c(t) = carry (1 - smoothstep(t / fade_s)) turns the epipole by
    (1 + e_c0^2) Phi(t), Phi = integral of c (rotational part of (7)); the reference starts from
    e_c0 plus that turn and vanishes by tau like (8): e_d = (e_c0 + (1 + e_c0^2) Phi) (1 + cos(pi t / tau)) / 2.
    At t = 0 the law (10) with ``distance="none"`` then commands ``carry``, not 0, so omega is
    continuous across a switch that came before omega_t had reached 0; with carry = 0 this is (8).
    Steps without a usable measurement before the reference starts decay the carry with omega_t.
    """
    x = min(t / fade_s, 1.0)
    phi = carry * fade_s * (x - x**3 + x**4 / 2)  # integral of 1 - 3x^2 + 2x^3
    rate = carry * (1.0 - smoothstep(x))
    gain = 1.0 + e_c0**2
    # the reference of the turned e_c0, and (8)'s shape, of e_c0 = 1, in one call
    (e_d, shape), (de_d_dt, _) = reference(np.array([e_c0 + gain * phi, 1.0]), t, tau)
    return float(e_d), float(de_d_dt + gain * rate * shape)


def tracking_omega(
    e_c: npt.ArrayLike,
    e_d: float | np.ndarray,
    de_d_dt: float | np.ndarray,
    k_c: float | np.ndarray,
    v: float | np.ndarray = 0.0,
    d: float | np.ndarray | None = None,
) -> np.ndarray:
    """RT (10), alpha_x = 1: omega_t = sin(phi-psi)/d v + cos^2(phi-psi) (de_d/dt - k_c (e_c - e_d)).

    phi - psi = arctan(e_c) (5). ``d`` is the SIGNED distance to the key (negative while
    approaching a key ahead); ``d=None`` drops the unobservable first term. Broadcasts.
    """
    e_c = np.asarray(e_c, dtype=float)
    cos2 = 1.0 / (1.0 + e_c**2)  # cos^2(arctan e_c)
    omega_t = cos2 * (de_d_dt - k_c * (e_c - e_d))
    if d is not None:
        omega_t = omega_t + e_c * np.sqrt(cos2) / d * v  # sin(arctan e_c) = e_c cos(arctan e_c)
    return omega_t
