# Issue 6, faults in the loop: dropped frames: 30% of the control periods get no frame.
# Run by `make robustness` (visnav sweep); one run: visnav scenario run configs/scenarios/faults/points-drop-30.yaml -o out/x
name: points-drop-30
description: "points mode: dropped frames: 30% of the control periods get no frame"
world: paper-loop
path: paper-loop
camera: paper-sim
points: {spacing_m: 1.0, noise_px: 0.0}
profile: {v_min: 0.2, v_max: 0.4, d_min: 0.8}
sweep_seeds: 10
replay:
  controller: {kind: rt+}
  faults: {drop_rate: 0.3}
