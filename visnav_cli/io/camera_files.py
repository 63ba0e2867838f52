"""Camera files: Kalibr camchain YAML and OpenCV FileStorage YAML <-> UnifiedCamera.

Kalibr (our presets use it)::

    cam0:
      camera_model: omni            # or pinhole (xi = 0)
      intrinsics: [xi, fu, fv, pu, pv]
      distortion_model: radtan      # or none
      distortion_coeffs: [k1, k2, r1, r2]
      resolution: [width, height]

OpenCV (as ``cv2.FileStorage`` writes it): ``K`` (3x3, skew in K[0,1]), ``xi``, ``D`` (1x4),
``image_width``, ``image_height``.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any, Literal, cast

import cv2
import numpy as np
import yaml

from visnav_cli.camera.unified import UnifiedCamera
from visnav_cli.errors import CameraError, VisnavError
from visnav_cli.io.atomic import atomic_path
from visnav_cli.io.config import UniqueKeyLoader, parse_yaml, read_text, resolve_preset

CameraFormat = Literal["kalibr", "opencv"]

_KALIBR_KEYS = {"camera_model", "intrinsics", "distortion_model", "distortion_coeffs", "resolution"}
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


def camera_from_kalibr(data: Any, source: str) -> UnifiedCamera:
    """Build a camera from a parsed Kalibr camchain (``cam0: {...}``) or a bare camera mapping."""
    if isinstance(data, dict) and "camera_model" not in data:
        cams = sorted(k for k in data if isinstance(k, str) and k.startswith("cam"))
        if not cams:
            raise CameraError(f"{source}: not a camera file (no 'cam0' entry and no 'camera_model')")
        data = data[cams[0]]
    if not isinstance(data, dict):
        raise CameraError(f"{source}: expected a mapping for the camera")
    unknown = sorted(set(data) - _KALIBR_KEYS - _KALIBR_EXTRA)
    if unknown:
        raise CameraError(
            f"{source}: unknown key {unknown[0]!r} in camera (expected {', '.join(sorted(_KALIBR_KEYS))})"
        )
    for key in ("camera_model", "intrinsics", "resolution"):
        if key not in data:
            raise CameraError(f"{source}: missing required key {key!r}")
    model = data["camera_model"]
    if model == "omni":
        xi, fx, fy, cx, cy = _numbers(data["intrinsics"], 5, "intrinsics", source)
    elif model == "pinhole":
        xi = 0.0
        fx, fy, cx, cy = _numbers(data["intrinsics"], 4, "intrinsics", source)
    else:
        raise CameraError(f"{source}: unsupported camera_model {model!r} (supported: omni, pinhole)")
    distortion = data.get("distortion_model", "none")
    if distortion == "radtan":
        k1, k2, p1, p2 = _numbers(data.get("distortion_coeffs"), 4, "distortion_coeffs", source)
    elif distortion == "none":
        k1 = k2 = p1 = p2 = 0.0
    else:
        raise CameraError(f"{source}: unsupported distortion_model {distortion!r} (supported: radtan, none)")
    width, height = _resolution(
        *cast(tuple[float, float], _numbers(data["resolution"], 2, "resolution", source)), source
    )
    try:
        return UnifiedCamera(width, height, xi, fx, fy, cx, cy, 0.0, k1, k2, p1, p2)
    except CameraError as e:
        raise CameraError(f"{source}: {e}") from None


def camera_to_kalibr(camera: UnifiedCamera) -> dict[str, Any]:
    """The camera as a Kalibr camchain mapping (``{'cam0': {...}}``)."""
    if camera.skew != 0.0:
        raise CameraError("Kalibr's omni model has no skew: write this camera with --format opencv")
    return {
        "cam0": {
            "camera_model": "omni",
            "intrinsics": [float(v) for v in (camera.xi, camera.fx, camera.fy, camera.cx, camera.cy)],
            "distortion_model": "radtan",
            "distortion_coeffs": [float(v) for v in camera.D],
            "resolution": [int(camera.width), int(camera.height)],
        }
    }


def kalibr_text(camera: UnifiedCamera) -> str:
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


def _camera_from_opencv(text: str, source: str) -> UnifiedCamera:
    text = re.sub(r"\A\s*%YAML:1\.0", "%YAML 1.1", text)  # OpenCV < 4's directive, not YAML
    try:
        data = parse_yaml(text, source, _OpenCVLoader)
    except VisnavError as e:
        raise CameraError(str(e)) from None
    if not isinstance(data, dict):
        raise CameraError(f"{source}: expected a mapping for the camera")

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

    (fx, skew, cx, _, fy, cy, *_), (xi,) = value("K", 9).tolist(), value("xi", 1).tolist()
    width, height = _resolution(
        *cast(tuple[float], value("image_width", 1)), *cast(tuple[float], value("image_height", 1)), source
    )
    try:
        return UnifiedCamera(width, height, xi, fx, fy, cx, cy, skew, *value("D", 4, np.zeros(4)).tolist())
    except CameraError as e:
        raise CameraError(f"{source}: {e}") from None


def parse_camera(text: str, source: str) -> UnifiedCamera:
    """Parse camera file text in either format (detected from the text)."""
    if text.lstrip().startswith("%YAML:") or "!!opencv-matrix" in text:
        return _camera_from_opencv(text, source)
    try:
        return camera_from_kalibr(parse_yaml(text, source), source)
    except VisnavError as e:
        raise CameraError(str(e)) from None


def load_camera(name_or_path: str | Path) -> tuple[UnifiedCamera, str]:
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


def read_camera(name_or_path: str | Path) -> UnifiedCamera:
    """Load a camera from a file path or a preset name in ``configs/cameras/``."""
    return load_camera(name_or_path)[0]


def write_camera(camera: UnifiedCamera, path: Path, fmt: CameraFormat = "kalibr") -> None:
    """Write the camera atomically as Kalibr camchain or OpenCV FileStorage YAML."""
    if fmt == "kalibr":
        text = kalibr_text(camera)
        with atomic_path(path) as tmp:
            tmp.write_text(text, encoding="utf-8")
        return
    if fmt != "opencv":
        raise CameraError(f"unknown camera file format {fmt!r} (supported: kalibr, opencv)")
    with atomic_path(path) as tmp:
        fs = cv2.FileStorage(str(tmp.with_suffix(".yaml")), cv2.FILE_STORAGE_WRITE)
        fs.write("camera_model", "omni")
        fs.write("image_width", camera.width)
        fs.write("image_height", camera.height)
        fs.write("K", camera.K)
        fs.write("xi", float(camera.xi))
        fs.write("D", camera.D.reshape(1, 4))
        fs.release()
        tmp.with_suffix(".yaml").replace(tmp)
