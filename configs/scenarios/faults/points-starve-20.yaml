# Issue 6, faults in the loop: frames with almost no matches: 20% of the frames keep 6 points.
# Run by `make robustness` (visnav sweep); one run: visnav scenario run configs/scenarios/faults/points-starve-20.yaml -o out/x
name: points-starve-20
description: "points mode: frames with almost no matches: 20% of the frames keep 6 points"
world: paper-loop
path: paper-loop
camera: paper-sim
points: {spacing_m: 1.0, noise_px: 0.0}
profile: {v_min: 0.2, v_max: 0.4, d_min: 0.8}
sweep_seeds: 10
replay:
  controller: {kind: rt+}
  faults: {starve_rate: 0.2}
