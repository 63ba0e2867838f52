"""Kalibr and OpenCV camera files round-trip; bad files give one-line CameraErrors."""

from __future__ import annotations

import numpy as np
import pytest

from visnav_cli.camera.double_sphere import DoubleSphereCamera
from visnav_cli.camera.equirectangular import EquirectangularCamera
from visnav_cli.camera.eucm import EucmCamera
from visnav_cli.camera.kannala_brandt import KannalaBrandtCamera
from visnav_cli.camera.mounting import MountedCamera, Mounting, mount
from visnav_cli.camera.unified import UnifiedCamera
from visnav_cli.errors import CameraError, ConfigError
from visnav_cli.io.camera_files import kalibr_text, parse_camera, parse_mount, read_camera, with_mount, write_camera

OPENCV_K = (
    "%YAML:1.0\n---\nimage_width: 640\nimage_height: 480\n"
    "K: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [100,0,320,0,100,240,0,0,1]\n"
)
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


def test_the_paper_real_fisheye_preset_is_equidistant_185_deg_across():
    """fisheye185-640x480: Kannala-Brandt with k = 0 (r = f theta), rays 92.5 deg left and
    right of the axis on the sensor's left and right edges, the optical axis at its centre."""
    camera = read_camera("fisheye185-640x480")
    assert isinstance(camera, KannalaBrandtCamera) and (camera.width, camera.height) == (640, 480)
    assert not camera.D.any() and camera.fx == camera.fy
    half = np.radians(92.5)
    rays = np.array([[-np.sin(half), 0.0, np.cos(half)], [np.sin(half), 0.0, np.cos(half)], [0.0, 0.0, 1.0]])
    uv, valid = camera.project(rays)
    assert valid.all()
    np.testing.assert_allclose(uv, [[-0.5, 239.5], [639.5, 239.5], [319.5, 239.5]], atol=0.01)  # fx to 0.01 px/rad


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
        (
            "cam0:\n  camera_model: scaramuzza\n  intrinsics: [1]\n  resolution: [1, 1]\n",
            "unsupported camera_model 'scaramuzza' \\(visnav takes the central models omni, pinhole, ds, eucm, "
            "equirectangular\\)",
        ),
        ("cam0:\n  camera_model: ds\n  intrinsics: [1]\n  resolution: [1, 1]\n", "intrinsics must be a list of 6"),
        (
            "cam0:\n  camera_model: eucm\n  intrinsics: [0.6, 1, 300, 300, 320, 240]\n  resolution: [640, 480]\n"
            "  distortion_model: radtan\n  distortion_coeffs: [0, 0, 0, 0]\n",
            "unsupported distortion_model 'radtan' for eucm \\(supported: none\\)",
        ),
        (
            "cam0:\n  camera_model: ds\n  intrinsics: [2, 0.5, 300, 300, 320, 240]\n  resolution: [640, 480]\n",
            "cam.yaml: double sphere needs xi in",
        ),
        (
            "cam0:\n  camera_model: pinhole\n  intrinsics: [300, 300, 320, 240]\n  resolution: [640, 480]\n"
            "  distortion_model: equidistant\n  distortion_coeffs: [0.1, 0]\n",
            "distortion_coeffs must be a list of 4",
        ),
        (
            "cam0:\n  camera_model: pinhole\n  intrinsics: [300, 300, 320, 240]\n  resolution: [640, 480]\n"
            "  distortion_model: fov\n  distortion_coeffs: [0.1]\n",
            "unsupported distortion_model 'fov' for pinhole \\(supported: radtan, none, equidistant\\)",
        ),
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
        (
            OPENCV_K + "camera_model: kb\n",
            "unsupported camera_model 'kb' \\(supported: omni, pinhole, fisheye, equirectangular\\)",
        ),
        (
            "cam0:\n  camera_model: equirectangular\n  intrinsics: [1920]\n  resolution: [1920, 960]\n",
            "intrinsics must be a list of 0 numbers",
        ),
        (
            "cam0:\n  camera_model: equirectangular\n  resolution: [1920, 960]\n  distortion_model: radtan\n"
            "  distortion_coeffs: [0, 0, 0, 0]\n",
            "unsupported distortion_model 'radtan' for equirectangular \\(supported: none\\)",
        ),
        (
            "cam0:\n  camera_model: equirectangular\n  resolution: [0, 960]\n",
            "cam.yaml: camera resolution must be positive integers, got 0x960",
        ),
        ("cam0:\n  camera_model: equirectangular\n", "missing required key 'resolution'"),
        (
            "%YAML:1.0\n---\ncamera_model: equirectangular\nimage_width: 1920\nimage_height: -960\n",
            "cam.yaml: camera resolution must be positive integers",
        ),
        ("%YAML:1.0\n---\ncamera_model: equirectangular\nimage_width: 1920\n", "missing required key 'image_height'"),
        (
            OPENCV_K.replace("[100,0,", "[100,2,") + "camera_model: fisheye\n",
            "cam.yaml: the fisheye model has no skew, got K\\[0,1\\] = 2",
        ),
        (OPENCV_K + "camera_model: fisheye\nD: [0.1, 0.2, 0.3]\n", "D must be 4 number"),
    ],
)
def test_bad_camera_files(text, message):
    with pytest.raises(CameraError, match=message):
        parse_camera(text, "cam.yaml")


