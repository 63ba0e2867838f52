"""Run a study of configs/studies/ with ``visnav sweep`` and write its document.

    .venv/bin/python tools/study.py configs/studies/sensitivity.yaml -o out/study -j 2 \
        --doc docs/sensitivity.md [--executor ray [--address ADDR]]

Each part of the study is one sweep (``visnav sweep SCENARIO --seeds ... --set ...``) into
``OUT/PART``; a sweep started again skips the runs it has (its cache), so an interrupted study
resumes. The document gets, per part, its command, a table per grid cell (runs completed, the
median lateral RMS and the median largest |delta omega| of the completed runs), the sweep's
figures (copied next to the document) and whether the paper's setting (the part's ``default``)
is near the part's best cell: as many runs completed, and a median RMS within
:data:`NEAR_BEST` of the best's. Every number in it comes from this run.
"""

from __future__ import annotations

import argparse
import csv
import shutil
import subprocess
import sys
import time
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tools"))

from performance_doc import machine  # noqa: E402

from visnav_cli.io.atomic import atomic_path  # noqa: E402

#: The paper's setting is near the best when its median RMS is at most this times the best cell's.
NEAR_BEST = 1.10


def _text(value: Any) -> str:
    return str(value).lower() if isinstance(value, bool) else str(value)


def sweep_command(part: dict[str, Any], study: Path, seeds: str, out: Path, args: argparse.Namespace) -> list[str]:
    """The ``visnav sweep`` command line of one part."""
    scenario = part["scenario"]
    if str(scenario).endswith((".yaml", ".yml")):
        scenario = str((study.parent / scenario).relative_to(ROOT))
    command = ["visnav", "sweep", scenario, "--seeds", seeds]
    for key, values in part["set"].items():
        command += ["--set", f"{key}={','.join(_text(v) for v in values)}"]
    command += ["-o", str(out), "-j", str(args.jobs), "--executor", args.executor]
    return command + (["--address", args.address] if args.address else [])


def _median(values: list[float]) -> float:
    return float(np.median(values)) if values else float("nan")


def cells(table: Path, keys: list[str]) -> list[dict[str, Any]]:
    """Per grid cell of a sweep's runs.csv: its values, runs, completed runs, and the medians of
    the completed runs' lateral RMS (m) and largest |delta omega| (rad/s)."""
    with table.open(encoding="utf-8", newline="") as f:
        rows = list(csv.DictReader(f))
    out: dict[str, dict[str, Any]] = {}
    for row in rows:
        cell = out.setdefault(
            row["cell"],
            {"values": {k: row[k] for k in keys}, "runs": 0, "completed": 0, "rms": [], "domega": [], "others": []},
        )
        cell["runs"] += 1
        if row["status"] == "completed":
            cell["completed"] += 1
            cell["rms"].append(float(row["lateral_rms_m"]))
            cell["domega"].append(float(row["max_domega"]))
        else:
            keys_reached = f" at key {row['keys_reached']} of {row['n_keys']}" if row["keys_reached"] else ""
            cell["others"].append(f"{row['status']}{keys_reached}")
    for cell in out.values():
        cell["rms_median"], cell["domega_median"] = _median(cell["rms"]), _median(cell["domega"])
    return list(out.values())


def _same(value: str, wanted: Any) -> bool:
    try:
        return float(value) == float(wanted)
    except ValueError:
        return value == _text(wanted)


def verdict(part: dict[str, Any], found: list[dict[str, Any]]) -> tuple[str, bool | None]:
    """The sentence on the paper's setting against the part's best cell, and whether it is near."""
    ranked = sorted(found, key=lambda c: (-c["completed"], c["rms_median"]))
    best = ranked[0]
    name = ", ".join(f"{k} {v}" for k, v in best["values"].items())
    if "default" not in part:
        return f"Best cell: {name} (median RMS {100 * best['rms_median']:.2f} cm).", None
    default = [c for c in found if all(_same(c["values"][k], v) for k, v in part["default"].items())]
    mine = ", ".join(f"{k} {v}" for k, v in part["default"].items())
    if not default:
        return f"The paper's setting ({mine}) is not in this grid.", None
    d = default[0]
    near = d["completed"] == best["completed"] and d["rms_median"] <= NEAR_BEST * best["rms_median"]
    where = "the best cell" if d is best else f"the best cell is {name}"
    return (
        f"The paper's setting ({mine}) completes {d['completed']} of {d['runs']} runs with a median RMS of "
        f"{100 * d['rms_median']:.2f} cm; {where} ({best['completed']} of {best['runs']}, "
        f"{100 * best['rms_median']:.2f} cm): **{'near' if near else 'not near'} the best**.",
        near,
    )


