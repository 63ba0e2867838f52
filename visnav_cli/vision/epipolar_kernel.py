"""The planar estimator's inner loops compiled with numba (:mod:`visnav_cli.vision.epipolar`).

The planar E = [[0, a, 0], [b, 0, c], [0, d, 0]] of the paper's (3) under planar motion has 4
entries, and every residual of a match is a few products of its per-match monomials with them:

- ``products`` (N, 4): ``xc_x xt_y, xc_y xt_x, xc_y xt_z, xc_z xt_y``, so that the algebraic
  error ``Xc^T E Xt = products . (a, b, c, d)``;
- ``quad_t`` (N, 4): ``xt_y^2, xt_x^2, xt_x xt_z, xt_z^2``, so that
  ``|E Xt|^2 = quad_t . (a^2 + d^2, b^2, 2 b c, c^2)``;
- ``quad_c`` (N, 4): ``xc_y^2, xc_x^2, xc_x xc_z, xc_z^2``, so that
  ``|E^T Xc|^2 = quad_c . (b^2 + c^2, a^2, 2 a d, d^2)``.

The symmetric residual of a match is ``|alg| (1 / |E Xt| + 1 / |E^T Xc|) / 2``: the sine of the
angle between each bearing and its partner's epipolar plane, averaged over the two views.

:func:`best_hypothesis` scores RANSAC's minimal samples (each one's E from the null vector of its
3 rows in closed form: the 4-D cross product of the rows) with the MSAC cost, and leaves a sample
as soon as its partial cost reaches the best one so far (it cannot win then); :func:`best_azimuth`
scores a scan of translation azimuths at one yaw the same way; :func:`residuals`
gives one E's residuals; :func:`refine` is the Gauss-Newton minimisation of the inliers' signed
residual over the motion's 2 degrees of freedom. They replace numpy code that made many small
arrays per hypothesis and per iteration: the arithmetic is float64, and its last bits need not
be numpy's (a different order of the same sums).
"""

from __future__ import annotations

import math

import numpy as np

from visnav_cli.compiled import compiled

#: The smallest squared norm of an epipolar line (keeps a bearing on the epipole finite).
_TINY = float(np.finfo(np.float64).tiny)
#: A sample's rows span less than 3 dimensions when their volume is below this share of the
#: product of their lengths (1 for orthogonal rows): its minors are then rounding, not an E.
_DEGENERATE_VOLUME = 1e-12


@compiled
def _null_vector(rows: np.ndarray, out: np.ndarray) -> float:
    """The null vector of a (3, 4) matrix into ``out`` (4,), unit length: its signed 3x3 minors
    (the 4-D cross product of the rows). Returns the norm before scaling, the rows' 3-volume: 0
    where it is below :data:`_DEGENERATE_VOLUME` of the product of the rows' norms (rank below 3:
    no E, and the minors are rounding)."""
    norm2 = 0.0
    for j in range(4):
        c0, c1, c2 = (1, 2, 3) if j == 0 else (0, 2, 3) if j == 1 else (0, 1, 3) if j == 2 else (0, 1, 2)
        minor = (
            rows[0, c0] * (rows[1, c1] * rows[2, c2] - rows[1, c2] * rows[2, c1])
            - rows[0, c1] * (rows[1, c0] * rows[2, c2] - rows[1, c2] * rows[2, c0])
            + rows[0, c2] * (rows[1, c0] * rows[2, c1] - rows[1, c1] * rows[2, c0])
        )
        out[j] = -minor if j % 2 else minor
        norm2 += minor * minor
    norm = math.sqrt(norm2)
    lengths = 1.0
    for k in range(3):
        lengths *= math.sqrt(rows[k, 0] ** 2 + rows[k, 1] ** 2 + rows[k, 2] ** 2 + rows[k, 3] ** 2)
    if not norm > _DEGENERATE_VOLUME * lengths:
        return 0.0
    for j in range(4):
        out[j] /= norm
    return norm


@compiled
def _residual(products: np.ndarray, quad_t: np.ndarray, quad_c: np.ndarray, n: int, e: np.ndarray) -> float:
    """The symmetric residual of match ``n`` for the planar E of entries ``e`` = (a, b, c, d)."""
    a, b, c, d = e[0], e[1], e[2], e[3]
    alg: float = abs(products[n, 0] * a + products[n, 1] * b + products[n, 2] * c + products[n, 3] * d)
    n2_t = quad_t[n, 0] * (a * a + d * d) + quad_t[n, 1] * b * b + quad_t[n, 2] * 2.0 * b * c + quad_t[n, 3] * c * c
    n2_c = quad_c[n, 0] * (b * b + c * c) + quad_c[n, 1] * a * a + quad_c[n, 2] * 2.0 * a * d + quad_c[n, 3] * d * d
    return 0.5 * (alg / math.sqrt(max(n2_t, _TINY)) + alg / math.sqrt(max(n2_c, _TINY)))