def test_missing_camera_file(tmp_path):
    with pytest.raises(CameraError, match="not found"):
        read_camera(tmp_path / "missing.yaml")


KB = KannalaBrandtCamera(748, 480, 250.1, 249.8, 374.2, 239.6, 0.021, -0.0043, 0.0011, -0.00013)
DS = DoubleSphereCamera(748, 480, 230.5, 230.1, 374.0, 239.0, -0.21, 0.58)
EUCM = EucmCamera(748, 480, 240.2, 240.0, 374.0, 239.0, 0.61, 1.07)
PINHOLE_K3 = UnifiedCamera(640, 480, 0.0, 400.0, 401.0, 320.0, 240.0, 0.0, -0.2, 0.05, 0.001, -0.002, 0.01)


EQUIRECT = EquirectangularCamera(1920, 960)


@pytest.mark.parametrize("camera", [KB, DS, EUCM, EQUIRECT, CAMERA], ids=["kb", "ds", "eucm", "equirect", "unified"])
def test_kalibr_round_trip_of_every_model(tmp_path, camera):
    write_camera(camera, tmp_path / "cam.yaml", "kalibr")
    assert read_camera(tmp_path / "cam.yaml") == camera


def test_kalibr_orders_and_names():
    """Kalibr's camera_model / distortion_model names and intrinsics orders, as written."""
    assert "camera_model: pinhole" in kalibr_text(KB) and "distortion_model: equidistant" in kalibr_text(KB)
    assert "distortion_coeffs: [0.021, -0.0043, 0.0011, -0.00013]" in kalibr_text(KB)
    assert "camera_model: ds" in kalibr_text(
        DS
    ) and "intrinsics: [-0.21, 0.58, 230.5, 230.1, 374.0, 239.0]" in kalibr_text(DS)
    assert "camera_model: eucm" in kalibr_text(
        EUCM
    ) and "intrinsics: [0.61, 1.07, 240.2, 240.0, 374.0, 239.0]" in kalibr_text(EUCM)
    assert "distortion_model: none" in kalibr_text(DS)
    assert "camera_model: equirectangular\n  intrinsics: []\n" in kalibr_text(EQUIRECT)
    assert "resolution: [1920, 960]" in kalibr_text(EQUIRECT)
    bare = "cam0:\n  camera_model: equirectangular\n  resolution: [1920, 960]\n"  # intrinsics may be left out
    assert parse_camera(bare, "k.yaml") == EQUIRECT
    assert read_camera("equirectangular-1920x960") == EQUIRECT
    text = "cam0:\n  camera_model: pinhole\n  intrinsics: [300, 301, 320, 240]\n  resolution: [640, 480]\n"
    assert parse_camera(text, "k.yaml") == UnifiedCamera(640, 480, 0.0, 300.0, 301.0, 320.0, 240.0)


@pytest.mark.parametrize(
    "camera", [KB, PINHOLE_K3, EQUIRECT, CAMERA], ids=["fisheye", "pinhole-k3", "equirect", "omni"]
)
def test_opencv_round_trip_of_every_model_opencv_has(tmp_path, camera):
    write_camera(camera, tmp_path / "cam.yaml", "opencv")
    assert read_camera(tmp_path / "cam.yaml") == camera


def test_opencv_models_without_camera_model():
    """Without camera_model: xi means omni, a D of 5 numbers a pinhole (k3 last); the fisheye needs it."""
    pinhole = parse_camera(OPENCV_K + "D: [0.1, 0.01, 0.001, 0.002, 0.03]\n", "cv.yaml")
    assert pinhole == UnifiedCamera(640, 480, 0.0, 100.0, 100.0, 320.0, 240.0, 0.0, 0.1, 0.01, 0.001, 0.002, 0.03)
    omni = parse_camera(OPENCV_K + "xi: 1.2\nD: [0.1, 0.01, 0.001, 0.002]\n", "cv.yaml")
    assert isinstance(omni, UnifiedCamera) and omni.xi == 1.2 and omni.k1 == 0.1
    fisheye = parse_camera(OPENCV_K + "camera_model: fisheye\nD: [0.1, 0.01, 0.001, 0.002]\n", "cv.yaml")
    assert fisheye == KannalaBrandtCamera(640, 480, 100.0, 100.0, 320.0, 240.0, 0.1, 0.01, 0.001, 0.002)
    plain = parse_camera(OPENCV_K + "camera_model: pinhole\n", "cv.yaml")
    assert plain == UnifiedCamera(640, 480, 0.0, 100.0, 100.0, 320.0, 240.0)