def part_section(part: dict[str, Any], command: list[str], found: list[dict[str, Any]], figures: list[str]) -> str:
    keys = list(part["set"])
    lines = [f"## {part['title']}", "", "```sh", " ".join(command), "```", ""]
    lines += [
        "| " + " | ".join(keys) + " | completed | RMS median (cm) | max abs delta omega median (rad/s) | the others |"
    ]
    lines += ["|" + "---|" * (len(keys) + 4)]
    for c in found:
        values = " | ".join(c["values"][k] for k in keys)
        rms = "-" if np.isnan(c["rms_median"]) else f"{100 * c['rms_median']:.2f}"
        domega = "-" if np.isnan(c["domega_median"]) else f"{c['domega_median']:.4f}"
        others = "; ".join(f"{n} x {what}" for what, n in Counter(c["others"]).most_common()) or "-"
        lines.append(f"| {values} | {c['completed']}/{c['runs']} | {rms} | {domega} | {others} |")
    lines += ["", verdict(part, found)[0], ""]
    lines += [f"![{name}](sensitivity/{name})" for name in figures]
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("study", type=Path)
    parser.add_argument("-o", "--out", type=Path, required=True)
    parser.add_argument("-j", "--jobs", type=int, default=2)
    parser.add_argument("--executor", choices=("local", "ray"), default="local")
    parser.add_argument("--address")
    parser.add_argument("--doc", type=Path)
    args = parser.parse_args()
    study = yaml.safe_load(args.study.read_text(encoding="utf-8"))
    visnav = Path(sys.executable).with_name("visnav")
    sections, verdicts, walls = [], [], []
    figures_dir = args.doc.parent / "sensitivity" if args.doc else None
    for part in study["parts"]:
        out = args.out / part["name"]
        command = sweep_command(part, args.study.resolve(), str(study["seeds"]), out, args)
        start = time.monotonic()
        out.parent.mkdir(parents=True, exist_ok=True)
        if subprocess.run([str(visnav), *command[1:]], cwd=ROOT).returncode != 0:
            sys.exit(f"study {study['name']}: part {part['name']} failed: {' '.join(command)}")
        walls.append((part["name"], time.monotonic() - start))
        found = cells(out / "runs.csv", list(part["set"]))
        figures = []
        if figures_dir is not None:
            figures_dir.mkdir(parents=True, exist_ok=True)
            for png in sorted(out.glob("*.png")):
                figures.append(f"{part['name']}-{png.name}")
                shutil.copyfile(png, figures_dir / figures[-1])
        sections.append(part_section(part, command, found, figures))
        verdicts.append((part["title"], verdict(part, found)[1]))
        print(f"{part['name']}: {walls[-1][1]:.0f} s", flush=True)
    total = sum(w for _, w in walls)
    print(f"study {study['name']}: {total:.0f} s wall ({args.executor}, -j {args.jobs})")
    if args.doc is None:
        return
    near = [t for t, v in verdicts if v is True]
    far = [t for t, v in verdicts if v is False]
    header = [
        "# Sensitivity of the method to its settings",
        "",
        f"Generated by `python tools/study.py {args.study} -o {args.out} -j {args.jobs} --executor {args.executor} "
        f"--doc {args.doc}` (`make study`); do not edit by hand. Points mode (the paper's simulation: the "
        f"paper-loop, its landmarks projected through the paper's camera), seeds {study['seeds']} in every cell. "
        "The medians are over the completed runs of a cell. The paper's setting is near the best when it "
        f"completes as many runs as the best cell (the most completed, then the smallest median RMS) and its "
        f"median RMS is at most {NEAR_BEST:g} times the best's.",
        "",
        f"Machine: {machine()}. Wall time of the whole study: {total:.0f} s with `--executor {args.executor}` "
        f"and `-j {args.jobs}` ("
        + ", ".join(f"{name} {wall:.0f} s" for name, wall in walls)
        + "; a part found done by an earlier run costs only its reading).",
        "",
        "## In short",
        "",
        f"- Near the best: {'; '.join(near) or 'none'}.",
        f"- Not near the best: {'; '.join(far) or 'none'}.",
        "",
    ]
    with atomic_path(args.doc) as tmp:
        tmp.write_text("\n".join(header) + "\n" + "\n".join(sections), encoding="utf-8")
    print(f"wrote {args.doc}")


if __name__ == "__main__":
    main()
