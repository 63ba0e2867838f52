# Issue 6, faults in the loop: outlier matches: 30% of the points moved to random pixels.
# Run by `make robustness` (visnav sweep); one run: visnav scenario run configs/scenarios/faults/points-outliers-30.yaml -o out/x
name: points-outliers-30
description: "points mode: outlier matches: 30% of the points moved to random pixels"
world: paper-loop
path: paper-loop
camera: paper-sim
points: {spacing_m: 1.0, noise_px: 0.0}
profile: {v_min: 0.2, v_max: 0.4, d_min: 0.8}
sweep_seeds: 20
replay:
  controller: {kind: rt+}
  faults: {outlier_fraction: 0.3}
