"""An open-loop evaluation (:mod:`visnav_cli.evaluation.open_loop`) as a run file and JSON.

The evaluation file is a run file (:mod:`visnav_cli.evaluation.run_file`: ``/visnav/state`` per
evaluated frame, its ``pose_true`` the log's pose, the taught path, the keys; Foxglove layouts and
``visnav report`` read it as a run) with, in addition:

==========================  ==========================  ==========================================
topic                       type                        content, per evaluated frame
==========================  ==========================  ==========================================
``/visnav/open_loop``       visnav/msg/OpenLoop         the frame against the taught path, from the
                                                        log's poses: arc length, lateral offset
                                                        (+ left), the key nearest along the path,
                                                        whether the command turns toward the path
                                                        (only when the log has poses)
==========================  ==========================  ==========================================

and the metadata record ``visnav_open_loop``: every field of the OpenLoopSummary as a string.
"""

from __future__ import annotations

import typing
from pathlib import Path

import numpy as np

from visnav_cli.errors import McapError
from visnav_cli.evaluation.open_loop import OpenLoopResult, OpenLoopSummary, PoseMetrics
from visnav_cli.evaluation.run_file import StepMessages, parse_summary, summary_strings, write_run
from visnav_cli.io import ros_msgs
from visnav_cli.io.mcap_read import iter_messages
from visnav_cli.io.mcap_records import ReadStats
from visnav_cli.io.mcap_summary import read_metadata

OPEN_LOOP_TOPIC = "/visnav/open_loop"
OPEN_LOOP = "visnav/msg/OpenLoop"
OPEN_LOOP_METADATA = "visnav_open_loop"
#: PoseMetrics fields carried by visnav/msg/OpenLoop, with their message types.
_FIELDS = {
    "s_m": "float64",
    "lateral_m": "float64",
    "nearest_key": "int32",
    "toward": "bool",
    "toward_bend": "bool",
    "counted": "bool",
}
_DTYPES = {"int32": np.int64, "float64": np.float64, "bool": np.bool_}
ros_msgs.register_msg(OPEN_LOOP, "std_msgs/Header header\n" + "".join(f"{t} {name}\n" for name, t in _FIELDS.items()))


def write_evaluation(path: Path, result: OpenLoopResult) -> None:
    """Write ``result`` to ``path`` atomically (a run file with the evaluation's topic and summary)."""
    metrics = result.metrics
    extra = None
    if metrics is not None:
        extra = StepMessages(OPEN_LOOP_TOPIC, OPEN_LOOP, {name: getattr(metrics, name).tolist() for name in _FIELDS})
    write_run(path, result.run, extra=extra, extra_metadata={OPEN_LOOP_METADATA: summary_strings(result.summary)})


def is_evaluation(path: Path) -> bool:
    """Whether ``path`` is an evaluation :func:`write_evaluation` wrote (False for any other file,
    unreadable ones included: their reader says why)."""
    try:
        return OPEN_LOOP_METADATA in read_metadata(Path(path), ReadStats())
    except McapError:
        return False


def read_evaluation(path: Path) -> tuple[OpenLoopSummary, PoseMetrics | None] | None:
    """The evaluation's summary and per-frame metrics (None without poses) of a file
    :func:`write_evaluation` wrote; None for a run that is no evaluation. Raises McapError when
    the file is damaged."""
    path = Path(path)
    stats = ReadStats()
    metadata = read_metadata(path, stats)
    if OPEN_LOOP_METADATA not in metadata:
        return None
    summary: OpenLoopSummary = parse_summary(metadata[OPEN_LOOP_METADATA], str(path), OpenLoopSummary)
    if not summary.pose_source:  # evaluated without poses: no metrics, no topic
        return summary, None
    rows: list[typing.Any] = [m.msg for m in iter_messages(path, [OPEN_LOOP_TOPIC], stats)]
    if stats.damage or stats.skipped or len(rows) != summary.n_evaluated:
        problems = "; ".join(stats.problems()) or f"{len(rows)} of {summary.n_evaluated} frames' metrics"
        raise McapError(f"{path} is a damaged evaluation ({problems})")
    columns: dict[str, np.ndarray] = {
        name: np.array([getattr(r, name) for r in rows], dtype=_DTYPES[t]) for name, t in _FIELDS.items()
    }
    return summary, PoseMetrics(**columns)
