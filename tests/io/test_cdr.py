"""The packed control-rate messages against mcap_ros2's encoding of the builders' dicts."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from mcap.reader import make_reader
from mcap_ros2.writer import Writer

from visnav_cli.frames import paper2ros_xy
from visnav_cli.io import cdr
from visnav_cli.io import mcap_write as mw
from visnav_cli.io import ros_msgs as rm
from visnav_cli.io.mcap_read import iter_messages

stamps = st.integers(0, 2**31 * 1_000_000_000 - 1)  # int32 seconds
values = st.floats(-1e6, 1e6, allow_nan=False)
frame_ids = st.text(st.characters(codec="utf-8", exclude_characters="\0"), max_size=9)  # every alignment


def library_bytes(msgtype: str, msg: mw.Msg, tmp: Path) -> bytes:
    """``msg`` encoded by mcap_ros2: a one-message file, its message read back raw."""
    with open(tmp, "wb") as stream:
        writer = Writer(stream)
        writer.write_message("/t", writer.register_msgdef(msgtype, rm.msgdef(msgtype)), msg, 0, 0)
        writer.finish()
    with open(tmp, "rb") as stream:
        return bytes(next(make_reader(stream).iter_messages())[2].data)


@settings(max_examples=60, deadline=None)
@given(stamps, values, values, values, values, values, frame_ids, frame_ids)
def test_packed_messages_are_the_library_encoding(tmp_path_factory, t, x, y, yaw, v, omega, frame, child):
    tmp = tmp_path_factory.mktemp("cdr") / "one.mcap"
    pairs = [
        (cdr.pose_stamped(t, x, y, yaw, frame), rm.POSE_STAMPED, mw.pose_stamped(t, x, y, yaw, frame)),
        (cdr.twist(v, omega), rm.TWIST, mw.twist(v, omega)),
        (
            cdr.odometry(t, x, y, yaw, v, omega, frame, child),
            rm.ODOMETRY,
            mw.odometry(t, x, y, yaw, v, omega, frame, child),
        ),
    ]
    for transforms in (
        [],
        [(frame, child, (x, y, 0.0), np.array([-0.5, 0.5, -0.5, 0.5]))],  # base_link -> camera_optical, level
        [("a", child, (v, omega, x), np.ones(4))] * 2,
    ):
        pairs.append((cdr.tf_message(t, transforms), rm.TF_MESSAGE, mw.tf_message(t, transforms)))
    for packed, msgtype, msg in pairs:
        assert packed == library_bytes(msgtype, msg, tmp), msgtype


def test_write_cdr_makes_the_file_write_makes(tmp_path):
    """Packed messages and dicts interleaved on several topics: the same file byte for byte
    (schemas and channels registered in the same order), and it reads back."""
    x_ros, y_ros = paper2ros_xy(0.3, -1.2)
    for name, packed in (("dicts.mcap", False), ("packed.mcap", True)):
        with mw.Ros2McapWriter(tmp_path / name) as out:
            for t in range(10**9, 10**9 + 5 * 10**7, 10**7):
                out.write("/pose", rm.POSE_STAMPED, mw.pose_stamped(t, 1.0, 2.0, 0.5), t)
                odom = mw.odometry(t, x_ros, y_ros, 0.4, 0.3, 0.1, frame_id="odom")
                if packed:
                    out.write_cdr("/odom", rm.ODOMETRY, cdr.odometry(t, x_ros, y_ros, 0.4, 0.3, 0.1, "odom"), t)
                    out.write_cdr("/cmd_vel", rm.TWIST, cdr.twist(0.3, -0.1), t)
                else:
                    out.write("/odom", rm.ODOMETRY, odom, t)
                    out.write("/cmd_vel", rm.TWIST, mw.twist(0.3, -0.1), t)
    assert (tmp_path / "dicts.mcap").read_bytes() == (tmp_path / "packed.mcap").read_bytes()
    odom = [m.msg for m in iter_messages(tmp_path / "packed.mcap", ["/odom"])]
    assert len(odom) == 5 and odom[0].header.frame_id == "odom" and odom[0].twist.twist.angular.z == 0.1


def test_write_cdr_keeps_one_type_per_topic(tmp_path):
    with (
        pytest.raises(ValueError, match="carries geometry_msgs/msg/Twist"),
        mw.Ros2McapWriter(tmp_path / "out.mcap") as out,
    ):
        out.write("/x", rm.TWIST, mw.twist(1.0, 0.0), 0)
        out.write_cdr("/x", rm.POSE_STAMPED, cdr.pose_stamped(0, 0.0, 0.0, 0.0), 1)
