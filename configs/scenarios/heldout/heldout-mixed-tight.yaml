# Held-out (issue 11): a path designed for it (configs/paths/mixed-tight.yaml: radii 1.0-2.5 m,
# S-bends), no default was chosen on it. make paper sweeps it over 20 seeds and docs/results.md
# reports it in its own section. One run:
#   visnav scenario run configs/scenarios/heldout/heldout-mixed-tight.yaml -o out/x
name: heldout-mixed-tight
description: "Held out: the mixed-tight path (about 19 m, radii 1.0-2.5 m, S-bends), landmarks drawn around the path, paper camera, keys every 1 m, d_min 0.8 m, 0.5 px noise on the keys and the views, RT+ (11)"
world: corridor
path: mixed-tight
camera: paper-sim
points: {spacing_m: 1.0, noise_px: 0.5, landmarks: around-path}
profile: {v_min: 0.2, v_max: 0.4, d_min: 0.8}
replay:
  controller: {kind: rt+}
  noise_px: 0.5
