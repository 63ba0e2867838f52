"""configs/foxglove/visnav-run.json: every topic and message path it draws is in a run MCAP."""

from __future__ import annotations

import json

import numpy as np
from rosbags.highlevel import AnyReader
from test_run_file import make_run

from visnav_cli.camera.unified import UnifiedCamera
from visnav_cli.evaluation.run_file import encode_image, write_run
from visnav_cli.io.config import REPO_ROOT

LAYOUT = REPO_ROOT / "configs" / "foxglove" / "visnav-run.json"


def _panels_in(tree) -> list[str]:
    return [tree] if isinstance(tree, str) else _panels_in(tree["first"]) + _panels_in(tree["second"])


def test_the_layout_draws_only_what_a_run_writes(tmp_path):
    layout = json.loads(LAYOUT.read_text(encoding="utf-8"))
    panels = layout["configById"]
    assert sorted(_panels_in(layout["layout"])) == sorted(panels)  # every panel placed, none missing
    run = make_run(6)
    write_run(
        tmp_path / "run.mcap",
        run,
        [(0, encode_image(np.zeros((8, 8), np.uint8)))],
        UnifiedCamera(8, 8, 1.0, 4.0, 4.0, 3.5, 3.5),
    )
    first: dict[str, object] = {}
    with AnyReader([tmp_path / "run.mcap"]) as reader:
        for connection, _, raw in reader.messages():
            first.setdefault(connection.topic, reader.deserialize(raw, connection.msgtype))
    drawn = [topic for name, c in panels.items() if name.startswith("3D!") for topic in c["topics"]]
    drawn += [c["imageMode"]["imageTopic"] for name, c in panels.items() if name.startswith("Image!")]
    assert drawn and all(topic in first for topic in drawn), sorted(first)
    plotted = [p["value"] for name, c in panels.items() if name.startswith("Plot!") for p in c["paths"]]
    assert {"/visnav/state.e_c", "/visnav/state.e_d", "/cmd_vel.angular.z", "/cmd_vel.linear.x"} <= set(plotted)
    for value in plotted:  # topic.field.field: a number in the message
        topic, *fields = value.split(".")
        msg = first[topic]
        for f in fields:
            msg = getattr(msg, f)
        assert isinstance(msg, float), value
    assert panels["3D!paths"]["followTf"] == "map"  # the frame /robot/pose and the paths are in
