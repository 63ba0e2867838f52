"""The equivalence rule of a change that alters bits (issue 29): before and after it, the 20-seed
sweeps of ``sim1-rtplus-noise``, ``sim1-rt-noise`` and ``sim1-images-rtplus`` and the images-mode
fault sweeps of docs/robustness.md complete as many runs or more, with the median lateral RMS and
the median largest |domega| within 5 % or better (no more than 1.05 times before).

    make -j2 equivalence    # runs those sweeps (make paper's and make robustness's rules) and
                            # records them: out/equivalence.json (the commit and every figure)
    .venv/bin/python tools/equivalence.py compare BEFORE.json AFTER.json

``compare`` prints the before/after table with a verdict per row and exits 1 if any row misses.
The medians are over the runs with a finite figure (``visnav sweep``'s spread).
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
from pathlib import Path

from visnav_cli.io.atomic import atomic_path

ROOT = Path(__file__).resolve().parents[1]
#: The sweeps of the rule under make paper's out/paper/sweeps/ (the faults' under out/robustness/).
POINTS_AND_IMAGES = ("sim1-rtplus-noise", "sim1-rt-noise", "sim1-images-rtplus")
#: How much worse a median may get: within 5 %.
TOLERANCE = 1.05


def _sweeps(out: Path) -> list[Path]:
    paper = [out / "paper" / "sweeps" / name / "sweep.json" for name in POINTS_AND_IMAGES]
    faults = sorted((ROOT / "configs" / "scenarios" / "faults").glob("images-*.yaml"))
    return paper + [out / "robustness" / "sweeps" / f.stem / "sweep.json" for f in faults]


def record(out: Path) -> dict:
    """Every sweep's runs, completions and the two medians, with the commit that made them."""
    rows = []
    for path in _sweeps(out):
        if not path.is_file():
            sys.exit(f"{path}: missing; run make -j2 equivalence first")
        sweep = json.loads(path.read_text(encoding="utf-8"))
        rows.append(
            {
                "scenario": sweep["scenario"],
                "runs": len(sweep["seeds"]),
                "completed": sweep["n_completed"],
                "rms_median_m": sweep["spread"]["lateral_rms_m"]["median"],
                "domega_median": sweep["spread"]["max_domega"]["median"],
            }
        )
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True)
    return {"commit": commit.stdout.strip() or "unknown", "rows": rows}


def _within(before: float, after: float) -> bool:
    """Whether ``after`` is within 5 % of ``before`` or better; two NaNs (no finite run either
    time) are alike."""
    return (math.isnan(before) and math.isnan(after)) or after <= TOLERANCE * before


def _change(before: float, after: float, spec: str) -> str:
    relative = f" ({after / before - 1:+.1%})" if before > 0 and math.isfinite(after) else ""
    return f"{before:{spec}} -> {after:{spec}}{relative}"


def compare(before: dict, after: dict) -> tuple[str, bool]:
    """The markdown table of the rule, row by row, and whether every row holds."""
    lines = [
        f"before {before['commit']}, after {after['commit']}; within 5 %: after <= {TOLERANCE} x before",
        "",
        "| scenario | completed | median lateral RMS (cm) | median largest abs(domega) (rad/s) | rule |",
        "|---|---|---|---|---|",
    ]
    ok_all = True
    previous = {row["scenario"]: row for row in before["rows"]}
    for name in sorted(set(previous) - {row["scenario"] for row in after["rows"]}):
        lines.append(f"| {name} | not in after | | | NOT RUN |")
        ok_all = False
    for row in after["rows"]:
        old = previous.get(row["scenario"])
        if old is None or old["runs"] != row["runs"]:
            lines.append(f"| {row['scenario']} | not in before with {row['runs']} runs | | | NOT RUN |")
            ok_all = False
            continue
        ok = row["completed"] >= old["completed"] and all(
            _within(old[key], row[key]) for key in ("rms_median_m", "domega_median")
        )
        ok_all &= ok
        lines.append(
            f"| {row['scenario']} | {old['completed']}/{old['runs']} -> {row['completed']}/{row['runs']} "
            f"| {_change(100 * old['rms_median_m'], 100 * row['rms_median_m'], '.2f')} "
            f"| {_change(old['domega_median'], row['domega_median'], '.4f')} | {'PASS' if ok else 'MISS'} |"
        )
    return "\n".join(lines), ok_all


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)
    rec = sub.add_parser("record", help="record the sweeps under OUT (make's out/) as JSON")
    rec.add_argument("out", type=Path)
    rec.add_argument("-o", "--output", type=Path, required=True)
    cmp = sub.add_parser("compare", help="the rule's table between two records")
    cmp.add_argument("before", type=Path)
    cmp.add_argument("after", type=Path)
    args = parser.parse_args()
    if args.command == "record":
        text = json.dumps(record(args.out), indent=1) + "\n"
        with atomic_path(args.output) as tmp:
            tmp.write_text(text, encoding="utf-8")
        print(f"wrote {args.output}")
        return
    table, ok = compare(*(json.loads(p.read_text(encoding="utf-8")) for p in (args.before, args.after)))
    print(table)
    sys.exit(0 if ok else 1)


if __name__ == "__main__":
    main()