@pytest.mark.parametrize(
    "camera, fmt, message",
    [
        (DS, "opencv", "OpenCV has no file convention for the DoubleSphereCamera model: use --format kalibr"),
        (EUCM, "opencv", "OpenCV has no file convention for the EucmCamera model"),
        (PINHOLE_K3, "kalibr", "Kalibr's radtan distortion has no k3: write this camera with --format opencv"),
    ],
)
def test_formats_that_cannot_hold_a_model_refuse_it(tmp_path, camera, fmt, message):
    with pytest.raises(CameraError, match=message):
        write_camera(camera, tmp_path / "cam.yaml", fmt)
    assert not (tmp_path / "cam.yaml").exists()


# --- the mounting key (T_base_cam), --mount and Kalibr's T_cam_imu ---------------------------
MOUNTED_KALIBR = """cam0:
  camera_model: omni
  intrinsics: [1.5, 300.0, 300.0, 159.5, 119.5]
  resolution: [320, 240]
  T_base_cam: {matrix}
"""


@pytest.mark.parametrize("fmt", ["kalibr", "opencv"])
def test_a_mounted_camera_round_trips(tmp_path, fmt):
    mounted = mount(UnifiedCamera(320, 240, 1.5, 300.0, 300.0, 159.5, 119.5), Mounting.from_rpy_deg(1.0, 10.0, 3.0))
    write_camera(mounted, tmp_path / "cam.yaml", fmt)
    again = read_camera(tmp_path / "cam.yaml")
    assert isinstance(again, MountedCamera)
    assert again.lens == mounted.lens
    assert np.allclose(again.mounting.rotation, mounted.mounting.rotation, atol=1e-12)


def test_the_mount_presets():
    pitched = read_camera("fisheye-748x480-pitch10-yaw3")
    assert isinstance(pitched, MountedCamera) and pitched.lens == read_camera("fisheye-748x480")
    assert np.allclose(pitched.mounting.rpy_deg(), (0.0, 10.0, 3.0), atol=1e-9)
    up = read_camera("catadioptric-up-640")
    assert isinstance(up, MountedCamera) and np.allclose(up.mounting.rpy_deg()[1], 90.0)
    # the mirror's field of view: a disc of f / sqrt(xi^2 - 1) = 310 px, out to 120 deg from the
    # axis (down), so to 30 deg above the horizon and no higher
    bearings, valid = up.lift(up.pixel_grid())
    elevation = np.degrees(np.arcsin(-bearings[valid, 1]))  # level frame: y down
    assert elevation.max() == pytest.approx(30.0, abs=0.5)
    assert valid.sum() == pytest.approx(np.pi * 310.0**2, rel=0.01)


@pytest.mark.parametrize(
    ("matrix", "message"),
    [
        ("[[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0]]", "T_base_cam must be a 4x4 homogeneous transform"),
        ("[[2, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]", "not a rotation matrix"),
        ("[[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 1, 1]]", "last row 0 0 0 1"),
        ("nope", "T_base_cam must be a 4x4"),
    ],
)
def test_bad_mountings_in_camera_files(matrix, message):
    with pytest.raises(CameraError, match=message):
        parse_camera(MOUNTED_KALIBR.format(matrix=matrix), "cam.yaml")


def test_parse_mount():
    assert parse_mount(None) is None and parse_mount("imu") == "imu"
    assert parse_mount("0,10,3") == Mounting.from_rpy_deg(0.0, 10.0, 3.0)
    for bad in ("0,10", "a,b,c", "0,nan,0", ""):
        with pytest.raises(ConfigError, match="--mount must be ROLL,PITCH,YAW"):
            parse_mount(bad)


def test_mount_imu_reads_kalibr_t_cam_imu():
    lens = UnifiedCamera(320, 240, 1.5, 300.0, 300.0, 159.5, 119.5)
    # an IMU aligned with the robot (x forward, y left, z up), the camera pitched 10 deg down on it
    base_cam = Mounting.from_rpy_deg(0.0, 10.0, 0.0).rotation
    t_cam_imu = np.eye(4)
    t_cam_imu[:3, :3] = base_cam.T  # IMU-frame points to the camera frame
    t_cam_imu[:3, 3] = -base_cam.T @ np.array([0.1, 0.0, 0.3])
    text = kalibr_text(lens).replace("  resolution:", f"  T_cam_imu: {t_cam_imu.tolist()}\n  resolution:")
    assert parse_camera(text, "camchain.yaml") == lens  # read only when asked
    camera, written = with_mount(lens, text, "imu", "camchain.yaml")
    assert isinstance(camera, MountedCamera)
    assert np.allclose(camera.mounting.rpy_deg(), (0.0, 10.0, 0.0), atol=1e-9)
    assert np.allclose(camera.mounting.t_base_cam, (0.1, 0.0, 0.3))
    assert "T_base_cam" in written
    with pytest.raises(CameraError, match="--mount imu needs the camera file's T_cam_imu"):
        with_mount(lens, kalibr_text(lens), "imu", "cam.yaml")
