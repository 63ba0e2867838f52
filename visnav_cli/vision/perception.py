"""The perception front end: one image (or one point set) -> a :class:`View`; two views ->
a :class:`Relation` (matches, epipolar geometry, the errors the controller needs).

The same :meth:`Frontend.relate` serves the three places where two views meet: key selection
(the matches shared with the current key), the consecutive-key epipoles e_m of the profile
(method.md sections 4 and 5) and every control period of the replay (section 6).

Two kinds of view:

- images mode: the features of a gray image (:mod:`visnav_cli.vision.features`, inside the camera's
  valid mask), matched by descriptor;
- points mode (the paper's own simulation): projected landmark points with their ids, matched
  by id.

Either way a view holds its features' pixels ``uv_px`` and their unit ``bearings`` lifted
through the camera's model (the unified model's inverse of (2), or any other
:class:`~visnav_cli.camera.model.CentralCamera`); the geometry works on bearings only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from functools import cached_property

import numpy as np

from visnav_cli.arrays import read_only, row_norms
from visnav_cli.camera.model import CentralCamera, lifted_pixels
from visnav_cli.camera.mounting import looks_vertically
from visnav_cli.errors import CameraError, ConfigError, FeatureError, GeometryError
from visnav_cli.frames import world2key_pose
from visnav_cli.vision.epipolar import (
    MIN_MATCHES,
    EpipolarResult,
    Estimator,
    angle_between,
    default_threshold,
    derotated_error,
    estimate_epipolar,
    kabsch_rotation,
)
from visnav_cli.vision.features import (
    FeatureConfig,
    Features,
    detect,
    match,
    patch_centres,
    radial_patch_size,
)
from visnav_cli.vision.measurement import Measurement, centroid_error, pose_angles


@dataclass(frozen=True)
class FrontendConfig:
    """How views are made and related: features, essential-matrix estimator, RANSAC (at most
    ``n_hypotheses``, at least ``min_hypotheses``, fewer once ``confidence`` is reached).

    ``threshold_rad`` None means :func:`visnav_cli.vision.epipolar.default_threshold` of the camera
    (about 2 px at the image centre).
    """

    features: FeatureConfig = field(default_factory=FeatureConfig)
    estimator: Estimator = "planar"
    n_hypotheses: int = 500
    threshold_rad: float | None = None
    confidence: float = 0.999
    min_hypotheses: int = 100

    def __post_init__(self) -> None:
        if self.estimator not in MIN_MATCHES:
            raise ConfigError(f"estimator must be one of {', '.join(sorted(MIN_MATCHES))}, got {self.estimator!r}")
        if self.n_hypotheses < 1:
            raise ConfigError(f"n_hypotheses must be >= 1, got {self.n_hypotheses}")
        if self.threshold_rad is not None and not self.threshold_rad > 0:
            raise ConfigError(f"threshold_rad must be > 0 or null, got {self.threshold_rad}")
        if not 0 < self.confidence < 1:
            raise ConfigError(f"confidence must be in (0, 1), got {self.confidence}")
        if self.min_hypotheses < 1:
            raise ConfigError(f"min_hypotheses must be >= 1, got {self.min_hypotheses}")


@dataclass(frozen=True, eq=False)
class View:
    """What one image or point set shows; arrays are read-only, row i is one feature.

    ``uv_px`` (N, 2) pixels; ``bearings`` (N, 3) unit vectors in the camera frame (x right,
    y down, z forward); ``features`` the image features (images mode) or None; ``ids`` (N,)
    int64 landmark ids, ascending (points mode) or None.
    """

    uv_px: np.ndarray
    bearings: np.ndarray
    features: Features | None = None
    ids: np.ndarray | None = None

    def __len__(self) -> int:
        return len(self.uv_px)

    @property
    def mode(self) -> str:
        return "points" if self.ids is not None else "images"


@dataclass(frozen=True, eq=False)
class Relation:
    """Two views related: ``current`` (the robot's view) against ``key`` (the target key image).

    Attributes:
        pairs: (M, 2) int64 matches, rows (index in current, index in key).
        epipolar: the two-view geometry of the matches, or None when it could not be
            estimated (too few or degenerate matches; ``reason`` says why).
        reason: "" when ``epipolar`` is set, else the GeometryError's message.
        n_shared: matches consistent with the two views: the RANSAC inliers; when the
            geometry is degenerate because the views share no baseline (a robot standing
            still or turning on the spot), the matches consistent with the best-fit rotation
            instead. The key-selection count (method.md section 4).
        current, key: the two views.

    The errors over the inliers (:attr:`image_error_px`, :attr:`derotated_error_rad`,
    :attr:`centroid_error_rad`) are computed when first read: key selection reads only
    ``n_shared``, and only the centroid baseline the centroid error (0.17 ms at 1,400 inliers).
    """

    pairs: np.ndarray
    epipolar: EpipolarResult | None
    reason: str
    n_shared: int
    current: View
    key: View

    @property
    def n_matches(self) -> int:
        return len(self.pairs)

    @property
    def n_inliers(self) -> int:
        return 0 if self.epipolar is None else self.epipolar.n_inliers

    @cached_property
    def inlier_pairs(self) -> np.ndarray:
        """(K, 2) the rows of ``pairs`` that are RANSAC inliers (empty without geometry)."""
        return self.pairs[self.epipolar.inliers] if self.epipolar is not None else self.pairs[:0]

    @cached_property
    def image_error_px(self) -> float:
        """The image error (14): mean pixel distance between the matched points of the two
        images, over the inliers (NaN without geometry)."""
        if self.epipolar is None:
            return math.nan
        rows = self.inlier_pairs
        shift_px = self.current.uv_px[rows[:, 0]] - self.key.uv_px[rows[:, 1]]
        return float(row_norms(shift_px).mean())

    @cached_property
    def derotated_error_rad(self) -> float:
        """Median angle between the inlier bearings once the estimated rotation is removed
        (NaN without geometry)."""
        if self.epipolar is None:
            return math.nan
        return derotated_error(*self._inlier_bearings, self.epipolar.R_cur_from_target)

    @property
    def parallax_rad(self) -> float:
        """De-rotated parallax of the inliers (the guard near the key; NaN without geometry)."""
        return math.nan if self.epipolar is None else self.epipolar.parallax_rad

    @cached_property
    def centroid_error_rad(self) -> float:
        """The centroid-of-abscissas baseline's feature over the inliers
        (:func:`visnav_cli.vision.measurement.centroid_error`; NaN without geometry)."""
        return math.nan if self.epipolar is None else centroid_error(*self._inlier_bearings)

    @cached_property
    def _inlier_bearings(self) -> tuple[np.ndarray, np.ndarray]:
        rows = self.inlier_pairs
        return self.current.bearings[rows[:, 0]], self.key.bearings[rows[:, 1]]

    def to_measurement(self, *, centroid: bool = True) -> Measurement:
        """The record one control period hands to :func:`visnav_cli.control.supervisor.step`.

        ``centroid`` False leaves the centroid baseline's feature NaN, for the controllers
        that do not read it.
        """
        e = self.epipolar
        if e is None:
            return Measurement(n_inliers=0, valid=False, n_matches=self.n_matches)
        rel_yaw, key_azimuth = pose_angles(e.R_cur_from_target, e.e_c)
        return Measurement(
            n_inliers=e.n_inliers,
            valid=True,
            n_matches=self.n_matches,
            heading_error_rad=pose_angles(e.R_derotation, e.e_c)[0],
            e_c=e.e_cx,
            key_ahead=bool(e.e_c[2] > 0),
            parallax_rad=self.parallax_rad,
            residual_rad=e.residual_rad,
            image_error=self.image_error_px,
            derotated_error=self.derotated_error_rad,
            centroid_error_rad=self.centroid_error_rad if centroid else math.nan,
            rel_yaw_rad=rel_yaw,
            key_azimuth_rad=key_azimuth,
        )


class Frontend:
    """Views of one camera and their relations, under one :class:`FrontendConfig`."""

    def __init__(self, camera: CentralCamera, config: FrontendConfig | None = None) -> None:
        self.camera = camera
        self.config = FrontendConfig() if config is None else config
        self.threshold_rad = self.config.threshold_rad or default_threshold(camera)
        bearings, valid = lifted_pixels(camera)
        self._mask = valid.reshape(camera.height, camera.width)
        # an optical axis that is vertical turns the image with the robot: radial patches
        self._radial_centre = (camera.cx, camera.cy) if looks_vertically(camera) else None
        if self._radial_centre is None:
            self._centres = patch_centres(self._mask, self.config.features)  # detect's, once per camera
        else:
            self._centres = patch_centres(
                self._mask, replace(self.config.features, patch_size=radial_patch_size(self.config.features))
            )
        self._pixel_bearings = bearings  # (H*W, 3): integer pixels (Harris corners) are looked up

    def _lift(self, uv_px: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """camera.lift, by table lookup when every pixel is an integer position on the sensor."""
        first_integral = not uv_px.size or float(uv_px.flat[0]).is_integer()  # (projected points fail here at once)
        if first_integral and np.array_equal(uv_px, np.round(uv_px)) and np.all(self.camera.contains(uv_px)):
            flat = (uv_px[:, 1] * self.camera.width + uv_px[:, 0]).astype(np.intp)
            bearings = self._pixel_bearings[flat]
            return bearings, np.isfinite(bearings).all(axis=1)
        return self.camera.lift(uv_px)

    def view_from_image(self, gray: np.ndarray) -> View:
        """Features of a gray image (H, W) uint8 of this camera, lifted to bearings.

        The features lie inside the camera's valid mask (the lift's own validity), so every
        one of them lifts. Raises CameraError when the image size is not the camera's,
        FeatureError on a malformed image.
        """
        shape = getattr(gray, "shape", None)
        if shape is not None and len(shape) == 2 and shape != self._mask.shape:
            raise CameraError(
                f"the images are {shape[1]}x{shape[0]} but the camera is {self.camera.width}x{self.camera.height}"
            )
        features = detect(gray, self._mask, self.config.features, self._centres, self._radial_centre)
        return View(features.uv_px, read_only(self._lift(features.uv_px)[0]), features=features)

    def view_from_points(self, uv_px: np.ndarray, ids: np.ndarray) -> View:
        """Projected points (N, 2) px with their landmark ids (N,); NaN or unliftable rows are dropped.

        Raises FeatureError for malformed input or repeated ids.
        """
        uv_px = np.asarray(uv_px, dtype=float)
        ids = np.asarray(ids)
        if uv_px.ndim != 2 or uv_px.shape[1] != 2 or ids.shape != (len(uv_px),):
            raise FeatureError(f"points need uv_px (N, 2) and ids (N,), got {uv_px.shape} and {ids.shape}")
        if ids.size and not np.issubdtype(ids.dtype, np.integer):
            raise FeatureError(f"point ids must be integers, got {ids.dtype}")
        bearings, valid = self._lift(uv_px)
        order = np.argsort(ids, kind="stable")
        order = order[valid[order]]
        ids = ids[order].astype(np.int64)
        if (np.diff(ids) == 0).any():
            raise FeatureError("point ids must be unique within a view")
        return View(read_only(uv_px[order]), read_only(bearings[order]), ids=read_only(ids))

    def relate(self, current: View, key: View, rng: np.random.Generator) -> Relation:
        """Match ``current`` against ``key`` and estimate their epipolar geometry (3).

        ``rng`` drives RANSAC. A degenerate geometry gives ``epipolar=None`` (with its reason),
        never an exception. Raises FeatureError when the views are of different modes.
        """
        pairs = self._pairs(current, key)
        xc, xt = current.bearings[pairs[:, 0]], key.bearings[pairs[:, 1]]
        c = self.config
        try:
            e = estimate_epipolar(
                xc,
                xt,
                rng,
                threshold_rad=self.threshold_rad,
                estimator=c.estimator,
                n_hypotheses=c.n_hypotheses,
                confidence=c.confidence,
                min_hypotheses=c.min_hypotheses,
            )
        except GeometryError as error:
            return Relation(pairs, None, str(error), self._rotation_consensus(xc, xt), current, key)
        return Relation(pairs, e, "", e.n_inliers, current, key)

    def _pairs(self, current: View, key: View) -> np.ndarray:
        if current.mode != key.mode:
            raise FeatureError(f"cannot relate a view of {current.mode} with a view of {key.mode}")
        if current.ids is None:
            assert current.features is not None and key.features is not None  # images mode: views have features
            return match(current.features, key.features, self.config.features).pairs
        assert key.ids is not None  # points mode, like the current view
        # both ids ascending and unique (View): each current id's place among the key's, the
        # matches in ascending id order (as np.intersect1d, in a fifth of its time)
        place = np.searchsorted(key.ids, current.ids).clip(max=max(len(key.ids) - 1, 0))
        shared = key.ids[place] == current.ids if len(key.ids) else np.zeros(len(current.ids), dtype=bool)
        return read_only(np.stack([np.flatnonzero(shared), place[shared]], axis=1).astype(np.int64))

    def _rotation_consensus(self, xc: np.ndarray, xt: np.ndarray) -> int:
        """Matches whose bearings agree within the threshold after the best-fit rotation.

        The count of views without baseline, whose geometry is degenerate: that happens only
        when every match fits one rotation exactly (any mismatch or noise makes E determined),
        so one Kabsch fit on all matches suffices.
        """
        try:
            rotation = kabsch_rotation(xc, xt)
        except GeometryError:
            return 0
        return int(np.count_nonzero(angle_between(xc, xt @ rotation.T) < self.threshold_rad))


def true_epipoles(current_pose: np.ndarray, target_pose: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The paper's closed forms (4) from ground-truth poses: (e_cx, e_tx), each shape (...).

    ``current_pose`` and ``target_pose`` are (..., 3) robot poses (x m, z m, phi rad) in the
    world frame of method.md section 1; the current pose is first expressed in the target
    key's frame, (x, z, phi), then e_cx = (x cos phi + z sin phi) / (z cos phi - x sin phi) and
    e_tx = x / z. For metrics and tests only (simulator truth).
    """
    relative = world2key_pose(current_pose, target_pose)
    x, z, phi = relative[..., 0], relative[..., 1], relative[..., 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        e_cx = (x * np.cos(phi) + z * np.sin(phi)) / (z * np.cos(phi) - x * np.sin(phi))
        return e_cx, x / z
