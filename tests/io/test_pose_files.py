"""TUM trajectory files read as pose tables in the paper's frame; every malformed file is one error."""

from __future__ import annotations

import numpy as np
import pytest

from visnav_cli.errors import ConfigError
from visnav_cli.frames import yaw_to_quaternion
from visnav_cli.io.pose_files import read_tum_poses


def tum_line(stamp: str, x_ros: float, y_ros: float, yaw: float) -> str:
    qx, qy, qz, qw = (float(q) for q in yaw_to_quaternion(yaw))
    return f"{stamp} {x_ros!r} {y_ros!r} 0.0 {qx!r} {qy!r} {qz!r} {qw!r}"


def test_a_tum_file_reads_as_paper_poses_with_exact_stamps(tmp_path):
    path = tmp_path / "poses.txt"
    lines = [
        "# timestamp tx ty tz qx qy qz qw",
        tum_line("1767225600.000000001", -1.0, 0.5, 3.0),
        "",
        tum_line("1767225600.25", -0.7, 0.5, -3.0),  # across +-pi: unwrapped
    ]
    path.write_text("\n".join(lines) + "\n")
    stamps, poses = read_tum_poses(path)
    np.testing.assert_array_equal(stamps, [1_767_225_600_000_000_001, 1_767_225_600_250_000_000])
    # map (x, y) = (z, -x) of the paper: paper x = -y_map, z = x_map; yaw = phi
    np.testing.assert_allclose(poses, [[-0.5, -1.0, 3.0], [-0.5, -0.7, 2 * np.pi - 3.0]], atol=1e-12)


@pytest.mark.parametrize(
    "text, message",
    [
        ("1 0 0 0 0 0 0 1\n2 0 0 0 0 0 1\n", "line 2: a TUM pose is 8 finite numbers"),
        ("1 0 0 0 0 0 0 1\n2 0 0 0 0 0 0 one\n", "line 2: a TUM pose is 8 finite numbers"),
        ("1 0 0 0 0 0 0 1\n2 0 nan 0 0 0 0 1\n", "line 2: a TUM pose is 8 finite numbers"),
        ("inf 0 0 0 0 0 0 1\n2 0 0 0 0 0 0 1\n", "line 1: a TUM pose is 8 finite numbers"),
        ("1 0 0 0 0 0 0 1\n2 0 0 0 0 0 0 0\n", "line 2: the quaternion is zero"),
        ("2 0 0 0 0 0 0 1\n2 0 0 0 0 0 0 1\n", "line 2: stamp 2 is not after the previous pose's"),
        ("# only one pose\n1 0 0 0 0 0 0 1\n", r"holds 1 pose\(s\): a trajectory needs at least 2"),
        (b"\xff\xfe", "cannot read the pose file"),
    ],
)
def test_malformed_tum_files(tmp_path, text, message):
    path = tmp_path / "poses.txt"
    path.write_bytes(text if isinstance(text, bytes) else text.encode())
    with pytest.raises(ConfigError, match=message):
        read_tum_poses(path)


def test_a_missing_pose_file(tmp_path):
    with pytest.raises(ConfigError, match="cannot read the pose file"):
        read_tum_poses(tmp_path / "none.txt")
