# Issue 6, faults in the loop: a moving occluder 30% of the field of view wide crosses the view every 13 s.
# Run by `make robustness` (visnav sweep); one run: visnav scenario run configs/scenarios/faults/points-occluder-30.yaml -o out/x
name: points-occluder-30
description: "points mode: a moving occluder 30% of the field of view wide crosses the view every 13 s"
world: paper-loop
path: paper-loop
camera: paper-sim
points: {spacing_m: 1.0, noise_px: 0.0}
profile: {v_min: 0.2, v_max: 0.4, d_min: 0.8}
sweep_seeds: 10
replay:
  controller: {kind: rt+}
  faults: {occluder_width: 0.3}
