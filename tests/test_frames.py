"""Paper frame <-> ROS REP-103 map, and the camera-to-world rotation (method.md section 1)."""

from __future__ import annotations

import numpy as np
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from visnav_cli.camera.mounting import Mounting
from visnav_cli.frames import (
    cam2world_rotation,
    key2world_pose,
    matrix_to_quaternion,
    offset_pose,
    paper2ros_points,
    paper2ros_xy,
    quaternion_to_matrix,
    quaternion_to_yaw,
    ros2paper_xy,
    rotation_angle_rad,
    world2key_pose,
    yaw_to_quaternion,
)

finite = st.floats(-1e4, 1e4, allow_nan=False)
angles = st.floats(-20.0, 20.0, allow_nan=False)


def wrap(angle: np.ndarray) -> np.ndarray:
    return np.angle(np.exp(1j * np.asarray(angle)))


def integrate(x: float, z: float, phi: float, v: float, omega: float, dt: float, steps: int):
    """Euler integration of the paper's kinematics (1)."""
    for _ in range(steps):
        x, z, phi = x - v * np.sin(phi) * dt, z + v * np.cos(phi) * dt, phi + omega * dt
    return x, z, phi


@given(arrays(float, (5,), elements=finite), arrays(float, (5,), elements=finite))
def test_xy_round_trip(x, z):
    x_back, z_back = ros2paper_xy(*paper2ros_xy(x, z))
    np.testing.assert_array_equal(x_back, x)
    np.testing.assert_array_equal(z_back, z)


@given(arrays(float, (3, 2), elements=angles))
def test_yaw_quaternion_round_trip(yaw):
    q = yaw_to_quaternion(yaw)
    assert q.shape == (3, 2, 4)
    np.testing.assert_allclose(np.linalg.norm(q, axis=-1), 1.0)
    np.testing.assert_allclose(wrap(quaternion_to_yaw(q) - yaw), 0.0, atol=1e-9)


@given(angles, st.floats(0.1, 10.0))
def test_quaternion_to_yaw_ignores_scale(yaw, scale):
    np.testing.assert_allclose(wrap(quaternion_to_yaw(scale * yaw_to_quaternion(yaw)) - yaw), 0.0, atol=1e-9)


def test_quaternion_matches_rotation_matrix():
    """yaw_to_quaternion rotates +x_ros towards +y_ros (counter-clockwise seen from above)."""
    x, y, z, w = yaw_to_quaternion(np.pi / 2)
    rotated_x_axis = np.array([1 - 2 * (y * y + z * z), 2 * (x * y + w * z), 2 * (x * z - w * y)])
    np.testing.assert_allclose(rotated_x_axis, [0.0, 1.0, 0.0], atol=1e-12)


def test_paper_start_pose():
    x_ros, y_ros = paper2ros_xy(5.0, -5.0)
    assert (x_ros, y_ros) == (-5.0, -5.0)
    np.testing.assert_allclose(quaternion_to_yaw(yaw_to_quaternion(0.0)), 0.0)


def test_forward_motion_at_zero_heading_is_plus_x_ros():
    x, z, _ = integrate(0.0, 0.0, 0.0, v=1.0, omega=0.0, dt=0.1, steps=10)
    x_ros, y_ros = paper2ros_xy(x, z)
    np.testing.assert_allclose([x_ros, y_ros], [1.0, 0.0], atol=1e-12)


def test_forward_motion_at_90_degrees_goes_to_plus_y_ros():
    x, z, _ = integrate(0.0, 0.0, np.pi / 2, v=1.0, omega=0.0, dt=0.1, steps=10)
    x_ros, y_ros = paper2ros_xy(x, z)
    np.testing.assert_allclose([x_ros, y_ros], [0.0, 1.0], atol=1e-12)


def test_left_turn_curves_to_plus_y_ros():
    """omega > 0 from phi = 0: the path bends to +y_ros, i.e. a left turn in REP-103."""
    x, z, phi = integrate(0.0, 0.0, 0.0, v=0.5, omega=0.5, dt=0.01, steps=100)
    _, y_ros = paper2ros_xy(x, z)
    assert y_ros > 0.1 and phi > 0


@given(angles)
def test_yaw_is_the_ros_heading_of_the_paper_velocity(phi):
    """The ROS heading (cos yaw, sin yaw) with yaw = phi is the direction of (1) in the map."""
    vx_ros, vy_ros = paper2ros_xy(-np.sin(phi), np.cos(phi))
    np.testing.assert_allclose([vx_ros, vy_ros], [np.cos(phi), np.sin(phi)], atol=1e-12)


