# Held-out (issue 11): a path and world no default was chosen on. make paper sweeps it over 20 seeds
# and docs/results.md reports it in its own section. One run:
#   visnav scenario run configs/scenarios/heldout/heldout-corridor-s.yaml -o out/x
name: heldout-corridor-s
description: "Held out: the corridor's S-bends (corridor-s, 21 m, radii 2.5-3 m), landmarks drawn around the path, paper camera, keys every 1 m, d_min 0.8 m, 0.5 px noise on the keys and the views, RT+ (11)"
world: corridor
path: corridor-s
camera: paper-sim
points: {spacing_m: 1.0, noise_px: 0.5, landmarks: around-path}
profile: {v_min: 0.2, v_max: 0.4, d_min: 0.8}
replay:
  controller: {kind: rt+}
  noise_px: 0.5
