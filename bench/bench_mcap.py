"""Reading MCAP logs through their index (issue 12, item 5) on the paper-loop teach log.

``visnav inspect``'s :func:`~visnav_cli.io.mcap_summary.summarize` (the summary section and the
chunks' message indexes, no message decompressed) against the ``mcap`` package's own
``SeekingReader.get_summary`` on the same file, side by side in this run (target: at most
5 times as long), and the linear scan it falls back to for a file without a summary.
Medians of repeats. Uses ``datasets/paper-loop-teach.mcap`` when present (``make demo``
writes it), else simulates it into a temporary folder first (about 40 s).
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import numpy as np
from bench_memory import teach_log
from mcap.reader import SeekingReader
from targets import one_thread

from visnav_cli.io.mcap_records import ReadStats, iter_records
from visnav_cli.io.mcap_summary import summarize

REPEATS = 15
TARGET_RATIO = 5.0


def median_s(fn, repeats: int = REPEATS) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return float(np.median(times))


def get_summary(path: Path) -> None:
    with open(path, "rb") as stream:
        SeekingReader(stream).get_summary()


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        log = teach_log(Path(tmp))
        summary = summarize(log)
        assert summary.scanned is None, summary.scanned
        ours, theirs = median_s(lambda: summarize(log)), median_s(lambda: get_summary(log))
        linear = median_s(lambda: sum(1 for _ in iter_records(log, ReadStats(), emit_chunks=True)), repeats=3)
        ratio = ours / theirs
        print(
            f"inspect (summarize) paper-loop teach log, {log.stat().st_size / 1e6:.0f} MB, "
            f"{summary.message_count} messages: {1e3 * ours:.1f} ms, mcap get_summary {1e3 * theirs:.1f} ms, "
            f"ratio {ratio:.2f} (target <= {TARGET_RATIO:g}): {'PASS' if ratio <= TARGET_RATIO else 'MISS'}"
        )
        print(f"  the linear scan it falls back to without a summary: {1e3 * linear:.0f} ms")


if __name__ == "__main__":
    one_thread()
    main()
