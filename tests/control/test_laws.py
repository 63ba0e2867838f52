"""control/laws.py: the reference (8) and its carried form; checked on their definitions."""

from __future__ import annotations

import numpy as np
import pytest

from visnav_cli.control.laws import carried_reference, reference


def test_reference_matches_its_definition_and_derivative():
    e_c0, tau = 0.3, 2.5
    t = np.linspace(0.0, 2 * tau, 401)
    e_d, de_d = reference(e_c0, t, tau)
    assert e_d.shape == de_d.shape == t.shape
    assert e_d[0] == pytest.approx(e_c0)
    assert reference(e_c0, tau, tau)[0] == pytest.approx(0.0, abs=1e-15)
    assert np.all(e_d[t > tau] == 0.0) and np.all(de_d[t > tau] == 0.0)
    assert np.all(np.diff(e_d[t <= tau]) < 0)  # monotone zeroing
    h = 1e-6
    inner = t[(t > h) & (t < tau - h)]
    fd = (reference(e_c0, inner + h, tau)[0] - reference(e_c0, inner - h, tau)[0]) / (2 * h)
    np.testing.assert_allclose(reference(e_c0, inner, tau)[1], fd, atol=1e-8)
    assert reference(e_c0, 0.0, tau)[1] == 0.0  # smooth start: no jump of omega_t at a switch


def test_carried_reference_is_the_reference_without_a_carry_and_ends_at_zero():
    tau, fade = 2.5, 1.0
    t = np.linspace(0.0, 3.0, 301)
    for e_c0 in (-0.4, 0.0, 0.3):
        plain = [carried_reference(e_c0, 0.0, s, tau, fade) for s in t]
        np.testing.assert_allclose(plain, np.stack(reference(e_c0, t, tau), axis=1))
        carried = np.array([carried_reference(e_c0, 0.25, s, tau, fade) for s in t])
        assert carried[0, 0] == e_c0 and carried[0, 1] == pytest.approx(0.25 * (1 + e_c0**2))
        np.testing.assert_allclose(np.gradient(carried[:, 0], t)[1:-1], carried[1:-1, 1], atol=2e-3)
        assert np.all(carried[t > tau] == 0.0)
