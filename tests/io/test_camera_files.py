"""Kalibr and OpenCV camera files round-trip; bad files give one-line CameraErrors."""

from __future__ import annotations

import pytest

from visnav_cli.camera.unified import UnifiedCamera
from visnav_cli.errors import CameraError
from visnav_cli.io.camera_files import parse_camera, read_camera, write_camera

CAMERA = UnifiedCamera(748, 480, 1.335, 487.1, 486.8, 384.7, 238.9, 0.0, -0.4256, 0.0972, 0.00198, 5.6e-05)


@pytest.mark.parametrize("fmt", ["kalibr", "opencv"])
def test_round_trip(tmp_path, fmt):
    path = tmp_path / "cam.yaml"
    write_camera(CAMERA, path, fmt)
    assert read_camera(path) == CAMERA


def test_opencv_keeps_skew_and_kalibr_refuses_it(tmp_path):
    skewed = UnifiedCamera(640, 480, 1.0, 300.0, 300.0, 320.0, 240.0, 0.7)
    write_camera(skewed, tmp_path / "cv.yaml", "opencv")
    assert read_camera(tmp_path / "cv.yaml") == skewed
    with pytest.raises(CameraError, match="no skew"):
        write_camera(skewed, tmp_path / "k.yaml", "kalibr")
    assert not (tmp_path / "k.yaml").exists()


def test_presets_load():
    paper = read_camera("paper-sim")
    assert (paper.xi, paper.fx, paper.fy, paper.cx, paper.cy) == (2.875, 222.9, 222.1, 305.1, 266.9)
    assert (paper.width, paper.height) == (640, 480) and not paper.has_distortion
    fisheye = read_camera("fisheye-748x480")
    assert 1.2 < fisheye.xi < 1.6 and 480 < fisheye.fx < 540  # see the file header
    assert read_camera("pinhole-640x480").xi == 0.0


def test_kalibr_pinhole_and_extra_keys():
    text = """cam0:
  camera_model: pinhole
  intrinsics: [400, 401, 320, 240]
  distortion_model: radtan
  distortion_coeffs: [0.1, 0.0, 0.0, 0.0]
  resolution: [640, 480]
  rostopic: /cam0/image_raw
"""
    camera = parse_camera(text, "k.yaml")
    assert camera.xi == 0.0 and camera.fy == 401.0 and camera.k1 == 0.1


@pytest.mark.parametrize(
    "text, message",
    [
        ("foo: 1\n", "no 'cam0' entry"),
        ("cam0:\n  camera_model: omni\n  resolution: [640, 480]\n", "missing required key 'intrinsics'"),
        ("cam0:\n  camera_model: ds\n  intrinsics: [1]\n  resolution: [1, 1]\n", "unsupported camera_model 'ds'"),
        (
            "cam0:\n  camera_model: omni\n  intrinsics: [1, 2]\n  resolution: [640, 480]\n",
            "intrinsics must be a list of 5",
        ),
        (
            "cam0:\n  camera_model: omni\n  intrinsics: [-1, 300, 300, 320, 240]\n  resolution: [640, 480]\n",
            "xi must be >= 0",
        ),
        (
            "cam0:\n  camera_model: omni\n  intrinsics: [1, 300, 300, 320, 240]\n  resolution: [640, 480]\n"
            "  distortion_model: equidistant\n",
            "unsupported distortion_model",
        ),
        (
            "cam0:\n  camera_model: omni\n  intrinsics: [1, 300, 300, 320, 240]\n  resolution: [640, 480]\n  colour: red\n",
            "unknown key 'colour'",
        ),
        ("cam0: [1, 2\n", "invalid YAML"),
        (
            "%YAML:1.0\n---\nK: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [1,0,0,0,1,0,0,0,1]\n",
            "missing required key 'xi'",
        ),
    ],
)
def test_bad_camera_files(text, message):
    with pytest.raises(CameraError, match=message):
        parse_camera(text, "cam.yaml")


def test_missing_camera_file(tmp_path):
    with pytest.raises(CameraError, match="not found"):
        read_camera(tmp_path / "missing.yaml")
