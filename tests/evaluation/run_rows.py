"""A StepTable row of a run driven blind (nothing measured), for the tests that write run files
of hand-placed poses."""

from __future__ import annotations

NAN = float("nan")


def blind_row(k: int, pose: tuple[float, float, float], v: float, key: int) -> dict[str, object]:
    """Step ``k`` (0.1 s periods) at true ``pose`` commanding ``v`` (m/s) towards ``key``; every
    measured field NaN, every flag off but ``usable``."""
    return {
        "stamp_ns": k * 100_000_000,
        "pose_true": pose,
        "v": v,
        "omega": 0.0,
        "key_index": key,
        **dict.fromkeys(
            ("e_c", "e_d", "tracking_error", "omega_t", "omega_bar", "image_error_px", "derotated_error_rad"), NAN
        ),
        "parallax_rad": NAN,
        "n_inliers": 0,
        "guard": False,
        "switched": False,
        "usable": True,
        "recovered": False,
        "relocalised": False,
    }