def test_paper2ros_points_is_a_proper_rotation_consistent_with_xy():
    rng = np.random.default_rng(0)
    p_world = rng.normal(size=(20, 3))
    p_ros = paper2ros_points(p_world)
    basis = paper2ros_points(np.eye(3))
    assert np.isclose(np.linalg.det(basis), 1.0)
    np.testing.assert_allclose(np.stack(paper2ros_xy(p_world[:, 0], p_world[:, 2]), axis=1), p_ros[:, :2])
    np.testing.assert_allclose(p_ros[:, 2], -p_world[:, 1])  # z_ros = -Y: up


@given(arrays(float, (4,), elements=angles))
def test_cam2world_is_a_rotation(phi):
    R = cam2world_rotation(phi)
    assert R.shape == (4, 3, 3)
    np.testing.assert_allclose(R @ np.swapaxes(R, -1, -2), np.broadcast_to(np.eye(3), R.shape), atol=1e-12)
    np.testing.assert_allclose(np.linalg.det(R), 1.0)


@given(angles)
def test_cam2world_optical_axis_follows_the_motion(phi):
    R = cam2world_rotation(phi)
    forward_world = R @ [0.0, 0.0, 1.0]
    np.testing.assert_allclose(forward_world, [-np.sin(phi), 0.0, np.cos(phi)], atol=1e-12)
    np.testing.assert_allclose(R @ [0.0, 1.0, 0.0], [0.0, 1.0, 0.0], atol=1e-12)  # camera y stays down
    # In the map the optical axis points along yaw = phi, camera y points down, camera x right.
    axes_ros = paper2ros_points((R @ np.eye(3)).T)  # rows: camera x, y, z in the map
    np.testing.assert_allclose(axes_ros[2], [np.cos(phi), np.sin(phi), 0.0], atol=1e-12)
    np.testing.assert_allclose(axes_ros[1], [0.0, 0.0, -1.0], atol=1e-12)
    np.testing.assert_allclose(axes_ros[0], [np.sin(phi), -np.cos(phi), 0.0], atol=1e-12)


def test_world2key_pose_puts_the_key_at_the_origin_and_ahead_on_plus_z():
    key = np.array([1.0, 2.0, 0.3])
    np.testing.assert_allclose(world2key_pose(key, key), [0.0, 0.0, 0.0], atol=1e-15)
    ahead = key + [-np.sin(0.3), np.cos(0.3), 0.1]  # 1 m along the key's heading (xdot = -sin phi, zdot = cos phi)
    np.testing.assert_allclose(world2key_pose(ahead, key), [0.0, 1.0, 0.1], atol=1e-12)
    poses = np.stack([key, ahead])
    np.testing.assert_array_equal(world2key_pose(poses, key)[1], world2key_pose(ahead, key))  # broadcast


@given(finite, finite, angles, finite, finite, angles)
def test_key2world_pose_inverts_world2key_pose(x, z, phi, key_x, key_z, key_phi):
    pose, key = np.array([x, z, phi]), np.array([key_x, key_z, key_phi])
    np.testing.assert_allclose(
        key2world_pose(world2key_pose(pose, key), key), pose, atol=1e-9 * (1 + np.abs(pose).max() + np.abs(key).max())
    )


@given(finite, finite, angles, st.floats(-5.0, 5.0), st.floats(-90.0, 90.0))
def test_offset_pose_moves_to_the_left_of_the_heading(x, z, phi, left, turn_deg):
    moved = offset_pose((x, z, phi), left, turn_deg)
    in_frame = world2key_pose(np.array(moved), np.array([x, z, phi]))  # x right, z forward of the pose
    np.testing.assert_allclose(in_frame, [-left, 0.0, np.radians(turn_deg)], atol=1e-9)


@given(st.floats(-3.0, 3.0), st.floats(-1.5, 1.5), st.floats(-3.0, 3.0))
def test_rotation_quaternion_round_trip(a: float, b: float, c: float) -> None:
    rotation = Mounting.from_rpy_deg(*np.degrees([a, b, c])).rotation
    q = matrix_to_quaternion(rotation)
    assert q[3] >= 0 and np.isclose(np.linalg.norm(q), 1.0)
    assert np.allclose(quaternion_to_matrix(q), rotation, atol=1e-12)
    assert np.allclose(quaternion_to_matrix(2.0 * q), rotation, atol=1e-12)  # any norm


@given(st.floats(0.0, 3.1), st.floats(-1.0, 1.0), st.floats(-1.0, 1.0), st.floats(0.1, 1.0))
def test_the_rotation_angle_is_the_angle_turned_about_any_axis(angle, ax, ay, az):
    axis = np.array([ax, ay, az]) / np.linalg.norm([ax, ay, az])
    k = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
    rotation = np.eye(3) + np.sin(angle) * k + (1.0 - np.cos(angle)) * k @ k  # Rodrigues
    assert abs(rotation_angle_rad(rotation) - angle) < 1e-6
