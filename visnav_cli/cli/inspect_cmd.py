"""``visnav inspect FILE.mcap``: topics, types, counts, rates, time span, attachments, metadata."""

from __future__ import annotations

import json
import textwrap
from dataclasses import asdict
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer

from visnav_cli.cli.app import app
from visnav_cli.cli.common import one_line, reports_errors, warn
from visnav_cli.errors import McapError

if TYPE_CHECKING:
    from visnav_cli.io.mcap_summary import McapSummary


def _seconds(stamp_ns: int | None) -> str:
    return "-" if stamp_ns is None else f"{stamp_ns / 1e9:.9f} s"


def _table(rows: list[tuple[str, ...]], right: set[int]) -> list[str]:
    """Rows as aligned columns (columns in ``right`` right-aligned), two spaces apart."""
    widths = [max(len(row[i]) for row in rows) for i in range(len(rows[0]))]
    return [
        "  ".join(
            cell.rjust(w) if i in right else cell.ljust(w) for i, (cell, w) in enumerate(zip(row, widths))
        ).rstrip()
        for row in rows
    ]


def format_summary(name: str, s: McapSummary) -> str:
    lines = [
        f"file:       {name}",
        f"profile:    {s.profile or '-'} (written by {s.library or '-'})",
        f"messages:   {s.message_count} on {len(s.topics)} topic(s)",
        f"start:      {_seconds(s.start_ns)}",
        f"end:        {_seconds(s.end_ns)}",
        f"duration:   {s.duration_ns / 1e9:.3f} s",
    ]
    if s.topics:
        rows: list[tuple[str, ...]] = [("topic", "type", "count", "rate Hz")]
        for t in s.topics:
            msgtype = (t.msgtype or "-") + ("" if t.encoding == "cdr" else f" ({t.encoding})")
            rate = "-" if t.rate_hz is None else f"{t.rate_hz:.2f}"
            rows.append((t.topic, msgtype, str(t.count), rate))
        lines += ["", *_table(rows, right={2, 3})]
    lines += ["", f"attachments: {len(s.attachments) or 'none'}"]
    if s.attachments:
        rows = [(a.name, a.media_type or "-", f"{a.size} bytes") for a in s.attachments]
        lines += ["  " + line for line in _table(rows, right={2})]
    lines.append(f"metadata:    {len(s.metadata) or 'none'}")
    for meta_name, values in s.metadata.items():
        lines.append(f"  {one_line(meta_name)}:")
        for key, value in values.items():
            lines += _key_value(one_line(key), value)
    return "\n".join(lines)


def _key_value(key: str, value: str, width: int = 100) -> list[str]:
    """``    key: value``, a long value wrapped and a multi-line one kept, under 8 spaces."""
    parts = value.splitlines() or [""]
    if len(parts) == 1 and len(key) + len(value) + 6 <= width:
        return [f"    {key}: {one_line(value)}"]
    return [f"    {key}:"] + [
        textwrap.fill(one_line(part), width, initial_indent=" " * 8, subsequent_indent=" " * 8) or " " * 8
        for part in parts
    ]


def summary_document(name: str, s: McapSummary) -> dict[str, Any]:
    """The summary as plain data: what ``--json`` prints."""
    return {
        "file": name,
        "profile": s.profile,
        "library": s.library,
        "message_count": s.message_count,
        "start_ns": s.start_ns,
        "end_ns": s.end_ns,
        "duration_s": s.duration_ns / 1e9,
        "topics": [{**asdict(t), "rate_hz": t.rate_hz} for t in s.topics],
        "attachments": [asdict(a) for a in s.attachments],
        "metadata": {k: dict(v) for k, v in s.metadata.items()},
        "damage": s.damage,
        "scanned": s.scanned,
    }


@app.command()
@reports_errors
def inspect(
    file: Annotated[Path, typer.Argument(metavar="FILE", help="MCAP log to describe.", show_default=False)],
    as_json: Annotated[bool, typer.Option("--json", help="Print one JSON document instead.")] = False,
) -> None:
    """Describe an MCAP log.

    Topics with their types, counts and rates, the time span, attachments and metadata (a
    run's or memory's settings, one per line). Writes nothing.

    \b
    Example:
      visnav inspect datasets/paper-loop-teach.mcap
      visnav inspect run.mcap --json
    """
    from visnav_cli.io.mcap_summary import summarize

    summary = summarize(file)
    if summary.damage and not (summary.message_count or summary.attachments or summary.metadata):
        raise McapError(f"{summary.damage}, and nothing before it can be read")  # never an empty result
    if summary.damage:  # damage: read linearly, up to it
        warn(f"{summary.damage}; showing what precedes it")
    elif summary.scanned:
        warn(f"{file}: {summary.scanned}")
    if as_json:
        typer.echo(json.dumps(summary_document(str(file), summary), indent=2))
    else:
        typer.echo(format_summary(str(file), summary))
