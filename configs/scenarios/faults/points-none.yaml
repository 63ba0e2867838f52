# Issue 6, faults in the loop: no fault (the reference: Simulation 1, RT+).
# Run by `make robustness` (visnav sweep); one run: visnav scenario run configs/scenarios/faults/points-none.yaml -o out/x
name: points-none
description: "points mode: no fault (the reference: Simulation 1, RT+)"
world: paper-loop
path: paper-loop
camera: paper-sim
points: {spacing_m: 1.0, noise_px: 0.0}
profile: {v_min: 0.2, v_max: 0.4, d_min: 0.8}
sweep_seeds: 10
replay:
  controller: {kind: rt+}
