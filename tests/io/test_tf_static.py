"""The mounting in /tf_static: chains composed, frames no chain reaches refused, what visnav writes."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from visnav_cli.camera.mounting import R_LEVEL, Mounting
from visnav_cli.errors import CameraError, McapError, VisnavWarning
from visnav_cli.frames import matrix_to_quaternion
from visnav_cli.io.tf_static import log_mounting, mounting_from_tf, mounting_transform


def _tf(parent: str, child: str, rotation: np.ndarray, xyz: tuple[float, float, float]) -> SimpleNamespace:
    """One decoded TFMessage holding one transform, as the MCAP reader gives it."""
    q = matrix_to_quaternion(rotation)
    return SimpleNamespace(
        transforms=[
            SimpleNamespace(
                header=SimpleNamespace(frame_id=parent),
                child_frame_id=child,
                transform=SimpleNamespace(
                    translation=SimpleNamespace(x=xyz[0], y=xyz[1], z=xyz[2]),
                    rotation=SimpleNamespace(x=q[0], y=q[1], z=q[2], w=q[3]),
                ),
            )
        ]
    )


def test_a_chain_is_composed() -> None:
    # base_footprint -> camera_link (raised 0.5 m, pitched 10 deg down) -> camera_optical (the
    # optical frame's fixed turn, R_LEVEL): the mounting pitched 10 deg down, 0.2 m ahead
    pitched = Mounting.from_rpy_deg(0.0, 10.0, 0.0).rotation @ R_LEVEL.T
    messages = [
        _tf("map", "odom", np.eye(3), (0.0, 0.0, 0.0)),
        _tf("base_footprint", "camera_link", pitched, (0.2, 0.0, 0.5)),
        _tf("camera_link", "/camera_optical", R_LEVEL, (0.0, 0.0, 0.0)),
    ]
    m = mounting_from_tf(messages, "camera_optical", "log")
    assert m is not None
    assert np.allclose(m.rpy_deg(), (0.0, 10.0, 0.0), atol=1e-9)
    assert np.allclose(m.t_base_cam, (0.2, 0.0, 0.5))


def test_the_written_transform_reads_back() -> None:
    mounting = Mounting.from_rpy_deg(2.0, -5.0, 30.0)
    parent, child, xyz, q = mounting_transform(mounting, (0.0, 0.0, 1.0))
    m = mounting_from_tf([_tf(parent, child, Mounting.from_rpy_deg(2.0, -5.0, 30.0).rotation, xyz)], child, "log")
    assert m is not None and np.allclose(m.rotation, mounting.rotation, atol=1e-12)
    assert np.array_equal(matrix_to_quaternion(R_LEVEL), [-0.5, 0.5, -0.5, 0.5])  # the level camera's, exactly


def test_no_base_frame_says_nothing() -> None:
    assert mounting_from_tf([_tf("map", "odom", np.eye(3), (0.0, 0.0, 0.0))], "camera_optical", "log") is None
    assert mounting_from_tf([], "camera_optical", "log") is None


def test_images_in_the_base_frame_say_nothing_with_a_warning() -> None:
    # no camera frame: not an identity mounting (a camera looking straight up), no mounting at all
    messages = [_tf("base_footprint", "base_link", np.eye(3), (0.0, 0.0, 0.1))]
    for frame in ("base_link", "/base_footprint"):
        with pytest.warns(VisnavWarning, match="its transforms do not say how the camera is mounted"):
            assert mounting_from_tf(messages, frame, "log") is None


def test_a_frame_no_chain_reaches_is_refused() -> None:
    messages = [_tf("base_link", "camera_optical", R_LEVEL, (0.0, 0.0, 1.0))]
    with pytest.raises(
        CameraError, match=r"no transform chain \(/tf_static, FrameTransforms\) reaches the images' frame 'front_cam'"
    ):
        mounting_from_tf(messages, "front_cam", "log")


def test_a_loop_is_refused() -> None:
    messages = [
        _tf("base_link", "other", np.eye(3), (0.0, 0.0, 0.0)),
        _tf("a", "b", np.eye(3), (0.0, 0.0, 0.0)),
        _tf("b", "a", np.eye(3), (0.0, 0.0, 0.0)),
    ]
    with pytest.raises(CameraError, match="loop"):
        mounting_from_tf(messages, "a", "log")


def test_a_damaged_transform_is_refused() -> None:
    for damaged in (
        SimpleNamespace(transforms=[SimpleNamespace(child_frame_id="x")]),
        SimpleNamespace(transforms=None),
    ):
        with pytest.raises(CameraError, match="does not read"):
            mounting_from_tf([damaged], "x", "log")


def _foxglove(parent: str, child: str, rotation: np.ndarray, xyz: tuple[float, float, float]) -> SimpleNamespace:
    """One Foxglove FrameTransform, as the JSON reader gives it."""
    q = matrix_to_quaternion(rotation)
    return SimpleNamespace(
        parent_frame_id=parent,
        child_frame_id=child,
        translation=SimpleNamespace(x=xyz[0], y=xyz[1], z=xyz[2]),
        rotation=SimpleNamespace(x=q[0], y=q[1], z=q[2], w=q[3]),
    )


def test_foxglove_transforms_one_by_one_or_in_a_list_chain_as_ros_ones() -> None:
    pitched = Mounting.from_rpy_deg(0.0, 8.0, 3.0)
    arm = _foxglove("base_link", "arm", np.eye(3), (0.2, 0.0, 0.5))
    cam = _foxglove("arm", "cam", pitched.rotation, (0.0, 0.0, 0.1))
    for messages in ([arm, cam], [SimpleNamespace(transforms=[arm, cam])]):  # FrameTransform, FrameTransforms
        mounting = mounting_from_tf(messages, "cam", "log")
        assert mounting is not None and np.allclose(mounting.rotation, pitched.rotation, atol=1e-12)
        assert np.allclose(mounting.t_base_cam, (0.2, 0.0, 0.6), atol=1e-12)


def test_transforms_that_do_not_decode_are_a_broken_chain() -> None:
    def messages(topics: list[str]):
        if topics == ["/camera"]:
            return iter([("/camera", SimpleNamespace(frame_id="cam"))])
        raise McapError("/tf: 'flatbuffer' messages are not supported (cdr, json, protobuf)")

    types = {"/camera": "foxglove.CompressedImage", "/tf": "foxglove.FrameTransforms"}
    with pytest.raises(CameraError, match=r"log: the transforms do not read \(/tf: 'flatbuffer' messages"):
        log_mounting(types, messages, "/camera", "log")
    assert log_mounting({"/camera": "foxglove.CompressedImage"}, messages, "/camera", "log") is None
