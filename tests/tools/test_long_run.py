"""tools/long_run.py: the long-run figures of docs/robustness.md, measured here on a short run."""

from __future__ import annotations

import importlib.util
import json
import sys

import numpy as np
import pytest

from visnav_cli.io.config import REPO_ROOT

_spec = importlib.util.spec_from_file_location("long_run", REPO_ROOT / "tools" / "long_run.py")
long_run = sys.modules.setdefault("long_run", importlib.util.module_from_spec(_spec))
_spec.loader.exec_module(long_run)

SCENARIO = """name: short
world: paper-loop
path: {path}
camera: paper-sim
points: {{spacing_m: 1.0, landmarks: around-path}}
profile: {{v_min: 0.2, v_max: 0.4, d_min: 0.8}}
replay:
  controller: {{kind: rt+}}
  max_time_s: {max_time_s}
"""


def short_scenario(folder, max_time_s: float = 100.0):
    """A points scenario on a 2 m straight (two laps of it: one 4 m straight split at 2 m)."""
    path = folder / "short.yaml"
    path.write_text("name: short\nstart: [0.0, 0.0, 0.0]\nsegments:\n  - {kind: straight, length_m: 2.0}\n")
    scenario = folder / "scenario.yaml"
    scenario.write_text(SCENARIO.format(path=path, max_time_s=max_time_s))
    return scenario


def test_figures_of_a_short_run_add_up(tmp_path, capsys):
    scenario = short_scenario(tmp_path)
    out = tmp_path / "long-run.json"
    long_run.main(["-o", str(out), "--laps", "2", "--scenario", str(scenario), "--trace"])
    assert "completed, keys 5/5" in capsys.readouterr().out
    assert sorted(p.name for p in tmp_path.iterdir()) == ["long-run.json", "scenario.yaml", "short.yaml"]
    f = json.loads(out.read_text())
    assert (f["path_length_m"], f["laps"], f["status"], f["n_keys"]) == (pytest.approx(4.0), 2, "completed", 5)
    laps, m, t = f["per_lap"], f["memory"], f["time"]
    # Every step is in one lap, and the per-lap errors recombine into the run's.
    assert [lap["lap"] for lap in laps] == [1, 2] and all(lap["steps"] > 10 for lap in laps)
    steps = np.array([lap["steps"] for lap in laps])
    assert steps.sum() == f["steps"]
    rms = np.array([lap["lateral_rms_m"] for lap in laps])
    assert np.sqrt(np.sum(steps * rms**2) / steps.sum()) == pytest.approx(f["lateral_rms_m"], rel=1e-9)
    assert max(lap["lateral_max_m"] for lap in laps) == pytest.approx(f["lateral_max_m"], rel=1e-12)
    assert (t["first_lap_median_s"], t["last_lap_median_s"]) == (laps[0]["step_median_s"], laps[1]["step_median_s"])
    assert t["last_over_first"] == pytest.approx(t["last_lap_median_s"] / t["first_lap_median_s"])
    # One memory sample per key reached after the first; the replay still holds its output.
    assert m["samples"] == f["keys_reached"] - 1
    assert m["output_step_arrays_bytes"] == f["steps"] * m["output_per_step_bytes"]
    assert m["traced_after_run_bytes"] >= m["output_step_arrays_bytes"] > 0
    assert m["traced_peak_bytes"] >= m["traced_last_key_bytes"] >= m["traced_first_key_bytes"] > 0
    assert m["output_run_mcap_bytes"] > 0 and m["rss_last_key_bytes"] > 0


@pytest.mark.parametrize(
    ("where", "laps", "message"),
    [
        ("missing/long-run.json", "1", "output folder does not exist: .*missing"),
        ("long-run.json", "0", "laps must be >= 1, got 0"),
    ],
)
def test_bad_input_is_one_line_and_writes_nothing(tmp_path, where, laps, message):
    with pytest.raises(SystemExit, match=f"^long_run: {message}$"):
        long_run.main(["-o", str(tmp_path / where), "--laps", laps])
    assert not any(tmp_path.iterdir())


def test_a_run_reaching_no_key_is_one_line(tmp_path):
    scenario = short_scenario(tmp_path, max_time_s=0.5)  # times out before the first key
    out = tmp_path / "long-run.json"
    with pytest.raises(SystemExit, match="^long_run: the run ended timeout before reaching a key: nothing to measure$"):
        long_run.main(["-o", str(out), "--laps", "2", "--scenario", str(scenario)])
    assert not out.exists()
