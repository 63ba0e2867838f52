# Issue 6, faults in the loop: the camera stops: every frame after the first is dropped.
# Run by `make robustness` (visnav sweep); one run: visnav scenario run configs/scenarios/faults/points-blackout.yaml -o out/x
name: points-blackout
description: "points mode: the camera stops: every frame after the first is dropped"
world: paper-loop
path: paper-loop
camera: paper-sim
points: {spacing_m: 1.0, noise_px: 0.0}
profile: {v_min: 0.2, v_max: 0.4, d_min: 0.8}
sweep_seeds: 10
replay:
  controller: {kind: rt+}
  faults: {drop_rate: 1.0}
