"""Point features of one image and their matches between two images (method.md section 4).

Two front ends share one output type:

- ``harris-zncc`` (the paper's): Harris corners inside the camera's valid mask, kept
  only where the whole ``patch_size`` square patch lies inside the mask, thinned by
  non-maximum suppression; each corner's descriptor is its patch, mean-centred and scaled
  to unit norm, so that the Zero-mean Normalised Cross-Correlation of two patches is the
  dot product of their descriptors and all ZNCC scores between two images are one
  float32 matrix product.
- ``orb`` (for comparison): ``cv2.ORB_create`` keypoints and binary descriptors; the
  Hamming distances of all pairs are likewise one matrix product of the unpacked bits.

A camera whose optical axis is vertical (a catadioptric one looking up into its mirror) sees
the robot's turns as rotations of the whole image about its principal point, which the square
patches of ``harris-zncc`` do not survive; for it the patches are *radial*
(:func:`radial_patches`): sampled on axes turned so that "down" points away from the principal
point, a descriptor that turns with the image.

Both are matched by mutual best score (the brute-force matcher with cross-check), with a
score threshold and, optionally, a search window on the pixel displacement.
:func:`detect` runs once per image, so a key image's features are computed once and
matched against many frames with :func:`match`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, cast

import cv2
import numpy as np

from visnav_cli.arrays import read_only
from visnav_cli.errors import ConfigError, FeatureError

#: ORB's descriptor patch at the finest pyramid level (cv2.ORB_create's patchSize), px.
_ORB_PATCH_PX = 31
#: Bits of an ORB descriptor (32 bytes).
_ORB_BITS = 256


FeatureKind = Literal["harris-zncc", "orb"]


@dataclass(frozen=True)
class FeatureConfig:
    """How features are detected and matched.

    ``min_spacing_px`` is the non-maximum suppression radius r of ``harris-zncc``: a
    corner is the strongest Harris response of the (2r+1)x(2r+1) square around it, so two
    corners are more than r px apart along u or v (ORB keeps its own suppression).
    ``harris_quality`` rejects corners weaker than that fraction of the image's strongest
    (the response grows with the fourth power of contrast: 0.001 keeps corners of about a
    fifth of the top contrast). ``zncc_min`` is the paper's 0.8; ``orb_max_hamming``
    (bits of 256) is ORB's counterpart. ``max_shift_px`` restricts candidate matches to a
    pixel displacement of at most that much (None: whole image, as in the paper).
    """

    kind: FeatureKind = "harris-zncc"
    patch_size: int = 11
    zncc_min: float = 0.8
    max_features: int = 500
    min_spacing_px: int = 5
    harris_quality: float = 0.001
    harris_k: float = 0.04
    harris_block_size: int = 3
    orb_max_hamming: int = 64
    max_shift_px: float | None = None

    def __post_init__(self) -> None:
        if self.kind not in ("harris-zncc", "orb"):
            raise ConfigError(f"kind must be harris-zncc or orb, got {self.kind!r}")
        if self.patch_size < 3 or self.patch_size % 2 == 0:
            raise ConfigError(f"patch_size must be an odd integer >= 3, got {self.patch_size}")
        if not 0.0 < self.zncc_min <= 1.0:
            raise ConfigError(f"zncc_min must be in (0, 1], got {self.zncc_min}")
        if self.max_features < 1:
            raise ConfigError(f"max_features must be >= 1, got {self.max_features}")
        if self.min_spacing_px < 1:
            raise ConfigError(f"min_spacing_px must be >= 1, got {self.min_spacing_px}")
        if not 0.0 < self.harris_quality < 1.0:
            raise ConfigError(f"harris_quality must be in (0, 1), got {self.harris_quality}")
        if not 0.0 < self.harris_k < 0.25:
            raise ConfigError(f"harris_k must be in (0, 0.25), got {self.harris_k}")
        if self.harris_block_size < 2:
            raise ConfigError(f"harris_block_size must be >= 2, got {self.harris_block_size}")
        if not 0 <= self.orb_max_hamming <= _ORB_BITS:
            raise ConfigError(f"orb_max_hamming must be in [0, {_ORB_BITS}], got {self.orb_max_hamming}")
        if self.max_shift_px is not None and not self.max_shift_px > 0.0:
            raise ConfigError(f"max_shift_px must be > 0 or null, got {self.max_shift_px}")


@dataclass(frozen=True, eq=False)
class Features:
    """The features of one image, strongest first; arrays are read-only.

    ``uv_px`` (N, 2) float64 pixel positions (u right, v down; integer for harris-zncc);
    ``descriptors`` (N, patch_size**2) float32 zero-mean unit-norm patches (harris-zncc)
    or (N, 32) uint8 ORB descriptors; ``scores`` (N,) float32 detector responses.
    """

    kind: str
    uv_px: np.ndarray
    descriptors: np.ndarray
    scores: np.ndarray

    def __len__(self) -> int:
        return len(self.uv_px)


@dataclass(frozen=True, eq=False)
class Matches:
    """Matched features of two images ``a`` and ``b``; arrays are read-only.

    ``pairs`` (M, 2) int64: rows ``(index in a, index in b)``, ascending in a;
    ``scores`` (M,) float32: ZNCC in [-1, 1] for harris-zncc, ``1 - hamming / 256`` for orb.
    """

    pairs: np.ndarray
    scores: np.ndarray

    def __len__(self) -> int:
        return len(self.pairs)


def _features(kind: str, uv_px: np.ndarray, descriptors: np.ndarray, scores: np.ndarray) -> Features:
    return Features(
        kind,
        read_only(np.asarray(uv_px, dtype=np.float64).reshape(-1, 2)),
        read_only(descriptors),
        read_only(np.asarray(scores, dtype=np.float32).ravel()),
    )


def _inner_mask(mask: np.ndarray, patch_px: int) -> np.ndarray:
    """(H, W) bool -> (H, W) uint8 0/255: centres whose ``patch_px`` square lies in ``mask``.

    Erosion with a zero border, so the image edge counts as outside the mask.
    """
    kernel = np.ones((patch_px, patch_px), np.uint8)
    return cv2.erode(mask.astype(np.uint8) * 255, kernel, borderType=cv2.BORDER_CONSTANT, borderValue=0)


def patch_centres(mask: np.ndarray, config: FeatureConfig) -> np.ndarray:
    """(H, W) bool of usable pixels -> (H, W) uint8 0/255 of the feature centres whose patch
    (``patch_size``, or ORB's 31 px) lies inside it: what :func:`detect` derives from its mask,
    for a caller that detects in many images of one mask (a
    :class:`~visnav_cli.vision.perception.Frontend`)."""
    return _inner_mask(
        np.asarray(mask, dtype=bool), config.patch_size if config.kind == "harris-zncc" else _ORB_PATCH_PX
    )


def radial_patch_size(config: FeatureConfig) -> int:
    """The square (px) a radial patch of ``config.patch_size`` may reach at any angle."""
    return 2 * int(np.ceil((config.patch_size // 2) * np.sqrt(2.0))) + 1


def radial_patches(gray: np.ndarray, uv_px: np.ndarray, patch_px: int, centre_px: tuple[float, float]) -> np.ndarray:
    """(N, patch_px**2) float32 bilinear samples of the patches at ``uv_px`` (N, 2), their rows
    along the direction away from ``centre_px`` (the patch's "down"), its columns across it.

    A rotation of the image about ``centre_px`` leaves them unchanged (but for interpolation); a
    feature within 1 px of the centre takes the image's own axes."""
    h = patch_px // 2
    dv, du = (a.ravel().astype(np.float64) for a in np.mgrid[-h : h + 1, -h : h + 1])
    radial = np.asarray(uv_px, dtype=np.float64) - centre_px
    length = np.hypot(radial[:, 0], radial[:, 1])[:, None]
    down = np.where(length >= 1.0, radial / np.maximum(length, 1.0), (0.0, 1.0))  # (N, 2) unit, away from centre
    right = np.stack([down[:, 1], -down[:, 0]], axis=1)  # the image's +u where down is +v
    map_u = uv_px[:, 0, None] + du * right[:, 0, None] + dv * down[:, 0, None]
    map_v = uv_px[:, 1, None] + du * right[:, 1, None] + dv * down[:, 1, None]
    samples = cv2.remap(
        gray, map_u.astype(np.float32), map_v.astype(np.float32), cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT
    )
    return cast(np.ndarray, samples)


def normalise_patches(patches: np.ndarray) -> np.ndarray:
    """Patches (N, ...) of any real dtype -> (N, K) float32 zero-mean, unit-norm vectors.

    The ZNCC of two patches is the dot product of their vectors; it is invariant to a
    positive gain and an offset of the intensities. A constant patch (ZNCC undefined)
    gives the zero vector, whose score with any patch is 0.
    """
    raw = np.asarray(patches, dtype=np.float64).reshape(len(patches), -1)
    vectors = raw - raw.mean(axis=1, keepdims=True)
    norms = np.linalg.norm(vectors, axis=1, keepdims=True)
    # rounding leaves a constant patch a residual of ~1e-16 of its own norm
    degenerate = norms <= 1e-12 * np.linalg.norm(raw, axis=1, keepdims=True)
    return cast(np.ndarray, np.divide(vectors, norms, out=np.zeros_like(vectors), where=~degenerate).astype(np.float32))


#: Corners sharing scores beyond which :func:`_first_of_equal` leaves the work to a dilation.
_MAX_TIED = 256


def _first_of_equal(flat: np.ndarray, scores: np.ndarray, width: int, radius: int) -> np.ndarray | None:
    """(N,) bool: False for a corner (strongest first, ties by position) that has an earlier one of
    its very score within ``radius`` px along u and v (its square); None when over
    :data:`_MAX_TIED` corners share scores (the caller then compares by dilation).

    Only a corner of equal score can precede a local maximum inside its square, so only
    runs of equal scores are compared, pairwise (they are rare: none in most frames).
    """
    first = np.ones(len(flat), bool)
    same = scores[1:] == scores[:-1]
    n_same = int(np.count_nonzero(same))
    if n_same == 0:
        return first
    if n_same > _MAX_TIED:
        return None
    steps = np.diff(np.concatenate([[0], same.astype(np.int8), [0]]))
    for start, stop in zip(np.flatnonzero(steps == 1), np.flatnonzero(steps == -1) + 1):
        u, v = flat[start:stop] % width, flat[start:stop] // width
        near = (np.abs(u[:, None] - u[None, :]) <= radius) & (np.abs(v[:, None] - v[None, :]) <= radius)
        first[start:stop] = ~np.tril(near, -1).any(axis=1)  # an earlier one (j < i) near
    return first


def _detect_harris(
    gray: np.ndarray,
    mask: np.ndarray,
    centres: np.ndarray | None,
    config: FeatureConfig,
    radial_centre: tuple[float, float] | None,
) -> Features:
    p = config.patch_size
    empty = _features(config.kind, np.empty((0, 2)), np.empty((0, p * p), np.float32), np.empty(0))
    height, width = gray.shape
    if min(height, width) < p:
        return empty
    if centres is not None:
        inner = centres
    else:
        inner = patch_centres(mask, config) if radial_centre is None else _inner_mask(mask, radial_patch_size(config))
    response = cv2.cornerHarris(gray, config.harris_block_size, 3, config.harris_k)
    response[inner == 0] = 0.0
    strongest = float(response.max())
    if strongest <= 0.0:
        return empty
    # non-maximum suppression: the strongest response of its (2r+1)^2 square
    window = np.ones((2 * config.min_spacing_px + 1,) * 2, np.uint8)
    local_max = response == cv2.dilate(response, window)
    flat = np.flatnonzero(local_max & (response > config.harris_quality * strongest))
    scores = response.ravel()[flat]
    order = np.lexsort((flat, -scores))  # strongest first, ties by position: deterministic
    flat, scores = flat[order], scores[order]
    # equal maxima within one square (symmetric corners) all pass: keep the first of them
    first = _first_of_equal(flat, scores, width, config.min_spacing_px)
    if first is None:
        rank = np.zeros(gray.shape, np.float32)
        rank.ravel()[flat] = np.arange(len(flat), 0, -1)
        first = rank.ravel()[flat] == cv2.dilate(rank, window).ravel()[flat]
    flat, scores = flat[first][: config.max_features], scores[first][: config.max_features]
    uv_px = np.stack([flat % width, flat // width], axis=1)
    if radial_centre is not None and len(uv_px):
        return _features(config.kind, uv_px, normalise_patches(radial_patches(gray, uv_px, p, radial_centre)), scores)
    h = p // 2
    dv, du = np.mgrid[-h : h + 1, -h : h + 1]
    patches = gray.ravel()[flat[:, None] + (dv * width + du).ravel()]  # (N, p*p)
    return _features(config.kind, uv_px, normalise_patches(patches), scores)


def _detect_orb(gray: np.ndarray, mask: np.ndarray, centres: np.ndarray | None, config: FeatureConfig) -> Features:
    empty = _features(config.kind, np.empty((0, 2)), np.empty((0, _ORB_BITS // 8), np.uint8), np.empty(0))
    if min(gray.shape) < _ORB_PATCH_PX:
        return empty
    inner = patch_centres(mask, config) if centres is None else centres
    # the cv2 stubs declare only cv2.ORB.create; cv2.ORB_create is the same factory
    orb = cv2.ORB_create(nfeatures=config.max_features, patchSize=_ORB_PATCH_PX, edgeThreshold=_ORB_PATCH_PX)  # type: ignore[attr-defined]
    keypoints, descriptors = orb.detectAndCompute(gray, inner)
    if descriptors is None or not keypoints:
        return empty
    scores = np.array([k.response for k in keypoints])
    order = np.argsort(-scores, kind="stable")
    uv_px = np.array([k.pt for k in keypoints])
    return _features(config.kind, uv_px[order], descriptors[order], scores[order])


def detect(
    gray: np.ndarray,
    mask: np.ndarray | None,
    config: FeatureConfig,
    centres: np.ndarray | None = None,
    radial_centre: tuple[float, float] | None = None,
) -> Features:
    """Detect and describe the features of one image.

    ``gray`` (H, W) uint8; ``mask`` (H, W) bool of usable pixels (e.g.
    a camera's ``valid_mask()``) or None for the whole image. Every patch
    (``patch_size`` for harris-zncc, ORB's 31 px for orb) lies inside the mask.
    ``centres``: :func:`patch_centres` of ``mask`` under ``config``, when the caller keeps it.
    ``radial_centre`` (px): harris-zncc's patches are :func:`radial_patches` about it (the
    caller's ``centres`` then of :func:`radial_patch_size`). An image without corners gives 0 features. Raises FeatureError on bad input.
    """
    if not isinstance(gray, np.ndarray) or gray.ndim != 2 or gray.dtype != np.uint8:
        what = f"shape {gray.shape}, dtype {gray.dtype}" if isinstance(gray, np.ndarray) else type(gray).__name__
        raise FeatureError(f"features need a 2-D uint8 grey image, got {what}")
    if mask is None:
        mask = np.ones(gray.shape, bool)
    mask = np.asarray(mask)
    if mask.shape != gray.shape:
        raise FeatureError(f"mask shape {mask.shape} differs from image shape {gray.shape}")
    gray = np.ascontiguousarray(gray)
    if config.kind == "harris-zncc":
        return _detect_harris(gray, mask, centres, config, radial_centre)
    return _detect_orb(gray, mask, centres, config)


def _product(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """(N, K), (M, K) float32 -> (N, M) float32 ``x @ y.T``.

    cv2.gemm rather than numpy's BLAS: OpenBLAS threads left spinning after a numpy
    product slow the next OpenCV calls (Harris on the next frame) by ~15 ms on 2 cores.
    """
    # the cv2 stubs require src3, but None (with beta 0) is what cv2.gemm documents for "no C"
    return cast(np.ndarray, cv2.gemm(x, y, 1.0, None, 0.0, flags=cv2.GEMM_2_T))  # type: ignore[call-overload]


def _similarity(a: Features, b: Features) -> np.ndarray:
    """(Na, Nb) float32 scores of all pairs: ZNCC, or ``1 - hamming / 256`` for ORB."""
    if a.kind == "harris-zncc":
        return _product(a.descriptors, b.descriptors)
    bits_a = np.unpackbits(a.descriptors, axis=1).astype(np.float32)
    bits_b = np.unpackbits(b.descriptors, axis=1).astype(np.float32)
    # hamming = |x| + |y| - 2 x.y for 0/1 vectors (exact in float32)
    hamming = bits_a.sum(axis=1)[:, None] + bits_b.sum(axis=1)[None, :] - 2.0 * _product(bits_a, bits_b)
    return cast(np.ndarray, 1.0 - hamming / np.float32(_ORB_BITS))


def match(a: Features, b: Features, config: FeatureConfig) -> Matches:
    """Mutual best matches of ``a``'s features to ``b``'s with a score threshold.

    A pair (i, j) is kept when j is i's best-scoring feature in ``b``, i is j's best in
    ``a``, and the score reaches ``zncc_min`` (harris-zncc) or the Hamming distance is at
    most ``orb_max_hamming`` (orb). With ``max_shift_px`` only pairs within that pixel
    distance compete. Ties go to the lower index. Empty inputs give empty matches.
    Raises FeatureError when ``a``, ``b`` and ``config`` disagree on the front end.
    """
    if a.kind != config.kind or b.kind != config.kind:
        raise FeatureError(f"cannot match {a.kind} with {b.kind} features under a {config.kind} configuration")
    if a.descriptors.shape[1] != b.descriptors.shape[1]:
        raise FeatureError(
            f"descriptor sizes differ ({a.descriptors.shape[1]} vs {b.descriptors.shape[1]}): "
            "features detected with different patch sizes"
        )
    if len(a) == 0 or len(b) == 0:
        return Matches(read_only(np.empty((0, 2), np.int64)), read_only(np.empty(0, np.float32)))
    similarity = _similarity(a, b)
    if config.max_shift_px is not None:
        du = a.uv_px[:, 0, None] - b.uv_px[None, :, 0]
        dv = a.uv_px[:, 1, None] - b.uv_px[None, :, 1]
        similarity[du * du + dv * dv > config.max_shift_px**2] = -np.inf
    if config.kind == "harris-zncc":
        min_score = config.zncc_min
    else:
        min_score = 1.0 - config.orb_max_hamming / _ORB_BITS
    best_b = similarity.argmax(axis=1)  # (Na,)
    best_a = similarity.argmax(axis=0)  # (Nb,)
    rows = np.arange(len(a))
    scores = similarity[rows, best_b]
    keep = np.flatnonzero((best_a[best_b] == rows) & (scores >= min_score))
    pairs = np.stack([keep, best_b[keep]], axis=1).astype(np.int64)
    return Matches(read_only(pairs), read_only(np.clip(scores[keep], -1.0, 1.0)))
