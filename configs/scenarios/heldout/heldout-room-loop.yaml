# Held-out (issue 11): a path and world no default was chosen on. make paper sweeps it over 20 seeds
# and docs/results.md reports it in its own section. One run:
#   visnav scenario run configs/scenarios/heldout/heldout-room-loop.yaml -o out/x
name: heldout-room-loop
description: "Held out: the room loop (about 10 m, 0.8 m turns), landmarks drawn around the path, paper camera, keys every 0.5 m (the turns need them), d_min 0.4 m, 0.5 px noise on the keys and the views, RT+ (11)"
world: room
path: room-loop
camera: paper-sim
points: {spacing_m: 0.5, noise_px: 0.5, landmarks: around-path}
profile: {v_min: 0.2, v_max: 0.4, d_min: 0.4}
replay:
  controller: {kind: rt+}
  noise_px: 0.5
