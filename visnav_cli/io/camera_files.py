"""Camera files: Kalibr camchain YAML and OpenCV FileStorage YAML <-> the central camera models.

Kalibr (our presets use it)::

    cam0:
      camera_model: omni            # unified; or pinhole, ds, eucm, equirectangular (below)
      intrinsics: [xi, fu, fv, pu, pv]
      distortion_model: radtan      # or none
      distortion_coeffs: [k1, k2, r1, r2]
      resolution: [width, height]

``camera_model`` and ``distortion_model`` pick the model, with Kalibr's orders:

- ``omni`` + ``radtan`` | ``none``: intrinsics [xi, fu, fv, pu, pv] (:class:`UnifiedCamera`);
- ``pinhole`` + ``radtan`` | ``none``: intrinsics [fu, fv, pu, pv] (:class:`UnifiedCamera`, xi = 0);
- ``pinhole`` + ``equidistant``: intrinsics [fu, fv, pu, pv], distortion_coeffs [k1, k2, k3, k4]
  (:class:`KannalaBrandtCamera`);
- ``ds`` + ``none``: intrinsics [xi, alpha, fu, fv, pu, pv] (:class:`DoubleSphereCamera`);
- ``eucm`` + ``none``: intrinsics [alpha, beta, fu, fv, pu, pv] (:class:`EucmCamera`);
- ``equirectangular`` + ``none``: intrinsics [] (or no key), the resolution only
  (:class:`EquirectangularCamera`). Kalibr has no such model: the name is visnav's extension.

Anything else (a model that is not central, or a distortion we do not have) is refused.

The camera's mounting on the robot (:mod:`visnav_cli.camera.mounting`) is the optional key
``T_base_cam``: a 4x4 homogeneous transform, four rows of four numbers, from the camera's optical
frame (x right, y down, z forward) to the robot's base frame (REP-103: x forward, y left, z up),
in the style of Kalibr's ``T_cam_imu`` (which maps IMU-frame points to the camera frame). Without
it the camera is level and looks along the robot's heading. Kalibr's own ``T_cam_imu`` is read
only when asked (:func:`imu_mounting`: ``--mount imu``): it is relative to an IMU, not to the
robot. OpenCV files carry ``T_base_cam`` as a 4x4 ``!!opencv-matrix``.
A unified camera is written as ``omni`` + ``radtan`` (also when xi = 0), a Kannala-Brandt
one as ``pinhole`` + ``equidistant``, the others with ``distortion_model: none``.

OpenCV (as ``cv2.FileStorage`` writes it): ``K`` (3x3, skew in K[0,1]), ``D``,
``image_width``, ``image_height``, and the model: ``camera_model`` when given (``omni``,
``pinhole`` or ``fisheye``), else ``omni`` if there is an ``xi`` and ``pinhole`` if ``D`` has 5
numbers. ``omni`` (cv2.omnidir) has ``xi`` and D = (k1, k2, p1, p2); ``pinhole``
(cv2.calibrateCamera) D = (k1, k2, p1, p2[, k3]); ``fisheye`` (cv2.fisheye) D = (k1, k2, k3, k4).
The double sphere and EUCM models have no OpenCV convention: Kalibr only. An equirectangular
camera is ``camera_model: equirectangular`` with ``image_width`` and ``image_height`` (no K, D).
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any, Literal, cast

import cv2
import numpy as np
import yaml

from visnav_cli.camera.double_sphere import DoubleSphereCamera
from visnav_cli.camera.equirectangular import EquirectangularCamera
from visnav_cli.camera.eucm import EucmCamera
from visnav_cli.camera.kannala_brandt import KannalaBrandtCamera
from visnav_cli.camera.model import CentralCamera
from visnav_cli.camera.mounting import Mounting, mount, unmounted
from visnav_cli.camera.unified import UnifiedCamera
from visnav_cli.errors import CameraError, ConfigError, VisnavError
from visnav_cli.io.atomic import atomic_path
from visnav_cli.io.config import UniqueKeyLoader, parse_yaml, read_text, resolve_preset

CameraFormat = Literal["kalibr", "opencv"]

_KALIBR_KEYS = {"camera_model", "intrinsics", "distortion_model", "distortion_coeffs", "resolution", "T_base_cam"}
#: Keys Kalibr writes beside the intrinsics; accepted and ignored.
_KALIBR_EXTRA = {"rostopic", "T_cam_imu", "T_cn_cnm1", "cam_overlaps", "timeshift_cam_imu", "line_delay"}


def _numbers(value: Any, n: int, key: str, source: str) -> list[float]:
    if (
        not isinstance(value, (list, tuple))
        or len(value) != n
        or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)
    ):
        raise CameraError(f"{source}: {key} must be a list of {n} numbers, got {value!r}")
    return [float(v) for v in value]


def _resolution(width: float, height: float, source: str) -> tuple[int, int]:
    """Width and height as whole pixels (a fraction is an error, not truncated)."""
    if not (float(width).is_integer() and float(height).is_integer()):
        raise CameraError(f"{source}: the resolution must be whole pixels, got {width:g}x{height:g}")
    return int(width), int(height)


#: Kalibr's central camera models and the distortion models we read with each.
_KALIBR_MODELS = {
    "omni": ("radtan", "none"),
    "pinhole": ("radtan", "none", "equidistant"),
    "ds": ("none",),
    "eucm": ("none",),
    "equirectangular": ("none",),
}
#: Kalibr's number of intrinsics per model (6 for the others).
_KALIBR_INTRINSICS = {"omni": 5, "pinhole": 4, "equirectangular": 0}


def transform_mounting(value: Any, key: str, source: str, *, inverse: bool = False) -> Mounting:
    """The mounting of a 4x4 homogeneous transform (nested lists or an array; ``inverse``: the
    transform maps base-frame points to the camera frame). CameraError when it is not one."""
    try:
        t = np.array(value, dtype=float)
    except (TypeError, ValueError):
        t = np.zeros(0)
    if t.size == 16 and not isinstance(value, list):
        t = t.reshape(4, 4)  # (an OpenCV matrix may come as 1x16)
    if t.shape != (4, 4) or not np.isfinite(t).all() or not np.allclose(t[3], (0, 0, 0, 1)):
        raise CameraError(f"{source}: {key} must be a 4x4 homogeneous transform (last row 0 0 0 1), got {value!r}")
    r, p = t[:3, :3], t[:3, 3]
    try:
        return Mounting.from_matrix(r.T, -r.T @ p) if inverse else Mounting.from_matrix(r, p)
    except CameraError as e:
        raise CameraError(f"{source}: {key}: {e}") from None


def _camera_entry(data: Any, source: str) -> dict[Any, Any]:
    """The camera mapping of a parsed Kalibr camchain (``cam0: {...}``) or a bare camera mapping."""
    if isinstance(data, dict) and "camera_model" not in data:
        cams = sorted(k for k in data if isinstance(k, str) and k.startswith("cam"))
        if not cams:
            raise CameraError(f"{source}: not a camera file (no 'cam0' entry and no 'camera_model')")
        data = data[cams[0]]
    if not isinstance(data, dict):
        raise CameraError(f"{source}: expected a mapping for the camera")
    return data


def camera_from_kalibr(data: Any, source: str) -> CentralCamera:
    """Build a camera from a parsed Kalibr camchain (``cam0: {...}``) or a bare camera mapping;
    mounted (:class:`~visnav_cli.camera.mounting.MountedCamera`) when it has ``T_base_cam``."""
    data = _camera_entry(data, source)
    if "T_base_cam" in data:
        mounting = transform_mounting(data["T_base_cam"], "T_base_cam", source)
        return mount(camera_from_kalibr({k: v for k, v in data.items() if k != "T_base_cam"}, source), mounting)
    unknown = sorted(set(data) - _KALIBR_KEYS - _KALIBR_EXTRA)
    if unknown:
        raise CameraError(
            f"{source}: unknown key {unknown[0]!r} in camera (expected {', '.join(sorted(_KALIBR_KEYS))})"
        )
    for key in ("camera_model", "intrinsics", "resolution"):
        if key not in data and not (key == "intrinsics" and data.get("camera_model") == "equirectangular"):
            raise CameraError(f"{source}: missing required key {key!r}")
    model = data["camera_model"]
    if not isinstance(model, str) or model not in _KALIBR_MODELS:
        raise CameraError(
            f"{source}: unsupported camera_model {model!r} (visnav takes the central models "
            f"{', '.join(_KALIBR_MODELS)})"
        )
    distortion = data.get("distortion_model", "none")
    if distortion not in _KALIBR_MODELS[model]:
        raise CameraError(
            f"{source}: unsupported distortion_model {distortion!r} for {model} "
            f"(supported: {', '.join(_KALIBR_MODELS[model])})"
        )
    intrinsics = _numbers(data.get("intrinsics", []), _KALIBR_INTRINSICS.get(model, 6), "intrinsics", source)
    coeffs = _numbers(data.get("distortion_coeffs"), 4, "distortion_coeffs", source) if distortion != "none" else []
    size = _resolution(*cast(tuple[float, float], _numbers(data["resolution"], 2, "resolution", source)), source)
    try:
        if model == "equirectangular":
            return EquirectangularCamera(*size)
        if model in ("ds", "eucm"):
            first, second, fx, fy, cx, cy = intrinsics
            return (DoubleSphereCamera if model == "ds" else EucmCamera)(*size, fx, fy, cx, cy, first, second)
        if distortion == "equidistant":
            return KannalaBrandtCamera(*size, *intrinsics, *coeffs)
        xi, fx, fy, cx, cy = intrinsics if model == "omni" else [0.0, *intrinsics]
        return UnifiedCamera(*size, xi, fx, fy, cx, cy, 0.0, *(coeffs or [0.0] * 4))
    except CameraError as e:
        raise CameraError(f"{source}: {e}") from None


def kalibr_fits(camera: CentralCamera) -> bool:
    """Whether a Kalibr camchain can hold the camera (no skew, no k3)."""
    camera = unmounted(camera)[0]
    return not isinstance(camera, UnifiedCamera) or (camera.skew == 0.0 and camera.k3 == 0.0)


def camera_to_kalibr(camera: CentralCamera) -> dict[str, Any]:
    """The camera as a Kalibr camchain mapping (``{'cam0': {...}}``), with ``T_base_cam`` when mounted."""
    c, mounting = unmounted(camera)
    intrinsics: tuple[float, ...]
    if isinstance(c, UnifiedCamera):
        if c.skew != 0.0:
            raise CameraError("Kalibr's omni model has no skew: write this camera with --format opencv")
        if c.k3 != 0.0:
            raise CameraError("Kalibr's radtan distortion has no k3: write this camera with --format opencv")
        model, intrinsics, distortion, coeffs = "omni", (c.xi, c.fx, c.fy, c.cx, c.cy), "radtan", c.D
    elif isinstance(c, KannalaBrandtCamera):
        model, intrinsics, distortion, coeffs = "pinhole", (c.fx, c.fy, c.cx, c.cy), "equidistant", c.D
    elif isinstance(c, DoubleSphereCamera):
        model, intrinsics, distortion, coeffs = "ds", (c.xi, c.alpha, c.fx, c.fy, c.cx, c.cy), "none", np.zeros(0)
    elif isinstance(c, EucmCamera):
        model, intrinsics, distortion, coeffs = "eucm", (c.alpha, c.beta, c.fx, c.fy, c.cx, c.cy), "none", np.zeros(0)
    elif isinstance(c, EquirectangularCamera):
        model, intrinsics, distortion, coeffs = "equirectangular", (), "none", np.zeros(0)
    else:
        raise CameraError(f"no Kalibr camera model for {type(c).__name__}")
    return {
        "cam0": {
            "camera_model": model,
            "intrinsics": [float(v) for v in intrinsics],
            "distortion_model": distortion,
            "distortion_coeffs": [float(v) for v in coeffs],
            "resolution": [int(c.width), int(c.height)],
            **({} if mounting is None else {"T_base_cam": mounting.matrix4().tolist()}),
        }
    }


def imu_mounting(text: str, source: str) -> Mounting:
    """``--mount imu``: the mounting of a Kalibr camchain's ``T_cam_imu`` (IMU-frame points to
    the camera frame), taking the IMU's axes for the robot's base frame. CameraError when the
    file has none or it is not a rigid transform."""
    try:
        data = _camera_entry(parse_yaml(text, source), source)
    except CameraError:
        raise
    except VisnavError as e:
        raise CameraError(str(e)) from None
    if "T_cam_imu" not in data:
        raise CameraError(f"{source}: --mount imu needs the camera file's T_cam_imu (Kalibr's camera-IMU calibration)")
    return transform_mounting(data["T_cam_imu"], "T_cam_imu", source, inverse=True)


def kalibr_text(camera: CentralCamera) -> str:
    """Kalibr YAML text of the camera (for files and MCAP attachments)."""
    return yaml.safe_dump(camera_to_kalibr(camera), sort_keys=False, default_flow_style=None)


class _OpenCVLoader(UniqueKeyLoader):
    """PyYAML for OpenCV FileStorage YAML: an ``!!opencv-matrix`` becomes a float array.

    (OpenCV's own parser aborts the process on some damaged files: it is not used to read.)
    """


def _opencv_matrix(loader: yaml.SafeLoader, node: yaml.Node) -> np.ndarray:
    # the stubs want a MappingNode; PyYAML takes any node and raises ConstructorError unless it is one
    m = loader.construct_mapping(node, deep=True)  # type: ignore[arg-type]
    try:
        return np.array(m["data"], dtype=float).reshape(int(m["rows"]), int(m["cols"]))
    except (KeyError, TypeError, ValueError):
        raise yaml.constructor.ConstructorError(
            None, None, "an !!opencv-matrix needs rows, cols and rows x cols numbers in data", node.start_mark
        ) from None


_OpenCVLoader.add_constructor("tag:yaml.org,2002:opencv-matrix", _opencv_matrix)


def _camera_from_opencv(text: str, source: str) -> CentralCamera:
    text = re.sub(r"\A\s*%YAML:1\.0", "%YAML 1.1", text)  # OpenCV < 4's directive, not YAML
    try:
        data = parse_yaml(text, source, _OpenCVLoader)
    except VisnavError as e:
        raise CameraError(str(e)) from None
    if not isinstance(data, dict):
        raise CameraError(f"{source}: expected a mapping for the camera")
    if "T_base_cam" in data:
        mounting = transform_mounting(data["T_base_cam"], "T_base_cam", source)
        return mount(_camera_from_opencv_data({k: v for k, v in data.items() if k != "T_base_cam"}, source), mounting)
    return _camera_from_opencv_data(data, source)


def _camera_from_opencv_data(data: dict[Any, Any], source: str) -> CentralCamera:
    """The lens of a parsed OpenCV FileStorage mapping."""

    def value(name: str, size: int, default: Any = None) -> np.ndarray:
        """``size`` numbers (a matrix, a list or a scalar) as a flat float array."""
        v = data.get(name, default)
        if v is None:
            raise CameraError(f"{source}: missing required key {name!r}")
        try:
            a = np.asarray(v)
        except ValueError:  # a ragged list
            a = np.array(None)
        if a.dtype.kind not in "iuf" or a.size != size:
            raise CameraError(f"{source}: {name} must be {size} number(s), got {v!r}")
        return a.astype(float).ravel()

    d = data.get("D")
    n_d = d.size if isinstance(d, np.ndarray) else len(d) if isinstance(d, list) else 0
    model = data.get("camera_model")
    if model is None:
        model = "pinhole" if "xi" not in data and n_d == 5 else "omni"
    if model not in ("omni", "pinhole", "fisheye", "equirectangular"):
        raise CameraError(
            f"{source}: unsupported camera_model {model!r} (supported: omni, pinhole, fisheye, equirectangular)"
        )
    (fx, skew, cx, _, fy, cy, *_) = value("K", 9).tolist() if model != "equirectangular" else [0.0] * 9
    (xi,) = value("xi", 1).tolist() if model == "omni" else (0.0,)
    width, height = _resolution(
        *cast(tuple[float], value("image_width", 1)), *cast(tuple[float], value("image_height", 1)), source
    )
    try:
        if model == "equirectangular":
            return EquirectangularCamera(width, height)
        if model == "omni":
            return UnifiedCamera(width, height, xi, fx, fy, cx, cy, skew, *value("D", 4, np.zeros(4)).tolist())
        if skew != 0.0:
            raise CameraError(f"the {model} model has no skew, got K[0,1] = {skew:g}")
        if model == "fisheye":
            return KannalaBrandtCamera(width, height, fx, fy, cx, cy, *value("D", 4, np.zeros(4)).tolist())
        coeffs = value("D", 5 if n_d == 5 else 4, np.zeros(4)).tolist()
        return UnifiedCamera(width, height, 0.0, fx, fy, cx, cy, 0.0, *coeffs)
    except CameraError as e:
        raise CameraError(f"{source}: {e}") from None


def parse_camera(text: str, source: str) -> CentralCamera:
    """Parse camera file text in either format (detected from the text)."""
    # (an equirectangular camera has no matrix: OpenCV's top-level image_width says it is one of its files)
    if text.lstrip().startswith("%YAML:") or "!!opencv-matrix" in text or re.search(r"^image_width\s*:", text, re.M):
        return _camera_from_opencv(text, source)
    try:
        return camera_from_kalibr(parse_yaml(text, source), source)
    except VisnavError as e:
        raise CameraError(str(e)) from None


def load_camera(name_or_path: str | Path) -> tuple[CentralCamera, str]:
    """Load a camera from a file path or a preset name in ``configs/cameras/``; returns the
    camera and the file's text (logs attach it as it was given)."""
    try:
        path = resolve_preset(name_or_path, "cameras")
        text = read_text(path, "camera file")
        return parse_camera(text, str(path)), text
    except CameraError:
        raise
    except VisnavError as e:
        raise CameraError(str(e)) from None


def read_camera(name_or_path: str | Path) -> CentralCamera:
    """Load a camera from a file path or a preset name in ``configs/cameras/``."""
    return load_camera(name_or_path)[0]


def write_camera(camera: CentralCamera, path: Path, fmt: CameraFormat = "kalibr") -> None:
    """Write the camera atomically as Kalibr camchain or OpenCV FileStorage YAML (module docstring).

    Raises:
        CameraError: the format cannot hold the camera (Kalibr: skew or k3; OpenCV: the double
            sphere and EUCM models), or an unknown format.
    """
    if fmt not in ("kalibr", "opencv"):
        raise CameraError(f"unknown camera file format {fmt!r} (supported: kalibr, opencv)")
    text = kalibr_text(camera) if fmt == "kalibr" else opencv_text(camera)
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")


def opencv_text(camera: CentralCamera) -> str:
    """OpenCV FileStorage YAML text of the camera (module docstring). CameraError for the double
    sphere and EUCM models, which have no OpenCV convention."""
    c, mounting = unmounted(camera)
    fs = cv2.FileStorage(".yaml", cv2.FILE_STORAGE_WRITE | cv2.FILE_STORAGE_MEMORY)
    if isinstance(c, EquirectangularCamera):
        fs.write("camera_model", "equirectangular")
        fs.write("image_width", c.width)
        fs.write("image_height", c.height)
        if mounting is not None:
            fs.write("T_base_cam", mounting.matrix4())
        return str(fs.releaseAndGetString())
    if isinstance(c, UnifiedCamera):
        model = "pinhole" if c.k3 else "omni"
    elif isinstance(c, KannalaBrandtCamera):
        model = "fisheye"
    else:
        raise CameraError(f"OpenCV has no file convention for the {type(c).__name__} model: use --format kalibr")
    fs.write("camera_model", model)
    fs.write("image_width", c.width)
    fs.write("image_height", c.height)
    fs.write("K", c.K)
    if model == "omni":
        fs.write("xi", float(cast(UnifiedCamera, c).xi))
    fs.write("D", c.D.reshape(1, -1))
    if mounting is not None:
        fs.write("T_base_cam", mounting.matrix4())
    return str(fs.releaseAndGetString())


#: ``--mount``: ROLL,PITCH,YAW degrees, or ``imu`` (the camera file's Kalibr T_cam_imu).
MountSpec = Mounting | Literal["imu"] | None


def parse_mount(text: str | None) -> MountSpec:
    """``--mount`` text: ``ROLL,PITCH,YAW`` (degrees about REP-103's base axes) or ``imu``;
    None for None. ConfigError for anything else."""
    if text is None or text.strip() == "imu":
        return None if text is None else "imu"
    parts = text.split(",")
    try:
        angles = [float(p) for p in parts]
    except ValueError:
        angles = []
    if len(angles) != 3 or not all(np.isfinite(angles)):
        raise ConfigError(f"--mount must be ROLL,PITCH,YAW in degrees (e.g. 0,10,3) or imu, got {text!r}")
    return Mounting.from_rpy_deg(*angles)


def with_mount(camera: CentralCamera, text: str, option: MountSpec, source: str) -> tuple[CentralCamera, str]:
    """``camera`` (its file ``text``) remounted by a ``--mount`` option (unchanged for None) and
    the text of the camera file that says so (the given text when nothing changed)."""
    if option is None:
        return camera, text
    mounted = mount(camera, imu_mounting(text, source) if option == "imu" else option)
    return mounted, text if mounted == camera else camera_text(mounted)


def camera_text(camera: CentralCamera) -> str:
    """The camera as file text: Kalibr YAML when a camchain holds it, else OpenCV YAML (a skew,
    a pinhole's k3)."""
    return kalibr_text(camera) if kalibr_fits(camera) else opencv_text(camera)