@compiled
def best_hypothesis(
    products: np.ndarray,
    quad_t: np.ndarray,
    quad_c: np.ndarray,
    samples: np.ndarray,
    limit: float,
    best_cost: float,
    best_e: np.ndarray,
) -> float:
    """The MSAC cost ``sum min(r, limit)^2`` of each sample's E, keeping the lowest below ``best_cost``.

    Args:
        products, quad_t, quad_c: (N, 4) per-match monomials (module docstring).
        samples: (H, 3) indices of the minimal samples.
        limit: the inlier threshold (rad), where the cost is truncated.
        best_cost: the cost to beat (inf for none yet).
        best_e: (4,) written with the entries (a, b, c, d) of a sample that beats it.

    Returns:
        The lowest cost: ``best_cost`` when no sample beats it (``best_e`` untouched).
    """
    rows = np.empty((3, 4))
    e = np.empty(4)
    for h in range(samples.shape[0]):
        for k in range(3):
            rows[k] = products[samples[h, k]]
        if _null_vector(rows, e) == 0.0:
            continue  # a degenerate sample defines no E
        best_cost = _kept(products, quad_t, quad_c, e, limit, best_cost, best_e)
    return best_cost


@compiled
def best_azimuth(
    products: np.ndarray,
    quad_t: np.ndarray,
    quad_c: np.ndarray,
    phi: float,
    n_azimuths: int,
    limit: float,
    best_cost: float,
    best_e: np.ndarray,
) -> float:
    """As :func:`best_hypothesis`, for the planar Es of the yaw ``phi`` and ``n_azimuths``
    translation azimuths theta = pi k / n_azimuths (t and -t give the same residuals)."""
    for k in range(n_azimuths):
        e = planar_entries(math.pi * k / n_azimuths, phi)[0]
        e /= math.sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2] + e[3] * e[3])
        best_cost = _kept(products, quad_t, quad_c, e, limit, best_cost, best_e)
    return best_cost


@compiled
def _kept(
    products: np.ndarray,
    quad_t: np.ndarray,
    quad_c: np.ndarray,
    e: np.ndarray,
    limit: float,
    best_cost: float,
    best_e: np.ndarray,
) -> float:
    """The lower of ``best_cost`` and the MSAC cost of the E of entries ``e``, copying ``e`` into
    ``best_e`` when it is lower (its scoring stops once it reaches ``best_cost``)."""
    cost = _msac(products, quad_t, quad_c, e, limit, best_cost)
    if cost < best_cost:
        best_e[:] = e
        return cost
    return best_cost


@compiled
def _msac(
    products: np.ndarray, quad_t: np.ndarray, quad_c: np.ndarray, e: np.ndarray, limit: float, stop: float
) -> float:
    """The MSAC cost ``sum min(r, limit)^2`` of the E of entries ``e``, or a partial sum once it reaches ``stop``."""
    cost = 0.0
    for n in range(products.shape[0]):
        r = min(_residual(products, quad_t, quad_c, n, e), limit)
        cost += r * r
        if cost >= stop:
            break
    return cost


@compiled
def residuals(products: np.ndarray, quad_t: np.ndarray, quad_c: np.ndarray, e: np.ndarray) -> np.ndarray:
    """(N,) symmetric residuals (rad) of the planar E of entries ``e`` (4,)."""
    out = np.empty(products.shape[0])
    for n in range(products.shape[0]):
        out[n] = _residual(products, quad_t, quad_c, n, e)
    return out


@compiled
def planar_entries(theta: float, phi: float) -> np.ndarray:
    """(3, 4) the entries (a, b, c, d) = (E01, E10, E12, E21) of the planar E = [t]x R,
    t = (sin theta, 0, cos theta), R the yaw by phi (epipolar._planar_rotation's), and their
    derivatives by theta and by phi."""
    st, ct, sp, cp = math.sin(theta), math.cos(theta), math.sin(phi), math.cos(phi)
    out = np.empty((3, 4))
    out[0, 0], out[0, 1], out[0, 2], out[0, 3] = -ct, ct * cp + st * sp, ct * sp - st * cp, st
    out[1, 0], out[1, 1], out[1, 2], out[1, 3] = st, ct * sp - st * cp, -st * sp - ct * cp, ct
    out[2, 0], out[2, 1], out[2, 2], out[2, 3] = 0.0, st * cp - ct * sp, ct * cp + st * sp, 0.0
    return out


