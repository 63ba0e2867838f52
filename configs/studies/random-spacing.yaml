# Simulation 1 with keys at spacings drawn uniformly from 0.6-1.4 m (1 m on average), 0.5 px
# noise on the keys and on every current view, RT+: the sensitivity study's random spacing.
name: sim1-random-spacing
description: "Simulation 1, keys at random spacing 0.6-1.4 m, 0.5 px noise, RT+ (11) on the path"
world: paper-loop
path: paper-loop
camera: paper-sim
points: {random_spacing_m: [0.6, 1.4], noise_px: 0.5}
profile: {v_min: 0.2, v_max: 0.4, d_min: 0.8}
replay:
  controller: {kind: rt+}
  noise_px: 0.5
