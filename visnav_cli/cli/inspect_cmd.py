"""``visnav inspect FILE.mcap``: topics, types, counts, rates, time span, attachments, metadata."""

from __future__ import annotations

from pathlib import Path

import typer

from visnav_cli.cli.app import app
from visnav_cli.cli.common import reports_errors, warn
from visnav_cli.io.mcap_read import McapSummary, summarize


def _seconds(stamp_ns: int | None) -> str:
    return "-" if stamp_ns is None else f"{stamp_ns / 1e9:.9f} s"


def _table(rows: list[tuple[str, ...]], right: set[int]) -> list[str]:
    """Rows as aligned columns (columns in ``right`` right-aligned), two spaces apart."""
    widths = [max(len(row[i]) for row in rows) for i in range(len(rows[0]))]
    return [
        "  ".join(cell.rjust(w) if i in right else cell.ljust(w) for i, (cell, w) in enumerate(zip(row, widths))).rstrip()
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
        rows = [("topic", "type", "count", "rate Hz")]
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
        lines.append(f"  {meta_name}: " + ", ".join(f"{k}={v}" for k, v in values.items()))
    return "\n".join(lines)


@app.command()
@reports_errors
def inspect(file: Path = typer.Argument(..., help="MCAP log to describe.", show_default=False)) -> None:
    """Describe an MCAP log: topics with types, counts and rates, time span, attachments, metadata."""
    summary = summarize(file)
    if summary.damage:
        warn(f"{summary.damage}; showing what precedes it")
    typer.echo(format_summary(str(file), summary))