@compiled
def _normal_equations(
    products: np.ndarray, quad_t: np.ndarray, quad_c: np.ndarray, theta: float, phi: float
) -> tuple[float, float, float, float, float, float]:
    """Gauss-Newton's ``J^T J`` (its 00, 01, 11 entries), ``J^T r`` and ``r^T r`` of the signed
    residuals ``alg (1 / |E Xt| + 1 / |E^T Xc|) / 2`` at (theta, phi)."""
    entries = planar_entries(theta, phi)
    a, b, c, d = entries[0, 0], entries[0, 1], entries[0, 2], entries[0, 3]
    w_t = np.array([a * a + d * d, b * b, 2.0 * b * c, c * c])
    w_c = np.array([b * b + c * c, a * a, 2.0 * a * d, d * d])
    dw_t, dw_c = np.empty((2, 4)), np.empty((2, 4))
    for k in range(2):
        da, db, dc, dd = entries[k + 1, 0], entries[k + 1, 1], entries[k + 1, 2], entries[k + 1, 3]
        dw_t[k, 0], dw_t[k, 1], dw_t[k, 2], dw_t[k, 3] = (
            2 * (a * da + d * dd),
            2 * b * db,
            2 * (db * c + b * dc),
            2 * c * dc,
        )
        dw_c[k, 0], dw_c[k, 1], dw_c[k, 2], dw_c[k, 3] = (
            2 * (b * db + c * dc),
            2 * a * da,
            2 * (da * d + a * dd),
            2 * d * dd,
        )
    jtj00 = jtj01 = jtj11 = jtr0 = jtr1 = rr = 0.0
    for n in range(products.shape[0]):
        alg = n2_t = n2_c = 0.0
        dalg0 = dalg1 = dn2_t0 = dn2_t1 = dn2_c0 = dn2_c1 = 0.0
        for j in range(4):
            p, q_t, q_c = products[n, j], quad_t[n, j], quad_c[n, j]
            alg += p * entries[0, j]
            n2_t += q_t * w_t[j]
            n2_c += q_c * w_c[j]
            dalg0 += p * entries[1, j]
            dalg1 += p * entries[2, j]
            dn2_t0 += q_t * dw_t[0, j]
            dn2_t1 += q_t * dw_t[1, j]
            dn2_c0 += q_c * dw_c[0, j]
            dn2_c1 += q_c * dw_c[1, j]
        inv_t, inv_c = 1.0 / math.sqrt(max(n2_t, _TINY)), 1.0 / math.sqrt(max(n2_c, _TINY))
        scale = inv_t + inv_c
        inv_t3, inv_c3 = inv_t * inv_t * inv_t, inv_c * inv_c * inv_c
        r = 0.5 * alg * scale
        # d(1 / n) = -d(n^2) / (2 n^3)
        j0 = 0.5 * (dalg0 * scale - 0.5 * alg * (dn2_t0 * inv_t3 + dn2_c0 * inv_c3))
        j1 = 0.5 * (dalg1 * scale - 0.5 * alg * (dn2_t1 * inv_t3 + dn2_c1 * inv_c3))
        jtj00 += j0 * j0
        jtj01 += j0 * j1
        jtj11 += j1 * j1
        jtr0 += j0 * r
        jtr1 += j1 * r
        rr += r * r
    return jtj00, jtj01, jtj11, jtr0, jtr1, rr


@compiled
def refine(
    products: np.ndarray,
    quad_t: np.ndarray,
    quad_c: np.ndarray,
    theta: float,
    phi: float,
    iterations: int,
    damping: float,
    tolerance_rad: float,
) -> tuple[float, float]:
    """Gauss-Newton from (theta, phi): at most ``iterations`` steps of the damped normal equations,
    each kept only when it lowers the sum of squared residuals, until a step is below
    ``tolerance_rad``. Returns the final (theta, phi)."""
    jtj00, jtj01, jtj11, jtr0, jtr1, rr = _normal_equations(products, quad_t, quad_c, theta, phi)
    for _ in range(iterations):
        a00, a11 = jtj00 + damping, jtj11 + damping
        det = a00 * a11 - jtj01 * jtj01
        d0 = -(a11 * jtr0 - jtj01 * jtr1) / det
        d1 = -(a00 * jtr1 - jtj01 * jtr0) / det
        trial = _normal_equations(products, quad_t, quad_c, theta + d0, phi + d1)
        if not trial[5] < rr:  # (a NaN step ends it too)
            break
        theta, phi = theta + d0, phi + d1
        jtj00, jtj01, jtj11, jtr0, jtr1, rr = trial
        if max(abs(d0), abs(d1)) < tolerance_rad:
            break
    return theta, phi
