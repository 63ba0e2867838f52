"""Epipolar geometry on the sphere, the paper's (3) and (4): essential matrix, epipoles, rotation.

Bearings ``xc`` (current view) and ``xt`` (target key image) are unit vectors, (N, 3), row i
of one matched with row i of the other. With ``Xc = R Xt + t`` (a point of the target camera
frame mapped to the current camera frame) the epipolar constraint (3) is

    Xc^T E Xt = 0,   E = [t]x R.

The **current epipole** ``e_c`` is the left null vector of E (``E^T e_c = 0``; it is the
direction of ``t``, the target camera's centre seen from the current camera) and the **target
epipole** ``e_t`` the right null vector (the current centre seen from the target camera);
``e_cx = e_c,x / e_c,z`` and ``e_tx = e_t,x / e_t,z`` are the paper's feedback (4).

Estimators (method.md section 3):

- ``planar`` (default): planar motion (rotation about the camera's y axis, translation in its
  x-z plane) gives ``E = [[0, a, 0], [b, 0, c], [0, d, 0]]``; 4 unknowns up to scale, minimal
  sample 3 matches; ``e_cx = -d / a``, ``e_tx = -c / b``.
- ``eight-point`` (paper): the linear 8-point algorithm on bearings with rank-2 projection.

Both run inside a RANSAC over hypotheses: minimal samples drawn in batches from the seeded
generator, each scored with the MSAC (truncated quadratic) cost (the planar estimator's in
compiled loops, :mod:`visnav_cli.vision.epipolar_kernel`, each sample's E in closed form and left
once its cost cannot win; the 8-point's null vectors from one batched QR per batch, its
hypotheses scored at once); it stops adaptively, once an all-inlier sample would
have been drawn with the given confidence (at least ``min_hypotheses``, at most
``n_hypotheses``). Then local optimisation: a least-squares refit on the inliers and a
re-score, repeated (at most 3 times) until the inliers settle, and for the planar estimator a
Gauss-Newton minimisation of the inliers' residual over the motion's 2 degrees of freedom (the
linear refit is biased under noise). The residual is the sine of the angle between a bearing
and the epipolar plane of its partner, averaged over the two views.

Degenerate input raises :class:`GeometryError`: fewer matches than the minimal sample,
non-finite bearings, fewer consistent matches than the minimal sample, or inliers that leave E
undetermined (a null space of more than one dimension): no baseline (pure rotation), all points
on one 3-D line or at the camera's height, all points on one plane (any plane for the 8-point,
a vertical one, a single wall, for the planar estimator). These are exact degeneracies, met by
noise-free data. Under noise the same configurations, and small baselines, give a result whose
epipole the noise decides: it carries ``parallax_rad``, the de-rotated parallax of its inliers
with the noise's share removed (about 0 without baseline), and the caller judges the epipole
by it (the controller's guard near the key).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Literal, Protocol, cast

import numpy as np

from visnav_cli.arrays import row_norms
from visnav_cli.camera.model import CentralCamera
from visnav_cli.errors import ConfigError, GeometryError

Estimator = Literal["planar", "eight-point"]
#: Matches in a minimal sample of each estimator (the fewest it accepts).
MIN_MATCHES: dict[str, int] = {"planar": 3, "eight-point": 8}
#: Entries of the row-major flattened E that the planar estimator solves for: a, b, c, d.
_PLANAR_ENTRIES = np.array([1, 3, 5, 7])
#: E is undetermined when its design matrix's second-smallest singular value is below this
#: fraction of the largest (a null space of two or more dimensions).
_DEGENERATE_RATIO = 1e-8
#: At most this many least-squares refits (each on the inliers of the previous one).
_MAX_REFITS = 3
#: Median de-rotated angle over median epipolar residual for noise alone: the 2-D angle's
#: Rayleigh median sqrt(2 ln 2) sigma_2 over the 1-D residual's half-normal median 0.6745 sigma_2
#: (both differences of two noisy bearings).
_PARALLAX_PER_RESIDUAL = math.sqrt(2.0 * math.log(2.0)) / 0.6744897501960817
#: Gauss-Newton of the planar refinement: at most this many iterations, a tiny damping (keeps
#: the 2x2 system solvable) and the step that ends it (rad).
_GN_ITERATIONS, _GN_DAMPING, _GN_TOLERANCE_RAD = 8, 1e-12, 1e-7
#: The local optimisation left the RANSAC winner's basin where it ends with fewer inliers than
#: this share of the winner's (a refit usually gains a few, Gauss-Newton may drop one or two).
_BASIN_SHARE = 0.95
#: The planar estimator's scan of translation azimuths (pi / this apart) at the best-fit rotation's yaw.
_SCAN_AZIMUTHS = 36
#: RANSAC draws its first min_hypotheses at once, then batches of this many.
_RANSAC_BATCH = 50
#: A unit epipole closer than this to the y axis has no x / z ratio (vertical motion).
_VERTICAL_EPIPOLE = 1e-9
#: All bearings parallel (Kabsch undetermined) below this ratio of singular values.
_PARALLEL_RATIO = 1e-12
#: Entries (00, 11, 22, 01, 02, 12) of a flattened symmetric 3x3 matching :func:`_quadratic`.
_QUAD_ENTRIES = np.array([0, 4, 8, 1, 2, 5])
_W = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])


@dataclass(frozen=True)
class EpipolarResult:
    """Two-view geometry between the current view and a target key image.

    Attributes:
        E: (3, 3) essential matrix, ``Xc^T E Xt = 0``, unit Frobenius norm, sign such that
            ``E ~ +[t]x R_cur_from_target``.
        e_c: (3,) unit current epipole (left null vector of E), oriented towards the target
            camera's centre: it is also the translation direction ``t / |t|``.
        e_t: (3,) unit target epipole (right null vector of E), oriented towards the current
            camera's centre as seen from the target camera.
        e_cx, e_tx: the paper's x-coordinates ``e_x / e_z`` (±inf for sideways motion; a
            vertical epipole raises GeometryError).
        R_cur_from_target: (3, 3) rotation with ``Xc ~ R Xt + t``.
        inliers: (N,) bool, the matches consistent with E (residual below the threshold).
        n_inliers: number of inliers.
        residual_rad: mean symmetric residual of the inliers, rad.
        parallax_rad: de-rotated parallax of the inliers, rad (see :func:`derotated_parallax`),
            with the bearing noise taken out (:func:`_denoised`): what the baseline gives.
        R_derotation: (3, 3) the best-fit (Kabsch) rotation of the inliers, ``Xc ~ R Xt``: the
            rotation between the views without the translation, well defined without
            baseline, where E's own rotation is not.
    """

    E: np.ndarray
    e_c: np.ndarray
    e_t: np.ndarray
    e_cx: float
    e_tx: float
    R_cur_from_target: np.ndarray
    inliers: np.ndarray
    n_inliers: int
    residual_rad: float
    parallax_rad: float
    R_derotation: np.ndarray

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, np.ndarray):
                value.flags.writeable = False

    @property
    def t_dir_cur(self) -> np.ndarray:
        """(3,) unit translation direction of ``Xc = R Xt + t`` in the current frame (= e_c)."""
        return self.e_c


def default_threshold(camera: CentralCamera) -> float:
    """RANSAC threshold in radians: the angle of about 2 px at the image centre (for the unified
    model 2 (1 + xi) / fx)."""
    return 2.0 * camera.centre_pixel_rad


def estimate_epipolar(
    xc: np.ndarray,
    xt: np.ndarray,
    rng: np.random.Generator,
    *,
    threshold_rad: float,
    estimator: Estimator = "planar",
    n_hypotheses: int = 500,
    confidence: float = 0.999,
    min_hypotheses: int = 100,
) -> EpipolarResult:
    """Robust essential matrix, epipoles and rotation from matched bearings.

    Args:
        xc: (N, 3) unit bearings in the current view.
        xt: (N, 3) unit bearings in the target key image, matched row by row with ``xc``.
        rng: seeded generator; the only source of randomness.
        threshold_rad: inlier threshold on the symmetric residual, rad (see
            :func:`default_threshold`).
        estimator: ``"planar"`` (default) or ``"eight-point"`` (the paper's).
        n_hypotheses: the most RANSAC hypotheses (minimal samples) drawn.
        confidence: RANSAC stops once an all-inlier sample would have been drawn with this
            probability, given the best hypothesis's inlier ratio ...
        min_hypotheses: ... and at least this many were drawn: under noise, the best of more
            hypotheses refits better (with 32, 0.5 px noise on the paper camera gave one
            consecutive-key epipole of -2.9 for -0.28).

    Raises:
        ConfigError: unknown estimator, non-positive threshold or hypothesis count.
        GeometryError: degenerate input (see the module docstring).
    """
    if estimator not in MIN_MATCHES:
        raise ConfigError(f"unknown essential-matrix estimator {estimator!r}; use one of {sorted(MIN_MATCHES)}")
    if not threshold_rad > 0.0:
        raise ConfigError(f"the RANSAC threshold must be positive, got {threshold_rad}")
    if n_hypotheses < 1:
        raise ConfigError(f"the RANSAC hypothesis count must be at least 1, got {n_hypotheses}")
    if not 0.0 < confidence < 1.0:
        raise ConfigError(f"the RANSAC confidence must be in (0, 1), got {confidence}")
    xc, xt = _check_matches(xc, xt)
    m = MIN_MATCHES[estimator]
    if len(xc) < m:
        raise GeometryError(f"{estimator} needs at least {m} matches, got {len(xc)}")
    if estimator == "planar":
        model: _Model = _PlanarModel(xc, xt)
    else:
        model = _LinearModel(xc, xt)

    # RANSAC, adaptive: batches of minimal samples, each batch's hypotheses scored with the MSAC
    # (truncated quadratic) cost; it stops once the best hypothesis's inlier ratio w makes a
    # further all-inlier sample unlikely to be missed, log(1 - confidence) / log(1 - w^m)
    # hypotheses, or at n_hypotheses.
    best_cost, inliers, E, drawn, needed = np.inf, None, None, 0, float(n_hypotheses)
    while drawn < min(max(needed, min_hypotheses), n_hypotheses):
        count = min(_RANSAC_BATCH if drawn else min_hypotheses, n_hypotheses - drawn)
        better = model.best(_sample_subsets(len(xc), m, count, rng), threshold_rad, best_cost)
        if better is not None:
            best_cost, inliers, E = better
            needed = _hypotheses_needed(np.count_nonzero(inliers) / len(xc), m, confidence)
        drawn += count
    # Planar, the yaw of the views' best-fit rotation with a scan of translation azimuths competes
    # too: where the parallax is little above the noise every minimal sample's E is poor, and the
    # best of them can be far from the motion (a points memory's consecutive keys 1 m apart at
    # 0.012 rad of parallax, the true epipole at 1.9 deg: the winner at -33 deg with 2190 of 2330
    # inliers, the scan's best at -3 deg with 2317).
    if isinstance(model, _PlanarModel) and (scanned := model.scan(_kabsch(xc, xt), threshold_rad, best_cost)):
        best_cost, inliers, E = scanned
    if inliers is None or E is None:  # every sample's rows left a null space of two or more dimensions
        raise _degenerate(estimator)

    # Local optimisation: least-squares refits on the inliers and re-scores, until the inliers settle.
    winner = E, inliers
    for _ in range(_MAX_REFITS):
        _consensus(inliers, m)
        E = _refit(model.design[inliers], estimator)
        residual = model.residuals(E)
        settled = np.array_equal(residual < threshold_rad, inliers)
        inliers = residual < threshold_rad
        if settled:
            break
    _consensus(inliers, m)
    if isinstance(model, _PlanarModel):  # the linear refit is biased under noise: minimise the residual itself
        E = model.refine(inliers, E)
        residual = model.residuals(E)
    # The refits can leave the RANSAC winner's basin where the parallax is little above the
    # threshold, for a geometry that fits markedly fewer matches (the autonomy study's points
    # memories: e_cx -5.9 with 1198 of 1376 inliers where the winner had 1341, its basin +0.05
    # with 1375): then the winner, refined (planar), is kept where it fits more.
    inliers = residual < threshold_rad
    if np.count_nonzero(inliers) < _BASIN_SHARE * np.count_nonzero(winner[1]):
        E_winner = model.refine(winner[1], winner[0]) if isinstance(model, _PlanarModel) else winner[0]
        residual_winner = model.residuals(E_winner)
        if np.count_nonzero(residual_winner < threshold_rad) > np.count_nonzero(inliers):
            E, residual = E_winner, residual_winner
            inliers = residual < threshold_rad
    n_inliers = _consensus(inliers, m)

    xc_in, xt_in = xc[inliers], xt[inliers]
    R_derotation = _kabsch(xc_in, xt_in)
    u, _, vt = np.linalg.svd(E)
    e_c, e_t = u[:, 2], vt[2]
    if estimator == "planar":
        rotations = _planar_rotation(E)[None]
    else:
        u_r = u * np.sign(np.linalg.det(u))
        vt_r = vt * np.sign(np.linalg.det(vt))
        rotations = np.stack([u_r @ _W @ vt_r, u_r @ _W.T @ vt_r])
    R, sign = _cheirality(xc_in, xt_in, rotations, e_c)
    e_c = sign * e_c
    e_t = e_t if e_t @ (R.T @ e_c) <= 0.0 else -e_t
    E = (E if (E * (_skew(e_c) @ R)).sum() >= 0.0 else -E) / np.linalg.norm(E)
    if min(np.hypot(e_c[0], e_c[2]), np.hypot(e_t[0], e_t[2])) < _VERTICAL_EPIPOLE:
        raise GeometryError("the epipole is vertical (motion along the camera's y axis): e_x / e_z is undefined")
    with np.errstate(divide="ignore"):  # +-inf for sideways motion, the epipole at infinity
        e_cx, e_tx = np.divide(e_c[0], e_c[2]), np.divide(e_t[0], e_t[2])
    return EpipolarResult(
        E=E,
        e_c=e_c,
        e_t=e_t,
        e_cx=float(e_cx),
        e_tx=float(e_tx),
        R_cur_from_target=R,
        inliers=inliers,
        n_inliers=n_inliers,
        residual_rad=float(residual[inliers].mean()),
        parallax_rad=_denoised(_median_angle(xc_in, xt_in, R_derotation), _median(residual[inliers])),
        R_derotation=R_derotation,
    )


def angle_between(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(N,) angles (rad) between the unit vectors (N, 3) ``a`` and ``b``, from their chord:
    2 arcsin(|a - b| / 2), exact for unit vectors and well conditioned at small angles."""
    chord = row_norms(a - b)
    angles: np.ndarray = 2.0 * np.arcsin(np.minimum(0.5 * chord, 1.0))
    return angles


def kabsch_rotation(xc: np.ndarray, xt: np.ndarray) -> np.ndarray:
    """Best-fit rotation ``R`` (3, 3) minimising ``sum |xc_i - R xt_i|^2`` (Kabsch).

    Args:
        xc, xt: (N, 3) matched unit bearings, current and target.

    Raises:
        GeometryError: fewer than 2 matches, or all bearings parallel (rotation undetermined).
    """
    xc, xt = _check_matches(xc, xt)
    if len(xc) < 2:
        raise GeometryError(f"a best-fit rotation needs at least 2 matches, got {len(xc)}")
    return _kabsch(xc, xt)


def _kabsch(xc: np.ndarray, xt: np.ndarray) -> np.ndarray:
    """:func:`kabsch_rotation` of checked bearings (N >= 2)."""
    u, s, vt = np.linalg.svd(xc.T @ xt)
    if s[1] <= _PARALLEL_RATIO * s[0]:
        raise GeometryError("all bearings are parallel: the rotation between the views is undetermined")
    d = np.sign(np.linalg.det(u @ vt))
    return cast(np.ndarray, (u * np.array([1.0, 1.0, d])) @ vt)


def derotated_error(xc: np.ndarray, xt: np.ndarray, R_cur_from_target: np.ndarray) -> float:
    """Median angle (rad) between ``xc_i`` and ``R xt_i``: the image error once the rotation is removed.

    The median, not the mean: a wrong match that passes the epipolar test (it lies near its
    partner's epipolar plane, anywhere along it) has an arbitrary angle, and a few of them
    would dominate a mean (with 30 % random outliers about 2 % of the inliers are such, and
    the mean parallax near a key was 5 times the true one).

    Args:
        xc, xt: (N, 3) matched unit bearings, N >= 1.
        R_cur_from_target: (3, 3) rotation, e.g. from :func:`estimate_epipolar` or
            :func:`kabsch_rotation`.
    """
    xc, xt = _check_matches(xc, xt)
    if len(xc) == 0:
        raise GeometryError("the image error needs at least 1 match")
    return _median_angle(xc, xt, np.asarray(R_cur_from_target, dtype=float))


def _median_angle(xc: np.ndarray, xt: np.ndarray, R_cur_from_target: np.ndarray) -> float:
    """:func:`derotated_error` of checked bearings (N >= 1) and a (3, 3) float rotation."""
    return _median(angle_between(xc, xt @ R_cur_from_target.T))


def _median(values: np.ndarray) -> float:
    """``float(np.median(values))`` of a 1-D float array (N >= 1) that the caller no longer
    needs (partitioned in place): the same partition and mean of the middle two, without
    np.median's generic overhead (a fifth of its time at 1,000 values)."""
    half = len(values) // 2
    values.partition([half - 1, half, -1] if len(values) % 2 == 0 else [half, -1])
    if math.isnan(values[-1]):  # (the partition puts NaN last; np.median gives NaN then)
        return math.nan
    return float(values[half]) if len(values) % 2 else float((values[half - 1] + values[half]) / 2)


def derotated_parallax(xc: np.ndarray, xt: np.ndarray) -> float:
    """De-rotated parallax (rad): the median angle between matched bearings after the Kabsch rotation.

    About zero for a pure rotation; grows with the baseline (method.md section 6, the guard).
    """
    return derotated_error(xc, xt, kabsch_rotation(xc, xt))


# --- internals ---------------------------------------------------------------------------
def _check_matches(xc: np.ndarray, xt: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    xc, xt = np.asarray(xc, dtype=float), np.asarray(xt, dtype=float)
    if xc.ndim != 2 or xc.shape[1:] != (3,) or xc.shape != xt.shape:
        raise GeometryError(f"matched bearings must be two (N, 3) arrays, got {xc.shape} and {xt.shape}")
    if not (np.isfinite(xc).all() and np.isfinite(xt).all()):
        raise GeometryError("matched bearings must be finite (drop invalid lifts first)")
    return xc, xt


def _terms(xc: np.ndarray, xt: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per-match terms of every residual evaluation, computed once.

    Returns the rows of the linear system ``A vec(E) = 0`` (row-major vec, so that
    ``Xc^T E Xt = A_i . vec(E)``), (N, 9), and the quadratic monomials of xc and of xt, (N, 6).
    """
    rows = np.einsum("ni,nj->nij", xc, xt).reshape(-1, 9)  # (the same products as broadcasting, twice as fast)
    return rows, _quadratic(xc), _quadratic(xt)


def _to_essential(params: np.ndarray, estimator: str) -> np.ndarray:
    """(H, 4 or 9) null vectors -> (H, 3, 3) essential matrices (rank 2 projected for 8-point)."""
    if estimator == "planar":  # [[0, a, 0], [b, 0, c], [0, d, 0]] is rank 2 by construction
        flat = np.zeros((len(params), 9))
        flat[:, _PLANAR_ENTRIES] = params
        return flat.reshape(-1, 3, 3)
    u, s, vt = np.linalg.svd(params.reshape(-1, 3, 3))
    s[:, 2] = 0.0
    return cast(np.ndarray, (u * s[:, None, :]) @ vt)


def _hypotheses_needed(inlier_ratio: float, m: int, confidence: float) -> float:
    """RANSAC's stopping count log(1 - confidence) / log(1 - w^m) for an inlier ratio w."""
    all_inliers = inlier_ratio**m
    if all_inliers >= 1.0:
        return 1.0
    if all_inliers <= 0.0:
        return np.inf
    return math.log(1.0 - confidence) / math.log1p(-all_inliers)


def _consensus(inliers: np.ndarray | None, m: int) -> int:
    """The number of inliers (None: none); GeometryError below the minimal sample ``m``."""
    n_inliers = 0 if inliers is None else int(np.count_nonzero(inliers))  # (np.count_nonzero(None) is 0 too)
    if n_inliers < m:
        raise GeometryError(f"only {n_inliers} matches agree on an essential matrix; need at least {m}")
    return n_inliers


def _refit(rows: np.ndarray, estimator: str) -> np.ndarray:
    """Least-squares E (3, 3) from the inliers' design rows (n, k): the smallest right singular vector.

    Raises GeometryError when the null space has more than one dimension (E undetermined).
    """
    k = rows.shape[1]
    if len(rows) < k:  # keep k singular values
        rows = np.vstack([rows, np.zeros((k - len(rows), k))])
    _, s, vt = np.linalg.svd(rows, full_matrices=False)
    if s[-2] <= _DEGENERATE_RATIO * s[0]:
        raise _degenerate(estimator)
    return cast(np.ndarray, _to_essential(vt[-1][None], estimator)[0])


def _degenerate(estimator: str) -> GeometryError:
    return GeometryError(
        f"degenerate matches: they do not determine the {estimator} essential matrix "
        "(no baseline, or all points on one line or plane)"
    )


def _denoised(parallax_rad: float, median_residual_rad: float) -> float:
    """The de-rotated parallax without the bearing noise's share: sqrt(p^2 - (c r)^2), 0 below.

    Under isotropic Gaussian bearing noise the median de-rotated angle of a view pair without
    baseline is _PARALLAX_PER_RESIDUAL times the inliers' median epipolar residual (both are
    noise alone there), and noise and baseline add in quadrature. Without it the noise floor
    (0.016 rad for 0.5 px on the paper camera) hides the parallax falling to zero at the key.
    """
    noise = _PARALLAX_PER_RESIDUAL * median_residual_rad
    return math.sqrt(max(parallax_rad * parallax_rad - noise * noise, 0.0))


class _Model(Protocol):
    """An estimator's RANSAC over the matches: its design rows (N, k) of ``A x = 0``, the best
    hypothesis of a batch of minimal samples and the residuals of an E."""

    design: np.ndarray

    def best(
        self, samples: np.ndarray, threshold_rad: float, best_cost: float
    ) -> tuple[float, np.ndarray, np.ndarray] | None:
        """The lowest MSAC cost of the samples' hypotheses, its inliers (N,) bool and its E
        (3, 3), if below ``best_cost`` (else None)."""
        ...

    def residuals(self, E: np.ndarray) -> np.ndarray:
        """(N,) symmetric residuals (rad) of one E (3, 3)."""
        ...


class _PlanarModel:
    """The planar estimator's terms and loops (:mod:`visnav_cli.vision.epipolar_kernel`)."""

    def __init__(self, xc: np.ndarray, xt: np.ndarray) -> None:
        from visnav_cli.vision import epipolar_kernel  # numba: imported where the planar estimator runs

        self._kernel = epipolar_kernel
        # The planar design rows are the products of E's entries (a, b, c, d) = (E01, E10, E12, E21).
        self.design = np.stack([xc[:, 0] * xt[:, 1], xc[:, 1] * xt[:, 0], xc[:, 1] * xt[:, 2], xc[:, 2] * xt[:, 1]], 1)
        self._quad_t = np.stack([xt[:, 1] ** 2, xt[:, 0] ** 2, xt[:, 0] * xt[:, 2], xt[:, 2] ** 2], axis=1)
        self._quad_c = np.stack([xc[:, 1] ** 2, xc[:, 0] ** 2, xc[:, 0] * xc[:, 2], xc[:, 2] ** 2], axis=1)

    def best(
        self, samples: np.ndarray, threshold_rad: float, best_cost: float
    ) -> tuple[float, np.ndarray, np.ndarray] | None:
        entries = np.empty(4)
        cost = self._kernel.best_hypothesis(
            self.design, self._quad_t, self._quad_c, samples, threshold_rad, best_cost, entries
        )
        return self._winner(cost, best_cost, entries, threshold_rad)

    def scan(
        self, R: np.ndarray, threshold_rad: float, best_cost: float
    ) -> tuple[float, np.ndarray, np.ndarray] | None:
        """As :meth:`best`, for the Es of the rotation ``R``'s yaw and _SCAN_AZIMUTHS translation azimuths."""
        entries = np.empty(4)
        phi = math.atan2(R[0, 2], R[0, 0])
        cost = self._kernel.best_azimuth(
            self.design, self._quad_t, self._quad_c, phi, _SCAN_AZIMUTHS, threshold_rad, best_cost, entries
        )
        return self._winner(cost, best_cost, entries, threshold_rad)

    def _winner(
        self, cost: float, best_cost: float, entries: np.ndarray, threshold_rad: float
    ) -> tuple[float, np.ndarray, np.ndarray] | None:
        """(cost, inliers, E) of the kernel's winner of entries ``entries``; None if it beat nothing."""
        if not cost < best_cost:
            return None
        E = np.zeros(9)
        E[_PLANAR_ENTRIES] = entries
        inliers = self._kernel.residuals(self.design, self._quad_t, self._quad_c, entries) < threshold_rad
        return cost, inliers, E.reshape(3, 3)

    def residuals(self, E: np.ndarray) -> np.ndarray:
        entries = np.ascontiguousarray(E.reshape(9)[_PLANAR_ENTRIES])
        return self._kernel.residuals(self.design, self._quad_t, self._quad_c, entries)

    def refine(self, inliers: np.ndarray, E: np.ndarray) -> np.ndarray:
        """Gauss-Newton on the planar motion's 2 degrees of freedom (translation azimuth, yaw),
        minimising the inliers' symmetric residual from the linear ``E``.

        The linear (algebraic) refit is biased under noise: with 0.5 px on the paper camera its
        epipole was 4-7 deg off at 0-30 % of the way to the key where this gives 0.4-0.8 deg. A
        step is kept only when it lowers the cost. Returns E (3, 3), unit norm.
        """
        a, b, c, d = E.reshape(9)[_PLANAR_ENTRIES]
        R = _planar_rotation(E)
        theta, phi = self._kernel.refine(
            self.design[inliers],  # (boolean indexing copies: contiguous rows)
            self._quad_t[inliers],
            self._quad_c[inliers],
            math.atan2(d, -a),  # t ~ (d, 0, -a)
            math.atan2(R[0, 2], R[0, 0]),
            _GN_ITERATIONS,
            _GN_DAMPING,
            _GN_TOLERANCE_RAD,
        )
        refined = np.zeros(9)
        refined[_PLANAR_ENTRIES] = self._kernel.planar_entries(theta, phi)[0]
        return refined.reshape(3, 3) / np.linalg.norm(refined)


class _LinearModel:
    """The 8-point estimator: each batch's null vectors from one batched QR, its hypotheses scored
    at once in float32 (only the ranking and the inlier set matter, and it is 2-3x faster)."""

    def __init__(self, xc: np.ndarray, xt: np.ndarray) -> None:
        self._terms = _terms(xc, xt)
        self._terms32 = tuple(term.astype(np.float32) for term in self._terms)
        self.design = self._terms[0]

    def best(
        self, samples: np.ndarray, threshold_rad: float, best_cost: float
    ) -> tuple[float, np.ndarray, np.ndarray] | None:
        q, _ = np.linalg.qr(self.design[samples].transpose(0, 2, 1), mode="complete")
        hypotheses = _to_essential(q[:, :, -1], "eight-point")
        clipped = _residuals(self._terms32, hypotheses.astype(np.float32))
        limit = np.float32(threshold_rad)
        np.minimum(clipped, limit, out=clipped)
        cost = np.einsum("nh,nh->h", clipped, clipped)
        best = int(np.argmin(cost))
        return (float(cost[best]), clipped[:, best] < limit, hypotheses[best]) if cost[best] < best_cost else None

    def residuals(self, E: np.ndarray) -> np.ndarray:
        return _residuals(self._terms, E[None])[:, 0]


def _sample_subsets(n: int, m: int, count: int, rng: np.random.Generator) -> np.ndarray:
    """(count, m) indices, each row a uniform random m-subset of range(n) (Floyd's algorithm)."""
    columns: list[np.ndarray] = []
    for j in range(n - m, n):
        pick = rng.integers(0, j + 1, size=count)
        if columns:  # a pick already in the row is replaced by j, which no earlier column can hold
            taken = pick == columns[0]
            for column in columns[1:]:
                taken |= pick == column
            pick[taken] = j
        columns.append(pick)
    return np.stack(columns, axis=1).astype(np.intp, copy=False)


def _quadratic(x: np.ndarray) -> np.ndarray:
    """(N, 3) -> (N, 6) monomials so that ``x^T G x = _quadratic(x) @ G.reshape(9)[_QUAD_ENTRIES]``."""
    return np.stack(
        [x[:, 0] ** 2, x[:, 1] ** 2, x[:, 2] ** 2, 2 * x[:, 0] * x[:, 1], 2 * x[:, 0] * x[:, 2], 2 * x[:, 1] * x[:, 2]],
        axis=1,
    )


def _residuals(terms: tuple[np.ndarray, ...], E: np.ndarray) -> np.ndarray:
    """(N, H) symmetric residuals of H essential matrices (H, 3, 3); ``terms`` from :func:`_terms`.

    ``|Xc^T E Xt| / |E Xt|`` is the sine of the angle between Xc and the epipolar plane of Xt
    (normal E Xt), ``|Xc^T E Xt| / |E^T Xc|`` the same in the target view; the mean of both.
    The squared norms are quadratic forms in the bearings (``Xt^T E^T E Xt``), so every term is
    one (N, k) @ (k, H) product; the rest runs in place.
    """
    design, quad_c, quad_t = terms
    tiny = np.finfo(design.dtype).tiny
    algebraic = design @ E.reshape(-1, 9).T
    np.abs(algebraic, out=algebraic)
    norm_t: np.ndarray = quad_t @ (E.transpose(0, 2, 1) @ E).reshape(-1, 9)[:, _QUAD_ENTRIES].T
    norm_c = quad_c @ (E @ E.transpose(0, 2, 1)).reshape(-1, 9)[:, _QUAD_ENTRIES].T
    for norm in (norm_t, norm_c):
        np.sqrt(np.maximum(norm, tiny, out=norm), out=norm)
        np.divide(algebraic, norm, out=norm)
    norm_t += norm_c
    norm_t *= 0.5
    return norm_t


def _planar_rotation(E: np.ndarray) -> np.ndarray:
    """Closed-form yaw rotation of a planar E = [t]x R, t = (tx, 0, tz), R = R(phi)^T.

    With a = -tz, d = tx: b = tz cos phi + tx sin phi, c = tz sin phi - tx cos phi, so
    (cos phi, sin phi) ~ (-a b - d c, d b - a c), whatever the scale and sign of E.
    """
    a, b, c, d = E.reshape(9)[_PLANAR_ENTRIES]
    phi = np.arctan2(d * b - a * c, -a * b - d * c)
    cos, sin = np.cos(phi), np.sin(phi)
    return np.array([[cos, 0.0, sin], [0.0, 1.0, 0.0], [-sin, 0.0, cos]])


def _cheirality(xc: np.ndarray, xt: np.ndarray, rotations: np.ndarray, t_unit: np.ndarray) -> tuple[np.ndarray, float]:
    """The (rotation, sign of t) that puts most triangulated inliers in front of both cameras.

    For ``lc xc = lt R xt + t`` (least squares, c = xc . R xt, 1 - c^2 >= 0):
    ``lc ~ (xc.t - c (R xt).t)`` and ``lt ~ (c xc.t - (R xt).t)``; both must be positive.
    """
    rotated = np.einsum("rij,nj->rni", rotations, xt)  # (C, N, 3)
    c = (xc * rotated).sum(axis=2)
    signs = np.array([1.0, -1.0])
    p, q = xc @ t_unit, rotated @ t_unit  # (N,), (C, N)
    # -t negates lc and lt exactly (p - c q for -p, -q is -(p - c q) bit for bit): one evaluation, two signs
    lc, lt = p - c * q, c * p - q
    in_front = np.stack([np.count_nonzero((lc > 0) & (lt > 0), axis=1), np.count_nonzero((lc < 0) & (lt < 0), axis=1)])
    sign_index, rotation_index = np.unravel_index(np.argmax(in_front), in_front.shape)  # (2, C)
    return rotations[rotation_index], float(signs[sign_index])


def _skew(v: np.ndarray) -> np.ndarray:
    """(3,) -> (3, 3) cross-product matrix ``[v]x``."""
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])
