# Issue 6, faults in the loop: start 0.5 m left of the first key, turned 20 deg.
# Run by `make robustness` (visnav sweep); one run: visnav scenario run configs/scenarios/faults/points-start-off.yaml -o out/x
name: points-start-off
description: "points mode: start 0.5 m left of the first key, turned 20 deg"
world: paper-loop
path: paper-loop
camera: paper-sim
points: {spacing_m: 1.0, noise_px: 0.0}
profile: {v_min: 0.2, v_max: 0.4, d_min: 0.8}
sweep_seeds: 10
replay:
  controller: {kind: rt+}
  start_offset: [0.5, 20.0]
