"""An open-loop evaluation as a run file: a run every reader reads, with its metrics and summary
read back exactly; the JSON beside it."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from rosbags.highlevel import AnyReader
from test_run_file import make_run

from visnav_cli.errors import McapError
from visnav_cli.evaluation.open_loop import OpenLoopResult, OpenLoopSummary, PoseMetrics
from visnav_cli.evaluation.open_loop_file import OPEN_LOOP_TOPIC, is_evaluation, read_evaluation, write_evaluation
from visnav_cli.evaluation.run_file import read_run, write_run, write_summary_json


def make_result(with_metrics: bool = True) -> OpenLoopResult:
    run = make_run()
    n = len(run.steps)
    metrics = PoseMetrics(
        s_m=np.linspace(0.0, 4.0, n),
        lateral_m=np.where(np.arange(n) == 3, np.nan, 0.25),
        nearest_key=np.where(np.arange(n) == 3, -1, np.arange(n) // 10),
        toward=np.arange(n) % 3 == 0,
        toward_bend=np.arange(n) % 2 == 0,
        counted=np.arange(n) > 10,
    )
    summary = OpenLoopSummary(
        status="ended",
        n_evaluated=n,
        n_keys=6,
        first_key=1,
        keys_reached=4,
        period_s=0.1,
        controller="rt+",
        pose_source="/ground_truth/pose" if with_metrics else "",
        n_posed=n - 1 if with_metrics else 0,
        lateral_mean_m=0.25,
        lateral_rms_m=0.25,
        lateral_max_m=0.25,
        toward_share=1 / 3 if with_metrics else math.nan,
        toward_share_bend=0.5,
        toward_counted=29,
        key_ahead_share=0.9,
        key_within_one_share=1.0,
        end_reason="the log ended at key 4 of 6 after 3.9 s",
    )
    return OpenLoopResult(run, summary, metrics if with_metrics else None)


def test_an_evaluation_reads_back_as_a_run_with_its_metrics(tmp_path):
    result, path = make_result(), tmp_path / "eval.mcap"
    write_evaluation(path, result)
    run = read_run(path)
    assert run.steps.equals(result.run.steps) and run.settings == result.run.settings
    summary, metrics = read_evaluation(path)
    assert summary == result.summary
    for name in ("s_m", "lateral_m", "nearest_key", "toward", "toward_bend", "counted"):
        np.testing.assert_array_equal(getattr(metrics, name), getattr(result.metrics, name))
    with AnyReader([path]) as reader:  # an independent reader decodes the evaluation's own type
        connection = next(c for c in reader.connections if c.topic == OPEN_LOOP_TOPIC)
        assert connection.msgtype == "visnav/msg/OpenLoop" and connection.msgcount == len(run.steps)
        raw = next(raw for c, _, raw in reader.messages([connection]))
        assert reader.deserialize(raw, connection.msgtype).lateral_m == 0.25


def test_without_poses_no_metrics_and_a_run_is_no_evaluation(tmp_path):
    write_evaluation(tmp_path / "eval.mcap", make_result(with_metrics=False))
    summary, metrics = read_evaluation(tmp_path / "eval.mcap")
    assert metrics is None and math.isnan(summary.toward_share)
    write_run(tmp_path / "run.mcap", make_run())
    assert read_evaluation(tmp_path / "run.mcap") is None
    (tmp_path / "notes.txt").write_text("not a log")
    assert is_evaluation(tmp_path / "eval.mcap")
    assert not any(is_evaluation(tmp_path / name) for name in ("run.mcap", "notes.txt", "none.mcap"))


def test_a_damaged_evaluation_is_refused(tmp_path):
    path = tmp_path / "eval.mcap"
    write_evaluation(path, make_result())
    data = bytearray(path.read_bytes())
    data[len(data) // 2] ^= 0xFF  # in the messages' chunk, whose CRC no longer holds
    path.write_bytes(bytes(data))
    with pytest.raises(McapError, match="is a damaged evaluation"):
        read_evaluation(path)


def test_the_summary_json_with_extra_keys(tmp_path):
    write_summary_json(tmp_path / "eval.json", make_result().summary, {"n_frames": 88})
    values = json.loads((tmp_path / "eval.json").read_text())
    assert values["n_frames"] == 88 and values["toward_share"] == 0.333333 and values["status"] == "ended"
