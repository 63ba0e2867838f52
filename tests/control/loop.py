"""A tiny local kinematic simulation for the controller's tests (method.md sections 1, 4, 5):
noise-free measurements from ground truth, the unicycle (1) integrated exactly, a closed loop."""

from __future__ import annotations

import math

import numpy as np

from visnav_cli.control.coast import OdometryStep
from visnav_cli.control.profile import ProfileConfig, velocity_profile
from visnav_cli.control.supervisor import initial_state, step
from visnav_cli.vision.measurement import Measurement, centroid_error, pose_angles

FX = 222.9  # paper camera, px per rad near the centre: scales angular errors to "pixels"


def rot(phi: float) -> np.ndarray:
    """Camera-to-world rotation for heading phi (method.md section 1)."""
    c, s = math.cos(phi), math.sin(phi)
    return np.array([[c, 0.0, -s], [0.0, 1.0, 0.0], [s, 0.0, c]])


def relative(pose, key):
    """Pose (x, z, phi) of the robot expressed in the key's frame."""
    dx, dz = pose[0] - key[0], pose[1] - key[1]
    c, s = math.cos(key[2]), math.sin(key[2])
    return c * dx + s * dz, -s * dx + c * dz, pose[2] - key[2]


def epipole(x, z, phi):
    """Closed form (4) of the current epipole, alpha_x = 1."""
    return (x * math.cos(phi) + z * math.sin(phi)) / (z * math.cos(phi) - x * math.sin(phi))


def signed_distance(x, z):
    """d = z / cos(psi), psi = -arctan(x / z) (5): negative behind the key."""
    return math.copysign(math.hypot(x, z), z)


def advance(pose, v, omega, dt):
    """Exact integration of the unicycle (1) over dt with constant (v, omega)."""
    x, z, phi = pose
    if abs(omega) < 1e-12:
        return x - v * dt * math.sin(phi), z + v * dt * math.cos(phi), phi
    phi1 = phi + omega * dt
    return x + v / omega * (math.cos(phi1) - math.cos(phi)), z + v / omega * (math.sin(phi1) - math.sin(phi)), phi1


def bearings(points, pose):
    """Unit bearings (N, 3) of world points (N, 3) in the camera at pose."""
    p = (points - np.array([pose[0], 0.0, pose[1]])) @ rot(pose[2])  # rows of R^T (P - C)
    return p / np.linalg.norm(p, axis=1, keepdims=True)


def measure(pose, key, points) -> Measurement:
    """Noise-free measurement of the current view against a key, from ground truth."""
    x, z, phi = relative(pose, key)
    b_cur, b_key = bearings(points, pose), bearings(points, key)
    seen = (b_cur[:, 2] > 0.1) & (b_key[:, 2] > 0.1)
    b_cur, b_key = b_cur[seen], b_key[seen]
    key2cur = rot(-phi)  # R_cur^T R_key
    derotated = np.arccos(np.clip(np.sum(b_cur * (b_key @ key2cur.T), axis=1), -1, 1))
    raw = np.arccos(np.clip(np.sum(b_cur * b_key, axis=1), -1, 1))
    key_in_cur = rot(pose[2]).T @ np.array([key[0] - pose[0], 0.0, key[1] - pose[1]])
    rel_yaw, key_azimuth = pose_angles(key2cur, key_in_cur)
    return Measurement(
        n_inliers=int(seen.sum()),
        valid=True,
        e_c=epipole(x, z, phi),
        parallax_rad=float(derotated.mean()),
        image_error=FX * float(raw.mean()),
        derotated_error=FX * float(derotated.mean()),
        centroid_error_rad=centroid_error(b_cur, b_key),
        rel_yaw_rad=rel_yaw,
        key_azimuth_rad=key_azimuth,
        key_ahead=bool(key_in_cur[2] > 0),
    )


def scene(rng, n=300, z_max=12.0, sides=(-1, 1)):
    """Points on both sides of the line x = 0 (1.5 to 3.5 m away, heights -2..1 m)."""
    side = rng.choice(sides, n)
    return np.stack([side * rng.uniform(1.5, 3.5, n), rng.uniform(-2.0, 1.0, n), rng.uniform(-6.0, z_max, n)], 1)


def arc_pose(kappa, s):
    """Pose after driving s metres along a left arc of curvature kappa from the origin."""
    return -(1 - math.cos(kappa * s)) / kappa, math.sin(kappa * s) / kappa, kappa * s


def straight_keys(n):
    return [(0.0, float(k), 0.0) for k in range(n)]


def memory_profile(keys, config=ProfileConfig()):
    e_m = [0.0] + [epipole(*relative(keys[i - 1], keys[i])) for i in range(1, len(keys))]
    return velocity_profile(np.array(e_m), config)


def run(config, keys, points, start, dt_steps=1, max_steps=2000, dropped=None, odometry_scale=(1.0, 1.0)):
    """Closed loop: measure against the current key, step, move the robot; until the end.
    ``dropped(k)``: whether period k's frame is lost (no measurement); the controller gets the
    wheel odometry of the last period, the command's motion with relative ``odometry_scale``
    errors (v, omega)."""
    profile, state, pose = memory_profile(keys), initial_state(1), start
    log, odometry = [], None
    for k in range(max_steps):
        m = (
            Measurement(0, False)
            if dropped is not None and dropped(k)
            else measure(pose, keys[state.key_index], points)
        )
        state, command, telemetry = step(state, m, profile, config, odometry=odometry)
        log.append((pose, telemetry))
        if state.status != "running":
            break
        pose = advance(pose, command.v, command.omega, config.control_period_s)
        dt = config.control_period_s
        odometry = OdometryStep(command.v * dt * odometry_scale[0], command.omega * dt * odometry_scale[1])
    return state, log
