"""The two baselines the paper compares against: the centroid law [9] and a pose-based law."""

from __future__ import annotations


def centroid_omega(centroid_error_rad: float, k_centroid: float) -> float:
    """Image-based baseline on the centroid of abscissas (the paper's reference [9]).

    The feature is the centroid s = mean azimuth of the matched points, s* its value in the
    key image (see ``centroid_error``). For a static point and the unicycle (1), the azimuth
    moves as d az/dt = omega + (cos^2(az) x / Z) v, i.e. with interaction coefficient 1 for
    omega (J = 1 + x^2 on the normalised plane becomes 1 on the sphere). Imposing
    d(s - s*)/dt = -k (s - s*) and dropping the depth-dependent v term (unknown depth) gives

        omega = -k_centroid (s - s*).

    The key image changes s* abruptly, so omega jumps at every key switch by construction.
    """
    return -k_centroid * centroid_error_rad


def pose_omega(rel_yaw_rad: float, key_azimuth_rad: float, k_alpha: float, k_beta: float, guard: bool) -> float:
    """Position-based baseline: the polar-coordinate law of Astolfi (1999), as in Siegwart,
    Nourbakhsh & Scaramuzza, "Introduction to Autonomous Mobile Robots", section 3.6.2.4:

        alpha = key_azimuth (direction of the key's position, relative to the heading)
        beta  = rel_yaw - alpha (key heading relative to the direction of the key)
        omega = k_alpha alpha + k_beta beta,   k_alpha > 0 > k_beta,

    with v taken from the profile instead of k_rho rho (rho is not observable from E). Near the
    key (guard) the translation direction is unreliable and the law aligns the heading only:
    omega = k_alpha rel_yaw.
    """
    if guard:
        return k_alpha * rel_yaw_rad
    return k_alpha * key_azimuth_rad + k_beta * (rel_yaw_rad - key_azimuth_rad)
