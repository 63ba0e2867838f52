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


def _best(found: list[dict[str, Any]]) -> dict[str, Any]:
    """The most completed runs, then the smallest median RMS."""
    return sorted(found, key=lambda c: (-c["completed"], np.nan_to_num(c["rms_median"], nan=np.inf)))[0]


def _near(mine: dict[str, Any], best: dict[str, Any]) -> bool:
    if mine["completed"] != best["completed"]:
        return False
    return best["completed"] == 0 or mine["rms_median"] <= NEAR_BEST * best["rms_median"]


def _cell_text(cell: dict[str, Any], keys: list[str]) -> str:
    rms = "no run completed" if cell["completed"] == 0 else f"{100 * cell['rms_median']:.2f} cm"
    values = ", ".join(f"{k} {cell['values'][k]}" for k in keys)
    return f"{values} ({cell['completed']} of {cell['runs']}, {rms})"


def verdict(part: dict[str, Any], found: list[dict[str, Any]]) -> tuple[str, bool | None]:
    """The sentence on the paper's setting against the part's best cell, and whether it is near.
    Where the grid has keys the setting does not fix (a condition such as the noise), the setting
    is compared with the best cell at each of their values, and is near only if near at every one."""
    keys = list(found[0]["values"])
    if "default" not in part:
        return f"Best cell: {_cell_text(_best(found), keys)}.", None
    fixed = list(part["default"])
    others = [k for k in keys if k not in fixed]
    mine_text = ", ".join(f"{k} {v}" for k, v in part["default"].items())
    slices: dict[tuple[str, ...], list[dict[str, Any]]] = {}
    for c in found:
        slices.setdefault(tuple(c["values"][k] for k in others), []).append(c)
    sentences, near_all = [], True
    for cells_ in slices.values():
        mine = [c for c in cells_ if all(_same(c["values"][k], v) for k, v in part["default"].items())]
        if not mine:
            return f"The paper's setting ({mine_text}) is not in this grid.", None
        best, near = _best(cells_), _near(mine[0], _best(cells_))
        near_all &= near
        where = "itself the best" if mine[0] is best else f"the best is {_cell_text(best, fixed)}"
        at = "at " + ", ".join(f"{k} {mine[0]['values'][k]}" for k in others) + ": " if others else ""
        sentences.append(f"{at}{_cell_text(mine[0], fixed)}, {where}, {'near' if near else 'not near'}")
    return (
        f"The paper's setting ({mine_text}) against the best cell: {'; '.join(sentences)}. "
        f"**{'Near' if near_all else 'Not near'} the best.**",
        near_all,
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


def study_arguments(description: str) -> argparse.ArgumentParser:
    """The options of a study's tool: the study file, ``-o``, ``-j``, the executor and ``--doc``."""
    parser = argparse.ArgumentParser(description=description)
    parser.add_argument("study", type=Path)
    parser.add_argument("-o", "--out", type=Path, required=True)
    parser.add_argument("-j", "--jobs", type=int, default=2)
    parser.add_argument("--executor", choices=("local", "ray"), default="local")
    parser.add_argument("--address")
    parser.add_argument("--doc", type=Path)
    return parser


def main() -> None:
    args = study_arguments(__doc__.splitlines()[0]).parse_args()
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
