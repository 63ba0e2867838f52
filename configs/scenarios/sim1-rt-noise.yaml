# Simulation 1 with 0.5 px noise, RT (10) on the path.
# The paper's section IV-A, method.md section 8. Run it with
#   visnav scenario run configs/scenarios/sim1-rt-noise.yaml -o out/paper/sim1-rt-noise
name: sim1-rt-noise
description: "Simulation 1 with Gaussian pixel noise of 0.5 px on the key points and on every current view, RT (10) on the path"
world: paper-loop
path: paper-loop
camera: paper-sim
points: {spacing_m: 1.0, noise_px: 0.5}
profile: {v_min: 0.2, v_max: 0.4, d_min: 0.8}
replay:
  controller: {kind: rt}
  noise_px: 0.5
